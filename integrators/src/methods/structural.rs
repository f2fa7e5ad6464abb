//! Structural methods on the second-order form M(q)·v' = f(t, q, v): Newmark-β, HHT-α and the
//! generalized-α method of Chung & Hulbert (1993), all as one family (Chung–Hulbert notation):
//!
//! ```text
//! M(q_{n+1−αf})·a_{n+1−αm} = f(t_{n+1−αf}, q_{n+1−αf}, v_{n+1−αf}),   x_{n+1−α} = (1−α)x_{n+1} + α·x_n
//! q_{n+1} = q_n + h·v_n + h²·((1/2 − β)·a_n + β·a_{n+1})
//! v_{n+1} = v_n + h·((1 − γ)·a_n + γ·a_{n+1})
//! ```
//!
//! Newmark: αm = αf = 0. HHT-α: αm = 0, αf = α, γ = 1/2 + α, β = (1 + α)²/4 (Hilber, Hughes &
//! Taylor 1977). Generalized-α from ρ∞: αm = (2ρ∞ − 1)/(ρ∞ + 1), αf = ρ∞/(ρ∞ + 1),
//! γ = 1/2 − αm + αf, β = (1 − αm + αf)²/4, which is second order with spectral radius ρ∞ as
//! ωh → ∞.
//!
//! The unknown a_{n+1} is found by Newton's method with the iteration matrix
//! S = (1 − αm)·M + (1 − αf)·(γh·C + βh²·K) (K = −∂f/∂q, C = −∂f/∂v; the ∂M/∂q term is neglected),
//! factorized once and reused across steps while h is unchanged and the iteration contracts.
//!
//! Local error estimate (Zienkiewicz & Xie 1991): e_q ≈ (β − 1/6)·h²·(a_{n+1} − a_n), O(h³) on
//! the displacements; the driver adapts h with it (exponent 1/3) unless `adaptive` is off.

use nalgebra::{DMatrix, DVector};

use crate::error::{IntegratorError, SettingsError};
use crate::integrator::{
    check_tolerances, Integrator, MethodInfo, NewtonMonitor, NewtonVerdict, RejectReason, Step,
    StepOutcome, Tolerances,
};
use crate::linalg::DenseLu;
use crate::system::SystemHandle;

/// One member of the generalized-α family (see the module docs).
#[derive(Debug, Clone)]
pub struct GeneralizedAlphaFamily {
    method: super::Method,
    am: f64,
    af: f64,
    beta: f64,
    gamma: f64,
    adaptive: bool,
    n: usize,
    t: f64,
    t_prev: f64,
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
    q_prev: DVector<f64>,
    v_prev: DVector<f64>,
    y: DVector<f64>,
    y_prev: DVector<f64>,
    a1: DVector<f64>,
    qh: DVector<f64>,
    vh: DVector<f64>,
    q1: DVector<f64>,
    v1: DVector<f64>,
    qa: DVector<f64>,
    va: DVector<f64>,
    m: DMatrix<f64>,
    f: DVector<f64>,
    r: DVector<f64>,
    /// The acceleration mix (1 − αm) a₁ + αm a of the residual.
    mix: DVector<f64>,
    dy: DVector<f64>,
    eq: DVector<f64>,
    kmat: DMatrix<f64>,
    cmat: DMatrix<f64>,
    lu: DenseLu<f64>,
    lu_valid: bool,
    lu_h: f64,
    tangents_valid: bool,
    tangents_current: bool,
    tol: Option<Tolerances>,
    newton: NewtonMonitor,
}

