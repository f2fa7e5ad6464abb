//! Collision checking (flexkane::collision) against hand-computed geometry.
//!
//! What is checked: (1) signed distances between primitives (sphere, box, cylinder, capsule,
//! half-space) that overlap by, or are apart by, a stated amount in several generic poses, to
//! 1e-9 m, with witness points in the world frame; (2) on the bundled 6-DoF test arm
//! (tests/data/collision/arm6.urdf, meshes in STL, OBJ and COLLADA), that the home pose is clear
//! and a folded pose reports exactly the pairs whose overlap follows from the link dimensions,
//! with their depths; adjacency filtering and allowed pairs from an SRDF and a YAML file;
//! (3) a flexible link bent by its modal coordinate into an obstacle is reported, with the
//! depth an independent computation of the displaced segment gives, while the same link
//! undeformed, and its rigid counterpart, are clear; (4) a missing or unreadable mesh is an
//! error naming the file and the link, and `no_meshes` falls back to bounding boxes with
//! warnings; (5) environment YAML errors; (6) that the broad phase loses no pair within the
//! margin (pruned and unpruned checks agree on 600 pseudo-random configurations) and that the
//! clearance tracker keeps each pair's minimum and the first contact time.
//!
//! Body world poses come from tests/data/collision/support.rs (straight products of joint
//! origins and joint rotations), because the project's kinematics is developed in parallel.

#[path = "data/collision/support.rs"]
mod support;

use std::collections::HashMap;
use std::path::Path;

use flexkane::collision::*;
use flexkane::io::geometry_model;
use flexkane::model::{Beam, Model};
use nalgebra::{DVector, Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use support::*;

const TOL: f64 = 1e-9;
/// STL and OBJ store vertices as f32 (about 6e-8 relative, 1.5e-9 m at 0.1 m): distances to
/// mesh shapes are compared to what the files can represent.
const MESH_TOL: f64 = 2e-8;

/// A robot with a geometry-less root and two sibling links `a`, `b` (not adjacent), each on
/// its own joint: their poses are set directly through the body poses.
fn two_links(geom_a: &str, geom_b: &str) -> (Model, urdf_rs::Robot) {
    let urdf = format!(
        r#"<robot name="pair"><link name="base"/>
        <link name="a"><collision>{geom_a}</collision></link>
        <link name="b"><collision>{geom_b}</collision></link>
        <joint name="ja" type="continuous"><parent link="base"/><child link="a"/><axis xyz="0 0 1"/></joint>
        <joint name="jb" type="continuous"><parent link="base"/><child link="b"/><axis xyz="0 0 1"/></joint>
        </robot>"#
    );
    let robot = urdf_rs::read_from_string(&urdf).unwrap();
    (model_from_urdf(&robot, &HashMap::new()), robot)
}

fn world(model: &Model, robot: &urdf_rs::Robot, env: &CollisionEnv, exact: bool) -> CollisionWorld {
    let options = CollisionOptions {
        exact_distances: exact,
        ..Default::default()
    };
    CollisionWorld::new(model, &geometry_model(robot), env, &resolver, options).unwrap()
}

fn generic_pose() -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(0.2, -0.4, 0.9),
        UnitQuaternion::from_euler_angles(0.3, -0.7, 1.1),
    )
}

/// Signed distance a–b and the witness points with body poses `pa`, `pb`.
fn distance_ab(geom_a: &str, geom_b: &str, pa: Isometry3<f64>, pb: Isometry3<f64>) -> PairDistance {
    let (model, robot) = two_links(geom_a, geom_b);
    let mut w = world(&model, &robot, &CollisionEnv::default(), true);
    let q = DVector::zeros(model.dof());
    let r = w.check(&[Isometry3::identity(), pa, pb], &q);
    assert_eq!(r.pairs.len(), 1);
    r.pairs[0].clone()
}

fn close(a: f64, b: f64, tol: f64, what: &str) {
    assert!(
        (a - b).abs() <= tol,
        "{what}: got {a}, expected {b} (diff {:e})",
        a - b
    );
}

fn close_v(a: &Vector3<f64>, b: &Vector3<f64>, tol: f64, what: &str) {
    assert!((a - b).norm() <= tol, "{what}: got {a:?}, expected {b:?}");
}

#[test]
fn sphere_sphere_apart_and_overlapping() {
    let pa = generic_pose();
    for (offset, expected) in [(0.5, 0.2), (0.27, -0.03), (1.3, 1.0)] {
        // b's centre `offset` along a's (rotated) x axis; radii 0.1 and 0.2.
        let pb = pa
            * Isometry3::from_parts(
                Translation3::new(offset, 0.0, 0.0),
                UnitQuaternion::from_euler_angles(1.0, 2.0, 3.0),
            );
        let d = distance_ab(
            r#"<geometry><sphere radius="0.1"/></geometry>"#,
            r#"<geometry><sphere radius="0.2"/></geometry>"#,
            pa,
            pb,
        );
        close(d.distance.unwrap(), expected, TOL, "sphere–sphere distance");
        let x = pa.rotation * Vector3::x();
        close_v(
            &d.point_a.unwrap(),
            &(pa.translation.vector + x * 0.1),
            TOL,
            "witness on a",
        );
        close_v(
            &d.point_b.unwrap(),
            &(pa.translation.vector + x * (offset - 0.2)),
            TOL,
            "witness on b",
        );
    }
}

#[test]
fn collision_origin_is_applied() {
    // a's sphere sits at (0.1, 0.2, 0.3) in a's frame; b's at its origin, 0.7 further along a's y.
    let pa = generic_pose();
    let pb = pa * Isometry3::translation(0.1, 0.9, 0.3);
    let d = distance_ab(
        r#"<origin xyz="0.1 0.2 0.3" rpy="0.5 0.1 -0.2"/><geometry><sphere radius="0.1"/></geometry>"#,
        r#"<geometry><sphere radius="0.15"/></geometry>"#,
        pa,
        pb,
    );
    close(
        d.distance.unwrap(),
        0.7 - 0.25,
        TOL,
        "distance with collision origin",
    );
}

