//! Collision checking through the real loader, kinematics and dynamics.
//!
//! Invariants checked:
//! - The bundled UR5 (robots/ur5_flex) at its home poses (stretched out, all joints 0; upright,
//!   shoulder lift and wrist 1 at −π/2) has no contact; folded at the elbow (q_elbow = π) the
//!   forearm lies back along the upper arm and the wrist lands in the shoulder (in the upper
//!   arm's frame the wrist-1 frame is at (−0.425 + 0.39225, 0, d4 = 0.10915) m, 3.3 cm from the
//!   shoulder-lift axis, inside the shoulder housings), so exactly the pairs around the shoulder
//!   are reported. Parent–child pairs are never checked; the SRDF's pair is allowed.
//! - A flexible cantilever (EI = 50 N·m², ρA = 1 kg/m, L = 1 m) held by its locked hinge and
//!   released undeformed sags under gravity: closed form, static tip deflection
//!   δ = ρA·g·L⁴/(8·EI) = 0.024525 m. Released from rest each mode swings to twice its static
//!   share (modal sums with the clamped-free modes: mode 1 carries 101.3 % of δ at the tip,
//!   mode 2 −1.4 %), so the tip reaches ≈ 2δ, and it passes δ near a quarter of the first
//!   period, T/4 = π / (2·1.8751²·√(EI/(ρA·L⁴))) = 0.0632 s. A block whose top is δ under the
//!   beam is hit by the flexible beam, never by its rigid counterpart (which stays exactly δ
//!   clear).
//! - `stop_on_collision` ends the run at the first contact with `StopReason::Collision` and
//!   keeps the rows; the CLI exits with 4.

use std::path::{Path, PathBuf};
use std::process::Command;

use flexkane::collision::{CollisionEnv, CollisionOptions, CollisionReport, CollisionWorld};
use flexkane::io::{load_robot, LoadOptions, LoadedRobot};
use flexkane::kane::Data;
use flexkane::sim::{Scenario, StopReason};
use flexkane::state::NamedState;
use flexkane::study::collisions::{body_poses_world, mesh_resolver};
use flexkane::study::job::{run_scenario, JobOptions};
use nalgebra::Isometry3;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ur5(flex: Option<&str>) -> LoadedRobot {
    let opts = LoadOptions {
        flexibility: flex.map(|f| root().join("robots/ur5_flex").join(f)),
        package_paths: vec![root().join("robots")],
        require_meshes: true,
    };
    load_robot(&root().join("robots/ur5_flex/ur5.urdf"), &opts).expect("UR5 loads")
}

fn ur5_world(robot: &LoadedRobot, env: &CollisionEnv) -> CollisionWorld {
    let dir = root().join("robots/ur5_flex");
    let paths = vec![root().join("robots")];
    let resolve = mesh_resolver(&dir, &paths);
    let opts = CollisionOptions {
        exact_distances: true,
        ..CollisionOptions::default()
    };
    CollisionWorld::new(&robot.model, &robot.geometry, env, &resolve, opts).expect("world")
}

fn check<'w>(
    world: &'w mut CollisionWorld,
    robot: &LoadedRobot,
    q: &[(&str, f64)],
) -> &'w CollisionReport {
    let named = NamedState {
        q: q.iter().map(|(n, v)| (n.to_string(), *v)).collect(),
        v: Default::default(),
    };
    let (q, _) = named.to_vectors(&robot.model, "test").unwrap();
    let mut data = Data::new(&robot.model);
    let mut poses = vec![Isometry3::identity(); robot.model.bodies.len()];
    body_poses_world(&robot.model, &mut data, &q, &mut poses).unwrap();
    world.check(&poses, &q)
}

fn pair_set(r: &CollisionReport) -> Vec<(String, String)> {
    let mut v: Vec<_> = r
        .colliding
        .iter()
        .map(|c| {
            let (a, b) = (c.link_a.to_string(), c.link_b.to_string());
            if a < b {
                (a, b)
            } else {
                (b, a)
            }
        })
        .collect();
    v.sort();
    v
}

