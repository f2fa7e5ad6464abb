//! The paper's robot (robots/paper: two flexible links, three flexible joints) on a
//! point-to-point quintic move, tracked by rigid-model computed torque and by the
//! flexible-joint-aware feedforward controller (same motor-encoder sensing, same bandwidth, same
//! 1 kHz rate and QP allocation), side by side; a third run adds ZVD input shaping of the
//! reference for the lowest linearized mode. Prints tracking and residual-vibration metrics.
//!
//! Run: `cargo run --release --example track_paper [METHOD]` (integrator, default dopri5; e.g.
//! `radau5`). Also prints the integrator counters (steps, f evaluations, Jacobians) per run.
use std::path::Path;

use flexkane::control::*;
use flexkane::io::{load_robot, LoadOptions};
use flexkane::sim::{ControlRate, ControlSpec, RobotSystem, Simulator};
use flexkane::Model;
use flexkane_integrators::{IntegratorConfig, Method, Stats, Tolerance};
use nalgebra::DVector;

/// Start and goal link angles [rad], move start and duration [s], run length [s].
const THETA0: [f64; 3] = [0.0, -0.3, 0.4];
const THETA1: [f64; 3] = [0.8, 0.1, -0.2];
const T_START: f64 = 0.5;
const T_MOVE: f64 = 3.0;
const T_END: f64 = 8.0;
/// Closed-loop bandwidth [rad/s] and damping ratio of both controllers.
const OMEGA: f64 = 12.0;
const ZETA: f64 = 1.0;

fn run(model: &Model, which: &str, method: Method) -> (TrackingMetrics, f64, Stats) {
    let nj = model.n_joints();
    let th0 = DVector::from_row_slice(&THETA0);
    let th1 = DVector::from_row_slice(&THETA1);
    let quintic = Quintic::new(th0.clone(), th1, T_START, T_MOVE).unwrap();
    let reference: Box<dyn Reference> = if which.ends_with("+ ZVD") {
        let (q_eq, _) = static_equilibrium(model, &th0).unwrap();
        let (shaper, f) = Shaper::from_modes(model, &q_eq, ShaperKind::Zvd, 1, 0.0, 0.05).unwrap();
        println!(
            "  ZVD shaper for {:.3} Hz: impulses at {:?} s",
            f[0], shaper.times
        );
        Box::new(Shaped::new(quintic, shaper))
    } else {
        Box::new(quintic)
    };
    let controller: Box<dyn Controller> = match which {
        "rigid computed torque" | "rigid CT + ZVD" => {
            Box::new(ComputedTorque::new(model, Gains::bandwidth(nj, OMEGA, ZETA)).unwrap())
        }
        _ => Box::new(
            FlexibleFeedforward::new(model, pd_gains(model, &th0, OMEGA, ZETA).unwrap()).unwrap(),
        ),
    };
    let spec = ControlSpec::new(
        controller,
        reference,
        Sensing::Motor,
        ControlRate::Period(1e-3),
    )
    .with_allocation(AllocationConfig::one_per_joint(model));
    let (q0, _) = static_equilibrium(model, &th0).unwrap();
    let v0 = DVector::zeros(model.dof());
    let mut cfg = IntegratorConfig::new(method);
    cfg.common.rtol = 1e-7;
    cfg.common.atol = Tolerance::Scalar(1e-9);
    let mut sim = Simulator::with_control(RobotSystem::new(model), &cfg, &q0, &v0, spec).unwrap();
    sim.set_sample_interval(0.005).unwrap();
    let wall = std::time::Instant::now();
    let r = sim.advance_to(T_END);
    assert!(r.status.is_completed(), "{which}: {}", r.status);
    (
        sim.metrics().unwrap(),
        wall.elapsed().as_secs_f64(),
        *sim.stats(),
    )
}

fn main() {
    let method: Method = match std::env::args().nth(1) {
        Some(name) => *Method::ALL
            .iter()
            .find(|m| m.name() == name)
            .unwrap_or_else(|| panic!("unknown integrator {name} (see `flexkane integrators`)")),
        None => Method::Dopri5,
    };
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/paper");
    let opts = LoadOptions {
        flexibility: Some(dir.join("paper_flex.yaml")),
        ..Default::default()
    };
    let model = load_robot(&dir.join("paper.urdf"), &opts)
        .expect("robots/paper loads")
        .model;
    println!(
        "paper robot: {} coordinates; move {THETA0:?} -> {THETA1:?} rad, quintic {T_MOVE} s from t = {T_START} s, \
         settle window [{}, {T_END}] s; motor encoders, 1 kHz, ω = {OMEGA} rad/s",
        model.dof(),
        T_START + T_MOVE
    );
    let mut rows = Vec::new();
    for which in [
        "rigid computed torque",
        "rigid CT + ZVD",
        "flexible feedforward",
        "flexible + ZVD",
    ] {
        let (m, wall, stats) = run(&model, which, method);
        rows.push((which, m, wall, stats));
    }
    println!();
    println!("| controller | max abs e [rad] per joint | residual tip RMS [mm] link1, link2 | residual θ oscillation RMS [mrad] | residual θ error RMS [mrad] | max tip [mm] | QP | wall [s] |");
    println!("|---|---|---|---|---|---|---|---|");
    for (which, m, wall, _) in &rows {
        let f = |v: &[f64], s: f64| {
            v.iter()
                .map(|x| format!("{:.3}", x * s))
                .collect::<Vec<_>>()
                .join(", ")
        };
        println!(
            "| {which} | {} | {} | {} | {} | {} | {:?} | {wall:.2} |",
            f(&m.max_error, 1.0),
            f(&m.residual_tip_rms, 1e3),
            f(&m.residual_error_oscillation, 1e3),
            f(&m.residual_error_rms, 1e3),
            f(&m.max_tip_deflection, 1e3),
            m.qp_status
        );
    }
    println!("\nintegrator {method:?} (rtol 1e-7, atol 1e-9):");
    println!("| controller | steps (rejected) | f evals | Jacobians | LU | wall [s] |");
    println!("|---|---|---|---|---|---|");
    for (which, _, wall, s) in &rows {
        println!(
            "| {which} | {} ({}) | {} | {} | {} | {wall:.2} |",
            s.steps(),
            s.rejected_steps,
            s.f_evals,
            s.jacobian_evals,
            s.factorizations
        );
    }
    let sum = |m: &TrackingMetrics| m.residual_tip_rms.iter().sum::<f64>();
    println!(
        "\nresidual tip vibration (sum over links) [mm]: rigid CT {:.3}, rigid CT + ZVD {:.3}, flexible feedforward {:.3}, \
         flexible + ZVD {:.3} ({:.1}x less than rigid CT)",
        sum(&rows[0].1) * 1e3,
        sum(&rows[1].1) * 1e3,
        sum(&rows[2].1) * 1e3,
        sum(&rows[3].1) * 1e3,
        sum(&rows[0].1) / sum(&rows[3].1)
    );
}
