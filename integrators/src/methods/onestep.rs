//! One-step implicit methods on the first-order form, run with a fixed step: backward Euler
//! (order 1, L-stable), implicit midpoint (order 2, symplectic, A-stable) and the trapezoidal
//! rule (order 2, A-stable). All three solve z = h·(β₀·f(t, y) + β₁·f(t + σh, y + σz)) for the
//! increment z = y₁ − y₀ by a simplified Newton iteration with the matrix I − hβ₁σ·J; the
//! Jacobian and its LU factorization are kept across steps while the iteration contracts well.

use nalgebra::{DMatrix, DVector};

use crate::error::IntegratorError;
use crate::integrator::{
    check_tolerances, linear, Integrator, MethodInfo, NewtonMonitor, NewtonVerdict, Step,
    StepOutcome, Tolerances,
};
use crate::linalg::DenseLu;
use crate::system::SystemHandle;

/// Which one-step implicit rule.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OneStepKind {
    /// y₁ = y₀ + h·f(t₁, y₁).
    BackwardEuler,
    /// y₁ = y₀ + h·f(t₀ + h/2, (y₀ + y₁)/2).
    ImplicitMidpoint,
    /// y₁ = y₀ + h/2·(f(t₀, y₀) + f(t₁, y₁)).
    Trapezoidal,
}

impl OneStepKind {
    /// (β₀, β₁, σ).
    fn coeffs(self) -> (f64, f64, f64) {
        match self {
            OneStepKind::BackwardEuler => (0.0, 1.0, 1.0),
            OneStepKind::ImplicitMidpoint => (0.0, 1.0, 0.5),
            OneStepKind::Trapezoidal => (0.5, 0.5, 1.0),
        }
    }
    fn method(self) -> super::Method {
        match self {
            OneStepKind::BackwardEuler => super::Method::BackwardEuler,
            OneStepKind::ImplicitMidpoint => super::Method::ImplicitMidpoint,
            OneStepKind::Trapezoidal => super::Method::Trapezoidal,
        }
    }
}

/// A fixed-step one-step implicit method (see the module docs).
#[derive(Debug, Clone)]
pub struct OneStepImplicit {
    kind: OneStepKind,
    t: f64,
    t_prev: f64,
    y: DVector<f64>,
    y_prev: DVector<f64>,
    f0: DVector<f64>,
    f0_valid: bool,
    z: DVector<f64>,
    z_prev: DVector<f64>,
    h_prev: f64,
    ys: DVector<f64>,
    fs: DVector<f64>,
    g: DVector<f64>,
    jac: DMatrix<f64>,
    jac_valid: bool,
    jac_current: bool,
    lu: DenseLu<f64>,
    lu_valid: bool,
    lu_h: f64,
    tol: Option<Tolerances>,
    newton: NewtonMonitor,
}

impl OneStepImplicit {
    /// A new, uninitialized method of the given kind.
    pub fn new(kind: OneStepKind) -> Self {
        Self {
            kind,
            t: 0.0,
            t_prev: 0.0,
            y: DVector::zeros(0),
            y_prev: DVector::zeros(0),
            f0: DVector::zeros(0),
            f0_valid: false,
            z: DVector::zeros(0),
            z_prev: DVector::zeros(0),
            h_prev: 0.0,
            ys: DVector::zeros(0),
            fs: DVector::zeros(0),
            g: DVector::zeros(0),
            jac: DMatrix::zeros(0, 0),
            jac_valid: false,
            jac_current: false,
            lu: DenseLu::new(0),
            lu_valid: false,
            lu_h: 0.0,
            tol: None,
            newton: NewtonMonitor::new(),
        }
    }

    fn ensure_f0(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        if !self.f0_valid {
            sys.rhs(self.t, &self.y, &mut self.f0)?;
            self.f0_valid = true;
        }
        Ok(())
    }

    fn refresh_jacobian(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        self.ensure_f0(sys)?;
        sys.jacobian(self.t, &self.y, Some(&self.f0), &mut self.jac)?;
        self.jac_valid = true;
        self.jac_current = true;
        self.lu_valid = false;
        Ok(())
    }

    fn factor(&mut self, sys: &mut SystemHandle<'_>, h: f64) {
        let (_, b1, sigma) = self.kind.coeffs();
        let n = self.y.len();
        let c = -(h * b1 * sigma);
        let m = self.lu.matrix_mut();
        for j in 0..n {
            for i in 0..n {
                m[(i, j)] = c * self.jac[(i, j)];
            }
            m[(j, j)] += 1.0;
        }
        sys.stats.factorizations += 1;
        // A singular matrix leaves the factorization unusable; the Newton iteration then fails.
        self.lu.factorize();
        self.lu_valid = true;
        self.lu_h = h;
    }

