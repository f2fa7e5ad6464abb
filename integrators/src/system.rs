//! System traits: the first-order form y' = f(t, y), the second-order (structural) form
//! M(q)·v' = f(t, q, v) with q' = v, the adapter between them, and [`SystemHandle`], the one
//! object through which integrators evaluate a system (it counts evaluations and supplies
//! finite-difference Jacobians and tangents when the system gives none).

use nalgebra::{DMatrix, DVector};

use crate::error::{IntegratorError, SystemError};
use crate::integrator::Stats;

/// A first-order system y' = f(t, y) of dimension [`OdeSystem::dim`].
///
/// All methods take `&mut self` so that an implementation can keep its work arrays inside, and
/// write into caller-provided buffers (no allocation is needed per evaluation).
pub trait OdeSystem {
    /// Dimension n of the state y.
    fn dim(&self) -> usize;
    /// Writes f(t, y) into `dy` (length n).
    fn rhs(&mut self, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) -> Result<(), SystemError>;
    /// Writes the Jacobian ∂f/∂y (n × n) into `jac` and returns `Ok(true)`, or returns
    /// `Ok(false)` when no analytic Jacobian is available (integrators then use forward
    /// differences).
    fn jacobian(
        &mut self,
        _t: f64,
        _y: &DVector<f64>,
        _jac: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        Ok(false)
    }
}

/// A second-order (structural) system M(q)·v' = f(t, q, v), q' = v, with n = [`dim`] generalized
/// coordinates q and velocities v.
///
/// [`dim`]: SecondOrderSystem::dim
pub trait SecondOrderSystem {
    /// Number n of generalized coordinates (the first-order state has 2n components).
    fn dim(&self) -> usize;
    /// Writes the acceleration a = M(q)⁻¹ f(t, q, v) into `a`. The system solves M a = f itself
    /// (e.g. by a Cholesky factorization kept in its workspace).
    fn acceleration(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &mut DVector<f64>,
    ) -> Result<(), SystemError>;
    /// Writes the mass matrix M(q) (n × n, symmetric positive definite) into `m`.
    fn mass_matrix(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        m: &mut DMatrix<f64>,
    ) -> Result<(), SystemError>;
    /// Writes M(q)·x into `out` without forming M (e.g. by one recursive inverse-dynamics pass)
    /// and returns `Ok(true)`, or returns `Ok(false)` (the default) when the system has no such
    /// product: callers then form M by [`SecondOrderSystem::mass_matrix`].
    fn mass_times(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _x: &DVector<f64>,
        _out: &mut DVector<f64>,
    ) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// Prepares products with M(q)⁻¹ for [`SecondOrderSystem::solve_mass`] without forming M
    /// (e.g. by a recursive articulated-body factorization) and returns `Ok(true)`, or returns
    /// `Ok(false)` (the default) when the system has no such solver: the Jacobian of
    /// [`SecondOrderAdapter`] then forms M by [`SecondOrderSystem::mass_matrix`] and factors it.
    fn factor_mass(&mut self, _t: f64, _q: &DVector<f64>) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// Overwrites `x` (length n) with M(q)⁻¹ x for the `q` of the last
    /// [`SecondOrderSystem::factor_mass`] that returned `Ok(true)`.
    fn solve_mass(&mut self, _x: &mut [f64]) -> Result<(), SystemError> {
        Err(SystemError::InvalidState(
            "solve_mass called on a system without factor_mass".into(),
        ))
    }
    /// Writes the residual r = M(q)·a − f(t, q, v) of the equations of motion at a trial
    /// acceleration `a` into `r` and returns `Ok(true)`, or returns `Ok(false)` (the default)
    /// when the system has no such evaluation. A multibody system gets it by one
    /// inverse-dynamics pass, without forming or factoring M: implicit methods that iterate on
    /// accelerations (RADAU5 on a second-order system) then evaluate it instead of
    /// [`SecondOrderSystem::acceleration`] at their stages.
    fn residual(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        _a: &DVector<f64>,
        _r: &mut DVector<f64>,
    ) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// Writes the generalized force f(t, q, v) (everything but the inertia term M·v') into `f`.
    fn force(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), SystemError>;
    /// Writes the tangent stiffness K = −∂f/∂q into `k` and returns `Ok(true)`, or `Ok(false)`
    /// when not provided (finite differences are used then).
    fn tangent_stiffness(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        _k: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// Writes the tangent damping C = −∂f/∂v into `c` and returns `Ok(true)`, or `Ok(false)` when
    /// not provided (finite differences are used then).
    ///
    /// See also [`SecondOrderSystem::tangents_are_exact`].
    fn tangent_damping(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        _c: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        Ok(false)
    }
    /// Whether [`tangent_stiffness`] and [`tangent_damping`] are the full derivatives of f
    /// (default `true`). Return `false` when they hold only part of them, e.g. the linear elastic
    /// terms of a multibody system without its gravity and velocity terms: implicit Newton
    /// methods work with such an approximation, but methods whose order relies on the exact
    /// Jacobian (Rosenbrock) then difference f instead.
    ///
    /// [`tangent_stiffness`]: SecondOrderSystem::tangent_stiffness
    /// [`tangent_damping`]: SecondOrderSystem::tangent_damping
    fn tangents_are_exact(&self) -> bool {
        true
    }
}

/// Presents a [`SecondOrderSystem`] as the first-order system y = [q; v], y' = [v; M⁻¹f].
///
/// Its Jacobian is built from the tangents and the mass matrix when the system provides both
/// tangents: J = [[0, I], [−M⁻¹(K + D), −M⁻¹C]] with D = ∂(M(q)·a)/∂q at fixed a. Through
/// [`OdeSystem::jacobian`] the term D is neglected (exact for constant M; an approximation that is
/// good enough for Newton iterations otherwise); [`SecondOrderAdapter::exact_jacobian`] adds D by
/// forward differences of M (n mass-matrix evaluations), as Rosenbrock methods need.
pub struct SecondOrderAdapter<'a> {
    sys: &'a mut dyn SecondOrderSystem,
    n: usize,
    q: DVector<f64>,
    v: DVector<f64>,
    a: DVector<f64>,
    m: DMatrix<f64>,
    k: DMatrix<f64>,
    c: DMatrix<f64>,
    r0: DVector<f64>,
    r1: DVector<f64>,
}

