//! Explicit methods: classical Runge–Kutta 4 (fixed step), Dormand–Prince 5(4) (adaptive, dense
//! output; coefficients of Dormand & Prince 1980 and the dense output of Hairer, Nørsett &
//! Wanner, *Solving ODEs I*, §II.6) and semi-implicit (symplectic) Euler on the second-order form.

use nalgebra::DVector;

use crate::error::IntegratorError;
use crate::integrator::{
    check_tolerances, hermite, linear, Integrator, MethodInfo, Needs, Step, StepOutcome,
    Tolerances, Use,
};
use crate::system::SystemHandle;

fn zeros(n: usize) -> DVector<f64> {
    DVector::zeros(n)
}

/// Classical fourth-order Runge–Kutta with a fixed step. The end-point derivative is kept for
/// the next step (4 f evaluations per step) and gives a cubic Hermite dense output.
#[derive(Debug, Clone, Default)]
pub struct Rk4 {
    t: f64,
    t_prev: f64,
    y: DVector<f64>,
    f: DVector<f64>,
    y_prev: DVector<f64>,
    f_prev: DVector<f64>,
    k2: DVector<f64>,
    k3: DVector<f64>,
    k4: DVector<f64>,
    tmp: DVector<f64>,
}

impl Rk4 {
    /// A new, uninitialized RK4.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Integrator for Rk4 {
    fn info(&self) -> MethodInfo {
        super::Method::Rk4.info()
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
        for v in [
            &mut self.y,
            &mut self.f,
            &mut self.y_prev,
            &mut self.f_prev,
            &mut self.k2,
            &mut self.k3,
            &mut self.k4,
            &mut self.tmp,
        ] {
            *v = zeros(n);
        }
        self.reset(sys, t0, y0)
    }

    fn reset(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from(y);
        self.y_prev.copy_from(y);
        sys.rhs(t, &self.y, &mut self.f)?;
        self.f_prev.copy_from(&self.f);
        Ok(())
    }

    fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        sys.rhs(self.t, &self.y, &mut self.f)
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let (t, h) = (self.t, step.h);
        let n = self.y.len();
        for i in 0..n {
            self.tmp[i] = self.y[i] + 0.5 * h * self.f[i];
        }
        sys.rhs(t + 0.5 * h, &self.tmp, &mut self.k2)?;
        for i in 0..n {
            self.tmp[i] = self.y[i] + 0.5 * h * self.k2[i];
        }
        sys.rhs(t + 0.5 * h, &self.tmp, &mut self.k3)?;
        for i in 0..n {
            self.tmp[i] = self.y[i] + h * self.k3[i];
        }
        sys.rhs(t + h, &self.tmp, &mut self.k4)?;
        std::mem::swap(&mut self.y_prev, &mut self.y);
        std::mem::swap(&mut self.f_prev, &mut self.f);
        for i in 0..n {
            self.y[i] = self.y_prev[i]
                + h / 6.0 * (self.f_prev[i] + 2.0 * self.k2[i] + 2.0 * self.k3[i] + self.k4[i]);
        }
        self.t_prev = t;
        self.t = step.t_end;
        if crate::integrator::first_non_finite(&self.y).is_none() {
            sys.rhs(self.t, &self.y, &mut self.f)?;
        } else {
            self.f.fill(f64::NAN);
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
        if h == 0.0 {
            out.copy_from(&self.y);
            return true;
        }
        let theta = (t - self.t_prev) / h;
        hermite(theta, h, &self.y_prev, &self.f_prev, &self.y, &self.f, out);
        true
    }
}

// Dormand–Prince 5(4) coefficients.
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Dormand–Prince 5(4): explicit, FSAL (6 f evaluations per step), embedded error estimate of
/// order 4, continuous output of order 4.
#[derive(Debug, Clone, Default)]
pub struct Dopri5 {
    t: f64,
    t_prev: f64,
    y: DVector<f64>,
    k: [DVector<f64>; 7],
    y_new: DVector<f64>,
    tmp: DVector<f64>,
    err: DVector<f64>,
    rc: [DVector<f64>; 5],
    tol: Option<Tolerances>,
}

impl Dopri5 {
    /// A new, uninitialized Dormand–Prince 5(4).
    pub fn new() -> Self {
        Self::default()
    }
}

impl Integrator for Dopri5 {
    fn info(&self) -> MethodInfo {
        super::Method::Dopri5.info()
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
        self.y = zeros(n);
        self.y_new = zeros(n);
        self.tmp = zeros(n);
        self.err = zeros(n);
        for k in self.k.iter_mut() {
            *k = zeros(n);
        }
        for r in self.rc.iter_mut() {
            *r = zeros(n);
        }
        self.reset(sys, t0, y0)
    }

    fn reset(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from(y);
        sys.rhs(t, &self.y, &mut self.k[0])?;
        self.rc[0].copy_from(y);
        for r in self.rc.iter_mut().skip(1) {
            r.fill(0.0);
        }
        Ok(())
    }

    fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        // The first stage is f at the step start (FSAL): evaluate it with the new input.
        sys.rhs(self.t, &self.y, &mut self.k[0])
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let (t, h) = (self.t, step.h);
        let n = self.y.len();
        let rows: [(f64, &[f64]); 5] = [
            (C2, &[A21]),
            (C3, &[A31, A32]),
            (C4, &[A41, A42, A43]),
            (C5, &[A51, A52, A53, A54]),
            (1.0, &[A61, A62, A63, A64, A65]),
        ];
        for (s, (c, a)) in rows.iter().enumerate() {
            for i in 0..n {
                let mut acc = 0.0;
                for (j, aj) in a.iter().enumerate() {
                    acc += aj * self.k[j][i];
                }
                self.tmp[i] = self.y[i] + h * acc;
            }
            let (head, tail) = self.k.split_at_mut(s + 1);
            let _ = head;
            sys.rhs(t + c * h, &self.tmp, &mut tail[0])?;
        }
        for i in 0..n {
            self.y_new[i] = self.y[i]
                + h * (A71 * self.k[0][i]
                    + A73 * self.k[2][i]
                    + A74 * self.k[3][i]
                    + A75 * self.k[4][i]
                    + A76 * self.k[5][i]);
        }
        let t_new = step.t_end;
        let (head, tail) = self.k.split_at_mut(6);
        let _ = head;
        sys.rhs(t + h, &self.y_new, &mut tail[0])?;
        for i in 0..n {
            self.err[i] = h
                * (E1 * self.k[0][i]
                    + E3 * self.k[2][i]
                    + E4 * self.k[3][i]
                    + E5 * self.k[4][i]
                    + E6 * self.k[5][i]
                    + E7 * self.k[6][i]);
        }
        let tol = self.tol.as_ref().expect("init called");
        let en = tol.norm(&self.err, &self.y, &self.y_new);
        if (en > 1.0 || !en.is_finite()) && !tol.accept_all {
            return Ok(StepOutcome::rejected(
                crate::integrator::RejectReason::ErrorTooLarge,
                Some(en),
                None,
            ));
        }
        // Dense output coefficients (Hairer's contd5 form).
        for i in 0..n {
            let ydiff = self.y_new[i] - self.y[i];
            let bspl = h * self.k[0][i] - ydiff;
            self.rc[0][i] = self.y[i];
            self.rc[1][i] = ydiff;
            self.rc[2][i] = bspl;
            self.rc[3][i] = ydiff - h * self.k[6][i] - bspl;
            self.rc[4][i] = h
                * (D1 * self.k[0][i]
                    + D3 * self.k[2][i]
                    + D4 * self.k[3][i]
                    + D5 * self.k[4][i]
                    + D6 * self.k[5][i]
                    + D7 * self.k[6][i]);
        }
        self.y.copy_from(&self.y_new);
        self.k.swap(0, 6);
        self.t_prev = t;
        self.t = t_new;
        Ok(StepOutcome::accepted(Some(en), None))
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &DVector<f64> {
        &self.y
    }
    fn dense_output(&self, t: f64, out: &mut DVector<f64>) -> bool {
        let h = self.t - self.t_prev;
        if h == 0.0 {
            out.copy_from(&self.y);
            return true;
        }
        let s = (t - self.t_prev) / h;
        let s1 = 1.0 - s;
        for i in 0..out.len() {
            out[i] = self.rc[0][i]
                + s * (self.rc[1][i]
                    + s1 * (self.rc[2][i] + s * (self.rc[3][i] + s1 * self.rc[4][i])));
        }
        true
    }
}

/// Semi-implicit (symplectic) Euler on the second-order form: v₁ = v₀ + h·a(t₀, q₀, v₀),
/// q₁ = q₀ + h·v₁. Order 1, fixed step, one acceleration per step; symplectic for separable
/// Hamiltonian systems with constant M (bounded energy error). Dense output: linear.
#[derive(Debug, Clone, Default)]
pub struct SymplecticEuler {
    n: usize,
    t: f64,
    t_prev: f64,
    y: DVector<f64>,
    y_prev: DVector<f64>,
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
}

impl SymplecticEuler {
    /// A new, uninitialized symplectic Euler.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Integrator for SymplecticEuler {
    fn info(&self) -> MethodInfo {
        super::Method::SymplecticEuler.info()
    }

    fn init(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        tol: &Tolerances,
    ) -> Result<(), IntegratorError> {
        let n = sys.second_order_dim().ok_or_else(|| {
            IntegratorError::Settings(crate::error::SettingsError::Unmet {
                method: "symplectic-euler".into(),
                what: "the second-order form M(q)·v' = f(t, q, v)".into(),
            })
        })?;
        check_tolerances(tol, 2 * n)?;
        self.n = n;
        self.y = zeros(2 * n);
        self.y_prev = zeros(2 * n);
        self.q = zeros(n);
        self.v = zeros(n);
        self.a = zeros(n);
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
        Ok(())
    }

    fn input_changed(&mut self, _sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        // Evaluates its acceleration at the step start anyway.
        Ok(())
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let n = self.n;
        let h = step.h;
        self.q.copy_from(&self.y.rows(0, n));
        self.v.copy_from(&self.y.rows(n, n));
        sys.acceleration(self.t, &self.q, &self.v, &mut self.a)?;
        self.y_prev.copy_from(&self.y);
        for i in 0..n {
            let v1 = self.v[i] + h * self.a[i];
            self.y[n + i] = v1;
            self.y[i] = self.q[i] + h * v1;
        }
        self.t_prev = self.t;
        self.t = step.t_end;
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

/// Needs of an explicit first-order method.
pub(crate) const EXPLICIT_NEEDS: Needs = Needs {
    jacobian: Use::No,
    second_order: false,
    mass_matrix: false,
};
