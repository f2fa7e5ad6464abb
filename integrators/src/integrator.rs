//! The integrator trait that every method implements (built-in or user-defined), its metadata,
//! the outcome of one step attempt, statistics, and the error norm shared by all methods.

use nalgebra::DVector;

use crate::error::{IntegratorError, SettingsError};
use crate::system::SystemHandle;

/// How a method uses a system capability.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Use {
    /// Not used.
    No,
    /// Used when the system provides it; approximated (finite differences) otherwise.
    Optional,
    /// Required: the driver refuses to run if the system does not provide it.
    Required,
}

/// What a method needs from the system.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Needs {
    /// The Jacobian ∂f/∂y (or, for structural methods, the tangents K and C).
    pub jacobian: Use,
    /// The second-order form M(q)·v' = f(t, q, v).
    pub second_order: bool,
    /// The mass matrix M(q) (only second-order systems provide it).
    pub mass_matrix: bool,
}

/// Metadata a method declares; the driver checks it against the system before the first step.
#[derive(Debug, Clone, PartialEq)]
pub struct MethodInfo {
    /// Name (the serde name for built-ins).
    pub name: String,
    /// Order of convergence p of the method (global error O(hᵖ)).
    pub order: u32,
    /// Order p̂ of the local error estimate's lower-order solution, or `None` when the method
    /// gives no error estimate (then it runs with a fixed step). The driver's controller uses
    /// the exponent 1/(p̂ + 1).
    pub error_order: Option<u32>,
    /// Whether the method adapts its step (requires an error estimate).
    pub adaptive: bool,
    /// Whether [`Integrator::dense_output`] interpolates inside the last step.
    pub dense_output: bool,
    /// Whether the method chooses its next step itself ([`StepOutcome::suggested_h`]).
    pub own_step_control: bool,
    /// What the method needs from the system.
    pub needs: Needs,
    /// One line on the method (shown by the CLI listing).
    pub summary: String,
}

/// Why a step attempt was rejected.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RejectReason {
    /// The local error estimate exceeded the tolerance.
    ErrorTooLarge,
    /// The Newton iteration diverged or did not converge in time.
    NewtonFailure,
    /// The iteration matrix was singular.
    SingularMatrix,
    /// A stage value was not finite.
    NonFinite,
}

/// Result of one step attempt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// `true`: the integrator advanced its state to the step end. `false`: the state is unchanged.
    pub accepted: bool,
    /// Scaled local error norm (≤ 1 means within tolerance), if the method estimates it.
    pub error_norm: Option<f64>,
    /// The next step size \[s\] the method suggests (methods with their own step control), or
    /// `None` to let the driver's PI controller choose.
    pub suggested_h: Option<f64>,
    /// Set when rejected.
    pub reason: Option<RejectReason>,
}

impl StepOutcome {
    /// Accepted, with an optional error norm and suggestion.
    pub fn accepted(error_norm: Option<f64>, suggested_h: Option<f64>) -> Self {
        Self {
            accepted: true,
            error_norm,
            suggested_h,
            reason: None,
        }
    }
    /// Rejected for `reason`.
    pub fn rejected(
        reason: RejectReason,
        error_norm: Option<f64>,
        suggested_h: Option<f64>,
    ) -> Self {
        Self {
            accepted: false,
            error_norm,
            suggested_h,
            reason: Some(reason),
        }
    }
}

/// One step request: the step size and the exact time the step ends at. `t_end` equals t + h up
/// to rounding; integrators set their time to `t_end` on acceptance so that the driver lands
/// exactly on output and stop times.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Step size \[s\].
    pub h: f64,
    /// Time \[s\] at the end of the step.
    pub t_end: f64,
}

/// Counters of one run.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Accepted steps.
    pub accepted_steps: u64,
    /// Rejected step attempts.
    pub rejected_steps: u64,
    /// Right-hand side / acceleration / force evaluations (including those for finite differences).
    pub f_evals: u64,
    /// Jacobian (or tangent) evaluations, analytic or by finite differences.
    pub jacobian_evals: u64,
    /// Mass-matrix evaluations.
    pub mass_evals: u64,
    /// Residual evaluations `M(q)·a − f(t, q, v)` ([`crate::SystemHandle::residual`]; each
    /// about the cost of one inverse-dynamics pass, not counted in `f_evals`).
    pub residual_evals: u64,
    /// LU factorizations (a complex one counts as one).
    pub factorizations: u64,
    /// Linear solves with a factorized matrix.
    pub linear_solves: u64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// Newton failures (each led to a smaller step or an error).
    pub newton_failures: u64,
}

