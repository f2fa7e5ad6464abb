//! RADAU5 on a robot builds its iteration matrices from the mass matrix and the tangents,
//! (c·M + C + K/c), instead of from the Jacobian J = [[0, I], [−M⁻¹K, −M⁻¹C]]
//! (`integrators/src/methods/radau5.rs`, module docs). It is the same matrix times M, so the
//! simplified Newton iteration is the same one up to rounding.
//!
//! Invariant: the paper robot with flexkane's defaults (second-order kinematics, clamped-mass
//! modes, 18 coordinates, a configuration-dependent and fully coupled M) with its joint-1 motor
//! held, released from a bent pose, integrated for 0.25 s at rtol 1e-8 through the second-order
//! handle (M, K, C) and through the first-order view (`SecondOrderAdapter`: the full 36 × 36
//! systems from J): the final states agree within 1e-6 of their scale (a hundred times rtol), the
//! accepted steps within 2 % (rounding can tip a step-size decision), and only the second-order
//! run evaluates mass matrices (one per Jacobian).
mod common;

use flexkane::integrators::{
    Driver, IntegratorConfig, Method, RunOptions, SecondOrderAdapter, SystemHandle, Tolerance,
};
use flexkane::sim::{Hold, RobotSystem};
use nalgebra::DVector;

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
    let motor = model.bodies.iter().find_map(|b| b.motor_coord).unwrap();
    let mut cfg = IntegratorConfig::new(Method::Radau5);
    cfg.common.rtol = 1e-8;
    cfg.common.atol = Tolerance::Scalar(1e-10);
    let run = |second_order: bool| {
        let mut sys = RobotSystem::new(&model);
        sys.hold(motor, Hold::Locked);
        let mut adapter;
        let mut handle = if second_order {
            SystemHandle::second_order(&mut sys)
        } else {
            adapter = SecondOrderAdapter::new(&mut sys);
            SystemHandle::first_order(&mut adapter)
        };
        let mut driver = Driver::from_config(&cfg).unwrap();
        driver
            .solve(&mut handle, 0.0, &y0, 0.25, &mut RunOptions::default())
            .unwrap()
            .summary
    };
    let (a, b) = (run(true), run(false));
    let scale = b.y.amax();
    let d = (&a.y - &b.y).amax() / scale;
    let (sa, sb) = (a.stats.accepted_steps, b.stats.accepted_steps);
    println!(
        "from M, K, C: {sa} steps, {} Jacobians, {} mass matrices; first-order view: {sb} steps, \
         {} Jacobians, {} mass matrices; final states differ by {d:.1e} of max |y| = {scale:.3}",
        a.stats.jacobian_evals, a.stats.mass_evals, b.stats.jacobian_evals, b.stats.mass_evals
    );
    assert!(d < 1e-6, "the two runs differ by {d:e}");
    assert!(
        (sa as f64 - sb as f64).abs() <= 0.02 * sb as f64,
        "steps {sa} vs {sb}"
    );
    assert_eq!(a.stats.mass_evals, a.stats.jacobian_evals);
    assert!(a.stats.jacobian_evals > 0 && b.stats.mass_evals == 0);
}
