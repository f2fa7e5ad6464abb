//! Programmatic models shared by the dynamics tests (no file loading involved).
#![allow(dead_code)]

use flexkane::model::*;
use nalgebra::{DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

/// A uniform rod of mass `m` and length `l` along body x from the origin.
pub fn rod(m: f64, l: f64) -> RigidInertia {
    let t = m * l * l / 12.0;
    RigidInertia {
        mass: m,
        com: Vector3::new(l / 2.0, 0.0, 0.0),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(1e-3 * m, t, t)),
    }
}

pub fn at(x: f64, y: f64, z: f64) -> Isometry3<f64> {
    Isometry3::from_parts(Translation3::new(x, y, z), UnitQuaternion::identity())
}

pub fn at_rpy(x: f64, y: f64, z: f64, r: f64, p: f64, yaw: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(x, y, z),
        UnitQuaternion::from_euler_angles(r, p, yaw),
    )
}

pub fn flexible(mut j: Joint, k: f64, n: f64, ir: f64) -> Joint {
    j.drive = Drive {
        gear_ratio: n,
        rotor_inertia: ir,
        stiffness: Some(k),
        spring_damping: 0.0,
    };
    j
}

/// The paper's three-link robot (§4): yaw joint about z, then two pitch joints about y; links 1
/// and 2 flexible (7.11 m, EI 3.8e6), link 3 rigid (1.3589 m); k = 1.33e6 at every joint.
/// Link 1 is a vertical column (neutral axis along body z), links 2 and 3 point along x.
pub fn paper(modes: usize, stiffening: bool) -> Model {
    paper_scaled(modes, stiffening, 1.0)
}

/// [`paper`] with joint stiffness and EI multiplied by `scale`.
pub fn paper_scaled(modes: usize, stiffening: bool, scale: f64) -> Model {
    let (l1, l2, l3) = (7.11, 7.11, 1.3589);
    let (m1, m2, m3) = (314.88, 279.2, 455.62);
    let k = 1.33e6 * scale;
    let ei = 3.8e6 * scale;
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
    let mut beam1 = Beam::along_x(l1, ei, m1 / l1, modes, modes);
    beam1.rotation = Beam::frame_for_axis(&Vector3::z()).unwrap();
    beam1.geometric_stiffening = stiffening;
    let j1 = flexible(
        Joint::revolute("joint1", at(0.0, 0.0, 0.0), Vector3::z()),
        k,
        100.0,
        1e-3,
    );
    b.add_body(BodySpec::new("link1", 0, j1, col).with_beam(beam1));
    let mut beam2 = Beam::along_x(l2, ei, m2 / l2, modes, modes);
    beam2.geometric_stiffening = stiffening;
    let j2 = flexible(
        Joint::revolute("joint2", at(0.0, 0.0, l1), Vector3::y()),
        k,
        100.0,
        1e-3,
    );
    b.add_body(BodySpec::new("link2", 1, j2, rod(m2, l2)).with_beam(beam2));
    let j3 = flexible(
        Joint::revolute("joint3", at(l2, 0.0, 0.0), Vector3::y()),
        k,
        100.0,
        1e-3,
    );
    b.add_body(BodySpec::new("link3", 2, j3, rod(m3, l3)));
    b.build().unwrap()
}

/// A tree that exercises everything: a flexible trunk with two branches (one through a
/// prismatic joint), rotated joint origins, off-axis attachment, off-diagonal inertia,
/// flexible and rigid joints, y- and z-modes.
pub fn mixed_tree() -> Model {
    mixed_tree_with(false)
}