#[test]
fn box_sphere_face_edge_and_overlap() {
    // Box half extents (0.1, 0.2, 0.3) in a generic pose; sphere r = 0.05 placed in box
    // coordinates: in front of the +x face 0.07 from it; beyond the (+x, +y) edge by (0.06, 0.08)
    // (0.1 from the edge); 0.02 in front of the face (0.03 deep).
    let pa = generic_pose();
    for (c, expected) in [
        (Vector3::new(0.17, 0.05, -0.1), 0.02),
        (Vector3::new(0.16, 0.28, 0.0), 0.05),
        (Vector3::new(0.12, 0.0, 0.0), -0.03),
    ] {
        let d = distance_ab(
            r#"<geometry><box size="0.2 0.4 0.6"/></geometry>"#,
            r#"<geometry><sphere radius="0.05"/></geometry>"#,
            pa,
            pa * Isometry3::translation(c.x, c.y, c.z),
        );
        close(d.distance.unwrap(), expected, TOL, "box–sphere distance");
    }
}

#[test]
fn box_box_face_to_face() {
    // A: half (0.1, 0.2, 0.3); B: cube of half side 0.05 turned 0.3 rad about x (its x faces stay
    // normal to x), centred 0.1 + gap + 0.05 along A's x: face-to-face distance = gap.
    let pa = generic_pose();
    for gap in [0.04, -0.02, 0.3] {
        let pb = pa
            * Isometry3::from_parts(
                Translation3::new(0.15 + gap, 0.03, 0.02),
                UnitQuaternion::from_euler_angles(0.3, 0.0, 0.0),
            );
        let d = distance_ab(
            r#"<geometry><box size="0.2 0.4 0.6"/></geometry>"#,
            r#"<geometry><box size="0.1 0.1 0.1"/></geometry>"#,
            pa,
            pb,
        );
        close(d.distance.unwrap(), gap, TOL, "box–box distance");
    }
}

#[test]
fn cylinder_sphere_side_end_and_overlap() {
    // Cylinder r = 0.1, length 0.4 along its z; sphere r = 0.05 at radius 0.25 (0.10 apart), above
    // the end face by 0.08 (0.03 apart), at radius 0.13 (0.02 deep). The cylinder element is
    // turned by its collision origin, so its axis is a's y axis.
    let pa = generic_pose();
    let turn = Isometry3::from_parts(
        Translation3::new(0.0, 0.0, 0.0),
        UnitQuaternion::from_euler_angles(-std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    );
    for (c, expected) in [
        (
            Vector3::new(0.25 * 0.7f64.cos(), 0.25 * 0.7f64.sin(), 0.05),
            0.10,
        ),
        (Vector3::new(0.03, -0.02, 0.28), 0.03),
        (
            Vector3::new(0.13 * 2.0f64.cos(), 0.13 * 2.0f64.sin(), -0.1),
            -0.02,
        ),
    ] {
        let centre = turn * Point3::from(c);
        let d = distance_ab(
            r#"<origin rpy="-1.5707963267948966 0 0"/><geometry><cylinder radius="0.1" length="0.4"/></geometry>"#,
            r#"<geometry><sphere radius="0.05"/></geometry>"#,
            pa,
            pa * Isometry3::translation(centre.x, centre.y, centre.z),
        );
        close(
            d.distance.unwrap(),
            expected,
            TOL,
            "cylinder–sphere distance",
        );
    }
}

#[test]
fn capsule_capsule_parallel_and_crossed() {
    // Capsules r = 0.05, segment length 0.3 along z. Parallel, axes 0.2 apart: 0.1. Crossed at
    // right angles, axes 0.15 apart: 0.05. Parallel 0.08 apart: 0.02 deep.
    let pa = generic_pose();
    let cap = r#"<geometry><capsule radius="0.05" length="0.3"/></geometry>"#;
    let crossed = Isometry3::from_parts(
        Translation3::new(0.15, 0.0, 0.0),
        UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0),
    );
    for (pb, expected) in [
        (Isometry3::translation(0.2, 0.0, 0.1), 0.1),
        (crossed, 0.05),
        (Isometry3::translation(0.0, 0.08, -0.05), -0.02),
    ] {
        let d = distance_ab(cap, cap, pa, pa * pb);
        close(
            d.distance.unwrap(),
            expected,
            TOL,
            "capsule–capsule distance",
        );
    }
}

fn floor_env(extra: &str) -> CollisionEnv {
    let yaml = format!(
        "obstacles:\n  - name: floor\n    shape: {{half_space: {{normal: [0, 0, 2]}}}}\n{extra}"
    );
    CollisionEnv::from_yaml_str(&yaml, Path::new("inline.yaml")).unwrap()
}

