//! The default tolerances of a scenario (README, "Integrators"): radau5 at rtol 1e-2 (which
//! RADAU5 tightens to 4.6e-3, `scenario::RADAU5_DEFAULT_RTOL`; the other methods 1e-3) with the
//! absolute tolerance `{scaled: 1e-3}` of each state component's characteristic magnitude
//! (`Model::state_scale`: a link's cantilever deflection under its own weight and what it
//! carries, qL⁴/8EI + PL³/3EI).
//!
//! Invariants: (1) the default is that; (2) a simulator resolves `{scaled: f}` against its
//! model, so the run is bit-for-bit the one with the per-component atol f·s; (3) the scale
//! follows gravity (a tenth of g: a tenth of the scale) and falls back to standard gravity in
//! space; (4) a model without flexible links gets 1e-5, i.e. the former atol 1e-8. The accuracy
//! of the defaults against the converged reference is `tests/reference_chain.rs`, which runs
//! them.
mod common;

use flexkane::sim::scenario::{default_integrator, default_integrator_for, Scenario};
use flexkane::sim::{RobotSystem, Simulator};
use flexkane::study::api::{apply_run_overrides, Overrides};
use flexkane_integrators::{IntegratorConfig, Method, ScaledTolerance, Tolerance};
use nalgebra::{DVector, Vector3};

fn paper(flex: &str) -> flexkane::Model {
    common::bundled(
        "robots/paper/paper.urdf",
        Some(&format!("robots/paper/{flex}")),
    )
}

#[test]
fn the_default_is_radau5_at_engineering_tolerances() {
    let c = default_integrator();
    assert_eq!(c.method, Method::Radau5);
    assert_eq!(c.common.rtol, 1e-2);
    assert_eq!(
        c.common.atol,
        Tolerance::Scaled(ScaledTolerance { scaled: 1e-3 })
    );
}

/// `--integrator` on a scenario without an integrator block gives that method its own default
/// rtol (the others take rtol as it is: at radau5's 1e-2, dopri5 is 926 % off on the paper
/// robot held by its brakes, `scenario::RADAU5_DEFAULT_RTOL`); a scenario's own block keeps its
/// common settings.
#[test]
fn switching_the_method_of_a_default_scenario_takes_that_methods_defaults() {
    let switch = |integrator: IntegratorConfig, to: Method| {
        let mut s: Scenario =
            serde_json::from_value(serde_json::json!({"robot": "r.urdf"})).unwrap();
        s.integrator = integrator;
        let o = Overrides {
            integrator: Some(to),
            ..Overrides::default()
        };
        apply_run_overrides(&mut s, &o, &mut serde_json::Map::new());
        s.integrator
    };
    let scaled = Tolerance::Scaled(ScaledTolerance { scaled: 1e-3 });
    for (to, rtol) in [
        (Method::Dopri5, 1e-3),
        (Method::Rodas, 1e-3),
        (Method::GeneralizedAlpha, 1e-3),
        (Method::Radau5, 1e-2),
    ] {
        let c = switch(default_integrator(), to);
        assert_eq!((c.method, c.common.rtol), (to, rtol));
        assert_eq!(c.common.atol, scaled);
        assert_eq!(c, default_integrator_for(to));
    }
    let mut own = default_integrator();
    own.common.rtol = 1e-6;
    own.common.atol = Tolerance::Scalar(1e-9);
    let c = switch(own, Method::Dopri5);
    assert_eq!(c.method, Method::Dopri5);
    assert_eq!(
        (c.common.rtol, c.common.atol),
        (1e-6, Tolerance::Scalar(1e-9))
    );
}

#[test]
fn a_simulator_resolves_the_scaled_tolerance_against_its_model() {
    let model = paper("paper_flex_defaults.yaml");
    let scale = model.state_scale();
    let n = model.dof();
    let (q0, v0) = (DVector::zeros(n), DVector::zeros(n));
    let run = |cfg: &flexkane_integrators::IntegratorConfig| {
        let mut sim = Simulator::new(RobotSystem::new(&model), cfg, &q0, &v0).unwrap();
        let r = sim.advance_to(1.0);
        assert!(r.status.is_completed(), "{:?}", r.status);
        (sim.state().clone(), sim.stats().accepted_steps)
    };
    let scaled = default_integrator();
    let mut per = scaled.clone();
    per.common.atol = Tolerance::PerComponent(scale.iter().map(|s| 1e-3 * s).collect());
    let (a, steps_a) = run(&scaled);
    let (b, steps_b) = run(&per);
    assert_eq!(steps_a, steps_b);
    assert_eq!(a, b);
    // Link 1 (0.26 m) and link 2 (0.17 m) of the paper robot; angles get link 2's.
    let link = |name: &str| {
        let b = model.bodies.iter().position(|b| b.name == name).unwrap();
        scale[model.bodies[b].mode_coords.0]
    };
    let (s1, s2) = (link("link1"), link("link2"));
    println!("paper robot scales: link1 {s1:.4} m, link2 {s2:.4} m");
    assert!((s1 - 0.263).abs() < 0.005 && (s2 - 0.173).abs() < 0.005);
    assert_eq!(scale[model.coordinates.index("joint1").unwrap()], s2);
    assert_eq!(scale[n + model.coordinates.index("joint1").unwrap()], s2);
}

#[test]
fn the_scale_follows_gravity_and_defaults_to_the_earths_in_space() {
    let mut model = paper("paper_flex_defaults.yaml");
    let earth = model.state_scale();
    model.gravity = Vector3::new(0.0, 0.0, -0.981);
    let tenth = model.state_scale();
    for (e, t) in earth.iter().zip(&tenth) {
        assert!((t / e - 0.1).abs() < 1e-12, "{t} vs {e}");
    }
    model.gravity = Vector3::zeros();
    let space = model.state_scale();
    for (e, s) in earth.iter().zip(&space) {
        let expected = e * flexkane::model::STANDARD_GRAVITY / 9.81;
        assert!((s - expected).abs() < 1e-12 * expected, "{s} vs {expected}");
    }
}

#[test]
fn a_model_without_flexible_links_keeps_the_former_absolute_tolerance() {
    let model = paper("paper_flex.yaml");
    assert!(model.flexible_bodies().count() > 0);
    let rigid = common::bundled("robots/ur5_flex/ur5.urdf", None);
    let s = rigid.state_scale();
    assert_eq!(s.len(), 2 * rigid.dof());
    assert!(s.iter().all(|x| *x == flexkane::model::RIGID_STATE_SCALE));
    assert!((1e-3 * flexkane::model::RIGID_STATE_SCALE - 1e-8).abs() < 1e-20);
}