/// [`mixed_tree`] with geometric stiffening on or off.
pub fn mixed_tree_with(stiffening: bool) -> Model {
    let mut b = ModelBuilder::new("tree");
    b.root("base", RigidInertia::zero());
    let mut beam = Beam::along_x(1.2, 40.0, 1.5, 2, 1);
    beam.rotation = Beam::frame_for_axis(&Vector3::new(1.0, 0.2, 0.1)).unwrap();
    beam.geometric_stiffening = stiffening;
    // The trunk's inertial: its beam's line mass plus a lumped 0.4 kg housing off the axis.
    let axis = beam.rotation.matrix().column(0).into_owned();
    let t = 1.8 * 1.2 * 1.2 / 12.0;
    let line = RigidInertia {
        mass: 1.8,
        com: axis * 0.6,
        inertia_com: (Matrix3::identity() - axis * axis.transpose()) * t,
    };
    let housing = RigidInertia {
        mass: 0.4,
        com: Vector3::new(0.5, 0.1, -0.05),
        inertia_com: Matrix3::new(
            0.03, 0.001, -0.002, 0.001, 0.025, 0.003, -0.002, 0.003, 0.01,
        ),
    };
    let trunk_inertia = line.combined(&housing);
    let j1 = flexible(
        Joint::revolute(
            "j1",
            at_rpy(0.0, 0.0, 0.1, 0.2, -0.1, 0.3),
            Vector3::new(0.0, 0.3, 1.0),
        ),
        500.0,
        -50.0,
        2e-4,
    );
    b.add_body(BodySpec::new("trunk", 0, j1, trunk_inertia).with_beam(beam));
    let j2 = Joint::revolute("j2", at_rpy(1.2, 0.1, 0.0, 0.0, 0.4, 0.0), Vector3::y());
    let mut beam2 = Beam::along_x(0.8, 15.0, 0.9, 1, 2);
    beam2.geometric_stiffening = stiffening;
    b.add_body(BodySpec::new("arm_a", 1, j2, rod(0.8, 0.8)).with_beam(beam2));
    let mut j3 = Joint::prismatic(
        "j3",
        at_rpy(0.7, -0.05, 0.02, 0.1, 0.0, 0.2),
        Vector3::new(1.0, 0.0, 0.2),
    );
    j3.drive.rotor_inertia = 1e-3;
    j3.drive.gear_ratio = 10.0;
    b.add_body(BodySpec::new("slider", 1, j3, rod(0.5, 0.3)));
    let j4 = flexible(
        Joint::revolute("j4", at(0.3, 0.0, 0.0), Vector3::x()),
        80.0,
        20.0,
        1e-4,
    );
    b.add_body(BodySpec::new("wrist", 3, j4, rod(0.3, 0.2)));
    let j5 = Joint::revolute("j5", at_rpy(0.8, 0.0, 0.0, 0.0, 0.0, 0.5), Vector3::z());
    b.add_body(BodySpec::new("hand", 2, j5, rod(0.2, 0.1)));
    b.build().unwrap()
}

/// Deterministic pseudo-random numbers in [-1, 1].
pub struct Lcg(pub u64);
impl Lcg {
    pub fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
    pub fn vector(&mut self, n: usize, scale: f64) -> DVector<f64> {
        DVector::from_fn(n, |_, _| self.next() * scale)
    }
}

/// Random state with modal coordinates scaled down to realistic small deflections.
pub fn random_state(model: &Model, rng: &mut Lcg) -> (DVector<f64>, DVector<f64>) {
    let mut q = rng.vector(model.dof(), 1.0);
    let mut v = rng.vector(model.dof(), 1.0);
    for (i, k) in model.coordinates.kinds.iter().enumerate() {
        if matches!(k, CoordKind::Mode { .. }) {
            // A few per cent of a link's length: every slope well below the right angle where
            // the exact kinematics ends.
            q[i] *= 0.02;
            v[i] *= 0.2;
        }
    }
    (q, v)
}

