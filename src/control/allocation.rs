//! Torque allocation: a QP (clarabel) that turns desired joint generalized forces `τ_des`
//! (length n_joints, link-side units) into actuator efforts `u` (length n_actuators):
//!
//! ```text
//! minimize    ‖W(B·u − τ_des)‖² + ε‖u‖²
//! subject to  max(−u_max, u_prev − ρ·Δt) ≤ u ≤ min(u_max, u_prev + ρ·Δt)
//! ```
//!
//! `B` (n_joints × n_actuators) is the allocation matrix: column `j` says how much generalized
//! force actuator `j` puts on each joint per unit effort (the identity for one actuator per
//! joint; two 1s in a row for two motors on one joint). `W` is diagonal (weights per joint), `ε`
//! a small regularisation that makes the problem strictly convex when `B` has more columns than
//! rows. `u_max` is the effort limit (URDF `<limit effort>` by default, overridable) and `ρ` the
//! torque-rate limit [N·m/s]; an actuator without either is unconstrained.
//!
//! The QP is built once ([`Allocator::new`], presolve off so the data can be updated) and each
//! tick only `q = −2BᵀW²τ_des` and the bounds `b` are updated in place before re-solving. The
//! solver status is returned every tick. Anything other than `Solved` / `AlmostSolved`
//! (infeasible bounds, iteration limit, numerical error) is a recorded outcome with a stated
//! fallback: `u = clip(B⁺·τ_des)` to the bounds (the effort limits alone when the bounds
//! cross), `B⁺ = Bᵀ(BBᵀ)⁻¹`. Solved answers are projected onto the bounds (the interior-point
//! solution can sit ~1e-9 outside), so the returned efforts never exceed the limits.
//!
//! Scaling: the solver works on `x_j = u_j / (c·s_j)` with the Jacobi scale `s_j = 1/√H_jj`
//! (`H = BᵀW²B + εI`) and the objective divided by `c²`, `c` the largest |entry| of the tick's
//! data (τ_des and the finite bounds), so that every number the solver sees is of order 1
//! whatever the torque range (unscaled, 60 kN·m limits gave spurious `DualInfeasible`
//! certificates). Tolerances: clarabel's gap and feasibility tolerances set to 1e-10.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use flexkane_integrators::linalg::{cholesky_leading_in_place, cholesky_solve_leading};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::{check_finite, check_len, ControlError, JointMap};
use crate::model::Model;

/// One actuator.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct Actuator {
    /// Name (for outputs).
    pub name: String,
    /// Its column of `B`: (joint index in [`JointMap`] order, generalized force per unit
    /// effort [-]).
    pub joints: Vec<(usize, f64)>,
    /// Effort limit |u| ≤ effort [N·m] (link side); `None`: unlimited.
    pub effort: Option<f64>,
    /// Rate limit |u − u_prev| ≤ rate·Δt [N·m/s]; `None`: unlimited.
    pub rate: Option<f64>,
}

/// The allocation problem.
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct AllocationConfig {
    /// Number of joints (rows of `B`).
    pub n_joints: usize,
    /// The actuators (columns of `B`).
    pub actuators: Vec<Actuator>,
    /// Diagonal of `W` [-] (one per joint, > 0). Default 1.
    pub weights: Vec<f64>,
    /// Regularisation ε [-] (≥ 0; > 0 needed with more actuators than joints). Default 1e-6.
    pub regularization: f64,
}

impl AllocationConfig {
    /// One actuator per joint (`B = I`), named after the joint, effort limits from the URDF,
    /// no rate limits.
    pub fn one_per_joint(model: &Model) -> Self {
        let map = JointMap::new(model);
        AllocationConfig {
            n_joints: map.len(),
            actuators: (0..map.len())
                .map(|i| Actuator {
                    name: map.names[i].clone(),
                    joints: vec![(i, 1.0)],
                    effort: map.effort[i],
                    rate: None,
                })
                .collect(),
            weights: vec![1.0; map.len()],
            regularization: 1e-6,
        }
    }

    /// The allocation matrix `B` (n_joints × n_actuators).
    pub fn matrix(&self) -> DMatrix<f64> {
        let mut b = DMatrix::zeros(self.n_joints, self.actuators.len());
        for (j, a) in self.actuators.iter().enumerate() {
            for &(i, g) in &a.joints {
                if i < self.n_joints {
                    b[(i, j)] += g;
                }
            }
        }
        b
    }

