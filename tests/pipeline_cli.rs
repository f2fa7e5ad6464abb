//! The one simulation pipeline through the binary, on the paper's robot:
//! - one stop status for every command: a controller that returns a non-finite output ends
//!   `track` with `{kind: controller_failure}` naming the controller and the joint in
//!   summary.json, and exit code 6;
//! - every command runs every block of a scenario or rejects it: `simulate` given a tracking
//!   scenario exits 3 naming the block and `flexkane track`; `track` rejects `inputs:`;
//! - `track` takes the run overrides `simulate` takes and records them in its summary.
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

/// robots/paper/track.yaml with absolute robot paths, `edit` applied, written to `name`.yaml.
fn track_scenario(name: &str, edit: impl Fn(String) -> String) -> PathBuf {
    let paper = root().join("robots/paper");
    let text = std::fs::read_to_string(paper.join("track.yaml"))
        .unwrap()
        .replace(
            "robot: paper.urdf",
            &format!("robot: {}", paper.join("paper.urdf").display()),
        )
        .replace(
            "flexibility: paper_flex.yaml",
            &format!("flexibility: {}", paper.join("paper_flex.yaml").display()),
        );
    let path = tmp(name).with_extension("yaml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn summary(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap()
}

/// A bandwidth of 1e160 rad/s squares to an infinite gain: the controller's first output is
/// not finite. The run ends at once as a controller failure (not a non-finite state of the
/// robot), summary and exit code saying so.
#[test]
fn a_nan_controller_is_a_controller_failure_in_summary_and_exit_code() {
    let scen = track_scenario("nan_controller", |t| {
        t.replace("bandwidth: 4.0", "bandwidth: 1.0e160")
    });
    let dir = tmp("nan_controller_out");
    let (code, out, err) = run(&[
        "track",
        scen.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 6, "{out}\n{err}");
    assert!(err.contains("controller failure"), "{err}");
    let s = summary(&dir);
    assert_eq!(s["stop"]["kind"], "controller_failure", "{}", s["stop"]);
    assert_eq!(s["stop"]["controller"], "flexible_feedforward");
    assert_eq!(s["stop"]["joint"], "joint1");
    assert_eq!(s["final_time"], 0.0);
}

/// `simulate` given a tracking study does not drop its controller silently: exit 3 naming the
/// blocks and the command that runs them, nothing written.
#[test]
fn simulate_rejects_a_tracking_study_naming_its_blocks_and_track() {
    let dir = tmp("simulate_track_out");
    let scen = root().join("robots/paper/track.yaml");
    let (code, out, err) = run(&[
        "simulate",
        scen.to_str().unwrap(),
        "--out",
        dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(code, 3, "{out}\n{err}");
    assert!(
        err.contains("reference, controller, allocation, thresholds")
            && err.contains("`flexkane simulate` does not run these blocks")
            && err.contains("flexkane track"),
        "{err}"
    );
    assert!(!dir.join("states.csv").exists());
}

/// `track` does not ignore what it cannot run: locked motors and a collision block are exit 3
/// naming the block.
#[test]
fn track_rejects_locked_motors_and_collision_blocks() {
    let with_collision = track_scenario("track_collision", |t| {
        t + "collision: { stop_on_collision: false }\n"
    });
    let (code, _, err) = run(&["track", with_collision.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 3, "{err}");
    assert!(
        err.contains("collision: `flexkane track` does not run this block"),
        "{err}"
    );
    let plain = track_scenario("track_locked", |t| t);
    let (code, _, err) = run(&["track", plain.to_str().unwrap(), "--motors-locked"]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("inputs.motors: locked"), "{err}");
}

/// Every run override of `simulate` works on `track` and is recorded in its summary as
/// `simulate` records it.
#[test]
fn track_takes_each_run_override_and_records_it() {
    let scen = track_scenario("track_overrides", |t| t);
    let cases: Vec<(Vec<&str>, &str, serde_json::Value)> = vec![
        (
            vec!["--integrator", "radau5"],
            "integrator",
            "radau5".into(),
        ),
        (vec!["--rtol", "1e-5"], "rtol", 1e-5.into()),
        (vec!["--atol", "1e-7"], "atol", 1e-7.into()),
        (
            vec!["--integrator", "rk4", "--step", "2e-5"],
            "step",
            2e-5.into(),
        ),
        (vec!["--dt", "0.01"], "dt", 0.01.into()),
        (vec!["--set", "joint2=0.1"], "set.joint2", 0.1.into()),
        (vec!["--tau", "joint1=50"], "tau.joint1", 50.0.into()),
        (
            vec!["--gravity", "0,0,-9.0"],
            "gravity",
            serde_json::json!([0.0, 0.0, -9.0]),
        ),
        (vec!["--no-plots"], "plots", false.into()),
    ];
    for (i, (extra, key, value)) in cases.iter().enumerate() {
        let dir = tmp(&format!("track_override_{i}"));
        let mut args = vec![
            "track",
            scen.to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--t-end",
            "0.2",
            "--quiet",
        ];
        // Plots by default (the first case), else off to keep the test short.
        if i > 0 && *key != "plots" {
            args.push("--no-plots");
        }
        args.extend(extra.iter().copied());
        let (code, out, err) = run(&args);
        assert_eq!(code, 0, "{extra:?}: {out}\n{err}");
        let s = summary(&dir);
        let o = &s["inputs"]["overrides"];
        assert_eq!(&o[key], value, "{extra:?}: {o}");
        assert_eq!(o["t_end"], 0.2);
        assert_eq!(s["final_time"], 0.2, "{extra:?}");
        let settings = &s["inputs"]["integrator"];
        let rows = std::fs::read_to_string(dir.join("states.csv")).unwrap();
        let header: Vec<&str> = rows.lines().next().unwrap().split(',').collect();
        let first: Vec<f64> = rows
            .lines()
            .nth(1)
            .unwrap()
            .split(',')
            .map(|x| x.parse().unwrap())
            .collect();
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        match *key {
            "integrator" => assert_eq!(settings["name"], "radau5"),
            "rtol" => assert_eq!(settings["settings"]["common"]["rtol"], 1e-5),
            "atol" => assert_eq!(settings["settings"]["common"]["atol"], 1e-7),
            "step" => assert_eq!(settings["settings"]["common"]["initial_step"], 2e-5),
            "dt" => assert_eq!(rows.lines().count(), 1 + 21, "0.2 s every 0.01 s"),
            // The start angle, then held in static equilibrium by the controller.
            "set.joint2" => assert!((first[col("joint2")] - 0.1).abs() < 1e-9),
            // The disturbance is in the applied torque on top of the controller's.
            // joint1 (yaw) is at rest on its reference and carries no gravity: the applied
            // torque at t = 0 is the disturbance alone.
            "tau.joint1" => assert!(
                (first[col("tau.joint1")] - 50.0).abs() < 1e-3,
                "{rows:.300}"
            ),
            "plots" => assert!(!dir.join("theta.svg").exists(), "--no-plots"),
            _ => {}
        }
        if i == 0 {
            assert!(dir.join("theta.svg").exists(), "plots by default");
        }
    }
}

/// A closed stdout (`flexkane simulate … | head -1`) ends the command quietly, as Unix tools
/// do: no panic, the exit code of the run, and the files written.
#[test]
fn a_closed_stdout_ends_quietly_and_keeps_the_files() {
    let dir = tmp("closed_stdout_out");
    let mut child = bin()
        .args([
            "simulate",
            root().join("robots/paper/fall.yaml").to_str().unwrap(),
            "--out",
            dir.to_str().unwrap(),
            "--t-end",
            "0.1",
            "--no-plots",
            "--quiet",
        ])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert_eq!(out.status.code(), Some(0), "{err}");
    assert!(dir.join("states.csv").exists() && dir.join("summary.json").exists());
}