impl std::ops::AddAssign for Stats {
    /// Accumulate the counters of another run (or session) into these.
    fn add_assign(&mut self, b: Stats) {
        self.accepted_steps += b.accepted_steps;
        self.rejected_steps += b.rejected_steps;
        self.f_evals += b.f_evals;
        self.jacobian_evals += b.jacobian_evals;
        self.mass_evals += b.mass_evals;
        self.residual_evals += b.residual_evals;
        self.factorizations += b.factorizations;
        self.linear_solves += b.linear_solves;
        self.newton_iterations += b.newton_iterations;
        self.newton_failures += b.newton_failures;
    }
}

impl Stats {
    /// All step attempts.
    pub fn steps(&self) -> u64 {
        self.accepted_steps + self.rejected_steps
    }
}

/// Resolved tolerances: relative `rtol` and per-component absolute `atol`.
#[derive(Debug, Clone, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance \[-\].
    pub rtol: f64,
    /// Absolute tolerance per component \[units of y\].
    pub atol: DVector<f64>,
    /// Newton tolerance (scaled norm of the last Newton correction), if set by the user.
    pub newton_tol: Option<f64>,
    /// Maximum Newton iterations per step.
    pub newton_max_iter: u32,
    /// Accept every step whatever its error estimate (fixed-step mode of adaptive methods).
    pub accept_all: bool,
}

impl Tolerances {
    /// Uniform tolerances for n components.
    pub fn uniform(n: usize, rtol: f64, atol: f64) -> Self {
        Self {
            rtol,
            atol: DVector::from_element(n, atol),
            newton_tol: None,
            newton_max_iter: 7,
            accept_all: false,
        }
    }

    /// Root-mean-square norm of `e` scaled by sc_i = atol_i + rtol·max(|a_i|, |b_i|).
    pub fn norm(&self, e: &DVector<f64>, a: &DVector<f64>, b: &DVector<f64>) -> f64 {
        let n = e.len();
        if n == 0 {
            return 0.0;
        }
        let mut s = 0.0;
        for i in 0..n {
            let sc = self.atol[i] + self.rtol * a[i].abs().max(b[i].abs());
            let r = e[i] / sc;
            s += r * r;
        }
        let r = (s / n as f64).sqrt();
        if r.is_nan() {
            f64::INFINITY
        } else {
            r
        }
    }

    /// Same as [`Tolerances::norm`] over the index range `offset..offset + e.len()` of a and b.
    pub fn norm_range(&self, e: &DVector<f64>, offset: usize, a: &DVector<f64>) -> f64 {
        let n = e.len();
        if n == 0 {
            return 0.0;
        }
        let mut s = 0.0;
        for i in 0..n {
            let sc = self.atol[offset + i] + self.rtol * a[offset + i].abs();
            let r = e[i] / sc;
            s += r * r;
        }
        let r = (s / n as f64).sqrt();
        if r.is_nan() {
            f64::INFINITY
        } else {
            r
        }
    }
}

/// A time-stepping method. Implement it outside the crate to add a method; the [`Driver`]
/// provides step-size control, landing on output/stop times, events and statistics.
///
/// Protocol: the driver calls [`init`](Integrator::init) once (allocate, store tolerances), then
/// [`reset`](Integrator::reset) at the start of every run (cheap: no allocation, forget the
/// history that is no longer valid), then repeatedly [`attempt_step`](Integrator::attempt_step),
/// with [`input_changed`](Integrator::input_changed) where a held input steps.
/// An accepted attempt advances [`t`](Integrator::t) / [`y`](Integrator::y) to the step end;
/// a rejected one leaves them unchanged.
///
/// `Send`: a [`Driver`] (and a simulation built on it) can move to another thread, e.g. one kept
/// inside a Python object that integrates with the interpreter lock released.
///
/// [`Driver`]: crate::Driver
pub trait Integrator: Send {
    /// Metadata (order, error estimate, needs, ...).
    fn info(&self) -> MethodInfo;
    /// Prepares for a system of dimension `sys.dim()` with tolerances `tol`, starting at
    /// (t0, y0). May allocate.
    fn init(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        tol: &Tolerances,
    ) -> Result<(), IntegratorError>;
    /// Restarts at (t, y) with the same dimension and tolerances: must be cheap (the controller
    /// loop restarts the integrator at every control tick). Cached Jacobians may be kept as a
    /// first guess; step history must be dropped.
    fn reset(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError>;
    /// The right-hand side changed discontinuously at the current time (a zero-order-hold input
    /// stepped, e.g. a controller tick) while the state is continuous. Refresh whatever was
    /// cached of f(t, y) (FSAL stages, the acceleration of structural methods); keep step-size
    /// history, Jacobian and factorization, which depend on the state only. Dense output of the
    /// step before need not stay valid. The default restarts with [`reset`](Integrator::reset)
    /// at the current state (correct for any method, but it drops the history and copies y).
    fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        let (t, y) = (self.t(), self.y().clone());
        self.reset(sys, t, &y)
    }
    /// Attempts one step from the current state. Counters go into `sys.stats`.
    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError>;
    /// Current time \[s\].
    fn t(&self) -> f64;
    /// Current state y (length `sys.dim()`).
    fn y(&self) -> &DVector<f64>;
    /// Interpolates the state at time `t` inside the last accepted step into `out`; returns
    /// `false` if the method has no dense output.
    fn dense_output(&self, _t: f64, _out: &mut DVector<f64>) -> bool {
        false
    }
}

