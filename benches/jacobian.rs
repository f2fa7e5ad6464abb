//! Cost of what an implicit step asks of a robot, per call, on the paper's robot with the
//! defaults (`paper_flex_defaults.yaml`: exact kinematics, 3 clamped-mass modes per
//! direction, 18 coordinates, first-order state of 36) and on the flexible UR5
//! (`ur5_flex_links.yaml`, 20 coordinates):
//!
//! - `forward_dynamics`: `kane::forward_dynamics` alone at the same state;
//! - `f`: one evaluation of y' = f(t, y) = [v; M⁻¹(q)·f(q, v)] through the integrators'
//!   `SystemHandle` (what every Newton iteration and stage costs);
//! - `jacobian`: the Jacobian radau5 and the structural methods use,
//!   J = [[0, I], [−M⁻¹K, −M⁻¹C]] from the mass matrix and the robot's linear-elastic tangents
//!   (one mass matrix, one factorization, 2n right-hand sides);
//! - `jacobian_exact`: the exact Jacobian rodas uses for the robots (their tangents are partial),
//!   by forward differences of the residual (2n + 1 inverse-dynamics passes and one
//!   factorization of M; before 2026-12-17 by differences of f, 2n + 1 forward dynamics).
//!
//! At a state away from rest (every coordinate and speed non-zero), so that no term vanishes.
//! Group `jacobian_paths`: the Jacobian of the 64-mode paper robot and a 24-link chain by the
//! composite and the articulated-body paths.
#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use flexkane::sim::RobotSystem;
use flexkane_integrators::system::SystemHandle;
use nalgebra::{DMatrix, DVector};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    for (name, urdf, flex) in [
        (
            "paper_defaults",
            "robots/paper/paper.urdf",
            "robots/paper/paper_flex_defaults.yaml",
        ),
        (
            "ur5_flexible_joints_links",
            "robots/ur5_flex/ur5.urdf",
            "robots/ur5_flex/ur5_flex_links.yaml",
        ),
    ] {
        let model = common::bundled(urdf, Some(flex));
        let n = model.dof();
        // Small deflections and speeds: 1e-2 rad / m scaled per coordinate.
        let y = DVector::from_fn(2 * n, |i, _| 1e-2 * (0.3 + 0.7 * ((i as f64) * 1.3).sin()));
        let mut system = RobotSystem::new(&model);
        let mut handle = SystemHandle::second_order(&mut system);
        let mut f0 = DVector::zeros(2 * n);
        handle.rhs(0.0, &y, &mut f0).expect("f at the bench state");
        let mut dy = DVector::zeros(2 * n);
        let mut jac = DMatrix::zeros(2 * n, 2 * n);
        let mut group = c.benchmark_group(format!("jacobian/{name}"));
        // The same state through `kane::forward_dynamics` alone (no system around it).
        let (q, v) = (y.rows(0, n).into_owned(), y.rows(n, n).into_owned());
        let tau = DVector::zeros(n);
        let mut data = flexkane::kane::Data::new(&model);
        group.bench_function("forward_dynamics", |b| {
            b.iter(|| {
                data.invalidate_positions();
                flexkane::kane::forward_dynamics(&model, &mut data, black_box(&q), &v, &tau)
                    .unwrap();
            })
        });
        group.bench_function("f", |b| {
            // Two states a hair apart, in turn: the robot's `Data` would otherwise keep the
            // position pass of the last call at the same state and skip it.
            let mut y2 = y.clone();
            y2[0] += 1e-9;
            let ys = [y.clone(), y2];
            let mut k = 0;
            b.iter(|| {
                k ^= 1;
                handle.rhs(0.0, black_box(&ys[k]), &mut dy).unwrap()
            })
        });
        group.bench_function("jacobian", |b| {
            b.iter(|| {
                handle
                    .jacobian(0.0, black_box(&y), Some(&f0), &mut jac)
                    .unwrap()
            })
        });
        group.bench_function("jacobian_exact", |b| {
            b.iter(|| {
                handle
                    .jacobian_exact(0.0, black_box(&y), Some(&f0), &mut jac)
                    .unwrap()
            })
        });
        group.finish();
    }
}

/// The Jacobian of a large model by either forward path: on the articulated-body path M⁻¹K and
/// M⁻¹C come from the recursion (`kane::aba_mass_factor` once, `kane::aba_mass_solve` per
/// column), on the composite path from the formed M and its Cholesky factor.
fn bench_paths(c: &mut Criterion) {
    use flexkane::kane::ForwardPath;
    let mut group = c.benchmark_group("jacobian_paths");
    group.sample_size(10);
    for (name, model) in [
        ("paper_files_64modes", common::paper_files_modes(64)),
        ("chain_24", common::flexible_chain(24)),
    ] {
        let n = model.dof();
        let y = DVector::from_fn(2 * n, |i, _| 1e-2 * (0.3 + 0.7 * ((i as f64) * 1.3).sin()));
        for path in [ForwardPath::Composite, ForwardPath::ArticulatedBody] {
            let mut system = RobotSystem::new(&model).with_forward_path(path);
            let mut handle = SystemHandle::second_order(&mut system);
            let mut f0 = DVector::zeros(2 * n);
            handle.rhs(0.0, &y, &mut f0).expect("f at the bench state");
            let mut jac = DMatrix::zeros(2 * n, 2 * n);
            group.bench_function(format!("{name}/{path:?}"), |b| {
                b.iter(|| {
                    handle
                        .jacobian(0.0, black_box(&y), Some(&f0), &mut jac)
                        .unwrap()
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench, bench_paths);
criterion_main!(benches);