#[test]
fn box_above_and_into_a_floor() {
    // Box half (0.1, 0.2, 0.3). Yawed only, centre at z: distance z − 0.3. Rolled by α about x:
    // lowest point at z − (0.2 sin α + 0.3 cos α).
    let (model, robot) = two_links(
        r#"<geometry><box size="0.2 0.4 0.6"/></geometry>"#,
        r#"<geometry><sphere radius="0.01"/></geometry>"#,
    );
    let mut w = world(&model, &robot, &floor_env(""), true);
    let far = Isometry3::translation(5.0, 5.0, 5.0);
    let q = DVector::zeros(model.dof());
    let a = 0.5f64;
    for (pose, expected) in [
        (
            Isometry3::from_parts(
                Translation3::new(0.3, 0.1, 0.4),
                UnitQuaternion::from_euler_angles(0.0, 0.0, 0.4),
            ),
            0.1,
        ),
        (
            Isometry3::from_parts(
                Translation3::new(0.3, 0.1, 0.4),
                UnitQuaternion::from_euler_angles(a, 0.0, 0.4),
            ),
            0.4 - (0.2 * a.sin() + 0.3 * a.cos()),
        ),
        (Isometry3::translation(-1.0, 2.0, 0.28), -0.02),
    ] {
        let r = w.check(&[Isometry3::identity(), pose, far], &q);
        let p = r.pair("a", "floor").unwrap();
        assert_eq!(p.kind, PairKind::Environment);
        close(p.distance.unwrap(), expected, TOL, "box–floor distance");
        if expected < 0.0 {
            assert_eq!(r.colliding.len(), 1);
            assert_eq!(
                (&*r.colliding[0].link_a, &*r.colliding[0].link_b),
                ("a", "floor")
            );
            close(r.colliding[0].depth, 0.02, TOL, "depth");
            // The deepest point of the box is on its bottom face, 0.02 below the floor.
            close(r.colliding[0].point_a.z, -0.02, TOL, "witness depth");
            close_v(
                &r.colliding[0].normal,
                &Vector3::new(0.0, 0.0, -1.0),
                1e-12,
                "normal",
            );
        }
    }
}

#[test]
fn obstacle_pose_and_margin() {
    // A sphere obstacle r = 0.2 at (1, 2, 0.5) rotated; link a's sphere r = 0.1 at a stated
    // offset. Within the margin the distance is reported; beyond it (not exact), `None`.
    let env = floor_env(
        "  - name: ball\n    shape: {sphere: 0.2}\n    pose: {xyz: [1, 2, 0.5], rpy: [0.3, 0.2, 0.1]}\n",
    );
    let (model, robot) = two_links(
        r#"<geometry><sphere radius="0.1"/></geometry>"#,
        r#"<geometry><sphere radius="0.01"/></geometry>"#,
    );
    let q = DVector::zeros(model.dof());
    let far = Isometry3::translation(-5.0, 5.0, 5.0);
    let mut w = world(&model, &robot, &env, false);
    let dir = Vector3::new(1.0, -2.0, 2.0) / 3.0;
    for (gap, reported) in [(0.03, true), (0.049, true), (0.051, false), (0.5, false)] {
        let c = Vector3::new(1.0, 2.0, 0.5) + dir * (0.3 + gap);
        let r = w.check(
            &[
                Isometry3::identity(),
                Isometry3::translation(c.x, c.y, c.z),
                far,
            ],
            &q,
        );
        let p = r.pair("a", "ball").unwrap();
        if reported {
            close(p.distance.unwrap(), gap, TOL, "sphere–obstacle distance");
        } else {
            assert_eq!(p.distance, None, "gap {gap} beyond the 0.05 m margin");
        }
    }
}

// ---------------------------------------------------------------------------------------------
// The test arm.

fn arm() -> (Model, urdf_rs::Robot) {
    let robot = urdf_rs::read_file(data_dir().join("arm6.urdf")).unwrap();
    (model_from_urdf(&robot, &HashMap::new()), robot)
}

/// Elbow folded by π: the forearm lies back along the upper arm and the wrist comes down onto
/// the shoulder and base. World z ranges (all on the z axis): base [0, 0.10] r 0.08, shoulder
/// [0.10, 0.20] r 0.06, upper arm [0.26, 0.64] r 0.05, wrist 1 box [0.17, 0.25] half 0.03,
/// wrist 2 [0.09, 0.17] r 0.03, wrist 3 [0.05, 0.09] r 0.03, tool0 box [−0.01, 0.05] half 0.01.
/// Depths: the smallest push apart, vertical in every case (sideways needs ≥ 0.089 m).
fn folded_expected() -> Vec<(&'static str, &'static str, f64)> {
    vec![
        ("shoulder_link", "wrist_2_link", 0.07),
        ("base_link", "wrist_3_link", 0.05),
        ("base_link", "tool0", 0.05),
        ("shoulder_link", "wrist_1_link", 0.03),
        ("base_link", "wrist_2_link", 0.01),
    ]
}

fn contact_set(r: &CollisionReport) -> Vec<(String, String, f64)> {
    let mut v: Vec<_> = r
        .colliding
        .iter()
        .map(|c| (c.link_a.to_string(), c.link_b.to_string(), c.depth))
        .collect();
    v.sort_by(|a, b| b.2.total_cmp(&a.2));
    v
}