impl<'a> SecondOrderAdapter<'a> {
    /// Wraps a second-order system; allocates the work arrays once.
    pub fn new(sys: &'a mut dyn SecondOrderSystem) -> Self {
        let n = sys.dim();
        Self {
            sys,
            n,
            q: DVector::zeros(n),
            v: DVector::zeros(n),
            a: DVector::zeros(n),
            m: DMatrix::zeros(n, n),
            k: DMatrix::zeros(n, n),
            c: DMatrix::zeros(n, n),
            r0: DVector::zeros(n),
            r1: DVector::zeros(n),
        }
    }

    /// The wrapped system.
    pub fn inner(&mut self) -> &mut dyn SecondOrderSystem {
        self.sys
    }

    /// The Jacobian including the mass-derivative term D (see the type docs). Returns
    /// `Ok(false)` if the system lacks a tangent. `mass_evals` counts the extra M evaluations.
    pub fn exact_jacobian(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        jac: &mut DMatrix<f64>,
        mass_evals: &mut u64,
    ) -> Result<bool, SystemError> {
        let n = self.n;
        self.split(y);
        if !self
            .sys
            .tangent_stiffness(t, &self.q, &self.v, &mut self.k)?
        {
            return Ok(false);
        }
        if !self.sys.tangent_damping(t, &self.q, &self.v, &mut self.c)? {
            return Ok(false);
        }
        self.sys.acceleration(t, &self.q, &self.v, &mut self.a)?;
        // D[:, j] = (M(q + δe_j) − M(q))·a / δ, added to K.
        let mut mp = DMatrix::zeros(n, n);
        self.sys.mass_matrix(t, &self.q, &mut self.m)?;
        *mass_evals += 1;
        let m0a = &self.m * &self.a;
        let mut qp = self.q.clone();
        for j in 0..n {
            let d = fd_delta(self.q[j]);
            qp[j] = self.q[j] + d;
            self.sys.mass_matrix(t, &qp, &mut mp)?;
            *mass_evals += 1;
            qp[j] = self.q[j];
            let mpa = &mp * &self.a;
            for i in 0..n {
                self.k[(i, j)] += (mpa[i] - m0a[i]) / d;
            }
        }
        self.fill_jacobian(t, jac)?;
        Ok(true)
    }

