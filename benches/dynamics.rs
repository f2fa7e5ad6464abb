//! Forward-dynamics cost per call (criterion). Models: the bundled UR5-class arm (rigid; with
//! harmonic-drive joints; with flexible upper arm and forearm too), the paper's three-link robot
//! (from its files, and built in code: 2 modes per bending direction on links 1 and 2, flexible
//! joints), and chains of N flexible links on flexible joints (2 modes per direction),
//! N = 2 … 48. Figures are recorded in the README. Group `forward_dynamics_aba`: the composite
//! path against the articulated-body algorithm on the chains (N = 2 … 96) and the paper robot,
//! with the right-hand side alone (`rhs_only`: positions, bias pass, elastic forces) for scale.
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexkane::kane::{self, Data};
use flexkane::model::*;
use nalgebra::{DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};
use std::hint::black_box;

fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

fn rod(m: f64, l: f64) -> RigidInertia {
    let t = m * l * l / 12.0;
    RigidInertia {
        mass: m,
        com: Vector3::new(l / 2.0, 0.0, 0.0),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(1e-4, t, t)),
    }
}

fn flexible(mut j: Joint) -> Joint {
    j.drive = Drive {
        gear_ratio: 100.0,
        rotor_inertia: 1e-3,
        stiffness: Some(1.33e6),
        spring_damping: 0.0,
    };
    j
}

/// The paper's robot (same geometry as tests/common::paper).
fn paper() -> Model {
    let (l1, l2, l3) = (7.11, 7.11, 1.3589);
    let (m1, m2, m3) = (314.88, 279.2, 455.62);
    let mut b = ModelBuilder::new("paper");
    b.root("base", RigidInertia::zero());
    let col = RigidInertia {
        mass: m1,
        com: Vector3::new(0.0, 0.0, l1 / 2.0),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(
            m1 * l1 * l1 / 12.0,
            m1 * l1 * l1 / 12.0,
            1e-3 * m1,
        )),
    };
    let mut beam1 = Beam::along_x(l1, 3.8e6, m1 / l1, 2, 2);
    beam1.rotation = Beam::frame_for_axis(&Vector3::z()).unwrap();
    beam1.geometric_stiffening = false;
    b.add_body(
        BodySpec::new(
            "link1",
            0,
            flexible(Joint::revolute("joint1", at(0.0, 0.0, 0.0), Vector3::z())),
            col,
        )
        .with_beam(beam1),
    );
    let mut beam2 = Beam::along_x(l2, 3.8e6, m2 / l2, 2, 2);
    beam2.geometric_stiffening = false;
    b.add_body(
        BodySpec::new(
            "link2",
            1,
            flexible(Joint::revolute("joint2", at(0.0, 0.0, l1), Vector3::y())),
            rod(m2, l2),
        )
        .with_beam(beam2),
    );
    b.add_body(BodySpec::new(
        "link3",
        2,
        flexible(Joint::revolute("joint3", at(l2, 0.0, 0.0), Vector3::y())),
        rod(m3, l3),
    ));
    b.build().unwrap()
}

/// N flexible links of 1 m, alternating joint axes y and z, flexible joints, 2 modes per direction.
fn chain(n: usize) -> Model {
    let mut b = ModelBuilder::new("chain");
    b.root("base", RigidInertia::zero());
    for i in 0..n {
        let origin = if i == 0 {
            at(0.0, 0.0, 0.0)
        } else {
            at(1.0, 0.0, 0.0)
        };
        let axis = if i % 2 == 0 {
            Vector3::y()
        } else {
            Vector3::z()
        };
        let j = flexible(Joint::revolute(&format!("j{i}"), origin, axis));
        let beam = Beam::along_x(1.0, 500.0, 2.0, 2, 2);
        b.add_body(BodySpec::new(&format!("l{i}"), i, j, rod(2.0, 1.0)).with_beam(beam));
    }
    b.build().unwrap()
}

fn state(model: &Model) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let n = model.dof();
    let q = DVector::from_fn(n, |i, _| 0.01 * ((i * 37 % 11) as f64 - 5.0));
    let v = DVector::from_fn(n, |i, _| 0.02 * ((i * 17 % 7) as f64 - 3.0));
    (q, v, DVector::from_element(n, 1.0))
}

fn load(urdf: &str, flex: Option<&str>) -> Model {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let opts = flexkane::io::LoadOptions {
        flexibility: flex.map(|f| root.join(f)),
        package_paths: vec![root.join("robots")],
        require_meshes: false,
    };
    flexkane::io::load_robot(&root.join(urdf), &opts)
        .expect("bundled robot")
        .model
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
        let model = load(urdf, flex);
        let mut data = Data::new(&model);
        let (q, v, tau) = state(&model);
        c.bench_function(&format!("forward_dynamics/{name}"), |b| {
            b.iter(|| {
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
    let model = paper();
    let mut data = Data::new(&model);
    let (q, v, tau) = state(&model);
    c.bench_function("forward_dynamics/paper", |b| {
        b.iter(|| {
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
    c.bench_function("inverse_dynamics/paper", |b| {
        b.iter(|| {
            kane::inverse_dynamics(
                &model,
                &mut data,
                black_box(&q),
                black_box(&v),
                black_box(&tau),
            )
            .unwrap();
        })
    });
    let mut group = c.benchmark_group("forward_dynamics/chain");
    for n in [2, 6, 12, 24, 48] {
        let model = chain(n);
        let mut data = Data::new(&model);
        let (q, v, tau) = state(&model);
        group.bench_with_input(BenchmarkId::from_parameter(n), &n, |b, _| {
            b.iter(|| {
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
        .map(|n| (format!("chain/{n}"), chain(n)))
        .collect();
    models.push(("paper".into(), paper()));
    models.push((
        "paper_files".into(),
        load(
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex.yaml"),
        ),
    ));
    for (name, model) in &models {
        let mut data = Data::new(model);
        let mut aba = kane::AbaData::new(model);
        let (q, v, tau) = state(model);
        group.bench_function(BenchmarkId::new("composite", name), |b| {
            b.iter(|| {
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