impl GeneralizedAlphaFamily {
    /// A member with explicit parameters (αm, αf, β, γ).
    pub fn with_parameters(
        method: super::Method,
        am: f64,
        af: f64,
        beta: f64,
        gamma: f64,
        adaptive: bool,
    ) -> Self {
        let e = || DVector::zeros(0);
        Self {
            method,
            am,
            af,
            beta,
            gamma,
            adaptive,
            n: 0,
            t: 0.0,
            t_prev: 0.0,
            q: e(),
            v: e(),
            a: e(),
            q_prev: e(),
            v_prev: e(),
            y: e(),
            y_prev: e(),
            a1: e(),
            qh: e(),
            vh: e(),
            q1: e(),
            v1: e(),
            qa: e(),
            va: e(),
            m: DMatrix::zeros(0, 0),
            f: e(),
            r: e(),
            mix: e(),
            dy: e(),
            eq: e(),
            kmat: DMatrix::zeros(0, 0),
            cmat: DMatrix::zeros(0, 0),
            lu: DenseLu::new(0),
            lu_valid: false,
            lu_h: 0.0,
            tangents_valid: false,
            tangents_current: false,
            tol: None,
            newton: NewtonMonitor::new(),
        }
    }

    /// Newmark-β with parameters β, γ.
    pub fn newmark(beta: f64, gamma: f64, adaptive: bool) -> Self {
        Self::with_parameters(super::Method::Newmark, 0.0, 0.0, beta, gamma, adaptive)
    }

    /// HHT-α with α ∈ [0, 1/3] (magnitude; Hilber's α = −alpha).
    pub fn hht(alpha: f64, adaptive: bool) -> Self {
        Self::with_parameters(
            super::Method::HhtAlpha,
            0.0,
            alpha,
            0.25 * (1.0 + alpha) * (1.0 + alpha),
            0.5 + alpha,
            adaptive,
        )
    }

    /// Chung–Hulbert generalized-α with spectral radius ρ∞ ∈ [0, 1] at infinite frequency.
    pub fn chung_hulbert(rho_inf: f64, adaptive: bool) -> Self {
        let am = (2.0 * rho_inf - 1.0) / (rho_inf + 1.0);
        let af = rho_inf / (rho_inf + 1.0);
        let gamma = 0.5 - am + af;
        let beta = 0.25 * (1.0 - am + af) * (1.0 - am + af);
        Self::with_parameters(
            super::Method::GeneralizedAlpha,
            am,
            af,
            beta,
            gamma,
            adaptive,
        )
    }

    /// The parameters (αm, αf, β, γ).
    pub fn parameters(&self) -> (f64, f64, f64, f64) {
        (self.am, self.af, self.beta, self.gamma)
    }

    fn refresh_tangents(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        sys.tangents(self.t, &self.q, &self.v, &mut self.kmat, &mut self.cmat)?;
        self.tangents_valid = true;
        self.tangents_current = true;
        self.lu_valid = false;
        Ok(())
    }

    fn factor(&mut self, sys: &mut SystemHandle<'_>, h: f64) -> Result<(), IntegratorError> {
        sys.mass_matrix(self.t, &self.q, &mut self.m)?;
        let cm = 1.0 - self.am;
        let ck = (1.0 - self.af) * self.beta * h * h;
        let cc = (1.0 - self.af) * self.gamma * h;
        let s = self.lu.matrix_mut();
        for j in 0..self.n {
            for i in 0..self.n {
                s[(i, j)] = cm * self.m[(i, j)] + ck * self.kmat[(i, j)] + cc * self.cmat[(i, j)];
            }
        }
        sys.stats.factorizations += 1;
        // A singular matrix leaves the factorization unusable; the Newton iteration then fails.
        self.lu.factorize();
        self.lu_valid = true;
        self.lu_h = h;
        Ok(())
    }