    /// The exact Jacobian by forward differences of the residual ρ(q, v, a) = M(q)·a − f(t, q, v)
    /// ([`SecondOrderSystem::residual`]) at the acceleration `a0` = M⁻¹f of `y`: with `a0` held,
    /// ∂ρ/∂q = ∂M/∂q·a0 − ∂f/∂q and ∂ρ/∂v = −∂f/∂v are the K (mass-derivative term included)
    /// and C of `J = [[0, I], [−M⁻¹K, −M⁻¹C]]`, so 2n + 1 residuals and one factorization of M
    /// stand for the 2n evaluations of f = M⁻¹f that differencing f takes (an inverse-dynamics
    /// pass costs about half a forward one, and the n speed perturbations keep the position
    /// pass of their configuration). `a0` is read from `f_at_y`'s second half when given.
    /// Returns `Ok(None)`, having written nothing, when the system has no residual, else the
    /// counts `(residual evaluations, f evaluations, mass-matrix evaluations)`. No allocation.
    pub fn residual_jacobian(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        f_at_y: Option<&DVector<f64>>,
        jac: &mut DMatrix<f64>,
    ) -> Result<Option<(u64, u64, u64)>, SystemError> {
        let n = self.n;
        self.split(y);
        let mut f_evals = 0;
        match f_at_y {
            Some(f) => self.a.copy_from(&f.rows(n, n)),
            None => {
                self.sys.acceleration(t, &self.q, &self.v, &mut self.a)?;
                f_evals += 1;
            }
        }
        // ρ at y itself (zero to rounding): the differences below subtract it.
        if !self
            .sys
            .residual(t, &self.q, &self.v, &self.a, &mut self.r0)?
        {
            return Ok(None);
        }
        for j in 0..2 * n {
            let (x, col) = if j < n {
                (&mut self.q[j], &mut self.k)
            } else {
                (&mut self.v[j - n], &mut self.c)
            };
            let x0 = *x;
            let d = residual_fd_delta(x0);
            *x = x0 + d;
            let res = self
                .sys
                .residual(t, &self.q, &self.v, &self.a, &mut self.r1);
            if j < n {
                self.q[j] = x0;
            } else {
                self.v[j - n] = x0;
            }
            res?;
            let c = j % n;
            for i in 0..n {
                col[(i, c)] = (self.r1[i] - self.r0[i]) / d;
            }
        }
        self.fill_jacobian(t, jac)?;
        Ok(Some((2 * n as u64 + 1, f_evals, 1)))
    }