fn srdf_env() -> CollisionEnv {
    let mut env = CollisionEnv::default();
    env.add_srdf(&root().join("robots/ur5_flex/ur5.srdf"))
        .unwrap();
    env
}

const PI: f64 = std::f64::consts::PI;
const HOME_UP: [(&str, f64); 2] = [
    ("shoulder_lift_joint", -PI / 2.0),
    ("wrist_1_joint", -PI / 2.0),
];

#[test]
fn ur5_home_is_clear_and_folded_reports_the_shoulder_pairs() {
    let robot = ur5(None);
    let mut w = ur5_world(&robot, &srdf_env());
    // Parent–child pairs are not checked; nor is the SRDF's pair.
    let checked: Vec<(String, String)> = w
        .checked_pairs()
        .map(|(a, b)| (a.to_string(), b.to_string()))
        .collect();
    for (a, b) in [
        ("base_link_inertia", "shoulder_link"),
        ("shoulder_link", "upper_arm_link"),
        ("upper_arm_link", "forearm_link"),
        ("forearm_link", "wrist_1_link"),
        ("wrist_1_link", "wrist_2_link"),
        ("wrist_2_link", "wrist_3_link"),
        ("base_link_inertia", "upper_arm_link"),
    ] {
        assert!(
            !checked
                .iter()
                .any(|p| (p.0 == a && p.1 == b) || (p.0 == b && p.1 == a)),
            "{a}/{b} must not be checked"
        );
    }
    assert!(checked
        .iter()
        .any(|p| p == &("upper_arm_link".into(), "wrist_1_link".into())));

    for home in [&[][..], &HOME_UP[..]] {
        let r = check(&mut w, &robot, home);
        assert!(!r.in_collision(), "home {home:?}: {:?}", pair_set(r));
        // Every pair is clear by at least the wrist's own spacing.
        assert!(r.min_distance().unwrap() > 0.015, "{:?}", r.min_distance());
    }

    let r = check(&mut w, &robot, &[("elbow_joint", PI)]);
    let got = pair_set(r);
    let expected: Vec<(String, String)> = [
        ("base_link_inertia", "forearm_link"),
        ("base_link_inertia", "wrist_1_link"),
        ("forearm_link", "shoulder_link"),
        ("shoulder_link", "wrist_1_link"),
        ("shoulder_link", "wrist_2_link"),
        ("upper_arm_link", "wrist_1_link"),
        ("upper_arm_link", "wrist_2_link"),
    ]
    .iter()
    .map(|(a, b)| (a.to_string(), b.to_string()))
    .collect();
    assert_eq!(got, expected);
    // The wrist is deep inside the shoulder housings, not grazing them.
    let deepest = &r.colliding[0];
    assert_eq!(
        (&*deepest.link_a, &*deepest.link_b),
        ("upper_arm_link", "wrist_1_link")
    );
    assert!(deepest.depth > 0.05, "{}", deepest.depth);
    // Folding the upright arm the same way gives the same wrist-in-shoulder contacts.
    let r = check(
        &mut w,
        &robot,
        &[("shoulder_lift_joint", -PI / 2.0), ("elbow_joint", PI)],
    );
    let up = pair_set(r);
    for p in [
        ("upper_arm_link", "wrist_1_link"),
        ("shoulder_link", "wrist_1_link"),
        ("forearm_link", "shoulder_link"),
    ] {
        assert!(up.contains(&(p.0.into(), p.1.into())), "{p:?} in {up:?}");
    }

    // Without the SRDF the always-touching base / upper-arm pair is reported at home.
    let mut bare = ur5_world(&robot, &CollisionEnv::default());
    let r = check(&mut bare, &robot, &[]);
    assert_eq!(
        pair_set(r),
        vec![(
            "base_link_inertia".to_string(),
            "upper_arm_link".to_string()
        )]
    );
    // The same pair as a YAML allowed pair does the same as the SRDF.
    let env = CollisionEnv {
        allowed_pairs: vec![["upper_arm_link".into(), "base_link_inertia".into()]],
        ..CollisionEnv::default()
    };
    let mut yaml = ur5_world(&robot, &env);
    assert!(!check(&mut yaml, &robot, &[]).in_collision());
}

