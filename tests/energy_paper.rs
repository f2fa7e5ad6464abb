//! Energy of the paper's robot (robots/paper, loaded from its URDF + flexibility overlay):
//! - with no damping, no torque and no geometric stiffening (the paper's model), total energy
//!   (kinetic + gravity + bending + joint springs) is conserved over 10 s of the fall to the
//!   integration tolerance (Radau IIA, rtol 1e-7: relative drift below 1e-6);
//! - the same with flexkane's defaults (`paper_flex_defaults.yaml`: the exact kinematics, whose
//!   geometric stiffening has a potential, and clamped-mass modes), and with the second-order
//!   kinematics: conserved over 10 s, and the drift shrinks with the tolerance (it is the
//!   integrator's, not the model's);
//! - with damping (spring-parallel joint dampers, URDF joint damping, modal damping) total
//!   energy never increases (checked at every 5 ms sample, up to the integration tolerance).
use std::path::Path;

use flexkane::kane::{self, Data};
use flexkane::model::BeamKinematics;
use flexkane::sim::{RobotSystem, Simulator};
use flexkane_integrators::{Flow, IntegratorConfig, Method, Tolerance};
use nalgebra::DVector;

fn paper() -> flexkane::Model {
    paper_with("paper_flex.yaml")
}

fn paper_with(flex: &str) -> flexkane::Model {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let opts = flexkane::io::LoadOptions {
        flexibility: Some(root.join("robots/paper").join(flex)),
        ..Default::default()
    };
    flexkane::io::load_robot(&root.join("robots/paper/paper.urdf"), &opts)
        .unwrap()
        .model
}

fn start(model: &flexkane::Model) -> (DVector<f64>, DVector<f64>) {
    let mut v = DVector::zeros(model.dof());
    for c in ["joint1", "joint1.motor"] {
        v[model.coordinates.index(c).unwrap()] = 0.2;
    }
    (DVector::zeros(model.dof()), v)
}

fn energies(model: &flexkane::Model, t_end: f64, rtol: f64) -> Vec<f64> {
    let mut cfg = IntegratorConfig::new(Method::Radau5);
    cfg.common.rtol = rtol;
    cfg.common.atol = Tolerance::Scalar(rtol * 1e-2);
    let (q0, v0) = start(model);
    let mut sim = Simulator::new(RobotSystem::new(model), &cfg, &q0, &v0).unwrap();
    sim.set_sample_interval(0.005).unwrap();
    let mut data = Data::new(model);
    let mut e = Vec::new();
    let r = sim.advance_to_with(t_end, &mut |s| {
        e.push(kane::energy(model, &mut data, s.q, s.v).unwrap().total);
        Flow::Continue
    });
    assert!(r.status.is_completed(), "{:?}", r.status);
    e
}

#[test]
fn undamped_fall_conserves_energy_over_10_s() {
    let model = paper();
    let e = energies(&model, 10.0, 1e-7);
    let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0].abs();
    println!(
        "relative energy drift over 10 s: {drift:.3e} (E0 = {:.1} J)",
        e[0]
    );
    assert!(drift < 1e-6, "{drift}");
}

#[test]
fn undamped_fall_with_the_default_kinematics_conserves_energy_over_10_s() {
    for kinematics in [BeamKinematics::Exact, BeamKinematics::SecondOrder] {
        let mut model = paper_with("paper_flex_defaults.yaml");
        for b in model.bodies.iter_mut() {
            if let (Some(beam), Some(modes)) = (b.beam.as_mut(), b.modes.as_mut()) {
                assert_eq!(beam.kinematics, BeamKinematics::Exact, "the default");
                beam.kinematics = kinematics;
                *modes = flexkane::model::BeamModes::new(beam, modes.tip);
            }
        }
        let mut drifts = Vec::new();
        for rtol in [1e-6, 1e-8] {
            let e = energies(&model, 10.0, rtol);
            let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max) / e[0].abs();
            println!(
                "{} kinematics, rtol {rtol:e}: relative energy drift over 10 s {drift:.3e}",
                kinematics.name()
            );
            drifts.push(drift);
        }
        assert!(drifts[1] < 1e-7, "{kinematics:?}: {drifts:?}");
        assert!(
            drifts[1] < drifts[0] / 10.0,
            "{kinematics:?}: drift does not fall with the tolerance: {drifts:?}"
        );
    }
}

#[test]
fn damped_fall_never_gains_energy() {
    let mut model = paper();
    for b in model.bodies.iter_mut().skip(1) {
        let j = b.joint.as_mut().unwrap();
        j.drive.spring_damping = 2.0e4; // [N·m·s/rad]
        j.damping = 50.0;
        if let (Some(beam), Some(modes)) = (b.beam.as_mut(), b.modes.as_mut()) {
            beam.damping_ratio = 0.02;
            *modes = flexkane::model::BeamModes::new(beam, modes.tip);
        }
    }
    let e = energies(&model, 3.0, 1e-8);
    let scale = e[0].abs();
    let worst = e.windows(2).map(|w| w[1] - w[0]).fold(f64::MIN, f64::max);
    println!(
        "largest energy increase between samples: {worst:.3e} J; lost {:.1} J of {:.1} J",
        e[0] - e[e.len() - 1],
        e[0]
    );
    assert!(worst < 1e-7 * scale, "energy increased by {worst} J");
    assert!(e[e.len() - 1] < e[0] - 1.0, "damping dissipated nothing");
}
