//! `replay.html` (`flexkane replay`, and by default beside the plots of `simulate` / `track`):
//! - the paper's 10 s fall gives one self-contained file of at most 5 MB: no URL, no `src=`, no
//!   external style or script; its Content-Security-Policy forbids every request and allows only
//!   the page's own script and style (their SHA-256 hashes match the inlined text); the scene
//!   data hold every frame, the robot's links and the rigid ghost;
//! - `--no-plots` writes no replay; `--max-frames` decimates with the stride recorded;
//! - a hostile URDF (a script in a link name, a mesh path at a local file that is not a mesh)
//!   gives a page whose only scripts are its own two, that holds the name as JSON text only and
//!   none of the file's bytes;
//! - a directory that is not a run gives exit code 3 and names the missing file.
//!
//! The same page opened in a browser is tested in `tests/replay_e2e.rs`.
use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::OnceLock;

use flexkane::output::replay::{base64, sha256};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_flexkane"))
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn run(args: &[&str]) -> (i32, String, String) {
    let out = bin()
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into(),
        String::from_utf8_lossy(&out.stderr).into(),
    )
}

/// The paper's fall, 10 s, with the rigid counterpart (run once for this file's tests).
fn paper_fall() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let d = tmp("replay_paper_fall");
        let (code, out, err) = run(&[
            "simulate",
            "robots/paper/fall.yaml",
            "--t-end",
            "10",
            "--compare-rigid",
            "--quiet",
            "--out",
            d.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}\n{err}");
        assert!(out.contains("replay.html"), "{out}");
        d
    })
}

/// The text between `open` and the next `close`.
fn between<'a>(s: &'a str, open: &str, close: &str) -> &'a str {
    let a = s.find(open).unwrap_or_else(|| panic!("no {open}")) + open.len();
    let b = s[a..].find(close).unwrap() + a;
    &s[a..b]
}

fn scene(html: &str) -> serde_json::Value {
    let data = between(
        html,
        "<script type=\"application/json\" id=\"scene\">",
        "</script>",
    );
    serde_json::from_str(data).unwrap()
}

#[test]
fn paper_fall_replay_is_one_small_self_contained_file() {
    let path = paper_fall().join("replay.html");
    let html = std::fs::read_to_string(&path).unwrap();
    let mb = html.len() as f64 / 1e6;
    println!("{}: {mb:.2} MB", path.display());
    assert!(html.len() <= 5_000_000, "{mb} MB");
    let lower = html.to_ascii_lowercase();
    for bad in [
        "http:", "https:", "//cdn", "src=", "<link", "@import", "url(", "<iframe", "<img",
    ] {
        assert!(!lower.contains(bad), "the page contains {bad:?}");
    }
    // Exactly the page's own two script elements: the JSON data block and the code.
    assert_eq!(lower.matches("<script").count(), 2);
    // The CSP forbids every request and allows exactly the inlined script and style.
    let csp = between(
        &html,
        "<meta http-equiv=\"Content-Security-Policy\" content=\"",
        "\"",
    );
    assert!(csp.starts_with("default-src 'none';"), "{csp}");
    let script = between(&html, "<script>", "</script>");
    let style = between(&html, "<style>", "</style>");
    assert!(script.len() > 10_000 && style.len() > 500);
    assert!(csp.contains(&format!(
        "script-src 'sha256-{}'",
        base64(&sha256(script.as_bytes()))
    )));
    assert!(csp.contains(&format!(
        "style-src 'sha256-{}'",
        base64(&sha256(style.as_bytes()))
    )));
    assert!(!csp.contains("unsafe"), "{csp}");
    let s = scene(&html);
    assert_eq!(s["rows"], 2001);
    assert_eq!(s["frames"], 2001);
    assert_eq!(s["stride"], 1);
    assert_eq!(
        s["links"],
        serde_json::json!(["base", "link1", "link2", "link3"])
    );
    let flex: Vec<&str> = s["flex"]
        .as_array()
        .unwrap()
        .iter()
        .map(|f| f["name"].as_str().unwrap())
        .collect();
    assert_eq!(flex, ["link1", "link2"]);
    assert_eq!(s["ghost"]["frames"], 2001);
    assert!(s["reference"].is_null() && s["collisions"].as_array().unwrap().is_empty());
}