    fn validate(&self) -> Result<(), ControlError> {
        check_len("allocation weights", self.weights.len(), self.n_joints)?;
        for w in &self.weights {
            check_finite("allocation weight", *w, true)?;
        }
        check_finite("allocation regularization", self.regularization, false)?;
        if self.regularization < 0.0 {
            return Err(ControlError::Invalid {
                what: "allocation regularization".into(),
                reason: "must be >= 0".into(),
            });
        }
        if self.actuators.is_empty() {
            return Err(ControlError::Invalid {
                what: "allocation".into(),
                reason: "no actuators".into(),
            });
        }
        for a in &self.actuators {
            for &(i, g) in &a.joints {
                if i >= self.n_joints || !g.is_finite() {
                    return Err(ControlError::Invalid {
                        what: format!("actuator \"{}\"", a.name),
                        reason: format!(
                            "joint index {i} / gain {g} invalid ({} joints)",
                            self.n_joints
                        ),
                    });
                }
            }
            if let Some(e) = a.effort {
                check_finite(&format!("effort limit of \"{}\"", a.name), e, true)?;
            }
            if let Some(r) = a.rate {
                check_finite(&format!("rate limit of \"{}\"", a.name), r, true)?;
            }
        }
        Ok(())
    }
}

/// The QP solver status of one tick (clarabel's statuses, plus `Skipped` when no QP ran).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    /// Solved to tolerance.
    Solved,
    /// Solved to reduced accuracy.
    AlmostSolved,
    /// The bounds are inconsistent (fallback used).
    PrimalInfeasible,
    /// Unbounded (cannot happen with ε > 0 or bounds on every actuator; fallback used).
    DualInfeasible,
    /// Iteration or time limit (fallback used).
    MaxIterations,
    /// Numerical error or lack of progress (fallback used).
    NumericalError,
    /// No QP was solved (controller output taken as actuator efforts and saturated).
    Skipped,
}

impl QpStatus {
    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::DualInfeasible
            }
            SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
            _ => QpStatus::NumericalError,
        }
    }

    /// True when the QP answer was used (no fallback).
    pub fn is_ok(self) -> bool {
        matches!(
            self,
            QpStatus::Solved | QpStatus::AlmostSolved | QpStatus::Skipped
        )
    }

    /// snake_case name (as in outputs).
    pub fn name(self) -> &'static str {
        match self {
            QpStatus::Solved => "solved",
            QpStatus::AlmostSolved => "almost_solved",
            QpStatus::PrimalInfeasible => "primal_infeasible",
            QpStatus::DualInfeasible => "dual_infeasible",
            QpStatus::MaxIterations => "max_iterations",
            QpStatus::NumericalError => "numerical_error",
            QpStatus::Skipped => "skipped",
        }
    }
}

/// What one allocation did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct AllocationOutcome {
    /// Solver status.
    pub status: QpStatus,
    /// True when the fallback (saturated pseudo-inverse) was used.
    pub fallback: bool,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Number of actuators at their effort limit after allocation.
    pub at_effort_limit: usize,
    /// Number of actuators held by their rate limit.
    pub at_rate_limit: usize,
}

/// The allocation QP, built once and updated in place each tick.
pub struct Allocator {
    config: AllocationConfig,
    b: DMatrix<f64>,
    /// `W²·B` (n_joints × n_actuators), for the linear term.
    w2b: DMatrix<f64>,
    pinv: DMatrix<f64>,
    /// Per bounded actuator: its index (rows 2k: u ≤ ub, 2k+1: −u ≤ −lb).
    bounded: Vec<usize>,
    solver: Option<DefaultSolver<f64>>,
    q: Vec<f64>,
    bvec: Vec<f64>,
    lb: DVector<f64>,
    ub: DVector<f64>,
    u_prev: DVector<f64>,
    raw: DVector<f64>,
    c: f64,
    /// `H = BᵀW²B + εI` (unscaled) and polishing work arrays.
    h: DMatrix<f64>,
    work: DMatrix<f64>,
    g: DVector<f64>,
    active: Vec<i8>,
    free: Vec<usize>,
    /// Per-actuator (Jacobi) scale `s_j = 1/√H_jj`, `H = BᵀW²B + εI`: the QP variable is
    /// `x = u/(c·s)` with `c` the magnitude of the tick's data.
    scale: DVector<f64>,
}

fn dense_triu_csc(m: &DMatrix<f64>) -> CscMatrix<f64> {
    let n = m.ncols();
    let (mut colptr, mut rowval, mut nzval) = (vec![0usize], Vec::new(), Vec::new());
    for j in 0..n {
        for i in 0..=j {
            rowval.push(i);
            nzval.push(m[(i, j)]);
        }
        colptr.push(rowval.len());
    }
    CscMatrix::new(n, n, colptr, rowval, nzval)
}