    fn newton(&mut self, sys: &mut SystemHandle<'_>, h: f64) -> Result<bool, IntegratorError> {
        let n = self.n;
        let (am, af, beta, gamma) = (self.am, self.af, self.beta, self.gamma);
        let tol = self.tol.as_ref().expect("init called");
        let ntol = tol.newton_tol.unwrap_or(0.01);
        let max_iter = tol.newton_max_iter;
        for i in 0..n {
            self.qh[i] = self.q[i] + h * self.v[i] + h * h * (0.5 - beta) * self.a[i];
            self.vh[i] = self.v[i] + h * (1.0 - gamma) * self.a[i];
        }
        self.a1.copy_from(&self.a);
        let ta = self.t + (1.0 - af) * h;
        self.newton.start();
        for k in 0..max_iter {
            for i in 0..n {
                self.q1[i] = self.qh[i] + beta * h * h * self.a1[i];
                self.v1[i] = self.vh[i] + gamma * h * self.a1[i];
                self.qa[i] = (1.0 - af) * self.q1[i] + af * self.q[i];
                self.va[i] = (1.0 - af) * self.v1[i] + af * self.v[i];
            }
            // Residual f − M·a_mix at the α-point, M·a_mix by the system's own product where it
            // has one (no M formed), else from the formed M.
            for i in 0..n {
                self.mix[i] = (1.0 - am) * self.a1[i] + am * self.a[i];
            }
            if !sys.mass_times(ta, &self.qa, &self.mix, &mut self.r)? {
                sys.mass_matrix(ta, &self.qa, &mut self.m)?;
                self.r.gemv(1.0, &self.m, &self.mix, 0.0);
            }
            sys.force(ta, &self.qa, &self.va, &mut self.f)?;
            for i in 0..n {
                self.r[i] = self.f[i] - self.r[i];
            }
            if !self.lu.is_factorized() {
                return Ok(false);
            }
            sys.stats.linear_solves += 1;
            sys.stats.newton_iterations += 1;
            self.lu.solve_in_place(self.r.as_mut_slice());
            self.a1 += &self.r;
            for i in 0..n {
                self.dy[i] = beta * h * h * self.r[i];
                self.dy[n + i] = gamma * h * self.r[i];
            }
            let tol = self.tol.as_ref().expect("init called");
            let dn = tol.norm(&self.dy, &self.y, &self.y);
            match self.newton.update(k, dn, ntol, max_iter) {
                NewtonVerdict::Converged => {
                    for i in 0..n {
                        self.q1[i] = self.qh[i] + beta * h * h * self.a1[i];
                        self.v1[i] = self.vh[i] + gamma * h * self.a1[i];
                    }
                    return Ok(true);
                }
                NewtonVerdict::Continue => {}
                NewtonVerdict::Diverged => return Ok(false),
            }
        }
        Ok(false)
    }
}

impl Integrator for GeneralizedAlphaFamily {
    fn info(&self) -> MethodInfo {
        let mut info = self.method.info();
        info.adaptive = self.adaptive;
        if (self.gamma - 0.5).abs() > 1e-12 && self.am == 0.0 && self.af == 0.0 {
            info.order = 1;
        }
        info
    }

    fn init(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        tol: &Tolerances,
    ) -> Result<(), IntegratorError> {
        let n = sys.second_order_dim().ok_or_else(|| {
            IntegratorError::Settings(SettingsError::Unmet {
                method: self.method.name().into(),
                what: "the second-order form M(q)·v' = f(t, q, v)".into(),
            })
        })?;
        check_tolerances(tol, 2 * n)?;
        self.n = n;
        self.tol = Some(tol.clone());
        for v in [
            &mut self.q,
            &mut self.v,
            &mut self.a,
            &mut self.q_prev,
            &mut self.v_prev,
            &mut self.a1,
            &mut self.qh,
            &mut self.vh,
            &mut self.q1,
            &mut self.v1,
            &mut self.qa,
            &mut self.va,
            &mut self.f,
            &mut self.r,
            &mut self.mix,
            &mut self.eq,
        ] {
            *v = DVector::zeros(n);
        }
        self.y = DVector::zeros(2 * n);
        self.y_prev = DVector::zeros(2 * n);
        self.dy = DVector::zeros(2 * n);
        self.m = DMatrix::zeros(n, n);
        self.kmat = DMatrix::zeros(n, n);
        self.cmat = DMatrix::zeros(n, n);
        self.tangents_valid = false;
        self.lu = DenseLu::new(n);
        self.lu_valid = false;
        self.newton = NewtonMonitor::new();
        self.reset(sys, t0, y0)
    }