    /// Newton solve for z; returns Ok(true) on convergence.
    fn newton(&mut self, sys: &mut SystemHandle<'_>, h: f64) -> Result<bool, IntegratorError> {
        let (b0, b1, sigma) = self.kind.coeffs();
        let n = self.y.len();
        let tol = self.tol.as_ref().expect("init called");
        let ntol = tol.newton_tol.unwrap_or(0.03);
        let max_iter = tol.newton_max_iter;
        // Predictor: the previous increment scaled to the new step.
        if self.h_prev > 0.0 {
            let r = h / self.h_prev;
            for i in 0..n {
                self.z[i] = r * self.z_prev[i];
            }
        } else {
            self.z.fill(0.0);
        }
        self.newton.start();
        for k in 0..max_iter {
            for i in 0..n {
                self.ys[i] = self.y[i] + sigma * self.z[i];
            }
            sys.rhs(self.t + sigma * h, &self.ys, &mut self.fs)?;
            for i in 0..n {
                let f0 = if b0 != 0.0 { b0 * self.f0[i] } else { 0.0 };
                self.g[i] = -(self.z[i] - h * (f0 + b1 * self.fs[i]));
            }
            if !self.lu.is_factorized() {
                return Ok(false);
            }
            sys.stats.linear_solves += 1;
            sys.stats.newton_iterations += 1;
            self.lu.solve_in_place(self.g.as_mut_slice());
            self.z += &self.g;
            let tol = self.tol.as_ref().expect("init called");
            let dn = tol.norm(&self.g, &self.y, &self.y);
            match self.newton.update(k, dn, ntol, max_iter) {
                NewtonVerdict::Converged => return Ok(true),
                NewtonVerdict::Continue => {}
                NewtonVerdict::Diverged => return Ok(false),
            }
        }
        Ok(false)
    }
}

impl Integrator for OneStepImplicit {
    fn info(&self) -> MethodInfo {
        self.kind.method().info()
    }

    fn init(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        tol: &Tolerances,
    ) -> Result<(), IntegratorError> {
        let n = sys.dim();
        check_tolerances(tol, n)?;
        self.tol = Some(tol.clone());
        for v in [
            &mut self.y,
            &mut self.y_prev,
            &mut self.f0,
            &mut self.z,
            &mut self.z_prev,
            &mut self.ys,
            &mut self.fs,
            &mut self.g,
        ] {
            *v = DVector::zeros(n);
        }
        self.jac = DMatrix::zeros(n, n);
        self.lu = DenseLu::new(n);
        self.lu_valid = false;
        self.jac_valid = false;
        self.newton = NewtonMonitor::new();
        self.reset(sys, t0, y0)
    }

    fn reset(
        &mut self,
        _sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from(y);
        self.y_prev.copy_from(y);
        self.f0_valid = false;
        self.h_prev = 0.0;
        // The Jacobian is kept as a first guess (it is refreshed if Newton converges poorly).
        self.jac_current = false;
        Ok(())
    }

    fn input_changed(&mut self, _sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        // f at the step start is evaluated again when needed; the Jacobian is kept.
        self.f0_valid = false;
        Ok(())
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let h = step.h;
        if self.kind == OneStepKind::Trapezoidal {
            self.ensure_f0(sys)?;
        }
        if !self.jac_valid {
            self.refresh_jacobian(sys)?;
        }
        loop {
            if !self.lu_valid || self.lu_h != h {
                self.factor(sys, h);
            }
            if self.newton(sys, h)? {
                break;
            }
            sys.stats.newton_failures += 1;
            if self.jac_current {
                return Err(IntegratorError::NewtonFailure {
                    t: self.t,
                    h,
                    reason: "no convergence with a fresh Jacobian (fixed-step method: reduce \
                             initial_step)"
                        .into(),
                });
            }
            self.refresh_jacobian(sys)?;
            self.h_prev = 0.0;
        }
        std::mem::swap(&mut self.y_prev, &mut self.y);
        self.y.copy_from(&self.y_prev);
        self.y += &self.z;
        self.z_prev.copy_from(&self.z);
        self.h_prev = h;
        self.t_prev = self.t;
        self.t = step.t_end;
        self.f0_valid = false;
        self.jac_current = false;
        if self.newton.theta > 0.3 {
            // Slow contraction: refresh the Jacobian at the next step.
            self.jac_valid = false;
        }
        if self.kind == OneStepKind::Trapezoidal
            && crate::integrator::first_non_finite(&self.y).is_none()
        {
            self.ensure_f0(sys)?;
        }
        Ok(StepOutcome::accepted(None, None))
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &DVector<f64> {
        &self.y
    }
    fn dense_output(&self, t: f64, out: &mut DVector<f64>) -> bool {
        let h = self.t - self.t_prev;
        let theta = if h == 0.0 { 1.0 } else { (t - self.t_prev) / h };
        linear(theta, &self.y_prev, &self.y, out);
        true
    }
}
