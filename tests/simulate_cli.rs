//! `flexkane simulate` end to end, through the binary, on the paper's robot:
//! - states.csv has the documented header (t, coordinates by name, their `_dot`, `tau.<joint>`,
//!   `tip.<link>.y|z`, `energy.total`), one row per sample exactly on the requested grid;
//! - the undamped, unforced run conserves total energy to the integration tolerance
//!   (summary.json `energy_drift`);
//! - the plots exist and are PNG / SVG images with content;
//! - a run that blows up (RK4 with a step far beyond its stability limit for k = 1.33e6 N·m/rad)
//!   keeps its rows, says why in summary.json and exits with code 4;
//! - the same inputs give byte-identical states.csv (summary.json differs only in wall time).
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexkane"))
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin().args(args).output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

#[test]
fn paper_fall_writes_states_summary_and_plots() {
    let dir = tmp("fall");
    let scen = root().join("robots/paper/fall.yaml");
    let (code, out, err) = run(&[
        "simulate",
        scen.to_str().unwrap(),
        "--t-end",
        "0.5",
        "--dt",
        "0.01",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let text = std::fs::read_to_string(dir.join("states.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let coords = [
        "joint1.motor",
        "joint2.motor",
        "joint3.motor",
        "joint1",
        "joint2",
        "joint3",
        "link1.y1",
        "link1.y2",
        "link1.z1",
        "link1.z2",
        "link2.y1",
        "link2.y2",
        "link2.z1",
        "link2.z2",
    ];
    let mut expected = vec!["t".to_string()];
    expected.extend(coords.iter().map(|c| c.to_string()));
    expected.extend(coords.iter().map(|c| format!("{c}_dot")));
    expected.extend(["tau.joint1", "tau.joint2", "tau.joint3"].map(String::from));
    expected.extend(
        [
            "tip.link1.y",
            "tip.link1.z",
            "tip.link2.y",
            "tip.link2.z",
            "energy.total",
        ]
        .map(String::from),
    );
    assert_eq!(header, expected);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 51);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), header.len());
        assert!(
            (r[0] - k as f64 * 0.01).abs() < 1e-12,
            "row {k}: t = {}",
            r[0]
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["stop"]["kind"], "completed");
    assert_eq!(summary["model"]["dof"], 14);
    let drift = summary["energy_drift"]["max_rel_drift"].as_f64().unwrap();
    assert!(drift < 1e-6, "energy drift {drift}");
    for f in [
        "theta.png",
        "theta_dot.png",
        "tip_link1.png",
        "tip_link2.png",
    ] {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        assert!(
            bytes.len() > 5000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
            "{f}: {} bytes",
            bytes.len()
        );
    }
    let svg = std::fs::read_to_string(dir.join("theta.svg")).unwrap();
    assert!(
        svg.contains("<svg") && svg.contains("<path") || svg.contains("<polyline"),
        "theta.svg has no curves"
    );
    // Same inputs, byte-identical rows.
    let dir2 = tmp("fall_again");
    let (code, _, _) = run(&[
        "simulate",
        scen.to_str().unwrap(),
        "--t-end",
        "0.5",
        "--dt",
        "0.01",
        "--out",
        dir2.to_str().unwrap(),
        "--quiet",
        "--no-plots",
    ]);
    assert_eq!(code, 0);
    assert_eq!(
        std::fs::read(dir.join("states.csv")).unwrap(),
        std::fs::read(dir2.join("states.csv")).unwrap()
    );
}

