//! Loading real URDF features into the model. The invariants checked here: fixed joints merge
//! into their parent body with the inertia a hand computation gives (parallel-axis theorem and
//! rotation of the inertia tensor, `I' = R I Rᵀ`); trees keep every branch; joint kinds, axes,
//! limits, transmissions and mimic relations are read as URDF defines them; the inline and YAML
//! forms of the flexibility data give identical models and the YAML wins key by key; mesh URIs
//! resolve through package paths; every bundled robot loads with the coordinate layout of its
//! README; the DH tables reproduce the URDF forward kinematics.

use std::path::{Path, PathBuf};
use std::process::Command;

use approx::assert_relative_eq;
use flexkane::io::{
    dh::dh_parameters, load_robot, resolve_mesh_path, LoadOptions, LoadedRobot, Severity,
};
use flexkane::model::{BeamKinematics, JointKind, ModeShape, Model};
use nalgebra::{Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

fn repo() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn data(name: &str) -> PathBuf {
    repo().join("tests/data/urdf").join(name)
}

fn load(urdf: &Path, flex: Option<&Path>) -> LoadedRobot {
    let opts = LoadOptions {
        flexibility: flex.map(Path::to_path_buf),
        ..Default::default()
    };
    match load_robot(urdf, &opts) {
        Ok(r) => r,
        Err(e) => panic!("{} does not load:\n{e}", urdf.display()),
    }
}

#[test]
fn fixed_joint_merging_matches_hand_computed_inertia() {
    let r = load(&data("fixed_merge.urdf"), None);
    let m = &r.model;
    assert_eq!(m.bodies.len(), 3, "base, arm (+ tool), finger");
    let arm = &m.bodies[1];
    assert_eq!(arm.name, "arm");
    assert_eq!(arm.links.len(), 2);
    assert_eq!(arm.links[1].0, "tool");
    // Tool frame in the arm frame: xyz (0.3, 0, 0.1), roll 90°: R = [[1,0,0],[0,0,-1],[0,1,0]].
    let rx90 = Matrix3::new(1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 1.0, 0.0);
    assert_relative_eq!(
        arm.links[1].1.rotation.to_rotation_matrix().into_inner(),
        rx90,
        epsilon = 1e-15
    );
    assert_relative_eq!(
        arm.links[1].1.translation.vector,
        Vector3::new(0.3, 0.0, 0.1),
        epsilon = 1e-15
    );

    // By hand: tool COM = (0.3, 0, 0.1) + R (0.1, 0.05, 0) = (0.4, 0, 0.15).
    // Tool inertia about its COM in the arm frame: R I Rᵀ with I = [[.01,.002,0],[.002,.02,0],[0,0,.03]]
    // = [[.01, 0, .002], [0, .03, 0], [.002, 0, .02]].
    // About the arm origin:
    //   arm:  diag(.1,.2,.3) + 1·(|c|²1 − ccᵀ), c = (.5,0,0)  → diag(.1, .45, .55)
    //   tool: [[.01,0,.002],[0,.03,0],[.002,0,.02]] + .5·[[.0225,0,−.06],[0,.1825,0],[−.06,0,.16]]
    //       = [[.02125, 0, −.028], [0, .12125, 0], [−.028, 0, .1]]
    let expected_origin = Matrix3::new(0.12125, 0.0, -0.028, 0.0, 0.57125, 0.0, -0.028, 0.0, 0.65);
    assert_relative_eq!(arm.inertia.mass, 1.5, epsilon = 1e-15);
    // COM = (1·(.5,0,0) + .5·(.4,0,.15)) / 1.5 = (.7/1.5, 0, .075/1.5)
    assert_relative_eq!(
        arm.inertia.com,
        Vector3::new(0.7 / 1.5, 0.0, 0.05),
        epsilon = 1e-14
    );
    assert_relative_eq!(
        arm.inertia.inertia_origin(),
        expected_origin,
        epsilon = 1e-14
    );

    // The finger's joint: fixed origin composed with j2's origin (0, 0, 0.2): R·(0,0,.2) = (0,−.2,0).
    let j2 = m.bodies[2].joint.as_ref().unwrap();
    assert_eq!(j2.name, "j2");
    assert_eq!(m.bodies[2].parent, Some(1));
    assert_relative_eq!(
        j2.origin.translation.vector,
        Vector3::new(0.3, -0.2, 0.1),
        epsilon = 1e-15
    );
    assert_relative_eq!(
        j2.origin.rotation.to_rotation_matrix().into_inner(),
        rx90,
        epsilon = 1e-15
    );
    assert_relative_eq!(j2.axis.into_inner(), Vector3::x(), epsilon = 0.0);
    assert_eq!(m.coordinates.names, ["j1", "j2"]);
    assert_eq!(m.body_of_link("tool"), Some(1));
}

#[test]
fn a_tree_with_prismatic_continuous_mimic_and_transmission() {
    let r = load(&data("gripper.urdf"), None);
    let m = &r.model;
    let names: Vec<&str> = m.bodies.iter().map(|b| b.name.as_str()).collect();
    assert_eq!(names, ["base", "palm", "finger_left", "finger_right"]);
    assert_eq!(
        m.bodies[1].children,
        [2, 3],
        "the palm branches into two fingers"
    );
    assert_eq!(m.coordinates.names, ["wrist", "left", "right"]);

    let wrist = m.bodies[1].joint.as_ref().unwrap();
    assert_eq!(wrist.kind, JointKind::Continuous);
    assert_eq!((wrist.limits.lower, wrist.limits.upper), (None, None));
    // Non-unit axis (0 0 3) normalized.
    assert_relative_eq!(wrist.axis.into_inner(), Vector3::z(), epsilon = 0.0);
    assert_eq!((wrist.damping, wrist.friction), (0.01, 0.02));
    // <transmission> <mechanicalReduction>-50 gives the gear ratio (reversed), joint stays rigid.
    assert_eq!(wrist.drive.gear_ratio, -50.0);
    assert!(!wrist.drive.is_flexible());

    let left = m.bodies[2].joint.as_ref().unwrap();
    assert_eq!(left.kind, JointKind::Prismatic);
    assert_eq!(
        (left.limits.lower, left.limits.upper),
        (Some(0.0), Some(0.04))
    );
    assert_eq!(
        (left.limits.effort, left.limits.velocity),
        (Some(20.0), Some(0.1))
    );
    let right = m.bodies[3].joint.as_ref().unwrap();
    assert_relative_eq!(right.axis.into_inner(), -Vector3::y(), epsilon = 0.0);
    let mimic = right.mimic.as_ref().expect("mimic read");
    assert_eq!(
        (mimic.joint.as_str(), mimic.multiplier, mimic.offset),
        ("left", 1.0, 0.0)
    );

    // The mimic gives exactly one warning naming the joint; gazebo/sensor/material are ignored.
    let warnings: Vec<String> = r.warnings.iter().map(|w| w.to_string()).collect();
    assert_eq!(warnings.len(), 1, "{warnings:#?}");
    assert!(
        warnings[0]
            .contains("gripper.urdf:50:5: warning: joint \"right\" <mimic>: mimics joint \"left\""),
        "{}",
        warnings[0]
    );
    assert_eq!(r.warnings[0].severity, Severity::Warning);

    // The palm's full inertia tensor keeps its off-diagonal term.
    assert_relative_eq!(
        m.bodies[1].inertia.inertia_com[(0, 1)],
        1e-4,
        epsilon = 1e-18
    );
    // No DH for a tree, with a reason naming the branching link.
    let why = dh_parameters(m).unwrap_err();
    assert!(why.contains("\"palm\"") && why.contains("tree"), "{why}");
}

#[test]
fn yaml_gear_ratio_wins_over_the_transmission() {
    let dir = std::env::temp_dir().join(format!("flexkane-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let y = dir.join("gear.yaml");
    std::fs::write(
        &y,
        "joints:\n  wrist:\n    gear_ratio: 30\n    rotor_inertia: 2.0e-5\n",
    )
    .unwrap();
    let r = load(&data("gripper.urdf"), Some(&y));
    let wrist = r.model.bodies[1].joint.as_ref().unwrap();
    assert_eq!(wrist.drive.gear_ratio, 30.0);
    // Rotor data without stiffness: rigid joint with armature I_r·N².
    assert!(!wrist.drive.is_flexible());
    assert_relative_eq!(
        wrist.drive.reflected_inertia(),
        2.0e-5 * 900.0,
        epsilon = 1e-18
    );
    assert_eq!(r.model.dof(), 3);
}

/// First clamped-mass frequency of `two_link.urdf`'s upper link [rad/s] (L = 1 m, ρ = 2 kg/m,
/// EI = 100 N·m², tip mass 1 kg, tip rotary inertia `j_tip`).
fn two_link_first_frequency(j_tip: f64) -> f64 {
    let bl = flexkane::model::modal::clamped_mass_roots(1, 0.5, j_tip / 2.0)[0];
    // Below the clamped-free root, as a tip mass must make it.
    assert!(bl > 1.0 && bl < 1.875_104_068_711_961, "{bl}");
    bl * bl * (100.0f64 / 2.0).sqrt()
}

#[test]
fn inline_and_yaml_forms_give_identical_models() {
    let inline = load(&data("two_link.urdf"), None);
    let yaml = load(&data("two_link_plain.urdf"), Some(&data("two_link.yaml")));
    // Every field of the model, bit for bit (Debug prints f64 exactly).
    assert_eq!(format!("{:?}", inline.model), format!("{:?}", yaml.model));
    let m = &inline.model;
    assert_eq!(
        m.coordinates.names,
        [
            "shoulder.motor",
            "shoulder",
            "elbow",
            "upper.y1",
            "upper.y2",
            "upper.z1"
        ]
    );
    let d = m.bodies[1].joint.as_ref().unwrap().drive;
    assert_eq!(
        (d.stiffness, d.gear_ratio, d.rotor_inertia),
        (Some(1000.0), 100.0, 1e-4)
    );
    // Beam defaults: axis from the link origin to the elbow origin (1, 0, 0), L = 1 m,
    // mass_per_length = 2 kg / 1 m, exact kinematics, clamped-mass modes built for the
    // outboard link (1 kg) lumped at the tip.
    let beam = m.bodies[1].beam.as_ref().unwrap();
    assert_eq!((beam.length, beam.mass_per_length), (1.0, 2.0));
    assert_eq!((beam.modes_y, beam.modes_z), (2, 1));
    assert_eq!(beam.kinematics, BeamKinematics::Exact);
    assert_eq!(beam.mode_shape, ModeShape::ClampedMass);
    assert_relative_eq!(beam.rotation.matrix(), &Matrix3::identity(), epsilon = 0.0);
    let modes = m.bodies[1].modes.as_ref().unwrap();
    assert_eq!(modes.tip.mass, 1.0);
    // First clamped-mass frequency (β₁L)² √(EI/(ρL⁴)) [rad/s], β₁L the first root for
    // μ = M/(ρL) = 0.5 and the outboard link's rotary inertia about the tip.
    let w1 = two_link_first_frequency(modes.tip.inertia[0]);
    assert_relative_eq!(modes.frequencies[0], w1, max_relative = 1e-12);
}

#[test]
fn yaml_overrides_inline_key_by_key() {
    let r = load(
        &data("two_link.urdf"),
        Some(&data("two_link_override.yaml")),
    );
    let m = &r.model;
    let d = m.bodies[1].joint.as_ref().unwrap().drive;
    // stiffness from the YAML, gear ratio and rotor inertia still inline.
    assert_eq!(
        (d.stiffness, d.gear_ratio, d.rotor_inertia),
        (Some(2500.0), 100.0, 1e-4)
    );
    let beam = m.bodies[1].beam.as_ref().unwrap();
    assert_eq!((beam.modes_y, beam.modes_z), (2, 0));
    assert_eq!(beam.damping_ratio, 0.02);
    assert_eq!(beam.flexural_rigidity_y, 100.0);
    assert!(!beam.geometric_stiffening, "global YAML key");
    assert_eq!(m.gravity, Vector3::new(0.0, -9.81, 0.0));
    assert_eq!(r.gravity_override, Some(Vector3::new(0.0, -9.81, 0.0)));
    assert_eq!(
        m.coordinates.names.last().map(String::as_str),
        Some("upper.y2")
    );
}

fn write_tmp(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("flexkane-io-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn leaf_link_with_length_axis_and_bending_override() {
    // The forearm (1 kg, centre of mass 0.4 m along x) as a 0.8 m beam along x: a leaf link, so
    // length and axis are given; bending_y (not perpendicular to the axis) is orthogonalized.
    let y = write_tmp(
        "leaf.yaml",
        "geometric_stiffening: false\nlinks:\n  fore:\n    flexural_rigidity: {y: 10, z: 20}\n    modes: {y: 1, z: 2}\n    length: 0.8\n    axis: [2, 0, 0]\n    bending_y: [1, 1, 1]\n    mass_per_length: 0.5\n    geometric_stiffening: true\n",
    );
    let r = load(&data("two_link_plain.urdf"), Some(&y));
    let b = r.model.bodies[2].beam.as_ref().unwrap();
    let rot = b.rotation.matrix();
    let s = std::f64::consts::FRAC_1_SQRT_2;
    assert_relative_eq!(rot.column(0).into_owned(), Vector3::x(), epsilon = 1e-15);
    assert_relative_eq!(
        rot.column(1).into_owned(),
        Vector3::new(0.0, s, s),
        epsilon = 1e-15
    );
    assert_relative_eq!(
        rot.column(2).into_owned(),
        Vector3::new(0.0, -s, s),
        epsilon = 1e-15
    );
    assert_eq!(
        (
            b.length,
            b.mass_per_length,
            b.flexural_rigidity_y,
            b.flexural_rigidity_z
        ),
        (0.8, 0.5, 10.0, 20.0)
    );
    assert!(
        b.geometric_stiffening,
        "the per-link key beats the global one"
    );
    assert_eq!(
        r.model.coordinates.names[2..],
        ["fore.y1", "fore.z1", "fore.z2"]
    );

    // Without bending_y: the smallest rotation taking x onto the axis (here x itself) is the
    // identity; mass_per_length defaults to the link mass / length: 1 kg / 0.8 m.
    let y2 = write_tmp("leaf2.yaml", "links:\n  fore:\n    flexural_rigidity: 10\n    modes: 1\n    length: 0.8\n    axis: [1, 0, 0]\n");
    let r = load(&data("two_link_plain.urdf"), Some(&y2));
    let b = r.model.bodies[2].beam.as_ref().unwrap();
    assert_relative_eq!(b.rotation.matrix(), &Matrix3::identity(), epsilon = 0.0);
    assert_relative_eq!(b.mass_per_length, 1.25, epsilon = 1e-15);
    assert!(b.geometric_stiffening, "default on");
    // For an axis along y the beam frame is +90° about z: y_b = −x, z_b = z.
    let rot = flexkane::model::Beam::frame_for_axis(&Vector3::new(0.0, 3.0, 0.0)).unwrap();
    assert_relative_eq!(
        rot.matrix().column(1).into_owned(),
        -Vector3::x(),
        epsilon = 1e-15
    );
    assert_relative_eq!(
        rot.matrix().column(2).into_owned(),
        Vector3::z(),
        epsilon = 1e-15
    );
}

#[test]
fn errors_are_reported_all_at_once_with_positions() {
    let bad = write_tmp(
        "bad.urdf",
        &std::fs::read_to_string(data("two_link.urdf"))
            .unwrap()
            .replace("<axis xyz=\"0 0 2\"/>", "<axis xyz=\"0 0 0\"/>")
            .replace("modes_y=\"2\"", "modes_y=\"x\"")
            .replace("<mass value=\"1\"/>", "<mass value=\"-1\"/>"),
    );
    let e = load_robot(&bad, &LoadOptions::default()).unwrap_err();
    let errs: Vec<_> = e.errors().collect();
    assert_eq!(errs.len(), 3, "{e}");
    assert_eq!(
        (errs[0].line, errs[0].element.as_str()),
        (Some(10), "link \"upper\" <flexibility modes_y>")
    );
    assert_eq!(
        (errs[1].line, errs[1].element.as_str()),
        (Some(15), "link \"fore\" <inertial> <mass>")
    );
    assert_eq!(
        (errs[2].line, errs[2].element.as_str()),
        (Some(22), "joint \"shoulder\" <axis>")
    );
    assert!(errs[2].message.contains("zero"));
    assert!(
        e.to_string()
            .contains("bad.urdf:22:11: error: joint \"shoulder\" <axis>: the axis is zero"),
        "{e}"
    );
}

#[test]
fn massless_frames_and_point_masses_are_accepted() {
    let urdf = write_tmp(
        "frames.urdf",
        r#"<robot name="frames"><link name="world"/><link name="a"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
        <link name="b"><inertial><origin xyz="0 0 1"/><mass value="2"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
        <joint name="fa" type="fixed"><parent link="world"/><child link="a"/></joint>
        <joint name="jb" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/><limit effort="1" velocity="1"/></joint></robot>"#,
    );
    let r = load(&urdf, None);
    assert_eq!(r.model.bodies[0].links.len(), 2);
    assert_eq!(r.model.bodies[1].inertia.mass, 2.0);
    assert_eq!(r.model.coordinates.names, ["jb"]);
}

#[test]
fn package_meshes_resolve_through_package_paths() {
    let urdf = data("meshes.urdf");
    let dir = urdf.parent().unwrap();
    let pkg = data("pkgroot");
    let found = resolve_mesh_path(
        "package://my_robot/meshes/part.stl",
        dir,
        std::slice::from_ref(&pkg),
    )
    .unwrap();
    assert_eq!(found, pkg.join("my_robot/meshes/part.stl"));
    // The package folder itself as a path works too.
    let found = resolve_mesh_path(
        "package://my_robot/meshes/part.stl",
        dir,
        &[pkg.join("my_robot")],
    )
    .unwrap();
    assert!(found.ends_with("my_robot/meshes/part.stl"));
    let err = resolve_mesh_path("package://my_robot/meshes/part.stl", dir, &[]).unwrap_err();
    assert!(err.contains("--package-path"), "{err}");
    assert_eq!(
        resolve_mesh_path("local_meshes/local.stl", dir, &[]).unwrap(),
        dir.join("local_meshes/local.stl")
    );
    let abs = format!("file://{}", dir.join("local_meshes/local.stl").display());
    assert_eq!(
        resolve_mesh_path(&abs, dir, &[]).unwrap(),
        dir.join("local_meshes/local.stl")
    );
    assert!(resolve_mesh_path("file:///nonexistent/x.stl", dir, &[]).is_err());

    // Loading for dynamics warns about missing meshes; loading for collision fails.
    let r = load_robot(&urdf, &LoadOptions::default()).unwrap();
    assert_eq!(r.warnings.len(), 2, "{:?}", r.warnings);
    assert!(r
        .warnings
        .iter()
        .all(|w| w.element.ends_with("<mesh>") && w.line.is_some()));
    let strict = LoadOptions {
        require_meshes: true,
        ..Default::default()
    };
    assert_eq!(load_robot(&urdf, &strict).unwrap_err().errors().count(), 2);
    let with_path = LoadOptions {
        require_meshes: true,
        package_paths: vec![pkg.clone()],
        ..Default::default()
    };
    let r = load_robot(&urdf, &with_path).unwrap();
    assert!(r.warnings.is_empty());
    // The links' geometry is read once, with the model: both mesh elements, by their URIs.
    assert_eq!(r.geometry.links.len(), 2);
    let uris: Vec<&str> = r
        .geometry
        .objects
        .iter()
        .filter_map(|o| match &o.shape {
            flexkane::model::Shape::Mesh { uri, .. } => Some(uri.as_str()),
            _ => None,
        })
        .collect();
    assert!(
        uris.contains(&"package://my_robot/meshes/part.stl")
            && uris.contains(&"local_meshes/local.stl"),
        "{uris:?}"
    );

    // The CLI takes --package-path: without it a warning, with it none.
    let run = |extra: &[&str]| {
        let out = Command::new(env!("CARGO_BIN_EXE_flexkane"))
            .arg("check")
            .arg(&urdf)
            .args(extra)
            .env_remove("ROS_PACKAGE_PATH")
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    let (code, stderr) = run(&[]);
    assert_eq!(code, Some(0));
    assert!(
        stderr.contains("warning") && stderr.contains("package://my_robot"),
        "{stderr}"
    );
    let (code, stderr) = run(&["--package-path", pkg.to_str().unwrap()]);
    assert_eq!((code, stderr.as_str()), (Some(0), ""));
}

/// URDF forward kinematics of the body of the last moving joint, written out independently.
fn urdf_fk(m: &Model, q: &[f64]) -> Isometry3<f64> {
    let mut x = Isometry3::identity();
    let mut k = 0;
    let mut last = x;
    for b in &m.bodies[1..] {
        let j = b.joint.as_ref().unwrap();
        let motion = match j.kind {
            JointKind::Revolute | JointKind::Continuous => {
                let v = q[k];
                k += 1;
                Isometry3::from_parts(
                    Translation3::identity(),
                    UnitQuaternion::from_axis_angle(&j.axis, v),
                )
            }
            JointKind::Prismatic => {
                let v = q[k];
                k += 1;
                Isometry3::from_parts(
                    Translation3::from(j.axis.into_inner() * v),
                    UnitQuaternion::identity(),
                )
            }
            JointKind::Fixed => Isometry3::identity(),
        };
        x = x * j.origin * motion;
        if j.kind != JointKind::Fixed {
            last = x;
        }
    }
    last
}

fn check_dh(m: &Model) {
    let t = dh_parameters(m).unwrap();
    let n = t.standard.len();
    // A fixed pseudo-random sequence of joint values in [-1.5, 1.5].
    let mut s = 0.123_f64;
    for _ in 0..20 {
        let q: Vec<f64> = (0..n)
            .map(|_| {
                s = (s * 9301.0 + 0.49297).fract();
                3.0 * s - 1.5
            })
            .collect();
        let want = urdf_fk(m, &q);
        for got in [t.forward_standard(&q), t.forward_modified(&q)] {
            assert_relative_eq!(
                got.translation.vector,
                want.translation.vector,
                epsilon = 1e-12
            );
            assert_relative_eq!(
                got.rotation.to_rotation_matrix().into_inner(),
                want.rotation.to_rotation_matrix().into_inner(),
                epsilon = 1e-12
            );
        }
    }
    // DH frames: each row's twist and length are those of consecutive axes; alpha in (−π, π].
    for r in t.standard.iter().chain(&t.modified) {
        assert!(
            r.alpha.abs() <= std::f64::consts::PI + 1e-12
                && r.theta.abs() <= std::f64::consts::PI + 1e-12
        );
    }
}

#[test]
fn dh_tables_reproduce_the_urdf_kinematics() {
    check_dh(&load(&data("chain_offsets.urdf"), None).model);
    check_dh(&load(&data("two_link.urdf"), None).model);
    let ur5 = repo().join("robots/ur5_flex/ur5.urdf");
    if ur5.exists() {
        check_dh(&load(&ur5, None).model);
    }
}

#[test]
fn dh_of_a_planar_arm_is_the_textbook_one() {
    // Two parallel z axes 1 m apart: standard a1 = 1, all other parameters 0.
    let t = dh_parameters(&load(&data("two_link_plain.urdf"), None).model).unwrap();
    let row = |r: &flexkane::io::dh::DhRow| [r.a, r.alpha, r.d, r.theta];
    assert_eq!(row(&t.standard[0]), [1.0, 0.0, 0.0, 0.0]);
    assert_eq!(row(&t.standard[1]), [0.0, 0.0, 0.0, 0.0]);
    assert_eq!(row(&t.modified[1]), [1.0, 0.0, 0.0, 0.0]);
}

/// Every robot file in robots/ (except invalid/), with its flexibility overlay, and the
/// coordinate layout its README documents.
#[test]
fn every_bundled_robot_loads_with_its_coordinates() {
    let flex_joints = |names: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = names.iter().map(|n| format!("{n}.motor")).collect();
        v.extend(names.iter().map(|n| n.to_string()));
        v
    };
    let paper_joints = ["joint1", "joint2", "joint3"];
    let mut paper = flex_joints(&paper_joints);
    for l in ["link1", "link2"] {
        for m in ["y1", "y2", "z1", "z2"] {
            paper.push(format!("{l}.{m}"));
        }
    }
    let ur5_joints = [
        "shoulder_pan_joint",
        "shoulder_lift_joint",
        "elbow_joint",
        "wrist_1_joint",
        "wrist_2_joint",
        "wrist_3_joint",
    ];
    let ur5_rigid: Vec<String> = ur5_joints.iter().map(|s| s.to_string()).collect();
    let deluca: Vec<String> = [
        "joint1", "joint2", "link1.y1", "link1.y2", "link2.y1", "link2.y2",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    let paper_rigid: Vec<String> = paper_joints.iter().map(|s| s.to_string()).collect();
    let mut paper3 = flex_joints(&paper_joints);
    let mut pendulum: Vec<String> = vec!["joint1".into(), "joint2".into()];
    for l in ["link1", "link2"] {
        for m in ["y1", "y2", "y3", "z1", "z2", "z3"] {
            paper3.push(format!("{l}.{m}"));
            pendulum.push(format!("{l}.{m}"));
        }
    }
    let mut ur5_links = flex_joints(&ur5_joints);
    for l in ["upper_arm_link", "forearm_link"] {
        for m in ["y1", "y2", "z1", "z2"] {
            ur5_links.push(format!("{l}.{m}"));
        }
    }
    // (urdf, yaml, coordinates)
    let cases: Vec<(&str, Option<&str>, Vec<String>)> = vec![
        ("paper/paper_inline.urdf", None, paper.clone()),
        (
            "paper/paper.urdf",
            Some("paper/paper_flex.yaml"),
            paper.clone(),
        ),
        (
            "paper/paper.urdf",
            Some("paper/paper_flex_defaults.yaml"),
            paper3,
        ),
        (
            "soft_pendulum/soft_pendulum.urdf",
            Some("soft_pendulum/soft_pendulum_flex.yaml"),
            pendulum,
        ),
        ("paper/paper.urdf", None, paper_rigid.clone()),
        ("paper/paper_rigid.urdf", None, paper_rigid.clone()),
        (
            "paper/paper_rigid.urdf",
            Some("paper/paper_rigid_rotors.yaml"),
            paper_rigid.clone(),
        ),
        (
            "deluca/deluca.urdf",
            Some("deluca/deluca_flex.yaml"),
            deluca,
        ),
        ("ur5_flex/ur5.urdf", None, ur5_rigid.clone()),
        (
            "ur5_flex/ur5.urdf",
            Some("ur5_flex/ur5_flex.yaml"),
            flex_joints(&ur5_joints),
        ),
        (
            "ur5_flex/ur5.urdf",
            Some("ur5_flex/ur5_flex_links.yaml"),
            ur5_links,
        ),
    ];
    let not_covered: [&str; 0] = [];
    let robots = repo().join("robots");
    let mut files = Vec::new();
    for dir in std::fs::read_dir(&robots).unwrap().flatten() {
        if !dir.path().is_dir() || dir.file_name() == "invalid" {
            continue;
        }
        for f in std::fs::read_dir(dir.path()).unwrap().flatten() {
            let p = f.path();
            // Scenario files (top-level `robot:` key) are covered by the simulate tests.
            // Scenario, sweep and collision-environment files are covered by their own tests.
            let scenario = std::fs::read_to_string(&p).is_ok_and(|t| {
                t.lines().any(|l| {
                    ["robot:", "scenario:", "obstacles:", "allowed_pairs:"]
                        .iter()
                        .any(|k| l.starts_with(k))
                })
            });
            if matches!(
                p.extension().and_then(|e| e.to_str()),
                Some("urdf" | "yaml")
            ) && !scenario
            {
                files.push(
                    p.strip_prefix(&robots)
                        .unwrap()
                        .to_string_lossy()
                        .to_string(),
                );
            }
        }
    }
    for f in &files {
        let covered = cases
            .iter()
            .any(|(u, y, _)| u == f || y.as_deref() == Some(f.as_str()));
        assert!(
            covered || not_covered.contains(&f.as_str()),
            "robots/{f} is not covered by this test"
        );
    }
    for (urdf, yaml, coords) in &cases {
        let y = yaml.map(|y| robots.join(y));
        let r = load(&robots.join(urdf), y.as_deref());
        assert_eq!(&r.model.coordinates.names, coords, "{urdf} + {yaml:?}");
        assert_eq!(r.model.dof(), coords.len());
        assert!(r.warnings.iter().all(|w| w.severity == Severity::Warning));
    }
    // The two annotation forms of the paper robot give identical models.
    let a = load(&robots.join("paper/paper_inline.urdf"), None).model;
    let b = load(
        &robots.join("paper/paper.urdf"),
        Some(&robots.join("paper/paper_flex.yaml")),
    )
    .model;
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
    // dof = 2N + Σ n_i for the paper robot: 2·3 + 2·4.
    assert_eq!(a.dof(), 2 * 3 + 8);
}

#[test]
fn check_json_has_the_documented_keys() {
    let out = Command::new(env!("CARGO_BIN_EXE_flexkane"))
        .args(["check", "--json"])
        .arg(data("two_link.urdf"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(0));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(v["dof"], 6);
    assert_eq!(v["coordinates"][0], "shoulder.motor");
    assert_eq!(v["joints"][0]["stiffness"], 1000.0);
    assert_eq!(v["joints"][0]["gear_ratio"], 100.0);
    assert_eq!(v["links"].as_array().unwrap().len(), 3);
    let f = &v["flexible_links"][0];
    assert_eq!(f["name"], "upper");
    let hz = f["frequencies_hz"][0].as_f64().unwrap();
    assert_eq!(f["kinematics"], "exact");
    // The text report names the same kinematics.
    let text = Command::new(env!("CARGO_BIN_EXE_flexkane"))
        .arg("check")
        .arg(data("two_link.urdf"))
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&text.stdout);
    assert!(text.contains("kinematics exact"), "{text}");
    let j_tip = load(&data("two_link.urdf"), None).model.bodies[1]
        .modes
        .as_ref()
        .unwrap()
        .tip
        .inertia[0];
    assert_relative_eq!(
        hz,
        two_link_first_frequency(j_tip) / (2.0 * std::f64::consts::PI),
        max_relative = 1e-12
    );
    assert_eq!(v["dh"]["standard"][0]["a"], 1.0);
}

#[test]
fn mode_count_defaults() {
    // EI in y only: one mode in y, none in z; modes 0 makes the link rigid.
    let y = write_tmp(
        "ei_y.yaml",
        "links:\n  upper:\n    flexural_rigidity_y: 50\n",
    );
    let r = load(&data("two_link_plain.urdf"), Some(&y));
    let b = r.model.bodies[1].beam.as_ref().unwrap();
    assert_eq!((b.modes_y, b.modes_z, b.flexural_rigidity_y), (1, 0, 50.0));
    assert_eq!(r.model.coordinates.names[2..], ["upper.y1"]);
    let y = write_tmp("rigid.yaml", "links:\n  upper:\n    modes: 0\n");
    let r = load(&data("two_link.urdf"), Some(&y));
    assert!(r.model.bodies[1].beam.is_none());
    assert_eq!(r.model.dof(), 3, "shoulder.motor, shoulder, elbow");
}

#[test]
fn ur5_dh_matches_the_published_table() {
    // Universal Robots' published UR5 DH parameters (standard convention):
    // d1 = 0.089159, a2 = −0.425, a3 = −0.39225, d4 = 0.10915, d5 = 0.09465, d6 = 0.0823,
    // α = (π/2, 0, 0, π/2, −π/2, 0). The signs of a and α depend on the choice of the x axes
    // (flipping x_i turns θ_i by π), so magnitudes are compared, and the forward kinematics test
    // above checks the full table.
    let ur5 = repo().join("robots/ur5_flex/ur5.urdf");
    if !ur5.exists() {
        return;
    }
    let t = dh_parameters(&load(&ur5, None).model).unwrap();
    let pi2 = std::f64::consts::FRAC_PI_2;
    let want = [
        (0.0, pi2, 0.089159),
        (0.425, 0.0, 0.0),
        (0.39225, 0.0, 0.0),
        (0.0, pi2, 0.10915),
        (0.0, pi2, 0.09465),
        (0.0, 0.0, 0.0823),
    ];
    for (r, (a, alpha, d)) in t.standard.iter().zip(want) {
        assert_relative_eq!(r.a.abs(), a, epsilon = 1e-12);
        assert_relative_eq!(r.alpha.abs(), alpha, epsilon = 1e-12);
        assert_relative_eq!(r.d.abs(), d, epsilon = 1e-12);
    }
    // The UR5 URDF frames are the DH frames at the base and the tool.
    assert_relative_eq!(
        t.base_standard.translation.vector.norm(),
        0.0,
        epsilon = 1e-12
    );
    assert_relative_eq!(
        t.tool_standard.translation.vector.norm(),
        0.0,
        epsilon = 1e-12
    );
}

#[test]
fn quaternion_origins_of_urdf_1_1() {
    // quat_xyzw (0, 0, sin 45°, cos 45°) is a quarter turn about z, as rpy (0, 0, π/2); urdf-rs,
    // parsing the same file independently for the links' geometry, converts it to that rpy.
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let text = format!(
        r#"<robot name="q" version="1.1"><link name="a"/><link name="b"><inertial><mass value="1"/><inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial><visual><origin xyz="0 0 0" quat_xyzw="0 0 {s} {s}"/><geometry><sphere radius="0.1"/></geometry></visual></link>
<joint name="j" type="revolute"><origin xyz="1 0 0" quat_xyzw="0 0 {s} {s}"/><parent link="a"/><child link="b"/><axis xyz="1 0 0"/><limit effort="1" velocity="1"/></joint></robot>"#
    );
    let r = load(&write_tmp("quat.urdf", &text), None);
    let o = r.model.bodies[1].joint.as_ref().unwrap().origin;
    let want = UnitQuaternion::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    assert_relative_eq!(o.rotation.angle_to(&want), 0.0, epsilon = 1e-15);
    let visual = &r.geometry.objects[0];
    assert_eq!(visual.role, flexkane::model::GeometryRole::Visual);
    assert_relative_eq!(visual.origin.rotation.angle_to(&want), 0.0, epsilon = 1e-12);

    // Both given: an error naming the attribute.
    let both = write_tmp(
        "quat2.urdf",
        &text.replace("quat_xyzw", "rpy=\"0 0 0\" quat_xyzw"),
    );
    let e = load_robot(&both, &LoadOptions::default()).unwrap_err();
    assert!(
        e.to_string()
            .contains("<origin>: both rpy and quat_xyzw given"),
        "{e}"
    );
}

#[test]
fn long_chains_and_long_cycles_do_not_overflow() {
    // Iterative tree walks: a 3000-link chain loads, and a 3000-joint cycle is one diagnostic.
    let n = 3000;
    let mut s = String::from("<robot name=\"long\">\n<link name=\"l0\"/>\n");
    for i in 1..=n {
        s += &format!("<link name=\"l{i}\"><inertial><mass value=\"1\"/><inertia ixx=\"1\" ixy=\"0\" ixz=\"0\" iyy=\"1\" iyz=\"0\" izz=\"1\"/></inertial></link>\n");
        s += &format!("<joint name=\"j{i}\" type=\"revolute\"><origin xyz=\"0 0 0.1\"/><parent link=\"l{}\"/><child link=\"l{i}\"/><axis xyz=\"0 1 0\"/><limit effort=\"1\" velocity=\"1\"/></joint>\n", i - 1);
    }
    let r = load(&write_tmp("long.urdf", &(s.clone() + "</robot>")), None);
    assert_eq!(r.model.dof(), n);
    assert_eq!(dh_parameters(&r.model).unwrap().standard.len(), n);
    // Close the chain l1 … ln back onto l1 (l0 is then a lone root without children).
    let cyc = s.replace("<parent link=\"l0\"/>", &format!("<parent link=\"l{n}\"/>")) + "</robot>";
    let e = load_robot(&write_tmp("cycle.urdf", &cyc), &LoadOptions::default()).unwrap_err();
    let errs: Vec<_> = e.errors().collect();
    assert_eq!(errs.len(), 1, "{e}");
    assert!(errs[0].message.contains("form a cycle"));
}

/// The `kinematics` key: inline and in YAML, per link and global; a bad value is an error at its
/// place, `linear` selects the paper's kinematics, and `geometric_stiffening` given with
/// second-order kinematics is a warning (it has no effect there).
#[test]
fn kinematics_key_inline_yaml_and_errors() {
    let inline = write_tmp(
        "kin_inline.urdf",
        &std::fs::read_to_string(data("two_link.urdf"))
            .unwrap()
            .replace("modes_y=\"2\"", "modes_y=\"2\" kinematics=\"linear\""),
    );
    let m = load(&inline, None).model;
    assert_eq!(
        m.bodies[1].beam.as_ref().unwrap().kinematics,
        BeamKinematics::Linear
    );
    let bad = write_tmp(
        "kin_bad.yaml",
        "kinematics: linear\nlinks:\n  upper:\n    kinematics: quadratic\n",
    );
    let e = load_robot(
        &data("two_link.urdf"),
        &LoadOptions {
            flexibility: Some(bad),
            ..Default::default()
        },
    )
    .unwrap_err();
    let errs: Vec<_> = e.errors().collect();
    assert_eq!(errs.len(), 1, "{e}");
    assert_eq!(errs[0].line, Some(4), "{e}");
    assert!(
        errs[0].message.contains("unknown beam kinematics")
            && errs[0].message.contains("second-order, exact, linear"),
        "{e}"
    );
    let global = write_tmp("kin_global.yaml", "kinematics: linear\n");
    assert_eq!(
        load(&data("two_link.urdf"), Some(&global)).model.bodies[1]
            .beam
            .as_ref()
            .unwrap()
            .kinematics,
        BeamKinematics::Linear
    );
    let warn = write_tmp(
        "kin_warn.yaml",
        "links:\n  upper:\n    geometric_stiffening: false\n",
    );
    let r = load(&data("two_link.urdf"), Some(&warn));
    assert!(
        r.warnings
            .iter()
            .any(|w| w.to_string().contains("no effect with exact kinematics")),
        "{:?}",
        r.warnings
    );
}

/// The library conveniences a user meets first: `Model::from_urdf`, coordinate vectors by name,
/// a link's tip deflection by name.
#[test]
fn model_from_urdf_and_by_name_helpers() {
    let root = repo().join("robots/paper");
    let model = flexkane::model::Model::from_urdf(
        root.join("paper.urdf"),
        Some(root.join("paper_flex_defaults.yaml")),
    )
    .unwrap();
    let q = model
        .coordinate_vector(&[("joint2", 0.3), ("link2.z1", 0.05)])
        .unwrap();
    assert_eq!(q[model.coordinates.index("joint2").unwrap()], 0.3);
    assert_eq!(q.iter().filter(|x| **x != 0.0).count(), 2);
    let e = model.coordinate_vector(&[("elbow", 1.0)]).unwrap_err();
    assert!(
        e.to_string().contains("\"elbow\"") && e.to_string().contains("joint2.motor"),
        "{e}"
    );
    let tip = flexkane::kane::tip_deflection(&model, &q, "link2")
        .unwrap()
        .unwrap();
    // A clamped-mass mode is scaled to a tip value of 1: the tip z deflection is e_z1.
    assert!((tip.displacement_beam.z - 0.05).abs() < 1e-12, "{tip:?}");
    assert!(tip.displacement_beam.x < 0.0, "foreshortened: {tip:?}");
    assert!(flexkane::kane::tip_deflection(&model, &q, "link3")
        .unwrap()
        .is_none());
    // A q of the wrong length is an error, not a panic.
    let short = nalgebra::DVector::zeros(model.dof() - 1);
    assert!(matches!(
        flexkane::kane::tip_deflections(&model, &short),
        Err(flexkane::kane::DynamicsError::Dimension { .. })
    ));
    // A failed load carries the positioned diagnostics.
    let err = flexkane::model::Model::from_urdf(
        repo().join("robots/invalid/unclosed_tag.urdf"),
        None::<&std::path::Path>,
    )
    .unwrap_err();
    assert!(err.to_string().contains("unclosed_tag.urdf:8:3"), "{err}");
}