pub(crate) fn check_tolerances(tol: &Tolerances, n: usize) -> Result<(), SettingsError> {
    if tol.atol.len() != n {
        return Err(SettingsError::ToleranceLength {
            given: tol.atol.len(),
            expected: n,
        });
    }
    Ok(())
}

/// Cubic Hermite interpolation at θ ∈ [0, 1] between (y0, h·f0) and (y1, h·f1), written into out.
pub(crate) fn hermite(
    theta: f64,
    h: f64,
    y0: &DVector<f64>,
    f0: &DVector<f64>,
    y1: &DVector<f64>,
    f1: &DVector<f64>,
    out: &mut DVector<f64>,
) {
    let t2 = theta * theta;
    let t3 = t2 * theta;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = t3 - 2.0 * t2 + theta;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = t3 - t2;
    for i in 0..out.len() {
        out[i] = h00 * y0[i] + h10 * h * f0[i] + h01 * y1[i] + h11 * h * f1[i];
    }
}

/// Linear interpolation at θ ∈ [0, 1] between y0 and y1.
pub(crate) fn linear(theta: f64, y0: &DVector<f64>, y1: &DVector<f64>, out: &mut DVector<f64>) {
    for i in 0..out.len() {
        out[i] = (1.0 - theta) * y0[i] + theta * y1[i];
    }
}

/// Index of the first non-finite component.
pub(crate) fn first_non_finite(y: &DVector<f64>) -> Option<usize> {
    y.iter().position(|x| !x.is_finite())
}

/// Newton convergence monitor shared by the implicit methods (Hairer's rate-based test): with
/// η = θ/(1−θ) from the observed contraction θ, the iteration has converged when η·‖Δ‖ ≤ tol.
#[derive(Debug, Clone, Copy)]
pub(crate) struct NewtonMonitor {
    pub eta: f64,
    prev: f64,
    pub theta: f64,
}

/// Verdict after one Newton iteration.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum NewtonVerdict {
    Converged,
    Continue,
    Diverged,
}

impl NewtonMonitor {
    pub fn new() -> Self {
        Self {
            eta: 1.0,
            prev: 0.0,
            theta: 0.0,
        }
    }
    /// Called at the start of each step: η is carried over, relaxed towards 1.
    pub fn start(&mut self) {
        self.eta = self.eta.max(f64::EPSILON).powf(0.8);
        self.prev = 0.0;
        self.theta = 0.0;
    }
    /// After iteration `k` (0-based) with scaled correction norm `dnorm`.
    pub fn update(&mut self, k: u32, dnorm: f64, tol: f64, max_iter: u32) -> NewtonVerdict {
        if !dnorm.is_finite() {
            return NewtonVerdict::Diverged;
        }
        if k > 0 {
            self.theta = dnorm / self.prev.max(f64::MIN_POSITIVE);
            if self.theta >= 0.99 {
                return NewtonVerdict::Diverged;
            }
            self.eta = self.theta / (1.0 - self.theta);
            // Predict whether the remaining iterations can reach the tolerance.
            let left = max_iter.saturating_sub(k + 1) as i32;
            if self.theta.powi(left) / (1.0 - self.theta) * dnorm > tol && left > 0 && k >= 2 {
                return NewtonVerdict::Diverged;
            }
        }
        self.prev = dnorm;
        if self.eta * dnorm <= tol || dnorm == 0.0 {
            NewtonVerdict::Converged
        } else if k + 1 >= max_iter {
            NewtonVerdict::Diverged
        } else {
            NewtonVerdict::Continue
        }
    }
}
