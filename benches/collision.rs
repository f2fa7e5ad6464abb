//! Collision check per configuration of the 6-DoF test arm (tests/data/collision/arm6.urdf:
//! seven mesh links, STL/OBJ/COLLADA 32-gon cylinders and a box, plus a box tool merged into
//! the last body) in an environment of a floor, 30 primitive obstacles and one mesh obstacle
//! (tests/data/collision/env_bench.yaml).
//!
//! Cases: `margin` (default options: broad phase, distances within 5 cm) over a sweep of 64
//! configurations along a smooth joint-space path (each iteration checks the next one);
//! `exact` (every pair's distance, no pruning) on the same path; `flex` the same arm with the
//! forearm flexible (2 + 2 modes, 8 slabs), bending as it moves.
//!
//! Machine of record: 2 shared cores (the numbers vary with load; see the final report).
//! Body poses are computed outside the timed loop by the test support's chain product (the
//! project's kinematics is developed in parallel).

#[path = "../tests/data/collision/support.rs"]
mod support;

use std::collections::HashMap;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexkane::collision::{CollisionEnv, CollisionOptions, CollisionWorld};
use flexkane::io::geometry_model;
use flexkane::model::Beam;
use nalgebra::{DVector, Isometry3};

fn path(model: &flexkane::Model, n: usize) -> Vec<(Vec<Isometry3<f64>>, DVector<f64>)> {
    (0..n)
        .map(|k| {
            let t = k as f64 / n as f64 * std::f64::consts::TAU;
            let mut q = DVector::zeros(model.dof());
            for (i, name) in [
                "shoulder_pan",
                "shoulder_lift",
                "elbow",
                "wrist_1",
                "wrist_2",
                "wrist_3",
            ]
            .iter()
            .enumerate()
            {
                let amp = [3.0, 1.2, 2.0, 1.5, 3.0, 3.0][i];
                q[model.coordinates.index(name).unwrap()] =
                    amp * (t * (1.0 + 0.3 * i as f64)).sin();
            }
            for (i, name) in model.coordinates.names.iter().enumerate() {
                if name.contains(".y") || name.contains(".z") {
                    q[i] = 0.02 * (3.0 * t + i as f64).sin();
                }
            }
            (support::body_poses(model, &q), q)
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let robot = urdf_rs::read_file(support::data_dir().join("arm6.urdf")).unwrap();
    let env = CollisionEnv::from_file(&support::data_dir().join("env_bench.yaml")).unwrap();
    let rigid = support::model_from_urdf(&robot, &HashMap::new());
    let mut forearm = Beam::along_x(0.35, 2.0e3, 2.0, 2, 2);
    forearm.origin = nalgebra::Vector3::new(0.0, 0.0, 0.05);
    forearm.rotation = Beam::frame_for_axis(&nalgebra::Vector3::z()).unwrap();
    let flex = support::model_from_urdf(&robot, &HashMap::from([("forearm_link", forearm)]));

    let mut group = c.benchmark_group("collision_check");
    for (label, model, exact) in [
        ("margin", &rigid, false),
        ("exact", &rigid, true),
        ("flex", &flex, false),
    ] {
        let opts = CollisionOptions {
            exact_distances: exact,
            ..Default::default()
        };
        let mut world = CollisionWorld::new(
            model,
            &geometry_model(&robot),
            &env,
            &support::resolver,
            opts,
        )
        .unwrap();
        let configs = path(model, 64);
        let mut k = 0;
        group.bench_function(BenchmarkId::new(label, world.n_shapes()), |b| {
            b.iter(|| {
                let (poses, q) = &configs[k % configs.len()];
                k += 1;
                std::hint::black_box(world.check(poses, q).colliding.len())
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
