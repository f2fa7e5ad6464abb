//! End to end: the replay of the paper's 10 s fall opened in headless Chromium (software WebGL,
//! SwiftShader), at two times through the URL fragment `#t=`.
//!
//! At each time the page reports from itself (`<pre id=selftest>`, read back with
//! `--dump-dom`) what it drew; the test checks that
//! - WebGL ran, the scene holds the robot's links (base, link1, link2, link3), triangles were
//!   drawn, no script error occurred, and the page opened in at most 2 s;
//! - the drawn tip of each flexible link (the end of its neutral axis as the page deforms its
//!   geometry) is where `states.csv` puts it: the tip in world coordinates from the row's
//!   coordinates (`kane::forward_kinematics`, `kane::tip_deflections`), whose beam-frame
//!   components are the row's `tip.<link>.y|z` columns — to 1 mm; the deflection there is large
//!   (tens of centimetres), so an undeformed drawing would fail; with the paper's linear beam
//!   kinematics (`paper_flex.yaml`) and with the library's default second-order kinematics
//!   (`paper_flex_defaults.yaml`, where the tip also moves back by its foreshortening);
//! - no request left the page: no resource-timing entry and no Content-Security-Policy
//!   violation (the policy is `default-src 'none'`, so a request would be both blocked and
//!   reported);
//! - screenshots at both times are not blank (the robot's shaded surfaces, darker than the
//!   background and the floor grid, cover part of the view) and differ.
//!
//! Then the hostile URDF (`tests/data/replay/hostile.urdf`): the page's title and link list
//! show the script-bearing names as text, no script of theirs ran.
//!
//! Chromium is Debian's `chromium` (or `$FLEXKANE_CHROMIUM`). Without it the test is skipped
//! with a message, unless `FLEXKANE_REQUIRE_CHROMIUM=1` (set by `.ci/run`, which installs it),
//! where its absence is a failure. `harness = false`: the skip message is always printed.
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode};