#[test]
fn blown_up_run_keeps_rows_says_why_and_exits_4() {
    let dir = tmp("blowup");
    let scen = root().join("robots/paper/fall.yaml");
    let (code, out, err) = run(&[
        "simulate",
        scen.to_str().unwrap(),
        "--integrator",
        "rk4",
        "--step",
        "0.05",
        "--t-end",
        "20",
        "--dt",
        "0.05",
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
        "--no-plots",
    ]);
    assert_eq!(code, 4, "{out}\n{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    // The state grows until the assumed-modes mass matrix is no longer positive definite (the
    // truncated second-order terms of I*(e) at tip deflections of kilometres): an integrator
    // failure whose message says what and when, on stderr too.
    assert_eq!(summary["stop"]["kind"], "integrator_failure", "{summary}");
    let message = summary["stop"]["message"].as_str().unwrap();
    assert!(message.contains("at t = "), "{message}");
    assert!(err.contains("the run stopped early at t = "), "{err}");
    let t_final = summary["final_time"].as_f64().unwrap();
    assert!(t_final > 0.0 && t_final < 20.0, "final time {t_final}");
    let rows = std::fs::read_to_string(dir.join("states.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert!(rows >= 2, "rows kept: {rows}");
    // Rows up to the failure, on the grid.
    assert!(((rows - 1) as f64 * 0.05) <= t_final + 1e-9);
}

/// A start speed whose square overflows gives an infinite acceleration at once: the robot's own
/// check reports it before the first step, the run stops as `non_finite` (not as a generic
/// failure) at t = 0 with the header of states.csv written and no rows, and exits 4.
#[test]
fn non_finite_acceleration_is_a_non_finite_stop() {
    let dir = tmp("nonfinite");
    std::fs::create_dir_all(&dir).unwrap();
    let paper = root().join("robots/paper");
    let scen = dir.join("nf.yaml");
    std::fs::write(
        &scen,
        format!(
            "robot: {}\nflexibility: {}\ninitial: {{ v: {{ joint1: 1.0e200 }} }}\nduration: 1.0\n",
            paper.join("paper.urdf").display(),
            paper.join("paper_flex.yaml").display()
        ),
    )
    .unwrap();
    let out_dir = dir.join("out");
    let (code, out, err) = run(&[
        "simulate",
        scen.to_str().unwrap(),
        "--out",
        out_dir.to_str().unwrap(),
        "--quiet",
        "--no-plots",
    ]);
    assert_eq!(code, 4, "{out}\n{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["stop"]["kind"], "non_finite", "{summary}");
    // The coordinate by name, and the robot's message.
    let what = summary["stop"]["component"].as_str().unwrap();
    assert!(
        what.starts_with("joint") || what.starts_with("link"),
        "{what}"
    );
    let message = summary["stop"]["message"].as_str().unwrap();
    assert!(message.contains("is not finite"), "{message}");
    let rows = std::fs::read_to_string(out_dir.join("states.csv")).unwrap();
    assert_eq!(rows.lines().count(), 1, "the header only");
    assert!(rows.starts_with("t,"), "{rows}");
    assert_eq!(summary["final_time"], 0.0);
}

#[test]
fn bad_scenario_key_is_reported_with_its_line() {
    let dir = tmp("badkey");
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.yaml");
    std::fs::write(
        &f,
        format!(
            "robot: {}\nduration: 1.0\ndurration: 2.0\n",
            root().join("robots/paper/paper.urdf").display()
        ),
    )
    .unwrap();
    let (code, _, err) = run(&["simulate", f.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("bad.yaml:3") && err.contains("durration"),
        "{err}"
    );
}

#[test]
fn track_writes_tracking_csv_and_exits_5_on_a_threshold() {
    // The bundled tracking study meets its own thresholds (exit 0); with a threshold it cannot
    // meet the same run exits 5, keeping its outputs.
    let dir = tmp("track");
    let scen = root().join("robots/paper/track.yaml");
    let (code, out, err) = run(&[
        "track",
        scen.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--t-end",
        "3",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let tracking = std::fs::read_to_string(dir.join("tracking.csv")).unwrap();
    let header = tracking.lines().next().unwrap();
    assert!(
        header.starts_with("t,ref.joint1,err.joint1,desired.joint1,allocated.joint1")
            && header.ends_with("qp_status"),
        "{header}"
    );
    assert!(tracking.lines().count() > 500);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let m = &summary["extra"]["tracking"];
    assert_eq!(m["qp_failures"], 0);
    assert!(m["max_error"][1].as_f64().unwrap() < 0.2, "{m}");
    // The output samples' share of the wall time is measured, as for `simulate`.
    let (wall, output) = (
        summary["wall_time"].as_f64().unwrap(),
        summary["output_time"].as_f64().unwrap(),
    );
    assert!(
        output > 0.0 && output < wall,
        "output_time {output} of {wall} s"
    );
    // Same study, impossible threshold.
    let strict = tmp("track_strict").with_extension("yaml");
    let text = std::fs::read_to_string(&scen)
        .unwrap()
        .replace("max_error: 0.2", "max_error: 0.001");
    let text = text.replace(
        "robot: paper.urdf",
        &format!(
            "robot: {}",
            root().join("robots/paper/paper.urdf").display()
        ),
    );
    let text = text.replace(
        "flexibility: paper_flex.yaml",
        &format!(
            "flexibility: {}",
            root().join("robots/paper/paper_flex.yaml").display()
        ),
    );
    std::fs::write(&strict, text).unwrap();
    let dir2 = tmp("track_strict_out");
    let (code, _, err) = run(&[
        "track",
        strict.to_str().unwrap(),
        "--out",
        dir2.to_str().unwrap(),
        "--t-end",
        "3",
    ]);
    assert_eq!(code, 5, "{err}");
    assert!(err.contains("threshold exceeded: max_error"), "{err}");
    assert!(dir2.join("summary.json").exists() && dir2.join("tracking.csv").exists());
}

#[test]
fn torque_series_from_csv_is_interpolated_and_written_to_tau_columns() {
    // A torque ramp on joint1 given at t = 0 and 1 s: the tau.joint1 column must be the linear
    // interpolation at every sample (the input is evaluated at the sample times), and a constant
    // --tau on joint2 must appear as given.
    let dir = tmp("series");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("torques.csv"), "t,joint1\n0,0\n1,1000\n").unwrap();
    let scen = dir.join("s.yaml");
    std::fs::write(
        &scen,
        format!(
            "robot: {}\nflexibility: {}\nduration: 0.5\nintegrator: {{ method: dopri5 }}\noutput: {{ dt: 0.05, dir: out, plots: false }}\ninputs: {{ series: torques.csv }}\n",
            root().join("robots/paper/paper.urdf").display(),
            root().join("robots/paper/paper_flex.yaml").display()
        ),
    )
    .unwrap();
    let (code, out, err) = run(&[
        "simulate",
        scen.to_str().unwrap(),
        "--tau",
        "joint2=250",
        "--quiet",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let text = std::fs::read_to_string(dir.join("out/states.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let (i1, i2) = (
        header.iter().position(|h| *h == "tau.joint1").unwrap(),
        header.iter().position(|h| *h == "tau.joint2").unwrap(),
    );
    let mut n = 0;
    for l in lines {
        let r: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
        assert!(
            (r[i1] - 1000.0 * r[0]).abs() < 1e-9,
            "t = {}: tau.joint1 = {}",
            r[0],
            r[i1]
        );
        assert_eq!(r[i2], 250.0);
        n += 1;
    }
    assert_eq!(n, 11);
}

#[test]
fn track_with_two_motors_on_one_joint_respects_their_combined_limit() {
    // An explicit allocation matrix: joint2 driven by two motors of 6e4 N·m each. The allocated
    // joint-2 torque (B·u) never exceeds their sum, and both reach their limit together.
    let dir = tmp("track_two_motors");
    std::fs::create_dir_all(&dir).unwrap();
    let scen = dir.join("t.yaml");
    let lines = [
        format!(
            "robot: {}",
            root().join("robots/paper/paper.urdf").display()
        ),
        format!(
            "flexibility: {}",
            root().join("robots/paper/paper_flex.yaml").display()
        ),
        "duration: 1.0".into(),
        "integrator: { method: dopri5 }".into(),
        "output: { dt: 0.01, dir: out }".into(),
        "reference: { kind: quintic, start: 0.2, duration: 0.5, to: { joint2: 0.1 } }".into(),
        "controller: { kind: flexible-feedforward, rate: 1000.0, bandwidth: 4.0 }".into(),
        "allocation:".into(),
        "  actuators:".into(),
        "    - { name: yaw, joints: { joint1: 1.0 }, effort: 2.0e5 }".into(),
        "    - { name: shoulder_a, joints: { joint2: 1.0 }, effort: 6.0e4 }".into(),
        "    - { name: shoulder_b, joints: { joint2: 1.0 }, effort: 6.0e4 }".into(),
        "    - { name: elbow, joints: { joint3: 1.0 }, effort: 1.0e5 }".into(),
    ];
    std::fs::write(&scen, lines.join("\n") + "\n").unwrap();
    let (code, out, err) = run(&["track", scen.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}\n{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("out/summary.json")).unwrap())
            .unwrap();
    let m = &summary["extra"]["tracking"];
    assert_eq!(
        m["actuators"],
        serde_json::json!(["yaw", "shoulder_a", "shoulder_b", "elbow"])
    );
    let at_limit: Vec<f64> = m["time_at_limit"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        at_limit[1] > 0.0 && (at_limit[1] - at_limit[2]).abs() < 1e-9,
        "{at_limit:?}"
    );
    let text = std::fs::read_to_string(dir.join("out/tracking.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = header
        .iter()
        .position(|h| *h == "allocated.joint2")
        .unwrap();
    for l in lines {
        let x: f64 = l.split(',').nth(col).unwrap().parse().unwrap();
        assert!(
            x.abs() <= 1.2e5 * (1.0 + 1e-6),
            "allocated joint2 torque {x}"
        );
    }
}

/// Starts `flexkane ARGS`, waits until its states.csv in `dir` has grown past 20 lines, sends
/// SIGINT (what Ctrl-C does) and returns the exit code and the summary.
fn interrupt(args: &[&str], dir: &Path) -> (i32, serde_json::Value, usize) {
    let mut child = bin().args(args).spawn().unwrap();
    let states = dir.join("states.csv");
    let start = std::time::Instant::now();
    loop {
        let lines = std::fs::read_to_string(&states).map_or(0, |s| s.lines().count());
        if lines > 20 {
            break;
        }
        assert!(start.elapsed().as_secs() < 60, "no rows after 60 s");
        assert!(
            child.try_wait().unwrap().is_none(),
            "ended before the interrupt"
        );
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let code = child.wait().unwrap().code().unwrap_or(-1);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let rows = std::fs::read_to_string(&states).unwrap().lines().count() - 1;
    (code, summary, rows)
}

/// Ctrl-C ends `simulate` and `track` cleanly: exit 4, `summary.json` with stop reason
/// `interrupted` at the time reached, and the rows up to it (one per 5 ms sample, plus the last
/// state reached).
#[test]
fn ctrl_c_stops_simulate_and_track_cleanly() {
    let dir = tmp("ctrlc_simulate");
    let scen = root().join("robots/paper/fall.yaml");
    // RK4 at 2e-5 s: about 2 simulated seconds per wall second, 1000 s would take minutes.
    let (code, summary, rows) = interrupt(
        &[
            "simulate",
            scen.to_str().unwrap(),
            "--integrator",
            "rk4",
            "--step",
            "2e-5",
            "--t-end",
            "1000",
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
            "--no-plots",
        ],
        &dir,
    );
    assert_eq!(code, 4, "{summary}");
    assert_eq!(summary["stop"]["kind"], "interrupted", "{summary}");
    let t = summary["final_time"].as_f64().unwrap();
    assert!(t > 0.1 && t < 1000.0, "{t}");
    let grid = (t / 0.005).floor() as usize + 1;
    assert!(rows == grid || rows == grid + 1, "{rows} rows for t = {t}");

    let dir = tmp("ctrlc_track");
    let scen = root().join("robots/paper/track.yaml");
    let (code, summary, rows) = interrupt(
        &[
            "track",
            scen.to_str().unwrap(),
            "--t-end",
            "5000",
            "--out",
            dir.to_str().unwrap(),
            "--quiet",
        ],
        &dir,
    );
    assert_eq!(code, 4, "{summary}");
    assert_eq!(summary["stop"]["kind"], "interrupted", "{summary}");
    let t = summary["final_time"].as_f64().unwrap();
    assert!(t > 0.0 && t < 5000.0 && rows > 20, "t = {t}, {rows} rows");
}

/// `--atol-scaled F` runs with the absolute tolerance F of each state component's magnitude
/// (recorded as `{"scaled": F}`), a tighter F takes more steps, and it cannot be combined with
/// `--atol` (a usage error, exit 2).
#[test]
fn atol_scaled_sets_the_model_scaled_tolerance() {
    let urdf = root().join("robots/paper/paper.urdf");
    let flex = root().join("robots/paper/paper_flex_defaults.yaml");
    let steps = |f: &str| {
        let dir = tmp(&format!("atol_scaled_{f}"));
        let (code, out, err) = run(&[
            "simulate",
            urdf.to_str().unwrap(),
            "--flex",
            flex.to_str().unwrap(),
            "--motors-locked",
            "--t-end",
            "1",
            "--atol-scaled",
            f,
            "--no-plots",
            "--quiet",
            "--out",
            dir.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}\n{err}");
        let s: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
                .unwrap();
        assert_eq!(
            s["inputs"]["overrides"]["atol"]["scaled"].as_f64(),
            Some(f.parse().unwrap())
        );
        s["integrator"]["accepted_steps"].as_u64().unwrap()
    };
    let (loose, tight) = (steps("1e-3"), steps("1e-5"));
    assert!(tight > loose, "{tight} vs {loose}");
    let (code, _, err) = run(&[
        "simulate",
        urdf.to_str().unwrap(),
        "--atol",
        "1e-8",
        "--atol-scaled",
        "1e-3",
    ]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("cannot be used with"), "{err}");
}
