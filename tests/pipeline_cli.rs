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
