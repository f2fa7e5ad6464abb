//! RADAU5 on a robot: three ways of running it that solve the same collocation equations.
//!
//! - **Residual form** (the default for a system that provides `SecondOrderSystem::residual`,
//!   as `RobotSystem` does by one inverse-dynamics pass): the stages are evaluated as
//!   M(q_s)·a_s − f(t_s, q_s, v_s) at the accelerations a_s the iterate implies, with no M
//!   formed or factored per stage; the iteration matrices c·M + C + K/c take M at each step's
//!   predicted middle stage.
//! - **Forward stages from M, K, C**: a system without a residual (here the robot behind a
//!   wrapper that hides it) has its stages evaluated by forward dynamics, with the same half-size
//!   matrices (`integrators/src/methods/radau5.rs`, module docs).
//! - **First-order view** (`SecondOrderAdapter`): the full 36 × 36 systems from
//!   J = [[0, I], [−M⁻¹K, −M⁻¹C]].
//!
//! Invariant: the paper robot with flexkane's defaults (second-order kinematics, clamped-mass
//! modes, 18 coordinates, a configuration-dependent and fully coupled M) with its joint-1 motor
//! held, released from a bent pose, integrated for 0.25 s at rtol 1e-8: the final states of the
//! three agree within 1e-6 of their scale (a hundred times rtol) and the accepted steps within
//! 2 % (the Newton iterations differ, and rounding can tip a step-size decision); the residual
//! run evaluates residuals and, after its start, no forward dynamics; only the forward runs of the
//! second-order handle form M per Jacobian.
mod common;

use flexkane::integrators::{
    Driver, IntegratorConfig, Method, RunOptions, RunSummary, SecondOrderAdapter,
    SecondOrderSystem, SystemError, SystemHandle, Tolerance,
};
use flexkane::model::Model;
use flexkane::sim::{Hold, RobotSystem};
use nalgebra::{DMatrix, DVector};

/// How radau5 sees the robot.
#[derive(Clone, Copy)]
enum Form {
    /// The second-order handle on the robot (stages as residuals).
    Residual,
    /// The second-order handle on the robot behind [`NoResidual`] (forward stages from M, K, C).
    Forward,
    /// The first-order view (`SecondOrderAdapter`, the full systems from J).
    FirstOrder,
}

/// radau5 with `cfg` on the robot `model` (held as `hold` says) from `y0` to `t_end`.
fn run(
    model: &Model,
    hold: fn(&mut RobotSystem),
    cfg: &IntegratorConfig,
    y0: &DVector<f64>,
    t_end: f64,
    form: Form,
) -> RunSummary {
    let mut sys = RobotSystem::new(model);
    hold(&mut sys);
    let mut adapter;
    let mut hidden;
    let mut handle = match form {
        Form::Residual => SystemHandle::second_order(&mut sys),
        Form::Forward => {
            hidden = NoResidual(&mut sys);
            SystemHandle::second_order(&mut hidden)
        }
        Form::FirstOrder => {
            adapter = SecondOrderAdapter::new(&mut sys);
            SystemHandle::first_order(&mut adapter)
        }
    };
    Driver::from_config(cfg)
        .unwrap()
        .solve(&mut handle, 0.0, y0, t_end, &mut RunOptions::default())
        .unwrap()
        .summary
}

/// The robot without its residual (every other method passed through).
struct NoResidual<'a, 'm>(&'a mut RobotSystem<'m>);

impl SecondOrderSystem for NoResidual<'_, '_> {
    fn dim(&self) -> usize {
        self.0.dim()
    }
    fn acceleration(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        self.0.acceleration(t, q, v, a)
    }
    fn mass_matrix(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        m: &mut DMatrix<f64>,
    ) -> Result<(), SystemError> {
        self.0.mass_matrix(t, q, m)
    }
    fn force(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        self.0.force(t, q, v, f)
    }
    fn tangent_stiffness(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        k: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        self.0.tangent_stiffness(t, q, v, k)
    }
    fn tangent_damping(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        c: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        self.0.tangent_damping(t, q, v, c)
    }
    fn tangents_are_exact(&self) -> bool {
        self.0.tangents_are_exact()
    }
}