    fn fill_jacobian(&mut self, t: f64, jac: &mut DMatrix<f64>) -> Result<(), SystemError> {
        let n = self.n;
        // M⁻¹K and M⁻¹C in place, skipping zero columns (an undamped system has C = 0): by the
        // system's own solver where it has one (no M formed), else by a Cholesky factor that
        // overwrites M's buffer. Nothing is allocated per Jacobian.
        if self.sys.factor_mass(t, &self.q)? {
            for mat in [&mut self.k, &mut self.c] {
                for col in mat.as_mut_slice().chunks_exact_mut(n) {
                    if col.iter().any(|&x| x != 0.0) {
                        self.sys.solve_mass(col)?;
                    }
                }
            }
        } else {
            self.sys.mass_matrix(t, &self.q, &mut self.m)?;
            crate::linalg::cholesky_in_place(&mut self.m)
                .map_err(|index| SystemError::MassMatrix { t, index })?;
            for mat in [&mut self.k, &mut self.c] {
                for col in mat.as_mut_slice().chunks_exact_mut(n) {
                    if col.iter().any(|&x| x != 0.0) {
                        crate::linalg::cholesky_solve_in_place(&self.m, col);
                    }
                }
            }
        }
        // J = [[0, I], [−M⁻¹K, −M⁻¹C]], column by column.
        let n2 = 2 * n;
        let js = jac.as_mut_slice();
        js.fill(0.0);
        for j in 0..n {
            let col = &mut js[j * n2..(j + 1) * n2];
            for (x, k) in col[n..]
                .iter_mut()
                .zip(&self.k.as_slice()[j * n..(j + 1) * n])
            {
                *x = -k;
            }
            let col = &mut js[(n + j) * n2..(n + j + 1) * n2];
            col[j] = 1.0;
            for (x, c) in col[n..]
                .iter_mut()
                .zip(&self.c.as_slice()[j * n..(j + 1) * n])
            {
                *x = -c;
            }
        }
        Ok(())
    }

    fn split(&mut self, y: &DVector<f64>) {
        let n = self.n;
        self.q.copy_from(&y.rows(0, n));
        self.v.copy_from(&y.rows(n, n));
    }
}

impl OdeSystem for SecondOrderAdapter<'_> {
    fn dim(&self) -> usize {
        2 * self.n
    }

    fn rhs(&mut self, t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) -> Result<(), SystemError> {
        let n = self.n;
        self.split(y);
        self.sys.acceleration(t, &self.q, &self.v, &mut self.a)?;
        dy.rows_mut(0, n).copy_from(&self.v);
        dy.rows_mut(n, n).copy_from(&self.a);
        Ok(())
    }

    fn jacobian(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        jac: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        let n = self.n;
        self.split(y);
        if !self
            .sys
            .tangent_stiffness(t, &self.q, &self.v, &mut self.k)?
        {
            return Ok(false);
        }
        if !self.sys.tangent_damping(t, &self.q, &self.v, &mut self.c)? {
            return Ok(false);
        }
        let _ = n;
        self.fill_jacobian(t, jac)?;
        Ok(true)
    }
}

enum Kind<'a> {
    First(&'a mut dyn OdeSystem),
    Second(Box<SecondOrderAdapter<'a>>),
}

/// The gateway through which integrators evaluate a system.
///
/// Built from a first-order system ([`SystemHandle::first_order`]) or a second-order one
/// ([`SystemHandle::second_order`], which also presents the first-order view y = [q; v]). It counts
/// evaluations in [`SystemHandle::stats`], converts system errors into
/// [`IntegratorError::System`] with the time, and supplies forward-difference Jacobians and
/// tangents when the system gives none. Its finite-difference buffers are allocated once.
pub struct SystemHandle<'a> {
    kind: Kind<'a>,
    /// Counters of this run (the driver resets them at the start of each run).
    pub stats: Stats,
    fd_y: DVector<f64>,
    fd_f0: DVector<f64>,
    fd_f1: DVector<f64>,
    fd_q: DVector<f64>,
    fd_v: DVector<f64>,
    fd_g0: DVector<f64>,
    fd_g1: DVector<f64>,
}

fn sys_err(t: f64, e: SystemError) -> IntegratorError {
    IntegratorError::System { t, error: e }
}

