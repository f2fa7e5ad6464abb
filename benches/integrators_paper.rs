//! Integrators on the paper's robot (robots/paper, k = 1.33e6 N·m/rad, 14 coordinates): wall
//! time of 10 s of the fall (robots/paper/fall.yaml's start: links horizontal, yaw slewing at
//! 0.2 rad/s, no torque) at rtol = 1e-6, atol = 1e-8, per method. Before timing, each method's
//! steps, f evaluations, Jacobians, LU factorizations and relative energy drift are printed
//! (stderr) — the README's integrator table. Fixed-step methods use a step that completes the run
//! (implicit midpoint at 1 ms fails its Newton iteration at t = 3.13 s, where the arm swings under
//! the yaw axis) at an energy accuracy of order 1e-6. Rodas differences f for its Jacobian (the
//! robot's analytic tangents hold only the linear elastic parts, `tangents_are_exact` = false):
//! 2n = 28 f evaluations per step.
use criterion::{criterion_group, criterion_main, Criterion};
use flexkane::kane::{self, Data};
use flexkane::sim::{RobotSystem, Simulator};
use flexkane_integrators::{Flow, IntegratorConfig, Method, Tolerance};
use nalgebra::DVector;

fn setup() -> (flexkane::Model, DVector<f64>, DVector<f64>) {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let opts = flexkane::io::LoadOptions {
        flexibility: Some(root.join("robots/paper/paper_flex.yaml")),
        ..Default::default()
    };
    let model = flexkane::io::load_robot(&root.join("robots/paper/paper.urdf"), &opts)
        .expect("bundled robot")
        .model;
    let mut v0 = DVector::zeros(model.dof());
    for c in ["joint1", "joint1.motor"] {
        v0[model.coordinates.index(c).expect("coordinate")] = 0.2;
    }
    let q0 = DVector::zeros(model.dof());
    (model, q0, v0)
}

/// The methods and their fixed steps (None: adaptive).
pub const METHODS: &[(Method, Option<f64>)] = &[
    (Method::Radau5, None),
    (Method::Rodas, None),
    (Method::Dopri5, None),
    (Method::GeneralizedAlpha, None),
    (Method::HhtAlpha, None),
    (Method::Newmark, None),
    (Method::ImplicitMidpoint, Some(5e-4)),
    (Method::Rk4, Some(2e-4)),
];

fn config(method: Method, step: Option<f64>) -> IntegratorConfig {
    let mut cfg = IntegratorConfig::new(method);
    cfg.common.rtol = 1e-6;
    cfg.common.atol = Tolerance::Scalar(1e-8);
    cfg.common.initial_step = step;
    cfg
}

fn bench(c: &mut Criterion) {
    let (model, q0, v0) = setup();
    eprintln!("| method | step | t reached [s] | steps (rejected) | f evals | residuals | Jacobians | LU | energy drift |");
    eprintln!("|---|---|---|---|---|---|---|---|---|");
    for &(method, step) in METHODS {
        let cfg = config(method, step);
        let mut sim =
            Simulator::new(RobotSystem::new(&model), &cfg, &q0, &v0).expect("valid settings");
        sim.set_sample_interval(0.01).expect("a positive interval");
        let mut data = Data::new(&model);
        let (mut e0, mut e_dev) = (None, 0.0f64);
        let r = sim.advance_to_with(10.0, &mut |s| {
            let e = kane::energy(&model, &mut data, s.q, s.v)
                .expect("the model's state")
                .total;
            e_dev = e_dev.max((e - *e0.get_or_insert(e)).abs());
            Flow::Continue
        });
        let e0 = e0.unwrap_or(1.0);
        eprintln!(
            "| {} | {} | {} | {} ({}) | {} | {} | {} | {} | {:.1e} |",
            method.name(),
            step.map_or("adaptive".to_string(), |h| format!("{h:e} s")),
            r.t,
            r.stats.accepted_steps,
            r.stats.rejected_steps,
            r.stats.f_evals,
            r.stats.residual_evals,
            r.stats.jacobian_evals,
            r.stats.factorizations,
            e_dev / e0.abs()
        );
    }
    let mut group = c.benchmark_group("paper_fall_10s");
    group.sample_size(10);
    for &(method, step) in METHODS {
        let cfg = config(method, step);
        group.bench_function(method.name(), |b| {
            b.iter(|| {
                let mut sim = Simulator::new(RobotSystem::new(&model), &cfg, &q0, &v0)
                    .expect("valid settings");
                sim.set_sample_interval(0.01).expect("a positive interval");
                sim.advance_to_with(10.0, &mut |_| Flow::Continue)
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
