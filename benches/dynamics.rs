//! Forward-dynamics cost per call (criterion). Models: the bundled UR5-class arm (rigid; with
//! harmonic-drive joints; with flexible upper arm and forearm too), the paper's three-link robot
//! (from its files, and built in code: 2 modes per bending direction on links 1 and 2, flexible
//! joints), and chains of N flexible links on flexible joints (2 modes per direction),
//! N = 2 … 48. Figures are recorded in the README. Group `forward_dynamics_aba`: the composite
//! path against the articulated-body algorithm on the chains (N = 2 … 96) and the paper robot,
//! with the right-hand side alone (`rhs_only`: positions, bias pass, elastic forces) for scale,
//! and the paper robot from its files with 64 modes per direction (262 coordinates). Inverse
//! dynamics (`inverse_dynamics/*`) on the paper robot: what radau5's residual form evaluates
//! per stage.
#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexkane::kane::{self, Data};
use flexkane::model::*;
use nalgebra::DVector;
use std::hint::black_box;

/// `kane::inverse_dynamics` at (q, v) with accelerations `a`, as benchmark `id`.
fn bench_inverse(
    c: &mut Criterion,
    id: &str,
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) {
    c.bench_function(id, |b| {
        b.iter(|| {
            data.invalidate_positions();
            kane::inverse_dynamics(model, data, black_box(q), black_box(v), black_box(a)).unwrap();
        })
    });
}

fn bench(c: &mut Criterion) {
    for (name, urdf, flex) in [
        ("ur5_rigid", "robots/ur5_flex/ur5.urdf", None),
        (
            "ur5_flexible_joints",
            "robots/ur5_flex/ur5.urdf",
            Some("robots/ur5_flex/ur5_flex.yaml"),
        ),
        (
            "ur5_flexible_joints_links",
            "robots/ur5_flex/ur5.urdf",
            Some("robots/ur5_flex/ur5_flex_links.yaml"),
        ),
        (
            "paper_files",
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex.yaml"),
        ),
        (
            "paper_defaults",
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex_defaults.yaml"),
        ),
    ] {
        let model = common::bundled(urdf, flex);
        let mut data = Data::new(&model);
        let (q, v, tau) = common::bench_state(&model);
        c.bench_function(&format!("forward_dynamics/{name}"), |b| {
            b.iter(|| {
                data.invalidate_positions();
                kane::forward_dynamics(
                    &model,
                    &mut data,
                    black_box(&q),
                    black_box(&v),
                    black_box(&tau),
                )
                .unwrap();
            })
        });
        if name == "paper_defaults" {
            // What radau5's residual form evaluates per stage on this model (the accelerations
            // given, no M formed or factored): compare with forward_dynamics/paper_defaults.
            bench_inverse(
                c,
                "inverse_dynamics/paper_defaults",
                &model,
                &mut data,
                &q,
                &v,
                &tau,
            );
        }
    }
    let model = common::paper(2, false);
    let mut data = Data::new(&model);
    let (q, v, tau) = common::bench_state(&model);
    c.bench_function("forward_dynamics/paper", |b| {
        b.iter(|| {
            data.invalidate_positions();
            kane::forward_dynamics(
                &model,
                &mut data,
                black_box(&q),
                black_box(&v),
                black_box(&tau),
            )
            .unwrap();
        })
    });
    bench_inverse(c, "inverse_dynamics/paper", &model, &mut data, &q, &v, &tau);
    let mut group = c.benchmark_group("forward_dynamics/chain");
    for n in [2, 6, 12, 24, 48] {
        let model = common::flexible_chain(n);
        let mut data = Data::new(&model);
        let (q, v, tau) = common::bench_state(&model);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
                data.invalidate_positions();
                kane::forward_dynamics(
                    &model,
                    &mut data,
                    black_box(&q),
                    black_box(&v),
                    black_box(&tau),
                )
                .unwrap();
            })
        });
    }
    group.finish();
    // The same chains and the paper robot, composite mass matrix + Cholesky vs the flexible
    // articulated-body algorithm (`kane::forward_dynamics_aba`).
    let mut group = c.benchmark_group("forward_dynamics_aba");
    group.sample_size(20);
    let mut models: Vec<(String, Model)> = [2, 6, 12, 24, 48, 96]
        .into_iter()
        .map(|n| (format!("chain/{n}"), common::flexible_chain(n)))
        .collect();
    models.push(("paper".into(), common::paper(2, false)));
    models.push((
        "paper_files".into(),
        common::bundled(
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex.yaml"),
        ),
    ));
    models.push(("paper_files_64modes".into(), common::paper_files_modes(64)));
    for (name, model) in &models {
        let mut data = Data::new(model);
        let mut aba = kane::AbaData::new(model);
        let (q, v, tau) = common::bench_state(model);
        group.bench_function(BenchmarkId::new("composite", name), |b| {
            b.iter(|| {
                data.invalidate_positions();
                kane::forward_dynamics(
                    model,
                    &mut data,
                    black_box(&q),
                    black_box(&v),
                    black_box(&tau),
                )
                .unwrap();
            })
        });
        group.bench_function(BenchmarkId::new("aba", name), |b| {
            b.iter(|| {
                data.invalidate_positions();
                kane::forward_dynamics_aba(
                    model,
                    &mut data,
                    &mut aba,
                    black_box(&q),
                    black_box(&v),
                    black_box(&tau),
                )
                .unwrap();
            })
        });
        group.bench_function(BenchmarkId::new("rhs_only", name), |b| {
            b.iter(|| {
                data.invalidate_positions();
                kane::generalized_forces(
                    model,
                    &mut data,
                    black_box(&q),
                    black_box(&v),
                    black_box(&tau),
                )
                .unwrap();
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