/// Forward-difference increment for component value `x` (Hairer's choice: √(u·max(1e-5, |x|))).
/// The increment of [`SecondOrderAdapter::residual_jacobian`]: 100·√ε·max(|x|, 1). The
/// residual M·a₀ − f is a small difference of large terms (on the paper robot the joint springs'
/// 1e6 N·m against the inertia forces), so its rounding over `fd_delta`'s increment spoiled the
/// speed columns (1.5e-2 of the block's largest entry against central differences); measured
/// against converged central differences of f at a bent, moving state (test
/// `rodas_jacobian_by_residual_differences_matches_differences_of_f`), the largest error of the
/// Jacobian was, for factors 1, 10, 30, 100, 300, 1000: 7.7e-3, 4.2e-4, 2.1e-4, 1.0e-4,
/// 3.0e-4, 1.0e-3 on the paper robot and 1.6e-5, 3.7e-6, 6.3e-6, 2.1e-5, 6.3e-5, 2.1e-4 on the
/// flexible UR5, against 2.2e-4 and 7.9e-5 for differences of f at `fd_delta`.
fn residual_fd_delta(x: f64) -> f64 {
    100.0 * f64::EPSILON.sqrt() * x.abs().max(1.0)
}

fn fd_delta(x: f64) -> f64 {
    (f64::EPSILON * x.abs().max(1e-5)).sqrt()
}

impl<'a> SystemHandle<'a> {
    /// A handle on a first-order system.
    pub fn first_order(sys: &'a mut dyn OdeSystem) -> Self {
        let n = sys.dim();
        Self::build(Kind::First(sys), n, 0)
    }

    /// A handle on a second-order system (the first-order view has dimension 2n).
    pub fn second_order(sys: &'a mut dyn SecondOrderSystem) -> Self {
        let n = sys.dim();
        Self::build(
            Kind::Second(Box::new(SecondOrderAdapter::new(sys))),
            2 * n,
            n,
        )
    }

    fn build(kind: Kind<'a>, n: usize, nq: usize) -> Self {
        Self {
            kind,
            stats: Stats::default(),
            fd_y: DVector::zeros(n),
            fd_f0: DVector::zeros(n),
            fd_f1: DVector::zeros(n),
            fd_q: DVector::zeros(nq),
            fd_v: DVector::zeros(nq),
            fd_g0: DVector::zeros(nq),
            fd_g1: DVector::zeros(nq),
        }
    }

    /// Dimension of the first-order state y (2n for a second-order system).
    pub fn dim(&self) -> usize {
        match &self.kind {
            Kind::First(s) => s.dim(),
            Kind::Second(a) => a.dim(),
        }
    }

    /// Number of generalized coordinates n if the system is second order.
    pub fn second_order_dim(&self) -> Option<usize> {
        match &self.kind {
            Kind::First(_) => None,
            Kind::Second(a) => Some(a.n),
        }
    }

    /// Whether the system is in second-order form (and so provides a mass matrix).
    pub fn is_second_order(&self) -> bool {
        matches!(self.kind, Kind::Second(_))
    }

    fn ode(&mut self) -> &mut dyn OdeSystem {
        match &mut self.kind {
            Kind::First(s) => *s,
            Kind::Second(a) => a.as_mut(),
        }
    }

    fn second(&mut self) -> Result<&mut dyn SecondOrderSystem, IntegratorError> {
        match &mut self.kind {
            Kind::Second(a) => Ok(a.inner()),
            Kind::First(_) => Err(IntegratorError::Settings(
                crate::error::SettingsError::Unmet {
                    method: "structural".into(),
                    what: "the second-order form".into(),
                },
            )),
        }
    }

    /// # First-order view
    ///
    /// Evaluates f(t, y) into `dy` (counts one f evaluation).
    pub fn rhs(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        dy: &mut DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.stats.f_evals += 1;
        self.ode().rhs(t, y, dy).map_err(|e| sys_err(t, e))
    }

    /// Evaluates the Jacobian ∂f/∂y at (t, y) into `jac`: analytic if the system provides it,
    /// otherwise by forward differences (n extra f evaluations; `f_at_y` = f(t, y) if the caller
    /// has it, else it is evaluated). Counts one Jacobian evaluation. Returns whether it was
    /// analytic.
    pub fn jacobian(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        f_at_y: Option<&DVector<f64>>,
        jac: &mut DMatrix<f64>,
    ) -> Result<bool, IntegratorError> {
        self.stats.jacobian_evals += 1;
        if self.ode().jacobian(t, y, jac).map_err(|e| sys_err(t, e))? {
            return Ok(true);
        }
        self.fd_jacobian(t, y, f_at_y, jac)
    }

