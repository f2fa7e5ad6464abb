//! Stiff limit: as the joint stiffness k and the flexural rigidity EI grow by a factor s, the
//! flexible robot's motion converges to its rigid counterpart's (same geometry, rotor inertia as
//! armature). The elastic deflections scale like 1/s, so the difference in the link angles after
//! a fixed time should shrink roughly 10× per decade of s. Checked on the paper's robot falling
//! for 1 s from a raised pose (Dormand–Prince, rtol 1e-9), as the largest difference of the link
//! angles over the run. Measured: 3.6e-2, 2.4e-3, 2.3e-4 rad for s = 10, 100, 1000 (×15, ×10 per
//! decade: the 1/s rate once the deflections are small; at s = 1 the error, 0.14 rad, is not yet
//! in that range).
mod common;

use common::*;
use flexkane::sim::{self, RobotSystem, Simulator};
use flexkane_integrators::{Flow, IntegratorConfig, Method, Tolerance};
use nalgebra::DVector;

/// Joint angles joint2, joint3 sampled every 10 ms over [0, 1] s.
fn trajectory(model: &flexkane::Model, q0: &DVector<f64>) -> Vec<[f64; 2]> {
    let mut cfg = IntegratorConfig::new(Method::Dopri5);
    cfg.common.rtol = 1e-9;
    cfg.common.atol = Tolerance::Scalar(1e-11);
    let mut sim = Simulator::new(
        RobotSystem::new(model),
        &cfg,
        q0,
        &DVector::zeros(model.dof()),
    )
    .unwrap();
    sim.set_sample_interval(0.01).unwrap();
    let (i2, i3) = (
        model.coordinates.index("joint2").unwrap(),
        model.coordinates.index("joint3").unwrap(),
    );
    let mut out = Vec::new();
    let r = sim.advance_to_with(1.0, &mut |s| {
        out.push([s.q[i2], s.q[i3]]);
        Flow::Continue
    });
    assert_eq!(r.status, sim::StopReason::Completed);
    out
}

fn start(model: &flexkane::Model) -> DVector<f64> {
    let mut q = DVector::zeros(model.dof());
    for (name, val) in [("joint2", -0.3), ("joint3", 0.5)] {
        q[model.coordinates.index(name).unwrap()] = val;
        if let Some(m) = model.coordinates.index(&format!("{name}.motor")) {
            q[m] = val;
        }
    }
    q
}

#[test]
fn flexible_motion_converges_to_rigid_as_stiffness_grows() {
    let rigid = paper(2, false).rigid_counterpart();
    let reference = trajectory(&rigid, &start(&rigid));
    let mut errors = Vec::new();
    for s in [10.0, 100.0, 1000.0] {
        let model = paper_scaled(2, false, s);
        let traj = trajectory(&model, &start(&model));
        assert_eq!(traj.len(), reference.len());
        let err = traj
            .iter()
            .zip(&reference)
            .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
            .fold(0.0, f64::max);
        errors.push(err);
    }
    println!("max over [0, 1] s of |θ_flex − θ_rigid| for s = 10, 100, 1000: {errors:?}");
    let rates: Vec<f64> = errors.windows(2).map(|w| w[0] / w[1]).collect();
    println!("reduction per decade of s: {rates:?}");
    assert!(errors[2] < 5e-4, "not converging: {errors:?}");
    for r in &rates {
        assert!(*r > 5.0, "convergence slower than ~1/s: {rates:?}");
    }
}