/// Classic RK4 on (q, v) with the engine's forward dynamics (a test-only integrator).
pub fn rk4(
    model: &Model,
    q: &mut DVector<f64>,
    v: &mut DVector<f64>,
    tau: &DVector<f64>,
    h: f64,
    steps: usize,
) {
    let mut data = flexkane::kane::Data::new(model);
    let mut acc = |q: &DVector<f64>, v: &DVector<f64>| {
        flexkane::kane::forward_dynamics(model, &mut data, q, v, tau)
            .unwrap()
            .clone()
    };
    for _ in 0..steps {
        let a1 = acc(q, v);
        let (q2, v2) = (&*q + &*v * (h / 2.0), &*v + &a1 * (h / 2.0));
        let a2 = acc(&q2, &v2);
        let (q3, v3) = (&*q + &v2 * (h / 2.0), &*v + &a2 * (h / 2.0));
        let a3 = acc(&q3, &v3);
        let (q4, v4) = (&*q + &v3 * h, &*v + &a3 * h);
        let a4 = acc(&q4, &v4);
        *q += (&*v + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        *v += (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
    }
}

/// A bundled robot (`urdf` and `flex` relative to the repository root), meshes not required.
pub fn bundled(urdf: &str, flex: Option<&str>) -> Model {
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

/// N flexible links of 1 m on flexible joints (k 1.33e6, N 100, I_r 1e-3), joint axes
/// alternating y and z, 2 modes per direction: the chains of the ABA tests and the benches.
pub fn flexible_chain(n: usize) -> Model {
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
        let j = flexible(
            Joint::revolute(&format!("j{i}"), origin, axis),
            1.33e6,
            100.0,
            1e-3,
        );
        let beam = Beam::along_x(1.0, 500.0, 2.0, 2, 2);
        b.add_body(BodySpec::new(&format!("l{i}"), i, j, rod(2.0, 1.0)).with_beam(beam));
    }
    b.build().unwrap()
}

/// The paper robot from its own files (`robots/paper/paper.urdf`, `paper_flex.yaml`: linear
/// kinematics, clamped-free shapes, flexible joints) with `modes` per bending direction on both
/// flexible links instead of the file's 2: the many-modes convergence studies (issue 16's
/// 64-mode case).
pub fn paper_files_modes(modes: usize) -> Model {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(root.join("robots/paper/paper_flex.yaml")).unwrap();
    let edited = text.replace("modes: 2 ", &format!("modes: {modes} "));
    assert_eq!(
        edited.matches(&format!("modes: {modes} ")).count(),
        2,
        "both links edited"
    );
    let path = std::env::temp_dir().join(format!(
        "flexkane_paper_modes{modes}_{}_{:?}.yaml",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::write(&path, edited).unwrap();
    let opts = flexkane::io::LoadOptions {
        flexibility: Some(path.clone()),
        package_paths: vec![root.join("robots")],
        require_meshes: false,
    };
    let model = flexkane::io::load_robot(&root.join("robots/paper/paper.urdf"), &opts)
        .expect("paper robot")
        .model;
    let _ = std::fs::remove_file(&path);
    model
}

/// The state of the dynamics benches (`benches/dynamics.rs`, `examples/forward_calls.rs`):
/// small, distinct coordinates and speeds on every coordinate, and a unit input [N·m, N]. The
/// modal coordinates of a link shorter than 2 m are scaled down with its length (up to 5 cm on
/// a link of 2 m or more; on the UR5's 0.4 m links 1 cm, where 5 cm would bend them past the
/// exact kinematics' right-angle slope).
pub fn bench_state(model: &Model) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let n = model.dof();
    let mut q = DVector::from_fn(n, |i, _| 0.01 * ((i * 37 % 11) as f64 - 5.0));
    let v = DVector::from_fn(n, |i, _| 0.02 * ((i * 17 % 7) as f64 - 3.0));
    for b in &model.bodies {
        let scale = b
            .beam
            .as_ref()
            .map_or(1.0, |beam| (beam.length / 2.0).min(1.0));
        let (ms, mn) = b.mode_coords;
        for k in ms..ms + mn {
            q[k] *= scale;
        }
    }
    (q, v, DVector::from_element(n, 1.0))
}