#[test]
fn radau5_from_mass_and_tangents_matches_the_first_order_view() {
    let model = common::bundled(
        "robots/paper/paper.urdf",
        Some("robots/paper/paper_flex_defaults.yaml"),
    );
    let n = model.dof();
    let mut y0 = DVector::zeros(2 * n);
    for (i, name) in model.coordinates.names.iter().enumerate() {
        if name.starts_with("link") {
            y0[i] = 0.02; // every modal coordinate bent by 2 cm
        }
    }
    y0[model.coordinates.index("joint2").unwrap()] = 0.3;
    let mut cfg = IntegratorConfig::new(Method::Radau5);
    cfg.common.rtol = 1e-8;
    cfg.common.atol = Tolerance::Scalar(1e-10);
    // The joint-1 motor (the first motor coordinate) held.
    let hold_joint1_motor: fn(&mut RobotSystem) = |sys| {
        let motor = sys.model().bodies.iter().find_map(|b| b.motor_coord);
        sys.hold(motor.unwrap(), Hold::Locked);
    };
    let run = |form| run(&model, hold_joint1_motor, &cfg, &y0, 0.25, form);
    let (r, f, j) = (
        run(Form::Residual),
        run(Form::Forward),
        run(Form::FirstOrder),
    );
    let scale = j.y.amax();
    for (name, x) in [
        ("residual form", &r),
        ("forward stages from M, K, C", &f),
        ("first-order view", &j),
    ] {
        let st = &x.stats;
        println!(
            "{name}: {} steps, {} f, {} residuals, {} Jacobians, {} mass matrices, {} Newton \
             iterations; final state {:.1e} of max |y| = {scale:.3} from the first-order view's",
            st.accepted_steps,
            st.f_evals,
            st.residual_evals,
            st.jacobian_evals,
            st.mass_evals,
            st.newton_iterations,
            (&x.y - &j.y).amax() / scale
        );
        let d = (&x.y - &j.y).amax() / scale;
        assert!(d < 1e-6, "{name}: differs by {d:e}");
        let (sa, sb) = (st.accepted_steps, j.stats.accepted_steps);
        assert!(
            (sa as f64 - sb as f64).abs() <= 0.02 * sb as f64,
            "{name}: steps {sa} vs {sb}"
        );
    }
    // From this bent pose at this tolerance the modes swing fast enough to change M by several
    // per cent within a step: the residual form's iteration (whose matrices hold one M) contracts
    // slowly and hands most steps to forward stages (module docs of radau5.rs); it is tried.
    assert!(r.stats.residual_evals > 0);
    assert_eq!(f.stats.residual_evals, 0);
    assert_eq!(f.stats.mass_evals, f.stats.jacobian_evals);
    assert!(f.stats.jacobian_evals > 0 && j.stats.mass_evals == 0);
}

/// The residual form carries a plain run: the paper robot with the defaults held by its brakes
/// and released straight (the brakes-on reference case), 1 s at rtol 1e-6. Every step but the
/// first evaluates residuals only (forward dynamics at the start and for the error estimate's
/// refinement after a rejection), M once per Jacobian (kept with it across steps); the final
/// state agrees with the run through the first-order view within 1e-5 of its scale (ten times
/// rtol).
#[test]
fn radau5_residual_form_carries_the_brakes_on_release() {
    let model = common::bundled(
        "robots/paper/paper.urdf",
        Some("robots/paper/paper_flex_defaults.yaml"),
    );
    let n = model.dof();
    let y0 = DVector::zeros(2 * n);
    let mut cfg = IntegratorConfig::new(Method::Radau5);
    cfg.common.rtol = 1e-6;
    cfg.common.atol = Tolerance::Scalar(1e-8);
    let run = |form| run(&model, |sys| sys.lock_motors(), &cfg, &y0, 1.0, form);
    let (r, j) = (run(Form::Residual), run(Form::FirstOrder));
    let scale = j.y.amax();
    let d = (&r.y - &j.y).amax() / scale;
    let st = &r.stats;
    println!(
        "residual form: {} + {} steps, {} residuals, {} f, {} mass matrices; first-order view: \
         {} + {} steps, {} f; final states {d:.1e} of max |y| = {scale:.3} apart",
        st.accepted_steps,
        st.rejected_steps,
        st.residual_evals,
        st.f_evals,
        st.mass_evals,
        j.stats.accepted_steps,
        j.stats.rejected_steps,
        j.stats.f_evals
    );
    assert!(d < 1e-5, "differ by {d:e}");
    assert!(st.residual_evals >= 3 * st.newton_iterations);
    assert!(st.f_evals <= 1 + st.rejected_steps, "{} f", st.f_evals);
    assert_eq!(st.mass_evals, st.jacobian_evals);
    assert!(st.mass_evals < st.steps(), "{st:?}");
}

/// Central differences of f = [v; M⁻¹f] at `y`, each coordinate moved by ±`rel`·max(|y_j|, 0.01).
fn central_jacobian(h: &mut SystemHandle, y: &DVector<f64>, rel: f64) -> DMatrix<f64> {
    let m = y.len();
    let mut jac = DMatrix::zeros(m, m);
    let (mut fp, mut fm) = (DVector::zeros(m), DVector::zeros(m));
    for j in 0..m {
        let d = rel * y[j].abs().max(1e-2);
        let (mut yp, mut ym) = (y.clone(), y.clone());
        yp[j] += d;
        ym[j] -= d;
        h.rhs(0.0, &yp, &mut fp).unwrap();
        h.rhs(0.0, &ym, &mut fm).unwrap();
        jac.set_column(j, &((&fp - &fm) / (2.0 * d)));
    }
    jac
}