/// The cantilever scenario with its output in a fresh folder.
fn cantilever(tag: &str, stop: bool) -> Scenario {
    let path = root().join("tests/data/collision/cantilever_sag.yaml");
    let mut s = Scenario::from_file(&path).unwrap();
    s.output.dir = out_dir(tag);
    s.collision.as_mut().unwrap().stop_on_collision = stop;
    s
}

fn out_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "flexkane_collision_sim_{}_{tag}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn csv_rows(path: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t,link_a,link_b,kind,depth,point_a_x,point_a_y,point_a_z,point_b_x,point_b_y,point_b_z,normal_x,normal_y,normal_z"
    );
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn num(s: &str) -> f64 {
    s.parse().unwrap()
}

const DELTA: f64 = 9.81 / 400.0; // ρA g L⁴ / (8 EI) [m]

#[test]
fn sagging_flexible_beam_hits_the_block_its_rigid_twin_clears() {
    let s = cantilever("sag", false);
    let r = run_scenario(
        &s,
        JobOptions {
            compare_rigid: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(r.completed());
    let flex_rows = csv_rows(&r.dir.join("collisions.csv"));
    let rigid_rows = csv_rows(&r.dir.join("rigid/collisions.csv"));
    assert!(!flex_rows.is_empty());
    assert!(rigid_rows.is_empty(), "{rigid_rows:?}");

    // Rigid: the beam never moves; the block stays δ below its underside (box–box, exact).
    let rigid = r.rigid.as_ref().unwrap();
    let rc = rigid.extra.collisions.as_ref().unwrap();
    assert!(rc.first_contact.is_none());
    let rd = rc.pairs[0].min_distance.unwrap();
    assert!((rd - DELTA).abs() < 1e-9, "rigid clearance {rd}");

    // Flexible: first contact when the tip has sagged by δ; single-mode estimate T/4.
    let c = r.summary.extra.collisions.as_ref().unwrap();
    assert_eq!(c.samples, 151);
    let first = c.first_contact.as_ref().unwrap().t;
    let omega1 = 1.875_104_07_f64.powi(2) * 50.0_f64.sqrt();
    let quarter = std::f64::consts::FRAC_PI_2 / omega1;
    assert!(
        (first - quarter).abs() < 0.003,
        "first contact {first} vs T/4 {quarter}"
    );
    assert_eq!(c.contact_rows, flex_rows.len());
    // Deepest penetration = largest tip sag − δ (tip sag from the states, independent of the
    // collision code), and the largest sag is ≈ 2δ.
    let max_tip = r.summary.max_tip[0].max_abs_z;
    // Two-mode modal sum at the first-mode peak t = π/ω₁:
    // 2·1.01339·δ − 0.0143·δ·(1 − cos(π·ω₂/ω₁)), ω₂/ω₁ = (4.69409/1.87510)² = 6.2669: 2.0220·δ.
    let reference = 2.0220 * DELTA;
    assert!(
        (max_tip - reference).abs() < 0.005 * DELTA,
        "max tip {max_tip} vs {reference}"
    );
    let deepest = flex_rows.iter().map(|row| num(&row[4])).fold(0.0, f64::max);
    assert!(
        (deepest - (max_tip - DELTA)).abs() < 1e-3,
        "{deepest} vs {}",
        max_tip - DELTA
    );
    let md = c.min_distance.unwrap();
    assert!((md + deepest).abs() < 1e-12);
    // Rows: the beam and the block, witness points at the beam's tip region on the block top.
    for row in &flex_rows {
        assert_eq!(
            (row[1].as_str(), row[2].as_str(), row[3].as_str()),
            ("beam", "block", "environment")
        );
        let (xa, zb) = (num(&row[5]), num(&row[10]));
        assert!((0.85..=1.0 + 1e-9).contains(&xa), "{xa}");
        assert!((zb - (0.49 - DELTA)).abs() < 1e-9, "{zb}");
    }
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(r.dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(
        written["extra"]["collisions"]["first_contact"]["link_b"],
        "block"
    );
}

#[test]
fn stop_on_collision_ends_the_run_and_keeps_the_rows() {
    let s = cantilever("stop", true);
    let r = run_scenario(&s, JobOptions::default()).unwrap();
    let StopReason::Collision {
        link_a,
        link_b,
        depth,
    } = &r.summary.stop
    else {
        panic!("{:?}", r.summary.stop)
    };
    assert_eq!((link_a.as_str(), link_b.as_str()), ("beam", "block"));
    assert!(*depth > 0.0 && *depth < 0.002, "{depth}");
    let rows = csv_rows(&r.dir.join("collisions.csv"));
    assert_eq!(rows.len(), 1);
    let t = num(&rows[0][0]);
    assert!((r.summary.final_time - t).abs() < 1e-12);
    assert!((num(&rows[0][4]) - depth).abs() < 1e-15);
    assert!(r.summary.final_time < 0.07);
    let written: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(r.dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(written["stop"]["kind"], "collision");
}

#[test]
fn ur5_sags_onto_the_table_through_its_flexible_joints_and_tubes() {
    let path = root().join("robots/ur5_flex/sag_into_table.yaml");
    let mut s = Scenario::from_file(&path).unwrap();
    s.output.dir = out_dir("ur5");
    s.collision.as_mut().unwrap().stop_on_collision = true;
    let r = run_scenario(
        &s,
        JobOptions {
            compare_rigid: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert!(
        matches!(
            &r.summary.stop,
            StopReason::Collision { link_a, link_b, .. } if link_a == "forearm_link" && link_b == "table"
        ),
        "{:?}",
        r.summary.stop
    );
    assert!(!csv_rows(&r.dir.join("collisions.csv")).is_empty());
    let rigid = r.rigid.as_ref().unwrap();
    assert!(rigid.stop.is_completed());
    assert!(csv_rows(&r.dir.join("rigid/collisions.csv")).is_empty());
    // The rigid arm does not move: the table stays 1 mm under the forearm (env.yaml).
    let pairs = &rigid.extra.collisions.as_ref().unwrap().pairs;
    let table = pairs
        .iter()
        .find(|p| &*p.a == "forearm_link" && &*p.b == "table")
        .unwrap();
    let d = table.min_distance.unwrap();
    assert!((d - 0.001).abs() < 1e-5, "{d}");
}

fn flexkane(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexkane"))
        .args(args)
        .current_dir(root())
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn state_file(tag: &str, json: &str) -> String {
    let p = std::env::temp_dir().join(format!(
        "flexkane_collide_{}_{tag}.json",
        std::process::id()
    ));
    std::fs::write(&p, json).unwrap();
    p.display().to_string()
}

#[test]
fn cli_collide_reports_pairs_and_exit_codes() {
    let base = [
        "collide",
        "robots/ur5_flex/ur5.urdf",
        "--package-path",
        "robots",
        "--srdf",
        "robots/ur5_flex/ur5.srdf",
    ];
    let folded = state_file("folded", r#"{"q": {"elbow_joint": 3.141592653589793}}"#);
    let mut args = base.to_vec();
    args.extend(["--state", &folded, "--json", "--exact"]);
    let (code, out, err) = flexkane(&args);
    assert_eq!(code, 1, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["in_collision"], true);
    assert_eq!(v["colliding"].as_array().unwrap().len(), 7);
    assert_eq!(v["colliding"][0]["link_a"], "upper_arm_link");
    assert_eq!(v["colliding"][0]["link_b"], "wrist_1_link");
    // Every checked pair has a distance with --exact.
    assert!(v["pairs"]
        .as_array()
        .unwrap()
        .iter()
        .all(|p| p["distance"].is_number()));

    let home = state_file("home", r#"{"q": {}}"#);
    let mut args = base.to_vec();
    args.extend(["--state", &home, "--env", "robots/ur5_flex/env.yaml"]);
    let (code, out, err) = flexkane(&args);
    assert_eq!(code, 0, "{out}{err}");
    assert!(out.contains("no collision"), "{out}");
    assert!(
        out.contains("forearm_link") && out.contains("table"),
        "{out}"
    );

    // Invalid input: a state naming an unknown coordinate; an environment file that is missing.
    let bad = state_file("bad", r#"{"q": {"elbow": 1.0}}"#);
    let mut args = base.to_vec();
    args.extend(["--state", &bad]);
    assert_eq!(flexkane(&args).0, 3);
    let mut args = base.to_vec();
    args.extend(["--state", &home, "--env", "no/such/env.yaml"]);
    let (code, _, err) = flexkane(&args);
    assert_eq!(code, 3);
    assert!(err.contains("no/such/env.yaml"), "{err}");
    // Usage error.
    assert_eq!(flexkane(&["collide", "robots/ur5_flex/ur5.urdf"]).0, 2);
}

#[test]
fn cli_simulate_exits_4_when_a_collision_stops_the_run() {
    let dir = out_dir("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let src = root().join("tests/data/collision");
    let text = std::fs::read_to_string(src.join("cantilever_sag.yaml"))
        .unwrap()
        .replace(
            "robot: cantilever.urdf",
            &format!("robot: {}", src.join("cantilever.urdf").display()),
        )
        .replace(
            "flexibility: cantilever_flex.yaml",
            &format!(
                "flexibility: {}",
                src.join("cantilever_flex.yaml").display()
            ),
        )
        .replace(
            "  margin: 0.05",
            "  margin: 0.05\n  stop_on_collision: true",
        );
    let scenario = dir.join("stop.yaml");
    std::fs::write(&scenario, text).unwrap();
    let (code, out, err) = flexkane(&["simulate", scenario.to_str().unwrap()]);
    assert_eq!(code, 4, "{out}{err}");
    let rows = csv_rows(&dir.join("out/collisions.csv"));
    assert_eq!(rows.len(), 1);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["stop"]["kind"], "collision");
    assert_eq!(summary["stop"]["link_b"], "block");

    let grid_first = summary["extra"]["collisions"]["first_contact"]["t"]
        .as_f64()
        .unwrap();

    // every_step: also checked at the end of every accepted step, so the first contact is found
    // no later than on the output grid; states.csv keeps only its grid rows.
    let text = std::fs::read_to_string(&scenario).unwrap().replace(
        "stop_on_collision: true",
        "stop_on_collision: true\n  every_step: true",
    );
    std::fs::write(&scenario, text).unwrap();
    let (code, out, err) = flexkane(&["simulate", scenario.to_str().unwrap()]);
    assert_eq!(code, 4, "{out}{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["stop"]["kind"], "collision");
    let step_first = summary["extra"]["collisions"]["first_contact"]["t"]
        .as_f64()
        .unwrap();
    assert!(
        step_first <= grid_first + 1e-12,
        "every step {step_first} vs grid {grid_first}"
    );
    assert!(
        step_first > grid_first - 0.001 - 1e-12,
        "every step {step_first} vs grid {grid_first}"
    );
    let states = std::fs::read_to_string(dir.join("out/states.csv")).unwrap();
    for line in states.lines().skip(1) {
        let t: f64 = line.split(',').next().unwrap().parse().unwrap();
        let k = (t / 0.001).round();
        assert!(
            (t - k * 0.001).abs() < 1e-9 || (t - step_first).abs() < 1e-12,
            "row off the grid at t = {t}"
        );
    }
}

#[test]
fn scenario_collision_block_rejects_unknown_keys_and_bad_margins() {
    let base = "robot: r.urdf\ncollision:\n";
    let e = Scenario::from_str(
        &format!("{base}  stop_on_colision: true\n"),
        Path::new("s.yaml"),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("stop_on_colision"), "{e}");
    let e = Scenario::from_str(&format!("{base}  margin: -1\n"), Path::new("s.yaml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("collision.margin"), "{e}");
    let s = Scenario::from_str(&format!("{base}  env: e.yaml\n"), Path::new("s.yaml")).unwrap();
    let c = s.collision.unwrap();
    assert_eq!(c.margin, CollisionOptions::default().margin);
    assert!(!c.stop_on_collision);
}