    fn reset(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        let n = self.n;
        self.t = t;
        self.t_prev = t;
        self.y.copy_from(y);
        self.y_prev.copy_from(y);
        self.q.copy_from(&y.rows(0, n));
        self.v.copy_from(&y.rows(n, n));
        self.q_prev.copy_from(&self.q);
        self.v_prev.copy_from(&self.v);
        // Start from the true acceleration (Chung & Hulbert's initialization).
        sys.acceleration(t, &self.q, &self.v, &mut self.a)?;
        self.tangents_current = false;
        Ok(())
    }

    fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        // The acceleration jumps with the input: start again from the true one (as `reset`),
        // keeping the tangents and the factorized iteration matrix.
        sys.acceleration(self.t, &self.q, &self.v, &mut self.a)
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let h = step.h;
        let n = self.n;
        if !self.tangents_valid {
            self.refresh_tangents(sys)?;
        }
        loop {
            if !self.lu_valid || self.lu_h != h {
                self.factor(sys, h)?;
            }
            if self.newton(sys, h)? {
                break;
            }
            sys.stats.newton_failures += 1;
            if !self.tangents_current {
                self.refresh_tangents(sys)?;
                continue;
            }
            if self.adaptive {
                self.tangents_valid = false;
                return Ok(StepOutcome::rejected(
                    RejectReason::NewtonFailure,
                    None,
                    Some(0.25 * h),
                ));
            }
            return Err(IntegratorError::NewtonFailure {
                t: self.t,
                h,
                reason: "no convergence with fresh tangents (fixed step: reduce initial_step)"
                    .into(),
            });
        }
        // Zienkiewicz–Xie estimate on the displacements.
        let c = (self.beta - 1.0 / 6.0) * h * h;
        for i in 0..n {
            self.eq[i] = c * (self.a1[i] - self.a[i]);
            self.dy[i] = self.q1[i];
        }
        let tol = self.tol.as_ref().expect("init called");
        let mut err = 0.0;
        for i in 0..n {
            let sc = tol.atol[i] + tol.rtol * self.q[i].abs().max(self.q1[i].abs());
            err += (self.eq[i] / sc).powi(2);
        }
        let err = if n > 0 { (err / n as f64).sqrt() } else { 0.0 };
        let err = if err.is_nan() { f64::INFINITY } else { err };
        if self.adaptive && err > 1.0 && !tol.accept_all {
            return Ok(StepOutcome::rejected(
                RejectReason::ErrorTooLarge,
                Some(err),
                None,
            ));
        }
        self.q_prev.copy_from(&self.q);
        self.v_prev.copy_from(&self.v);
        self.y_prev.copy_from(&self.y);
        self.q.copy_from(&self.q1);
        self.v.copy_from(&self.v1);
        self.a.copy_from(&self.a1);
        self.y.rows_mut(0, n).copy_from(&self.q);
        self.y.rows_mut(n, n).copy_from(&self.v);
        self.t_prev = self.t;
        self.t = step.t_end;
        self.tangents_current = false;
        if self.newton.theta > 0.3 {
            self.tangents_valid = false;
        }
        Ok(StepOutcome::accepted(Some(err), None))
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &DVector<f64> {
        &self.y
    }
    fn dense_output(&self, t: f64, out: &mut DVector<f64>) -> bool {
        let n = self.n;
        let h = self.t - self.t_prev;
        if h == 0.0 {
            out.copy_from(&self.y);
            return true;
        }
        let th = (t - self.t_prev) / h;
        // q: cubic Hermite with the velocities; v: linear.
        let t2 = th * th;
        let t3 = t2 * th;
        let (h00, h10, h01, h11) = (
            2.0 * t3 - 3.0 * t2 + 1.0,
            t3 - 2.0 * t2 + th,
            -2.0 * t3 + 3.0 * t2,
            t3 - t2,
        );
        for i in 0..n {
            out[i] = h00 * self.q_prev[i]
                + h10 * h * self.v_prev[i]
                + h01 * self.q[i]
                + h11 * h * self.v[i];
            out[n + i] = (1.0 - th) * self.v_prev[i] + th * self.v[i];
        }
        true
    }
}