/// The largest difference of `a` from `b`, column by column, in units of the largest entry of
/// `b`'s coordinate columns (the first n) or speed columns (the last n).
fn jacobian_error(a: &DMatrix<f64>, b: &DMatrix<f64>) -> f64 {
    let n = b.ncols() / 2;
    let (sq, sv) = (b.columns(0, n).amax(), b.columns(n, n).amax());
    (0..2 * n)
        .map(|j| (a.column(j) - b.column(j)).amax() / if j < n { sq } else { sv })
        .fold(0.0, f64::max)
}

/// The exact Jacobian rodas takes (`SystemHandle::jacobian_exact`) by differences of the
/// residual M(q)·a₀ − f(t, q, v) at the state's acceleration a₀ (2n + 1 inverse-dynamics
/// passes, no forward dynamics): with a₀ held, ∂a/∂q = −M⁻¹(∂M/∂q·a₀ − ∂f/∂q) and
/// ∂a/∂v = M⁻¹∂f/∂v. Judged against central differences of f, themselves converged (at ±1e-4
/// and ±1e-5 of each coordinate they agree within 2e-6 of the block's largest entry), on the
/// paper robot with the defaults (exact kinematics) and the flexible UR5 at a bent, moving
/// state: no farther from them than the forward differences of f it replaces (2n forward
/// dynamics, the robot behind [`NoResidual`]; measured 1.0e-4 against 2.2e-4 on the paper
/// robot, 2.1e-5 against 7.9e-5 on the UR5), and far closer than the linear-elastic tangents
/// radau5 uses (1 and 1.6e-2: those miss the gravity, gyroscopic and geometric terms).
#[test]
fn rodas_jacobian_by_residual_differences_matches_differences_of_f() {
    for (urdf, flex) in [
        (
            "robots/paper/paper.urdf",
            "robots/paper/paper_flex_defaults.yaml",
        ),
        (
            "robots/ur5_flex/ur5.urdf",
            "robots/ur5_flex/ur5_flex_links.yaml",
        ),
    ] {
        let model = common::bundled(urdf, Some(flex));
        let n = model.dof();
        let mut y = DVector::from_fn(2 * n, |i, _| 0.2 * (0.3 + 0.7 * ((i as f64) * 1.3).sin()));
        for b in &model.bodies {
            let (ms, mn) = b.mode_coords;
            for k in ms..ms + mn {
                y[k] *= 0.02;
            }
        }
        let mut robot = RobotSystem::new(&model);
        let mut h = SystemHandle::second_order(&mut robot);
        let mut f0 = DVector::zeros(2 * n);
        h.rhs(0.0, &y, &mut f0).unwrap();
        let mut by_residual = DMatrix::zeros(2 * n, 2 * n);
        let before = h.stats;
        h.jacobian_exact(0.0, &y, Some(&f0), &mut by_residual)
            .unwrap();
        let counts = (
            h.stats.residual_evals - before.residual_evals,
            h.stats.f_evals - before.f_evals,
        );
        assert_eq!(counts, (2 * n as u64 + 1, 0), "{urdf}: residuals, f");
        let mut tangents = DMatrix::zeros(2 * n, 2 * n);
        h.jacobian(0.0, &y, Some(&f0), &mut tangents).unwrap();
        let reference = central_jacobian(&mut h, &y, 1e-5);
        let coarse = central_jacobian(&mut h, &y, 1e-4);

        let mut by_f = DMatrix::zeros(2 * n, 2 * n);
        let mut robot = RobotSystem::new(&model);
        let mut hidden = NoResidual(&mut robot);
        let mut h = SystemHandle::second_order(&mut hidden);
        h.jacobian_exact(0.0, &y, Some(&f0), &mut by_f).unwrap();

        let own = jacobian_error(&coarse, &reference);
        let (e_res, e_f, e_tan) = (
            jacobian_error(&by_residual, &reference),
            jacobian_error(&by_f, &reference),
            jacobian_error(&tangents, &reference),
        );
        println!(
            "{urdf}: reference's own {own:.1e}; by residuals {e_res:.1e}, by f {e_f:.1e}, \
             tangents {e_tan:.1e}"
        );
        assert!(
            own < 2e-6,
            "{urdf}: the reference is not converged ({own:e})"
        );
        assert!(e_res <= e_f, "{urdf}: by residuals {e_res:e}, by f {e_f:e}");
        assert!(
            e_res < 1e-2 * e_tan,
            "{urdf}: by residuals {e_res:e}, tangents {e_tan:e}"
        );
    }
}