    /// Forward-difference Jacobian of the first-order view (n f evaluations, one more if
    /// `f_at_y` is `None`). Returns `Ok(false)` (not analytic).
    fn fd_jacobian(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        f_at_y: Option<&DVector<f64>>,
        jac: &mut DMatrix<f64>,
    ) -> Result<bool, IntegratorError> {
        let n = y.len();
        let mut f0 = std::mem::replace(&mut self.fd_f0, DVector::zeros(0));
        let mut f1 = std::mem::replace(&mut self.fd_f1, DVector::zeros(0));
        let mut yp = std::mem::replace(&mut self.fd_y, DVector::zeros(0));
        let res = (|| {
            match f_at_y {
                Some(f) => f0.copy_from(f),
                None => self.rhs(t, y, &mut f0)?,
            }
            yp.copy_from(y);
            for j in 0..n {
                let d = fd_delta(y[j]);
                yp[j] = y[j] + d;
                self.rhs(t, &yp, &mut f1)?;
                yp[j] = y[j];
                for i in 0..n {
                    jac[(i, j)] = (f1[i] - f0[i]) / d;
                }
            }
            Ok(false)
        })();
        self.fd_f0 = f0;
        self.fd_f1 = f1;
        self.fd_y = yp;
        res
    }

    /// Like [`SystemHandle::jacobian`] but exact for second-order systems with a
    /// configuration-dependent mass matrix (adds the ∂M/∂q·a term, see [`SecondOrderAdapter`]),
    /// and by forward differences when the system's tangents are partial
    /// ([`SecondOrderSystem::tangents_are_exact`]): of the residual where the system has one
    /// ([`SecondOrderAdapter::residual_jacobian`], 2n + 1 residuals and one factorization of M),
    /// else of f (2n evaluations). Rosenbrock methods use it: their order relies on the exact
    /// Jacobian. Returns whether it was analytic.
    pub fn jacobian_exact(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        f_at_y: Option<&DVector<f64>>,
        jac: &mut DMatrix<f64>,
    ) -> Result<bool, IntegratorError> {
        if let Kind::Second(a) = &mut self.kind {
            if !a.sys.tangents_are_exact() {
                self.stats.jacobian_evals += 1;
                // By the residual where the system has one, else by differences of f.
                if let Some((r, f, m)) = a
                    .residual_jacobian(t, y, f_at_y, jac)
                    .map_err(|e| sys_err(t, e))?
                {
                    self.stats.residual_evals += r;
                    self.stats.f_evals += f;
                    self.stats.mass_evals += m;
                    return Ok(false);
                }
                return self.fd_jacobian(t, y, f_at_y, jac);
            }
            let mut me = 0u64;
            let ok = a
                .exact_jacobian(t, y, jac, &mut me)
                .map_err(|e| sys_err(t, e))?;
            self.stats.mass_evals += me;
            if ok {
                self.stats.jacobian_evals += 1;
                self.stats.f_evals += 1;
                return Ok(true);
            }
        }
        self.jacobian(t, y, f_at_y, jac)
    }

    /// Forward difference of f in t at (t, y) into `ft` (one f evaluation; `f_at_y` = f(t, y)).
    /// Used by Rosenbrock methods for non-autonomous systems.
    pub fn time_derivative(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        f_at_y: &DVector<f64>,
        ft: &mut DVector<f64>,
    ) -> Result<(), IntegratorError> {
        let d = fd_delta(t);
        self.rhs(t + d, y, ft)?;
        for i in 0..ft.len() {
            ft[i] = (ft[i] - f_at_y[i]) / d;
        }
        Ok(())
    }