use flexkane::io::{load_robot, LoadOptions};
use flexkane::kane::{forward_kinematics, tip_deflections, Data};
use flexkane::output::plot::Table;
use nalgebra::{DVector, Vector3};
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn tmp(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn find_chromium() -> Option<PathBuf> {
    if let Some(p) = std::env::var_os("FLEXKANE_CHROMIUM") {
        return Some(PathBuf::from(p));
    }
    let path = std::env::var_os("PATH")?;
    for dir in std::env::split_paths(&path) {
        for name in ["chromium", "chromium-browser"] {
            let p = dir.join(name);
            if p.is_file() {
                return Some(p);
            }
        }
    }
    None
}

/// Run headless Chromium on `url` with `extra` flags; returns stdout.
fn chromium(exe: &Path, url: &str, extra: &[String]) -> String {
    let profile = tmp(&format!("chromium_profile_{}", extra.len()));
    let out = Command::new(exe)
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--use-angle=swiftshader",
            "--enable-unsafe-swiftshader",
            "--disable-background-networking",
            "--disable-component-update",
            "--disable-sync",
            "--no-first-run",
            "--hide-scrollbars",
            "--window-size=1280,800",
            "--virtual-time-budget=3000",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(url)
        .output()
        .expect("chromium runs");
    assert!(
        out.status.success(),
        "chromium failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn unescape_html(s: &str) -> String {
    s.replace("&lt;", "<")
        .replace("&gt;", ">")
        .replace("&quot;", "\"")
        .replace("&#39;", "'")
        .replace("&amp;", "&")
}

/// The page's self-test report at `#t=SECONDS`.
fn self_test(exe: &Path, page: &Path, t: f64) -> (Value, String) {
    let url = format!("file://{}#t={t}", page.display());
    let dom = chromium(exe, &url, &["--dump-dom".to_string()]);
    let start = dom
        .find("<pre id=\"selftest\"")
        .unwrap_or_else(|| panic!("no selftest in the DOM:\n{dom}"));
    let body = &dom[start..];
    let a = body.find('>').unwrap() + 1;
    let b = body.find("</pre>").unwrap();
    let json = unescape_html(&body[a..b]);
    let v: Value = serde_json::from_str(&json)
        .unwrap_or_else(|e| panic!("selftest is not JSON ({e}): {json}"));
    (v, dom)
}

fn screenshot(exe: &Path, page: &Path, t: f64, file: &Path) -> (u32, u32, Vec<u8>) {
    let url = format!("file://{}#t={t}", page.display());
    chromium(exe, &url, &[format!("--screenshot={}", file.display())]);
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(file).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert!(matches!(
        info.color_type,
        png::ColorType::Rgb | png::ColorType::Rgba
    ));
    let ch = if info.color_type == png::ColorType::Rgba {
        4
    } else {
        3
    };
    let rgb: Vec<u8> = buf[..info.buffer_size()]
        .chunks(ch)
        .flat_map(|p| [p[0], p[1], p[2]])
        .collect();
    (info.width, info.height, rgb)
}

/// Fraction of the 3D view's pixels (below the title and info lines, above the controls,
/// outside the tip plot) that are much darker than the page background and the floor grid:
/// the robot's shaded surfaces.
fn robot_pixels(w: u32, h: u32, rgb: &[u8]) -> f64 {
    let (w, h) = (w as usize, h as usize);
    let (mut n, mut total) = (0usize, 0usize);
    for y in 110..h.saturating_sub(60) {
        for x in 0..w {
            if x + 400 > w && y < 190 {
                continue;
            }
            total += 1;
            let p = &rgb[3 * (y * w + x)..3 * (y * w + x) + 3];
            if p.iter().map(|&c| c as u32).sum::<u32>() < 3 * 175 {
                n += 1;
            }
        }
    }
    n as f64 / total.max(1) as f64
}

fn main() -> ExitCode {
    let Some(exe) = find_chromium() else {
        if std::env::var("FLEXKANE_REQUIRE_CHROMIUM").as_deref() == Ok("1") {
            eprintln!("replay_e2e: FAILED: FLEXKANE_REQUIRE_CHROMIUM=1 but no chromium on PATH");
            return ExitCode::FAILURE;
        }
        println!(
            "replay_e2e: SKIPPED: no chromium on PATH (apt-get install chromium, or set \
             FLEXKANE_CHROMIUM; .ci/run installs it and requires this test)"
        );
        return ExitCode::SUCCESS;
    };
    let started = std::time::Instant::now();
    paper_fall(&exe);
    hostile(&exe);
    println!(
        "replay_e2e: ok ({:.1} s, {})",
        started.elapsed().as_secs_f64(),
        exe.display()
    );
    ExitCode::SUCCESS
}

fn simulate(args: &[&str]) {
    let out = Command::new(env!("CARGO_BIN_EXE_flexkane"))
        .current_dir(root())
        .args(args)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn paper_fall(exe: &Path) {
    // The paper's files (linear beam kinematics, eq. 6), 10 s with the rigid ghost.
    check_fall(exe, "paper_flex.yaml", "10", &[2.5, 6.0], true);
    // The library's default second-order kinematics (the tip also moves back along the beam
    // by its foreshortening): the page draws what the library computes.
    check_fall(exe, "paper_flex_defaults.yaml", "3", &[2.5], false);
}

fn check_fall(exe: &Path, flex: &str, t_end: &str, at: &[f64], screenshots: bool) {
    let dir = tmp(&format!("replay_e2e_fall_{flex}"));
    let flex_path = root().join("robots/paper").join(flex);
    simulate(&[
        "simulate",
        "robots/paper/fall.yaml",
        "--flex",
        flex_path.to_str().unwrap(),
        "--t-end",
        t_end,
        "--compare-rigid",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let page = dir.join("replay.html");
    let robot = load_robot(
        &root().join("robots/paper/paper.urdf"),
        &LoadOptions {
            flexibility: Some(flex_path),
            ..Default::default()
        },
    )
    .unwrap();
    let model = robot.model;
    let states = Table::read(dir.join("states.csv")).unwrap();
    let times = states.column("t").unwrap();
    let mut data = Data::new(&model);
    let mut shots = Vec::new();
    for &t in at {
        let (st, _) = self_test(exe, &page, t);
        println!("replay_e2e: {flex}: t = {t} s: {st}");
        assert_eq!(st["t"].as_f64(), Some(t), "{st}");
        assert_eq!(st["webgl"], true, "{st}");
        assert_eq!(st["errors"], serde_json::json!([]), "{st}");
        assert_eq!(
            st["links"],
            serde_json::json!(["base", "link1", "link2", "link3"])
        );
        for l in ["base", "link1", "link2", "link3"] {
            assert!(
                st["drawn_parts"].as_array().unwrap().iter().any(|p| p == l),
                "{l} not drawn: {st}"
            );
        }
        assert!(st["triangles"].as_f64().unwrap() > 1000.0, "{st}");
        assert_eq!(st["resources"], 0, "a request left the page: {st}");
        assert_eq!(st["csp_violations"], 0, "{st}");
        let init_ms = st["init_ms"].as_f64().unwrap();
        assert!(init_ms <= 2000.0, "opening took {init_ms} ms");
        // The expected tips from the row of states.csv at t.
        let row = times.iter().position(|x| (x - t).abs() < 1e-9).unwrap();
        let q = DVector::from_iterator(
            model.dof(),
            model
                .coordinates
                .names
                .iter()
                .map(|n| states.column(n).unwrap()[row]),
        );
        forward_kinematics(&model, &mut data, &q).unwrap();
        for tip in tip_deflections(&model, &q).unwrap() {
            let body = &model.bodies[tip.body];
            let name = &body.links[0].0;
            let modes = body.modes.as_ref().unwrap();
            let axial = tip.displacement_beam.x;
            let y = states.column(&format!("tip.{name}.y")).unwrap()[row];
            let z = states.column(&format!("tip.{name}.z")).unwrap()[row];
            assert!((tip.displacement_beam.y - y).abs() <= 1e-12 * (1.0 + y.abs()));
            assert!((tip.displacement_beam.z - z).abs() <= 1e-12 * (1.0 + z.abs()));
            let pose = data.pose_world(tip.body);
            let rest = modes.origin + modes.axis * modes.length;
            let undeformed = pose.transform_point(&rest.into()).coords;
            let expected = pose
                .transform_point(&(rest + tip.displacement_body).into())
                .coords;
            let drawn = &st["tips"][name.as_str()];
            let drawn = Vector3::new(
                drawn[0].as_f64().unwrap(),
                drawn[1].as_f64().unwrap(),
                drawn[2].as_f64().unwrap(),
            );
            let err = (drawn - expected).norm();
            println!(
                "replay_e2e: {flex}: t = {t} s, {name}: tip drawn {:?}, from states.csv {:?}: \
                 {:.3} mm apart; deflection {:.3} m (axial {:.1} mm)",
                drawn.as_slice(),
                expected.as_slice(),
                err * 1e3,
                (expected - undeformed).norm(),
                axial * 1e3
            );
            assert!(err <= 1e-3, "{name} at t = {t}: drawn tip {err} m off");
            if name == "link2" {
                assert!((expected - undeformed).norm() > 0.05);
            }
        }
        if !screenshots {
            continue;
        }
        let file = dir.join(format!("screenshot_{t}.png"));
        let (w, h, rgb) = screenshot(exe, &page, t, &file);
        let ink = robot_pixels(w, h, &rgb);
        println!(
            "replay_e2e: {}: {w}×{h}, robot on {:.2} % of the view",
            file.display(),
            100.0 * ink
        );
        assert!(ink > 0.002, "{} shows no robot", file.display());
        shots.push(rgb);
    }
    if !screenshots {
        return;
    }
    let differ = shots[0]
        .chunks(3)
        .zip(shots[1].chunks(3))
        .filter(|(a, b)| a != b)
        .count() as f64
        / (shots[0].len() / 3) as f64;
    println!(
        "replay_e2e: the screenshots differ in {:.2} % of pixels",
        100.0 * differ
    );
    assert!(differ > 0.005);
}

fn hostile(exe: &Path) {
    let dir = tmp("replay_e2e_hostile");
    simulate(&[
        "simulate",
        "tests/data/replay/hostile.urdf",
        "--t-end",
        "0.2",
        "--quiet",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let (st, dom) = self_test(exe, &dir.join("replay.html"), 0.1);
    let name = "</script><script>document.title='pwned'</script>";
    assert!(
        st["links"].as_array().unwrap().iter().any(|l| l == name),
        "{st}"
    );
    assert_eq!(st["errors"], serde_json::json!([]), "{st}");
    assert_eq!(st["resources"], 0, "{st}");
    let title =
        unescape_html(&dom[dom.find("<title>").unwrap() + 7..dom.find("</title>").unwrap()]);
    assert_eq!(title, "flexkane replay: <img src=x onerror=alert(2)>");
    // The names are text: the DOM has no element made from them.
    assert!(!dom.contains("<img"), "an element was made from input text");
    assert_eq!(dom.matches("<script").count(), 2);
    println!("replay_e2e: hostile URDF: names shown as text, title {title:?}");
}