impl Allocator {
    /// Build the QP for `config` (validated). The previous effort starts at 0.
    pub fn new(config: AllocationConfig) -> Result<Self, ControlError> {
        config.validate()?;
        let b = config.matrix();
        let (n, m) = (config.n_joints, config.actuators.len());
        let bbt = &b * b.transpose();
        let pinv = match bbt.clone().try_inverse() {
            Some(inv) => b.transpose() * inv,
            None => b
                .transpose()
                .pseudo_inverse(1e-12)
                .map_err(|e| ControlError::QpSetup(e.to_string()))?,
        };
        let w2 = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            config.weights.iter().map(|w| w * w),
        ));
        let w2b = &w2 * &b;
        let h = b.transpose() * &w2b;
        let scale = DVector::from_fn(m, |j, _| {
            let d = h[(j, j)] + config.regularization;
            if d > 0.0 {
                1.0 / d.sqrt()
            } else {
                1.0
            }
        });
        let bounded: Vec<usize> = (0..m)
            .filter(|&j| config.actuators[j].effort.is_some() || config.actuators[j].rate.is_some())
            .collect();
        let mut a = Allocator {
            b,
            w2b,
            pinv,
            bounded,
            solver: None,
            q: vec![0.0; m],
            bvec: Vec::new(),
            lb: DVector::from_element(m, f64::NEG_INFINITY),
            ub: DVector::from_element(m, f64::INFINITY),
            u_prev: DVector::zeros(m),
            raw: DVector::zeros(m),
            c: 1.0,
            h: DMatrix::zeros(m, m),
            work: DMatrix::zeros(m, m),
            g: DVector::zeros(m),
            active: vec![0; m],
            free: Vec::with_capacity(m),
            scale,
            config,
        };
        a.bvec = vec![0.0; 2 * a.bounded.len()];
        a.h = a.b.transpose() * &a.w2b + DMatrix::identity(m, m) * a.config.regularization;
        a.build_solver()?;
        Ok(a)
    }

    /// Hessian of the scaled problem: `2·S(BᵀW²B + εI)S` (unit diagonal × 2).
    fn hessian(&self) -> DMatrix<f64> {
        let m = self.b.ncols();
        let h = (self.b.transpose() * &self.w2b
            + DMatrix::identity(m, m) * self.config.regularization)
            * 2.0;
        DMatrix::from_fn(m, m, |i, j| h[(i, j)] * self.scale[i] * self.scale[j])
    }

    fn build_solver(&mut self) -> Result<(), ControlError> {
        let m = self.b.ncols();
        let p = dense_triu_csc(&self.hessian());
        let nb = self.bounded.len();
        // A = [e_j; −e_j] rows for each bounded actuator.
        let mut colptr = vec![0usize];
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        for j in 0..m {
            if let Some(k) = self.bounded.iter().position(|&x| x == j) {
                rowval.extend([2 * k, 2 * k + 1]);
                nzval.extend([1.0, -1.0]);
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(2 * nb, m, colptr, rowval, nzval);
        // Initial bounds: the effort limits (or a large box) so the first setup is feasible.
        for (k, &j) in self.bounded.iter().enumerate() {
            let e = self.config.actuators[j].effort.unwrap_or(1e12) / self.scale[j];
            self.bvec[2 * k] = e;
            self.bvec[2 * k + 1] = e;
        }
        let settings = DefaultSettingsBuilder::default()
            .verbose(false)
            .presolve_enable(false)
            .input_sparse_dropzeros(false)
            .max_iter(100)
            .tol_gap_abs(1e-10)
            .tol_gap_rel(1e-10)
            .tol_feas(1e-10)
            .build()
            .map_err(|e| ControlError::QpSetup(e.to_string()))?;
        let cones = if nb > 0 {
            vec![SupportedConeT::NonnegativeConeT(2 * nb)]
        } else {
            Vec::new()
        };
        let solver = DefaultSolver::new(&p, &self.q, &a, &self.bvec, &cones, settings)
            .map_err(|e| ControlError::QpSetup(e.to_string()))?;
        if !solver.is_data_update_allowed() {
            return Err(ControlError::QpSetup(
                "clarabel does not allow data updates with these settings".into(),
            ));
        }
        self.solver = Some(solver);
        Ok(())
    }

    /// The configuration.
    pub fn config(&self) -> &AllocationConfig {
        &self.config
    }

    /// The allocation matrix `B`.
    pub fn matrix(&self) -> &DMatrix<f64> {
        &self.b
    }

    /// Number of actuators.
    pub fn n_actuators(&self) -> usize {
        self.b.ncols()
    }

    /// Set the previous efforts (the start of the rate limit), e.g. the holding torques.
    pub fn reset(&mut self, u_prev: &DVector<f64>) -> Result<(), ControlError> {
        check_len("previous efforts", u_prev.len(), self.n_actuators())?;
        self.u_prev.copy_from(u_prev);
        Ok(())
    }

    /// The efforts of the last allocation (or of [`Allocator::reset`]).
    pub fn previous(&self) -> &DVector<f64> {
        &self.u_prev
    }

    /// Change the weights and regularisation: updates `P` in place (same sparsity).
    pub fn set_weights(
        &mut self,
        weights: &[f64],
        regularization: f64,
    ) -> Result<(), ControlError> {
        let mut c = self.config.clone();
        c.weights = weights.to_vec();
        c.regularization = regularization;
        c.validate()?;
        self.config = c;
        let n = self.config.n_joints;
        let w2 = DMatrix::from_diagonal(&DVector::from_iterator(
            n,
            self.config.weights.iter().map(|w| w * w),
        ));
        self.w2b = &w2 * &self.b;
        let m = self.b.ncols();
        self.h =
            self.b.transpose() * &self.w2b + DMatrix::identity(m, m) * self.config.regularization;
        let p = dense_triu_csc(&self.hessian());
        let solver = self.solver.as_mut().expect("built in new");
        solver
            .update_P(&p.nzval)
            .map_err(|e| ControlError::QpSetup(e.to_string()))
    }

    /// Allocate `tau_des` (length n_joints) over a tick of `dt` \[s\] into `u` (length
    /// n_actuators). The efforts become the previous ones for the next tick's rate limit.
    pub fn allocate(
        &mut self,
        tau_des: &DVector<f64>,
        dt: f64,
        u: &mut DVector<f64>,
    ) -> AllocationOutcome {
        let m = self.n_actuators();
        // Bounds.
        for j in 0..m {
            let a = &self.config.actuators[j];
            let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
            if let Some(e) = a.effort {
                lo = -e;
                hi = e;
            }
            if let Some(r) = a.rate {
                lo = lo.max(self.u_prev[j] - r * dt);
                hi = hi.min(self.u_prev[j] + r * dt);
            }
            self.lb[j] = lo;
            self.ub[j] = hi;
        }
        let finite = tau_des.iter().all(|x| x.is_finite()) && dt.is_finite() && dt >= 0.0;
        let mut status = QpStatus::NumericalError;
        let mut iterations = 0;
        if finite {
            // Magnitude of this tick's data: the objective is divided by c², the variables by c.
            let mut c = tau_des.amax();
            for &j in &self.bounded {
                for x in [self.lb[j], self.ub[j]] {
                    if x.is_finite() {
                        c = c.max(x.abs());
                    }
                }
            }
            let c = if c > 0.0 { c } else { 1.0 };
            self.c = c;
            for k in 0..m {
                self.q[k] = -2.0 * self.w2b.column(k).dot(tau_des) * self.scale[k] / c;
            }
            for (k, &j) in self.bounded.iter().enumerate() {
                self.bvec[2 * k] = self.ub[j] / (c * self.scale[j]);
                self.bvec[2 * k + 1] = -self.lb[j] / (c * self.scale[j]);
            }
            let solver = self.solver.as_mut().expect("built in new");
            let updated = solver
                .update_q(&self.q)
                .and_then(|_| solver.update_b(&self.bvec));
            if updated.is_ok() {
                solver.solve();
                status = QpStatus::from_clarabel(solver.solution.status);
                iterations = solver.solution.iterations;
                if status.is_ok() {
                    for j in 0..m {
                        self.raw[j] = solver.solution.x[j] * self.scale[j] * self.c;
                        self.active[j] = 0;
                    }
                    // Active bounds from the duals (z > s), for polishing.
                    for (k, &j) in self.bounded.iter().enumerate() {
                        let (z, sl) = (&solver.solution.z, &solver.solution.s);
                        if z[2 * k] > sl[2 * k] {
                            self.active[j] = 1;
                        } else if z[2 * k + 1] > sl[2 * k + 1] {
                            self.active[j] = -1;
                        }
                    }
                    self.polish(tau_des);
                }
            }
        }
        let fallback = !status.is_ok();
        if fallback {
            if finite {
                self.raw.gemv(1.0, &self.pinv, tau_des, 0.0);
            } else {
                self.raw.copy_from(&self.u_prev);
            }
        }
        let mut at_effort = 0;
        let mut at_rate = 0;
        for j in 0..m {
            let (mut lo, mut hi) = (self.lb[j], self.ub[j]);
            if lo > hi {
                // Crossed bounds (only possible when limits change): keep the effort limits.
                let e = self.config.actuators[j].effort.unwrap_or(f64::INFINITY);
                lo = -e;
                hi = e;
            }
            let x = self.raw[j].clamp(lo, hi);
            u[j] = x;
            let a = &self.config.actuators[j];
            let tol = 1e-6 * (1.0 + x.abs());
            if a.effort.is_some_and(|e| x.abs() >= e - tol) {
                at_effort += 1;
            } else if a.rate.is_some() && ((x - hi).abs() <= tol || (x - lo).abs() <= tol) {
                at_rate += 1;
            }
        }
        self.u_prev.copy_from(u);
        AllocationOutcome {
            status,
            fallback,
            iterations,
            at_effort_limit: at_effort,
            at_rate_limit: at_rate,
        }
    }

    /// Active-set polishing (as OSQP's): with the bounds the interior-point answer marks active
    /// fixed, solve the equality-constrained problem `H_ff u_f = g_f − H_fa u_a` exactly, and keep
    /// it if it is within the bounds and the multipliers of the active bounds have the right
    /// sign (otherwise the interior-point answer stays). Makes the answer exact to rounding
    /// instead of to the solver's tolerance.
    fn polish(&mut self, tau_des: &DVector<f64>) {
        let m = self.n_actuators();
        self.g.gemv_tr(1.0, &self.w2b, tau_des, 0.0);
        self.free.clear();
        for j in 0..m {
            if self.active[j] == 0 {
                self.free.push(j);
            }
        }
        let r = self.free.len();
        // `work`: leading r×r block = H_ff, factorized in place.
        let mut rhs = [0.0f64; 64];
        if r > rhs.len() {
            return;
        }
        for (a, &i) in self.free.iter().enumerate() {
            let mut s = self.g[i];
            for j in 0..m {
                if self.active[j] != 0 {
                    let uj = if self.active[j] > 0 {
                        self.ub[j]
                    } else {
                        self.lb[j]
                    };
                    s -= self.h[(i, j)] * uj;
                }
            }
            rhs[a] = s;
            for (b, &j) in self.free.iter().enumerate() {
                self.work[(a, b)] = self.h[(i, j)];
            }
        }
        if cholesky_leading_in_place(&mut self.work, r).is_err() {
            return;
        }
        cholesky_solve_leading(&self.work, &mut rhs[..r]);
        // Check the bounds of the free variables and the multiplier signs of the active ones.
        let tol = 1e-9 * self.c.max(1.0);
        for (a, &i) in self.free.iter().enumerate() {
            if rhs[a] > self.ub[i] + tol || rhs[a] < self.lb[i] - tol {
                return;
            }
        }
        for j in 0..m {
            if self.active[j] == 0 {
                continue;
            }
            // Gradient of ½uᵀHu − gᵀu at the polished point; λ = −grad for an upper bound.
            let mut grad = -self.g[j];
            for i in 0..m {
                let ui = match self.active[i] {
                    0 => rhs[self.free.iter().position(|&f| f == i).unwrap_or(0)],
                    1 => self.ub[i],
                    _ => self.lb[i],
                };
                grad += self.h[(j, i)] * ui;
            }
            let ok = if self.active[j] > 0 {
                grad <= tol
            } else {
                grad >= -tol
            };
            if !ok {
                return;
            }
        }
        for (a, &i) in self.free.iter().enumerate() {
            self.raw[i] = rhs[a];
        }
        for j in 0..m {
            match self.active[j] {
                1 => self.raw[j] = self.ub[j],
                -1 => self.raw[j] = self.lb[j],
                _ => {}
            }
        }
    }

    /// Generalized forces per joint produced by efforts `u`: `B·u` into `tau`.
    pub fn joint_forces(&self, u: &DVector<f64>, tau: &mut DVector<f64>) {
        tau.gemv(1.0, &self.b, u, 0.0);
    }

    /// The effort bounds of the last allocation (lower, upper) [N·m].
    pub fn bounds(&self) -> (&DVector<f64>, &DVector<f64>) {
        (&self.lb, &self.ub)
    }
}