#[test]
fn no_plots_writes_no_replay_and_max_frames_decimates() {
    let d = tmp("replay_no_plots");
    let (code, out, err) = run(&[
        "simulate",
        "robots/paper/fall.yaml",
        "--t-end",
        "1",
        "--no-plots",
        "--quiet",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(d.join("states.csv").is_file());
    assert!(!d.join("replay.html").exists());
    // 201 rows at most 50 frames: stride 5, rows 0, 5, …, 200.
    let f = d.join("small.html");
    let (code, out, err) = run(&[
        "replay",
        d.to_str().unwrap(),
        "--out",
        f.to_str().unwrap(),
        "--max-frames",
        "50",
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(out.contains("stride 5: one in 5 of 201 rows"), "{out}");
    let s = scene(&std::fs::read_to_string(&f).unwrap());
    assert_eq!(
        (s["rows"].as_u64(), s["stride"].as_u64()),
        (Some(201), Some(5))
    );
    assert_eq!(s["frames"], 41);
}

#[test]
fn hostile_urdf_shows_names_as_text_and_embeds_no_file_bytes() {
    let d = tmp("replay_hostile");
    let (code, out, err) = run(&[
        "simulate",
        "tests/data/replay/hostile.urdf",
        "--t-end",
        "0.2",
        "--quiet",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    assert!(
        err.contains("not_a_mesh.stl") && err.contains("drawn as a capsule"),
        "{err}"
    );
    let html = std::fs::read_to_string(d.join("replay.html")).unwrap();
    let secret = std::fs::read_to_string("tests/data/replay/not_a_mesh.stl").unwrap();
    assert!(!html.contains("FLEXKANE-PRIVATE-MARKER-9c41e7"));
    assert!(!html.contains("do-not-leak-3b8f2a"));
    for line in secret.lines() {
        assert!(!html.contains(line.trim()), "the page holds {line:?}");
    }
    let lower = html.to_ascii_lowercase();
    assert_eq!(lower.matches("<script").count(), 2);
    assert_eq!(lower.matches("</script").count(), 2);
    assert!(!lower.contains("<img"));
    // The names are in the data block as JSON strings, intact once parsed.
    let name = "</script><script>document.title='pwned'</script>";
    let s = scene(&html);
    assert_eq!(s["robot"], "<img src=x onerror=alert(2)>");
    assert!(s["links"].as_array().unwrap().iter().any(|l| l == name));
    assert_eq!(s["flex"][0]["name"], name);
    let w = s["warnings"].as_array().unwrap();
    assert!(w
        .iter()
        .any(|w| w.as_str().unwrap().contains("not_a_mesh.stl")));
}

#[test]
fn not_a_run_directory_is_an_input_error() {
    let d = tmp("replay_not_a_run");
    std::fs::create_dir_all(&d).unwrap();
    let (code, _, err) = run(&["replay", d.to_str().unwrap()]);
    assert_eq!(code, 3, "{err}");
    assert!(err.contains("summary.json"), "{err}");
}

/// A run records its working directory, so `flexkane replay` finds the robot, the flexibility
/// and the scenario (all given as relative paths) from any directory.
#[test]
fn replay_runs_from_any_directory() {
    let d = tmp("replay_elsewhere");
    let (code, out, err) = run(&[
        "simulate",
        "robots/paper/paper.urdf",
        "--flex",
        "robots/paper/paper_flex_defaults.yaml",
        "--t-end",
        "0.2",
        "--no-plots",
        "--quiet",
        "--out",
        d.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}\n{err}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("summary.json")).unwrap()).unwrap();
    assert_eq!(
        summary["inputs"]["working_dir"].as_str().map(PathBuf::from),
        Some(PathBuf::from(env!("CARGO_MANIFEST_DIR")))
    );
    let elsewhere = tmp("replay_elsewhere_cwd");
    std::fs::create_dir_all(&elsewhere).unwrap();
    let out = bin()
        .current_dir(&elsewhere)
        .arg("replay")
        .arg(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(d.join("replay.html").is_file());
}