    /// # Second-order view
    ///
    /// Acceleration a = M⁻¹ f (counts one f evaluation).
    pub fn acceleration(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &mut DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.stats.f_evals += 1;
        self.second()?
            .acceleration(t, q, v, a)
            .map_err(|e| sys_err(t, e))
    }

    /// Mass matrix M(q) (counts one mass-matrix evaluation).
    pub fn mass_matrix(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        m: &mut DMatrix<f64>,
    ) -> Result<(), IntegratorError> {
        self.stats.mass_evals += 1;
        self.second()?
            .mass_matrix(t, q, m)
            .map_err(|e| sys_err(t, e))
    }

    /// M(q)·x without forming M where the system can ([`SecondOrderSystem::mass_times`]):
    /// `Ok(false)` when it cannot. Not counted in [`Stats`] (it costs about one force
    /// evaluation).
    pub fn mass_times(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        x: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<bool, IntegratorError> {
        self.second()?
            .mass_times(t, q, x, out)
            .map_err(|e| sys_err(t, e))
    }

    /// The residual M(q)·a − f(t, q, v) at a trial acceleration `a`
    /// ([`SecondOrderSystem::residual`]): `Ok(false)` when the system has none (nothing is
    /// written). Counts one residual evaluation when it has.
    pub fn residual(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &DVector<f64>,
        r: &mut DVector<f64>,
    ) -> Result<bool, IntegratorError> {
        let done = self
            .second()?
            .residual(t, q, v, a, r)
            .map_err(|e| sys_err(t, e))?;
        if done {
            self.stats.residual_evals += 1;
        }
        Ok(done)
    }

    /// Generalized force f(t, q, v) (counts one f evaluation).
    pub fn force(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.stats.f_evals += 1;
        self.second()?.force(t, q, v, f).map_err(|e| sys_err(t, e))
    }

    /// Tangent stiffness K = −∂f/∂q and damping C = −∂f/∂v at (t, q, v): analytic where the
    /// system provides them, forward differences of the force otherwise (n force evaluations
    /// each). Counts one Jacobian evaluation.
    pub fn tangents(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        k: &mut DMatrix<f64>,
        c: &mut DMatrix<f64>,
    ) -> Result<(), IntegratorError> {
        self.stats.jacobian_evals += 1;
        let have_k = self
            .second()?
            .tangent_stiffness(t, q, v, k)
            .map_err(|e| sys_err(t, e))?;
        let have_c = self
            .second()?
            .tangent_damping(t, q, v, c)
            .map_err(|e| sys_err(t, e))?;
        if have_k && have_c {
            return Ok(());
        }
        let n = q.len();
        let mut g0 = std::mem::replace(&mut self.fd_g0, DVector::zeros(0));
        let mut g1 = std::mem::replace(&mut self.fd_g1, DVector::zeros(0));
        let mut qp = std::mem::replace(&mut self.fd_q, DVector::zeros(0));
        let mut vp = std::mem::replace(&mut self.fd_v, DVector::zeros(0));
        let res = (|| {
            self.force(t, q, v, &mut g0)?;
            qp.copy_from(q);
            vp.copy_from(v);
            if !have_k {
                for j in 0..n {
                    let d = fd_delta(q[j]);
                    qp[j] = q[j] + d;
                    self.force(t, &qp, v, &mut g1)?;
                    qp[j] = q[j];
                    for i in 0..n {
                        k[(i, j)] = -(g1[i] - g0[i]) / d;
                    }
                }
            }
            if !have_c {
                for j in 0..n {
                    let d = fd_delta(v[j]);
                    vp[j] = v[j] + d;
                    self.force(t, q, &vp, &mut g1)?;
                    vp[j] = v[j];
                    for i in 0..n {
                        c[(i, j)] = -(g1[i] - g0[i]) / d;
                    }
                }
            }
            Ok(())
        })();
        self.fd_g0 = g0;
        self.fd_g1 = g1;
        self.fd_q = qp;
        self.fd_v = vp;
        res
    }
}