#[test]
fn arm_home_is_clear_and_folded_reports_the_right_pairs() {
    let (model, robot) = arm();
    let mut w = world(&model, &robot, &CollisionEnv::default(), true);
    // Adjacent (parent–child) and same-body pairs are not checked.
    let pairs: Vec<(String, String)> = w
        .checked_pairs()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    for (a, b) in [
        ("base_link", "shoulder_link"),
        ("shoulder_link", "upper_arm_link"),
        ("forearm_link", "wrist_1_link"),
        ("wrist_3_link", "tool0"),
        ("wrist_2_link", "tool0"),
    ] {
        assert!(
            !pairs
                .iter()
                .any(|p| (p.0 == a && p.1 == b) || (p.0 == b && p.1 == a)),
            "{a}/{b} should be excluded"
        );
    }
    // 8 links: 28 pairs, minus 6 parent–child link pairs, minus wrist_3/tool0 (same body), minus
    // wrist_2/tool0 (tool0 is on wrist_3's body, wrist_2's child).
    assert_eq!(pairs.len(), 28 - 6 - 1 - 1);

    let home = w
        .check(
            &body_poses(&model, &state(&model, &[])),
            &state(&model, &[]),
        )
        .clone();
    assert!(!home.in_collision(), "home pose: {:?}", home.colliding);
    // At home every link is a coaxial stack on the z axis (world z ranges: base [0, 0.10],
    // shoulder [0.10, 0.20], upper arm [0.26, 0.64], forearm [0.75, 1.10], wrist 1 [1.15, 1.23],
    // wrist 2 [1.23, 1.31], wrist 3 [1.31, 1.35], tool0 [1.35, 1.41]): the gaps of non-adjacent
    // pairs are differences of these ends.
    for (a, b, gap) in [
        ("base_link", "upper_arm_link", 0.16),
        ("shoulder_link", "forearm_link", 0.55),
        ("upper_arm_link", "wrist_1_link", 0.51),
        ("forearm_link", "wrist_2_link", 0.13),
        ("wrist_1_link", "wrist_3_link", 0.08),
        ("wrist_1_link", "tool0", 0.12),
    ] {
        close(
            home.pair(a, b).unwrap().distance.unwrap(),
            gap,
            MESH_TOL,
            &format!("{a}–{b} at home"),
        );
    }
    close(home.min_distance().unwrap(), 0.08, MESH_TOL, "min distance");
    assert_eq!(
        home.closest.map(|k| (&*home.pairs[k].a, &*home.pairs[k].b)),
        Some(("wrist_1_link", "wrist_3_link"))
    );

    let q = state(&model, &[("elbow", std::f64::consts::PI)]);
    let r = w.check(&body_poses(&model, &q), &q);
    let got = contact_set(r);
    let expected = folded_expected();
    assert_eq!(got.len(), expected.len(), "{got:?}");
    for ((a, b, depth), (ea, eb, ed)) in got.iter().zip(&expected) {
        assert_eq!((a.as_str(), b.as_str()), (*ea, *eb));
        close(*depth, *ed, MESH_TOL, &format!("{a}/{b} depth"));
    }
    // Near misses stay clear: wrist 3 top 0.09 vs shoulder bottom 0.10; wrist 1 top 0.25 vs
    // upper arm bottom 0.26.
    close(
        r.pair("shoulder_link", "wrist_3_link")
            .unwrap()
            .distance
            .unwrap(),
        0.01,
        MESH_TOL,
        "shoulder–wrist 3",
    );
    close(
        r.pair("upper_arm_link", "wrist_1_link")
            .unwrap()
            .distance
            .unwrap(),
        0.01,
        MESH_TOL,
        "upper arm–wrist 1",
    );
    // The broad-phase path (margin, not exact) gives the same contacts.
    let mut fast = world(&model, &robot, &CollisionEnv::default(), false);
    let r2 = fast.check(&body_poses(&model, &q), &q);
    assert_eq!(contact_set(r2).len(), expected.len());
    for (g, e) in contact_set(r2).iter().zip(&expected) {
        assert_eq!((g.0.as_str(), g.1.as_str()), (e.0, e.1));
        close(g.2, e.2, MESH_TOL, "broad-phase depth");
    }
    let json = serde_json::to_value(r2).unwrap();
    assert_eq!(json["colliding"][0]["link_a"], "shoulder_link");
    assert_eq!(json["colliding"][0]["point_a"].as_array().unwrap().len(), 3);
    assert!(json["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .any(|p| p["kind"] == "self"));
}

#[test]
fn adjacent_pairs_are_checked_on_request() {
    // Without the adjacency filter, the base top (z 0.10) touches the shoulder bottom at home.
    let (model, robot) = arm();
    let opts = CollisionOptions {
        exclude_adjacent: false,
        ..Default::default()
    };
    let mut w = CollisionWorld::new(
        &model,
        &geometry_model(&robot),
        &CollisionEnv::default(),
        &resolver,
        opts,
    )
    .unwrap();
    let q = state(&model, &[]);
    let r = w.check(&body_poses(&model, &q), &q);
    let p = r.pair("base_link", "shoulder_link").unwrap();
    close(p.distance.unwrap(), 0.0, MESH_TOL, "touching");
    assert!(r
        .colliding
        .iter()
        .any(|c| &*c.link_a == "base_link" && &*c.link_b == "shoulder_link"));
    // Same-body pairs stay excluded.
    assert!(r.pair("wrist_3_link", "tool0").is_none());
}

#[test]
fn allowed_pairs_from_srdf_and_yaml() {
    let (model, robot) = arm();
    let mut env = CollisionEnv::from_file(&data_dir().join("allowed.yaml")).unwrap();
    env.add_srdf(&data_dir().join("arm6.srdf")).unwrap();
    let mut w = world(&model, &robot, &env, true);
    for (a, b) in [
        ("base_link", "tool0"),
        ("base_link", "wrist_3_link"),
        ("shoulder_link", "wrist_1_link"),
    ] {
        assert!(
            w.checked_pairs().all(|p| p != (a, b) && p != (b, a)),
            "{a}/{b} allowed"
        );
    }
    let q = state(&model, &[("elbow", std::f64::consts::PI)]);
    let r = w.check(&body_poses(&model, &q), &q);
    let got: Vec<(String, String)> = contact_set(r).into_iter().map(|c| (c.0, c.1)).collect();
    assert_eq!(
        got,
        [
            ("shoulder_link", "wrist_2_link"),
            ("base_link", "wrist_2_link")
        ]
        .map(|(a, b)| (a.to_string(), b.to_string()))
    );
}

#[test]
fn allowed_pair_with_unknown_name_suggests() {
    let (model, robot) = arm();
    let env =
        CollisionEnv::from_yaml_str("allowed_pairs: [[base_lnk, tool0]]", Path::new("env.yaml"))
            .unwrap();
    let err = CollisionWorld::new(
        &model,
        &geometry_model(&robot),
        &env,
        &resolver,
        CollisionOptions::default(),
    )
    .err()
    .unwrap();
    let msg = err.to_string();
    assert!(
        msg.contains("allowed_pairs[0]")
            && msg.contains("\"base_lnk\"")
            && msg.contains("did you mean \"base_link\""),
        "{msg}"
    );
    let srdf = parse_srdf_disabled(
        &std::fs::read_to_string(data_dir().join("arm6.srdf")).unwrap(),
        Path::new("arm6.srdf"),
    )
    .unwrap();
    assert_eq!(srdf.len(), 2);
    let bad = parse_srdf_disabled(
        "<robot><disable_collisions link1=\"a\"/></robot>",
        Path::new("x.srdf"),
    )
    .unwrap_err();
    assert!(
        bad.to_string().contains("x.srdf") && bad.to_string().contains("link2"),
        "{bad}"
    );
}

// ---------------------------------------------------------------------------------------------
// Flexible link.

/// A 1 m beam on a hinge about z, with a 1 × 0.04 × 0.04 box as collision geometry along it, and
/// a sphere obstacle r = 0.05 at (0.9, 0, −0.12): 0.05 below the undeformed beam.
fn beam_setup() -> (Model, urdf_rs::Robot, CollisionEnv) {
    let urdf = r#"<robot name="flex"><link name="base"/>
        <link name="beam"><collision><origin xyz="0.5 0 0"/><geometry><box size="1.0 0.04 0.04"/></geometry></collision></link>
        <joint name="hinge" type="revolute"><parent link="base"/><child link="beam"/><axis xyz="0 0 1"/></joint></robot>"#;
    let robot = urdf_rs::read_from_string(urdf).unwrap();
    let beams = HashMap::from([("beam", Beam::along_x(1.0, 50.0, 1.0, 1, 1))]);
    let model = model_from_urdf(&robot, &beams);
    let env = CollisionEnv::from_yaml_str(
        "obstacles:\n  - name: post\n    shape: {sphere: 0.05}\n    pose: {xyz: [0.9, 0, -0.12]}\n",
        Path::new("env.yaml"),
    )
    .unwrap();
    (model, robot, env)
}

/// Independent reference: signed distance from the sphere to the 8 slabs of the box, each moved
/// rigidly by the beam's displacement and rotation at its mid-station.
fn reference_beam_distance(model: &Model, e_z: f64) -> f64 {
    let modes = model.bodies[1].modes.as_ref().unwrap();
    let (c, r) = (Vector3::new(0.9, 0.0, -0.12), 0.05);
    let mut best = f64::INFINITY;
    for i in 0..8 {
        let (x0, x1) = (i as f64 / 8.0, (i + 1) as f64 / 8.0);
        let xs = 0.5 * (x0 + x1);
        let (phi, slope, _) = modes.shapes[1].eval(xs); // z mode
                                                        // δ = φ(xs) e ẑ; rotation about (x̂ × ẑ) = −ŷ by φ'(xs) e (bending down turns the section).
        let delta = Vector3::new(0.0, 0.0, phi * e_z);
        let rot = UnitQuaternion::from_scaled_axis(Vector3::new(0.0, -slope * e_z, 0.0));
        let local = rot.inverse() * (c - Vector3::new(xs, 0.0, 0.0) - delta);
        let h = Vector3::new(0.5 * (x1 - x0), 0.02, 0.02);
        let clamped = Vector3::new(
            local.x.clamp(-h.x, h.x),
            local.y.clamp(-h.y, h.y),
            local.z.clamp(-h.z, h.z),
        );
        let outside = (local - clamped).norm();
        assert!(
            outside > 0.0,
            "reference assumes the centre is outside the slab"
        );
        best = best.min(outside - r);
    }
    best
}

#[test]
fn bent_flexible_link_hits_an_obstacle_its_rigid_twin_misses() {
    let (model, robot, env) = beam_setup();
    assert_eq!(model.coordinates.names, ["hinge", "beam.y1", "beam.z1"]);
    let mut w = world(&model, &robot, &env, true);
    assert_eq!(w.n_shapes(), 8 + 1, "eight slabs and the obstacle");
    let poses = body_poses(&model, &DVector::zeros(3));

    // Undeformed: the slabs together are the box, 0.05 above the sphere.
    let r = w.check(&poses, &DVector::zeros(3));
    close(
        r.pair("beam", "post").unwrap().distance.unwrap(),
        0.05,
        TOL,
        "undeformed",
    );
    assert!(!r.in_collision());

    // Tip bent 0.1 m down (z mode): the segment over the sphere reaches into it.
    let q = DVector::from_vec(vec![0.0, 0.0, -0.1]);
    let expected = reference_beam_distance(&model, -0.1);
    assert!(
        expected < -0.01,
        "the bend is meant to reach 1 cm or more into the sphere: {expected}"
    );
    let r = w.check(&poses, &q);
    close(
        r.pair("beam", "post").unwrap().distance.unwrap(),
        expected,
        TOL,
        "bent beam",
    );
    assert_eq!(r.colliding.len(), 1);
    close(r.colliding[0].depth, -expected, TOL, "depth");
    // The same bend sideways (y mode) keeps it clear of the sphere below.
    let r = w.check(&poses, &DVector::from_vec(vec![0.0, -0.1, 0.0]));
    assert!(!r.in_collision());

    // The rigid counterpart has no modes: clear, 0.05 m away.
    let rigid = model.rigid_counterpart();
    let mut wr = world(&rigid, &robot, &env, true);
    assert_eq!(wr.n_shapes(), 2);
    let r = wr.check(&body_poses(&rigid, &DVector::zeros(1)), &DVector::zeros(1));
    close(
        r.pair("beam", "post").unwrap().distance.unwrap(),
        0.05,
        TOL,
        "rigid",
    );
}

// ---------------------------------------------------------------------------------------------
// Meshes and files.

fn one_mesh_robot(file: &str) -> (Model, urdf_rs::Robot) {
    let urdf = format!(
        r#"<robot name="m"><link name="base"/>
        <link name="forearm_link"><collision><geometry><mesh filename="{file}" scale="2 2 0.5"/></geometry></collision></link>
        <joint name="j" type="continuous"><parent link="base"/><child link="forearm_link"/><axis xyz="0 0 1"/></joint></robot>"#
    );
    let robot = urdf_rs::read_from_string(&urdf).unwrap();
    (model_from_urdf(&robot, &HashMap::new()), robot)
}

#[test]
fn missing_or_unreadable_mesh_names_file_and_link() {
    for (file, what) in [
        ("package://arm6/meshes/nope.stl", "not found"),
        ("package://arm6/meshes/broken.stl", "cannot read"),
    ] {
        let (model, robot) = one_mesh_robot(file);
        let err = CollisionWorld::new(
            &model,
            &geometry_model(&robot),
            &CollisionEnv::default(),
            &resolver,
            CollisionOptions::default(),
        )
        .err()
        .unwrap();
        let msg = err.to_string();
        let name = file.rsplit('/').next().unwrap();
        assert!(
            msg.contains("link \"forearm_link\"") && msg.contains(name) && msg.contains(what),
            "{msg}"
        );
    }
    let (model, robot) = one_mesh_robot("package://other/x.stl");
    let err = CollisionWorld::new(
        &model,
        &geometry_model(&robot),
        &CollisionEnv::default(),
        &resolver,
        CollisionOptions::default(),
    )
    .err()
    .unwrap();
    assert!(
        matches!(err, CollisionError::MeshUnresolved { .. }),
        "{err}"
    );
}

#[test]
fn no_meshes_falls_back_to_bounding_boxes() {
    // forearm.stl: cylinder r 0.04, z ∈ [0.05, 0.40]; scaled (2, 2, 0.5): box x, y ∈ ±0.08,
    // z ∈ [0.025, 0.2]. A floor 0.1 below shows the box bottom: distance 0.125.
    let (model, robot) = one_mesh_robot("package://arm6/meshes/forearm.stl");
    let env = CollisionEnv::from_yaml_str(
        "obstacles:\n  - name: floor\n    shape: {half_space: {normal: [0, 0, 1]}}\n    pose: {xyz: [0, 0, -0.1]}\n  - name: wall\n    shape: {box: [0.1, 1, 1]}\n    pose: {xyz: [0.2, 0, 0], rpy: [0, 0, 0]}\n",
        Path::new("env.yaml"),
    )
    .unwrap();
    let opts = CollisionOptions {
        no_meshes: true,
        exact_distances: true,
        ..Default::default()
    };
    let mut w = CollisionWorld::new(
        &model,
        &geometry_model(&robot),
        &env,
        &resolver,
        opts.clone(),
    )
    .unwrap();
    assert_eq!(w.warnings().len(), 1);
    assert!(
        w.warnings()[0].contains("forearm_link") && w.warnings()[0].contains("bounding box"),
        "{:?}",
        w.warnings()
    );
    let q = DVector::zeros(1);
    let poses = [Isometry3::identity(), Isometry3::identity()];
    let r = w.check(&poses, &q);
    close(
        r.pair("forearm_link", "floor").unwrap().distance.unwrap(),
        0.125,
        MESH_TOL,
        "box bottom",
    );
    // The wall's near face is at x = 0.15; the box side at 0.08 (the hull's would be 0.08 too,
    // at a vertex, but the box is flat there).
    close(
        r.pair("forearm_link", "wall").unwrap().distance.unwrap(),
        0.07,
        MESH_TOL,
        "box side",
    );
    // A missing mesh with no_meshes: a warning, the shape skipped.
    let (model, robot) = one_mesh_robot("package://arm6/meshes/nope.stl");
    let w = CollisionWorld::new(
        &model,
        &geometry_model(&robot),
        &CollisionEnv::default(),
        &resolver,
        opts,
    )
    .unwrap();
    assert_eq!(w.n_shapes(), 0);
    assert!(
        w.warnings()[0].contains("nope.stl") && w.warnings()[0].contains("skipped"),
        "{:?}",
        w.warnings()
    );
}

#[test]
fn mesh_formats_agree_and_trimesh_mode_works() {
    // The same 32-gon cylinder r 0.04 as STL (forearm.stl) vs the DAE (mm units) and OBJ
    // versions of other meshes: check the loaded extents directly.
    let dir = data_dir().join("meshes");
    let bb = |f: &str| load_mesh(&dir.join(f)).unwrap().bounding_box().unwrap();
    let (lo, hi) = bb("shoulder.dae");
    close_v(
        &lo,
        &Vector3::new(-0.06, -0.06, 0.0),
        1e-7,
        "dae min (mm → m)",
    );
    close_v(
        &hi,
        &Vector3::new(
            0.06,
            0.06 * (2.0 * std::f64::consts::PI * 8.0 / 32.0).sin(),
            0.10,
        ),
        1e-7,
        "dae max",
    );
    let (lo, hi) = bb("upper_arm.obj");
    close(lo.z, 0.06, 1e-7, "obj z min");
    close(hi.z, 0.44, 1e-7, "obj z max");
    // TriMesh mode gives the same clearances as the hull for these convex meshes.
    let (model, robot) = arm();
    let opts = CollisionOptions {
        robot_meshes: MeshMode::TriMesh,
        exact_distances: true,
        ..Default::default()
    };
    let mut w = CollisionWorld::new(
        &model,
        &geometry_model(&robot),
        &CollisionEnv::default(),
        &resolver,
        opts,
    )
    .unwrap();
    let q = state(&model, &[]);
    let r = w.check(&body_poses(&model, &q), &q);
    close(
        r.pair("base_link", "upper_arm_link")
            .unwrap()
            .distance
            .unwrap(),
        0.16,
        MESH_TOL,
        "trimesh clearance",
    );
}

#[test]
fn environment_yaml_errors_are_clear() {
    let cases = [
        (
            "obstacles:\n  - name: a\n    shapee: {sphere: 1}\n",
            "unknown field `shapee`",
        ),
        (
            "obstacles:\n  - name: a\n    shape: {cube: 1}\n",
            "unknown field `cube`",
        ),
        (
            "obstacles:\n  - name: a\n    shape: {sphere: 1}\n    pose: {xyz: [0, 0]}\n",
            "line 4",
        ),
        ("obstacle: []\n", "unknown field `obstacle`"),
    ];
    for (yaml, needle) in cases {
        let err = CollisionEnv::from_yaml_str(yaml, Path::new("cell.yaml"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("cell.yaml") && err.contains(needle), "{err}");
    }
    let (model, robot) = arm();
    for (yaml, needle) in [
        (
            "obstacles:\n  - name: a\n    shape: {sphere: -1}\n",
            "obstacle \"a\": sphere radius must be positive",
        ),
        (
            "obstacles:\n  - name: base_link\n    shape: {sphere: 1}\n",
            "already used by link \"base_link\"",
        ),
        (
            "obstacles:\n  - name: f\n    shape: {half_space: {normal: [0, 0, 0]}}\n",
            "normal must be non-zero",
        ),
        (
            "obstacles:\n  - name: m\n    shape: {mesh: {file: meshes/none.obj}}\n",
            "obstacle \"m\": mesh file",
        ),
    ] {
        let env = CollisionEnv::from_yaml_str(yaml, &data_dir().join("cell.yaml")).unwrap();
        let err = CollisionWorld::new(
            &model,
            &geometry_model(&robot),
            &env,
            &resolver,
            CollisionOptions::default(),
        )
        .err()
        .unwrap()
        .to_string();
        assert!(err.contains(needle), "{err}");
    }
}

#[test]
fn bench_environment_loads_and_sizes_are_checked() {
    let (model, robot) = arm();
    let env = CollisionEnv::from_file(&data_dir().join("env_bench.yaml")).unwrap();
    assert_eq!(env.obstacles.len(), 32);
    let mut w = world(&model, &robot, &env, false);
    let q = state(&model, &[]);
    let r = w.check(&body_poses(&model, &q), &q);
    assert!(!r.in_collision(), "{:?}", r.colliding);
    assert!(w.try_check(&[Isometry3::identity()], &q).is_err());
    assert!(w
        .try_check(&body_poses(&model, &q), &DVector::zeros(2))
        .is_err());
}

#[test]
fn tilted_floor_and_mesh_obstacle() {
    // A half-space with outward normal n = (0, sin 0.3, cos 0.3) through (0, 0, −0.2) (its pose
    // rolls the frame by −0.3 about x): a sphere r = 0.1 at c is n·(c − p0) − 0.1 away.
    // The mesh obstacle is forearm.stl scaled (3, 3, 1): a 32-gon prism of circumradius 0.12,
    // z ∈ [0.05, 0.40], here at (2, 0, 0); a sphere above its top face at z = 0.40 + 0.1 + gap.
    let env = CollisionEnv::from_yaml_str(
        "obstacles:\n  - name: slope\n    shape: {half_space: {normal: [0, 0, 1]}}\n    pose: {xyz: [0, 0, -0.2], rpy: [-0.3, 0, 0]}\n  - name: pillar\n    shape: {mesh: {file: meshes/forearm.stl, scale: [3, 3, 1]}}\n    pose: {xyz: [2, 0, 0]}\n",
        &data_dir().join("inline.yaml"),
    )
    .unwrap();
    let (model, robot) = two_links(
        r#"<geometry><sphere radius="0.1"/></geometry>"#,
        r#"<geometry><box size="0.1 0.1 0.1"/></geometry>"#,
    );
    let mut w = world(&model, &robot, &env, true);
    let q = DVector::zeros(model.dof());
    let n = Vector3::new(0.0, 0.3f64.sin(), 0.3f64.cos());
    for c in [Vector3::new(0.4, -0.3, 0.5), Vector3::new(-1.0, 2.0, -0.7)] {
        let expected = n.dot(&(c - Vector3::new(0.0, 0.0, -0.2))) - 0.1;
        let r = w.check(
            &[
                Isometry3::identity(),
                Isometry3::translation(c.x, c.y, c.z),
                Isometry3::translation(9.0, 9.0, 9.0),
            ],
            &q,
        );
        close(
            r.pair("a", "slope").unwrap().distance.unwrap(),
            expected,
            TOL,
            "sphere–tilted floor",
        );
    }
    for gap in [0.07, 0.5] {
        let r = w.check(
            &[
                Isometry3::identity(),
                Isometry3::translation(2.01, 0.02, 0.5 + gap),
                Isometry3::translation(9.0, 9.0, 9.0),
            ],
            &q,
        );
        close(
            r.pair("a", "pillar").unwrap().distance.unwrap(),
            gap,
            MESH_TOL,
            "sphere–mesh top face",
        );
    }
    // The box link of b, its bottom face 0.03 into the mesh top at z 0.40 (triangle-mesh obstacle).
    let r = w.check(
        &[
            Isometry3::identity(),
            Isometry3::translation(9.0, 9.0, 9.0),
            Isometry3::translation(2.0, 0.0, 0.42),
        ],
        &q,
    );
    let c = r
        .colliding
        .iter()
        .find(|c| &*c.link_b == "pillar")
        .expect("box in the mesh");
    assert_eq!(&*c.link_a, "b");
    close(c.depth, 0.03, MESH_TOL, "box into mesh top");
}

#[test]
fn sphere_on_a_flexible_tip_moves_with_the_tip_deflection() {
    // With tip-normalized modes (φ_k(L) = 1), a sphere centred on the tip moves by exactly
    // e_y ŷ + e_z ẑ; the obstacle sphere r = 0.05 at (1, 0.3, 0.2) is then |c − tip| − 0.07 away.
    let urdf = r#"<robot name="flex"><link name="base"/>
        <link name="beam"><collision><origin xyz="1 0 0"/><geometry><sphere radius="0.02"/></geometry></collision></link>
        <joint name="hinge" type="revolute"><parent link="base"/><child link="beam"/><axis xyz="0 0 1"/></joint></robot>"#;
    let robot = urdf_rs::read_from_string(urdf).unwrap();
    let model = model_from_urdf(
        &robot,
        &HashMap::from([("beam", Beam::along_x(1.0, 50.0, 1.0, 2, 1))]),
    );
    let env = CollisionEnv::from_yaml_str(
        "obstacles:\n  - name: ball\n    shape: {sphere: 0.05}\n    pose: {xyz: [1, 0.3, 0.2]}\n",
        Path::new("env.yaml"),
    )
    .unwrap();
    let mut w = world(&model, &robot, &env, true);
    let hinge = 0.4;
    let poses = body_poses(&model, &state(&model, &[("hinge", hinge)]));
    for (ey1, ey2, ez) in [(0.0, 0.0, 0.0), (0.1, 0.05, 0.12), (-0.2, 0.0, 0.3)] {
        let q = state(
            &model,
            &[
                ("hinge", hinge),
                ("beam.y1", ey1),
                ("beam.y2", ey2),
                ("beam.z1", ez),
            ],
        );
        let tip = poses[1] * Point3::new(1.0, ey1 + ey2, ez);
        let expected = (Vector3::new(1.0, 0.3, 0.2) - tip.coords).norm() - 0.07;
        let r = w.check(&poses, &q);
        close(
            r.pair("beam", "ball").unwrap().distance.unwrap(),
            expected,
            TOL,
            "tip sphere",
        );
    }
    assert!(w
        .try_check(&poses, &DVector::from_vec(vec![0.0, f64::NAN, 0.0, 0.0]))
        .is_err());
}

#[test]
fn broad_phase_misses_no_pair_within_the_margin() {
    // Property: over 300 pseudo-random configurations of the arm among the bench obstacles (and
    // with the forearm flexible and bent), the pruned check reports exactly the pairs the
    // unpruned one finds closer than the margin, with the same distances.
    let robot = urdf_rs::read_file(data_dir().join("arm6.urdf")).unwrap();
    let mut forearm = Beam::along_x(0.35, 2.0e3, 2.0, 2, 2);
    forearm.origin = Vector3::new(0.0, 0.0, 0.05);
    forearm.rotation = Beam::frame_for_axis(&Vector3::z()).unwrap();
    let env = CollisionEnv::from_file(&data_dir().join("env_bench.yaml")).unwrap();
    for beams in [HashMap::new(), HashMap::from([("forearm_link", forearm)])] {
        let model = model_from_urdf(&robot, &beams);
        let mut fast = world(&model, &robot, &env, false);
        let mut exact = world(&model, &robot, &env, true);
        let margin = fast.options().margin;
        let mut seed = 0x2545_f491_4f6c_dd1du64;
        let mut rand = move || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let mut within = 0;
        for _ in 0..300 {
            let q = DVector::from_fn(model.dof(), |i, _| {
                if model.coordinates.names[i].contains('.') {
                    0.1 * (rand() - 0.5)
                } else {
                    std::f64::consts::PI * (2.0 * rand() - 1.0)
                }
            });
            let poses = body_poses(&model, &q);
            let a = fast.check(&poses, &q).clone();
            let b = exact.check(&poses, &q);
            for (pa, pb) in a.pairs.iter().zip(&b.pairs) {
                assert_eq!((&pa.a, &pa.b), (&pb.a, &pb.b));
                let d = pb.distance.unwrap();
                match pa.distance {
                    Some(x) => {
                        within += 1;
                        assert!((x - d).abs() < 1e-9, "{}/{}: {x} vs {d}", pa.a, pa.b);
                    }
                    None => assert!(d >= margin, "{}/{} at {d} missed", pa.a, pa.b),
                }
            }
            assert_eq!(a.colliding.len(), b.colliding.len());
        }
        assert!(within > 300, "the sample exercises close pairs: {within}");
    }
}

#[test]
fn clearance_tracker_over_a_folding_motion() {
    // The elbow folds from 0 to π over t ∈ [0, 1] s and the wrist comes down onto the shoulder
    // and base. The tracker must keep, for every pair, the smallest distance of any sample and
    // its time, and the first contact must be the first sample whose report has one.
    let (model, robot) = arm();
    let mut w = world(&model, &robot, &CollisionEnv::default(), false);
    let q0 = state(&model, &[]);
    let mut tracker = ClearanceTracker::new(w.check(&body_poses(&model, &q0), &q0));
    let mut first_seen = None;
    let mut history: Vec<Vec<Option<f64>>> = Vec::new();
    for k in 0..=100 {
        let t = k as f64 / 100.0;
        let q = state(&model, &[("elbow", std::f64::consts::PI * t)]);
        let r = w.check(&body_poses(&model, &q), &q);
        if r.in_collision() && first_seen.is_none() {
            first_seen = Some(t);
        }
        history.push(r.pairs.iter().map(|p| p.distance).collect());
        tracker.record(t, r);
    }
    assert_eq!(tracker.samples, 101);
    let (k, t) = tracker.first_contact.unwrap();
    assert_eq!(Some(t), first_seen);
    assert!(t > 0.5 && t < 1.0, "{t}");
    assert_eq!(tracker.pairs[k].first_contact_time, Some(t));
    for (p, summary) in tracker.pairs.iter().enumerate() {
        let best = history
            .iter()
            .enumerate()
            .filter_map(|(s, row)| row[p].map(|d| (d, s as f64 / 100.0)))
            .min_by(|x, y| x.0.total_cmp(&y.0));
        assert_eq!(
            summary.min_distance,
            best.map(|b| b.0),
            "{}/{}",
            summary.a,
            summary.b
        );
        assert_eq!(summary.min_distance_time, best.map(|b| b.1));
    }
    // At the end (θ = π) shoulder/wrist 2 is 0.07 deep (see folded_expected); over the motion it
    // is the deepest pair.
    let c = tracker.closest().unwrap();
    assert_eq!((&*c.a, &*c.b), ("shoulder_link", "wrist_2_link"));
    assert!(c.min_distance.unwrap() <= -0.07 + MESH_TOL);
    assert!(serde_json::to_string(&tracker)
        .unwrap()
        .contains("first_contact_time"));
}
