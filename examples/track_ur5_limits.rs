//! The 6-DoF arm (robots/ur5_flex: UR5 geometry, harmonic-drive joint springs) on a fast
//! point-to-point move whose torque demand exceeds the URDF effort limits (150 N·m on the three
//! big joints, 28 N·m on the wrists), with a torque-rate limit of 20 kN·m/s on every actuator.
//! Elastic-joint feedforward + motor PD at 1 kHz; the clarabel QP clips the demand to the limits
//! every tick. Prints the time each actuator spent at its limit, the QP statuses and the
//! tracking errors, then the same move over 0.6 s instead of 0.25 s (limits no longer binding) for contrast.
//!
//! Run: `cargo run --release --example track_ur5_limits`.
use std::path::Path;

use flexkane::control::*;
use flexkane::io::{load_robot, LoadOptions};
use flexkane::sim::{ControlRate, ControlSpec, RobotSystem, Simulator, StopReason};
use flexkane::Model;
use flexkane_integrators::{IntegratorConfig, Method, Tolerance};
use nalgebra::DVector;

const THETA0: [f64; 6] = [0.0, -1.57, 0.0, -1.57, 0.0, 0.0];
const THETA1: [f64; 6] = [1.5, -0.4, -1.4, -0.3, 1.2, 1.0];

fn run(model: &Model, duration: f64) -> (TrackingMetrics, f64, Vec<f64>) {
    let nj = model.n_joints();
    let th0 = DVector::from_row_slice(&THETA0);
    let reference =
        Quintic::new(th0.clone(), DVector::from_row_slice(&THETA1), 0.1, duration).unwrap();
    let controller =
        FlexibleFeedforward::new(model, pd_gains(model, &th0, 30.0, 1.0).unwrap()).unwrap();
    let mut allocation = AllocationConfig::one_per_joint(model);
    for a in &mut allocation.actuators {
        a.rate = Some(2e4);
    }
    let spec = ControlSpec::new(
        Box::new(controller),
        Box::new(reference),
        Sensing::Motor,
        ControlRate::Period(1e-3),
    )
    .with_allocation(allocation);
    let (q0, _) = static_equilibrium(model, &th0).unwrap();
    let mut cfg = IntegratorConfig::new(Method::Dopri5);
    cfg.common.rtol = 1e-6;
    cfg.common.atol = Tolerance::Scalar(1e-8);
    let mut sim = Simulator::with_control(
        RobotSystem::new(model),
        &cfg,
        &q0,
        &DVector::zeros(model.dof()),
        spec,
    )
    .unwrap();
    sim.set_sample_interval(0.002).unwrap();
    let mut peak = vec![0.0f64; nj];
    let wall = std::time::Instant::now();
    let r = sim.advance_to_with(duration + 1.1, &mut |s| {
        if let Some(c) = s.control {
            for (p, d) in peak.iter_mut().zip(c.desired.iter()) {
                *p = p.max(d.abs());
            }
        }
        flexkane_integrators::Flow::Continue
    });
    assert_eq!(r.status, StopReason::Completed, "{}", r.status);
    (sim.metrics().unwrap(), wall.elapsed().as_secs_f64(), peak)
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    let dir = root.join("ur5_flex");
    let opts = LoadOptions {
        flexibility: Some(dir.join("ur5_flex.yaml")),
        package_paths: vec![root.clone()],
        ..Default::default()
    };
    let model = load_robot(&dir.join("ur5.urdf"), &opts)
        .expect("robots/ur5_flex loads")
        .model;
    let limits: Vec<f64> = model
        .joints()
        .map(|(_, j)| j.limits.effort.unwrap_or(f64::INFINITY))
        .collect();
    println!(
        "UR5 (flexible joints): {} coordinates, effort limits {limits:?} N·m, rate limit 2e4 N·m/s",
        model.dof()
    );
    for duration in [0.25, 0.6] {
        let (m, wall, peak) = run(&model, duration);
        println!(
            "\nquintic move {THETA0:?} -> {THETA1:?} in {duration} s (wall {wall:.2} s, {} ticks)",
            m.ticks
        );
        println!("| joint | peak demand [N·m] | limit [N·m] | time at limit [s] | max abs e [rad] | RMS e [rad] |");
        println!("|---|---|---|---|---|---|");
        for i in 0..m.joints.len() {
            println!(
                "| {} | {:.1} | {:.0} | {:.3} | {:.4} | {:.4} |",
                m.joints[i], peak[i], limits[i], m.time_at_limit[i], m.max_error[i], m.rms_error[i]
            );
        }
        println!(
            "QP statuses: {:?}; QP failures (fallback used): {}",
            m.qp_status, m.qp_failures
        );
    }
}
