//! flexkane with its default modelling (exact inextensible beam kinematics, clamped-mass modes built
//! for what each link carries, ≤ 3 modes per direction) against a geometrically exact reference:
//! the rigid-finite-element chain of `scripts/reference_chain.py` (MuJoCo; S, 2S, 4S segments,
//! Richardson-extrapolated at the observed order), whose numbers are committed in
//! `tests/fixtures/reference/` with the reference's own error estimate beside every output.
//!
//! Invariant: the flexible-link tip deflections (beam frame, `tip.<link>.y|z`) and the joint
//! angles of a run agree with the converged reference within the stated fraction of each output's
//! peak, over the horizon within which the refined references agree with one another. Each check
//! also asserts that the reference's own error estimate is well below the tolerance, so that the
//! reference is fit to judge.

use std::collections::HashMap;
use std::path::Path;
use std::process::Command;

/// A table read from a CSV file: column name → values.
struct Table {
    columns: HashMap<String, Vec<f64>>,
}

impl Table {
    fn read(path: &Path) -> Table {
        let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{path:?}: {e}"));
        let mut lines = text.lines();
        let header: Vec<String> = lines
            .next()
            .unwrap()
            .split(',')
            .map(|s| s.trim().to_string())
            .collect();
        let mut cols = vec![Vec::new(); header.len()];
        for line in lines.filter(|l| !l.trim().is_empty()) {
            for (i, v) in line.split(',').enumerate() {
                cols[i].push(v.trim().parse::<f64>().unwrap_or(f64::NAN));
            }
        }
        Table {
            columns: header.into_iter().zip(cols).collect(),
        }
    }

    fn col(&self, name: &str) -> &[f64] {
        self.columns
            .get(name)
            .unwrap_or_else(|| panic!("no column {name}"))
    }
}

/// Run `flexkane simulate` with `args` (output every 0.01 s, like the fixtures) and read its
/// states.csv.
fn simulate(name: &str, args: &[&str]) -> Table {
    let root = env!("CARGO_MANIFEST_DIR");
    let out = std::env::temp_dir().join(format!("flexkane_refchain_{name}_{}", std::process::id()));
    let status = Command::new(env!("CARGO_BIN_EXE_flexkane"))
        .current_dir(root)
        .arg("simulate")
        .args(args)
        .args(["--dt", "0.01", "--no-plots", "--quiet", "--out"])
        .arg(&out)
        .status()
        .unwrap();
    assert!(status.success(), "{name}: flexkane simulate failed");
    let t = Table::read(&out.join("states.csv"));
    let _ = std::fs::remove_dir_all(&out);
    t
}

/// Worst |ours − reference| over t ≤ t_max, in % of the reference's peak |value| over the same
/// window, and the reference's own worst error estimate in the same units. (The peak is taken
/// where the error is: beyond its agreement horizon the reference is not converged, and a
/// larger peak there would shrink every percentage.)
fn worst(ours: &Table, reference: &Table, column: &str, t_max: f64) -> (f64, f64) {
    let (t, r, a) = (reference.col("t"), reference.col(column), ours.col(column));
    let ot = ours.col("t");
    let err = reference.columns.get(&format!("err.{column}"));
    let peak = t
        .iter()
        .zip(r)
        .take_while(|(t, _)| **t <= t_max + 1e-9)
        .fold(0.0f64, |m, (_, x)| m.max(x.abs()));
    let (mut e, mut own) = (0.0f64, 0.0f64);
    for i in 0..t.len() {
        if t[i] > t_max + 1e-9 {
            break;
        }
        assert!(
            (ot[i] - t[i]).abs() < 1e-9,
            "{column}: time grids differ at row {i}"
        );
        e = e.max((a[i] - r[i]).abs());
        if let Some(err) = err {
            own = own.max(err[i]);
        }
    }
    (100.0 * e / peak, 100.0 * own / peak)
}

fn fixture(case: &str) -> Table {
    Table::read(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/fixtures/reference")
            .join(format!("{case}.csv")),
    )
}

/// Check every listed column within `tol` % of its peak up to `t_max`; print the table. `case`
/// names the fixture, optionally followed by a label after a space.
fn check(case: &str, ours: &Table, columns: &[&str], t_max: f64, tol: f64) {
    let reference = fixture(case.split(' ').next().unwrap_or(case));
    let mut failures = Vec::new();
    for c in columns {
        let (e, own) = worst(ours, &reference, c, t_max);
        println!("{case:>18} {c:<14} worst error {e:7.3} % of peak (reference's own {own:.3} %), t ≤ {t_max} s");
        if !(e <= tol) || !(own < 0.5 * tol) {
            failures.push(format!(
                "{c}: {e:.3} % (reference {own:.3} %), bound {tol} %"
            ));
        }
    }
    assert!(failures.is_empty(), "{case}: {failures:?}");
}

const PAPER: &[&str] = &[
    "robots/paper/paper.urdf",
    "--flex",
    "robots/paper/paper_flex_defaults.yaml",
];

/// The soft pendulum with the defaults for 1 s (`name` as for [`fall`]).
fn pendulum(name: &str) -> Table {
    simulate(
        name,
        &[
            "robots/soft_pendulum/soft_pendulum.urdf",
            "--flex",
            "robots/soft_pendulum/soft_pendulum_flex.yaml",
            "--t-end",
            "1",
        ],
    )
}

/// The fall with the defaults for 3 s; `name` keeps concurrent tests' output directories apart.
fn fall(name: &str) -> Table {
    simulate(
        name,
        &[
            "robots/paper/fall.yaml",
            "--flex",
            "robots/paper/paper_flex_defaults.yaml",
            "--t-end",
            "3",
        ],
    )
}

#[test]
fn paper_robot_brakes_on_full_gravity_within_1_percent_over_10_s() {
    let mut args = PAPER.to_vec();
    args.extend(["--motors-locked", "--t-end", "10"]);
    let ours = simulate("locked_g1", &args);
    check(
        "paper_locked_g1",
        &ours,
        &["tip.link1.z", "tip.link2.z"],
        10.0,
        1.0,
    );
}

#[test]
fn paper_robot_brakes_on_tenth_gravity_within_half_a_percent_over_10_s() {
    let mut args = PAPER.to_vec();
    args.extend([
        "--motors-locked",
        "--t-end",
        "10",
        "--gravity",
        "0,0,-0.981",
    ]);
    let ours = simulate("locked_g01", &args);
    check(
        "paper_locked_g01",
        &ours,
        &["tip.link1.z", "tip.link2.z"],
        10.0,
        0.5,
    );
}

/// The fall over fall.yaml's 3 s, through the swing under the yaw axis near 1.5 s (tips 15 % of
/// the link length, the free yaw spinning up to 13 rad): every tip component of both links
/// (link 1's y / z, link 2's y / z: 0.08, 0.32, 0.15, 0.52 % of their peaks over the 3 s; the
/// reference's own 0.08, 0.26, 0.31, 0.45 %). It takes both the twist of link 1's cross-sections
/// (it bends in both directions at once) and link 1's modes built for the arm's inertia averaged
/// over joint 2's angle (issue 11 note). The reference is also checked finer: the chains of 12,
/// 24 and 48 segments over these 3 s, extrapolated, agree with the fixture within 0.15 % of
/// every tip's peak (`scripts/reference_chain.py --case paper_fall_g1 --segments 12,24,48
/// --t-end 3 --no-write`).
#[test]
fn paper_fall_within_1_percent_over_its_3_s() {
    check(
        "paper_fall_g1",
        &fall("fall_g1"),
        &["tip.link1.y", "tip.link1.z", "tip.link2.y", "tip.link2.z"],
        3.0,
        1.0,
    );
}

/// The same fall with the default integrator (a scenario without an `integrator` block:
/// radau5 at rtol 1e-2 and `atol: {scaled: 1e-3}`, where `fall.yaml` runs dopri5 at rtol 1e-6):
/// 0.09 / 0.37 / 0.32 / 0.58 % of the tips' peaks over the 3 s (0.08 / 0.32 / 0.13 / 0.56 % at
/// rtol 1e-3).
#[test]
fn paper_fall_with_the_default_integrator_within_1_percent_over_its_3_s() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!(
        "flexkane_refchain_fall_default_{}",
        std::process::id()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let scenario = dir.join("fall_default.yaml");
    std::fs::write(
        &scenario,
        format!(
            "robot: {}\nflexibility: {}\ninitial: {{ q: {{}}, v: {{ joint1: 0.2 }} }}\nduration: 3.0\n",
            root.join("robots/paper/paper.urdf").display(),
            root.join("robots/paper/paper_flex_defaults.yaml").display()
        ),
    )
    .unwrap();
    let ours = simulate("fall_default", &[scenario.to_str().unwrap()]);
    let _ = std::fs::remove_dir_all(&dir);
    check(
        "paper_fall_g1 (default integrator)",
        &ours,
        &["tip.link1.y", "tip.link1.z", "tip.link2.y", "tip.link2.z"],
        3.0,
        1.0,
    );
}

#[test]
fn soft_pendulum_angles_within_2_percent_over_1_s() {
    check(
        "soft_pendulum",
        &pendulum("pendulum"),
        &["joint1", "joint2"],
        1.0,
        2.0,
    );
}

/// The soft pendulum's tips over 1 s with the defaults (3 modes per direction): 1.83 / 1.44 %
/// of their peaks (the reference's own error 0.08 / 0.10 %). With the second-order kinematics
/// they are 2.79 / 2.89 %, and no number of modes brought them under 2 %: the missing part was
/// the foreshortening beyond second order (−⅛∫|w′|⁴ and on), which the exact kinematics carries
/// (`scripts/planar_exact.py`, an independent planar model, gives the same for the fourth-order
/// field with these shapes).
#[test]
fn soft_pendulum_tips_within_2_percent_over_1_s() {
    check(
        "soft_pendulum",
        &pendulum("pendulum_tips"),
        &["tip.link1.z", "tip.link2.z"],
        1.0,
        2.0,
    );
}

/// The soft pendulum with the default model under every adaptive integrator, each at rtol and
/// `atol-scaled` 1e-5 (at its own default tolerance the second-order-accurate structural methods
/// are 7–37 % off, their integration error, and dopri5 2.5 %): all within 2 % of the tips' peaks
/// over 1 s (1.92 / 1.49 % for dopri5, radau5 and rodas, where the integration error is gone;
/// 1.5–1.8 / 0.9–1.0 % for newmark, hht-alpha and generalized-alpha).
#[test]
fn soft_pendulum_under_every_adaptive_integrator() {
    for method in [
        "dopri5",
        "radau5",
        "rodas",
        "newmark",
        "hht-alpha",
        "generalized-alpha",
    ] {
        let ours = simulate(
            &format!("pendulum_{method}"),
            &[
                "robots/soft_pendulum/soft_pendulum.urdf",
                "--flex",
                "robots/soft_pendulum/soft_pendulum_flex.yaml",
                "--t-end",
                "1",
                "--integrator",
                method,
                "--rtol",
                "1e-5",
                "--atol-scaled",
                "1e-5",
            ],
        );
        check(
            &format!("soft_pendulum ({method})"),
            &ours,
            &["joint1", "joint2", "tip.link1.z", "tip.link2.z"],
            1.0,
            2.0,
        );
    }
}

/// The soft pendulum in the small-amplitude regime: a quarter of g gives the same swing (the
/// angles), twice as slow, with tips 4.5× smaller (2 % of the length). With 8 modes per
/// direction on both links the model is within 0.12 / 0.09 % of the chain's tips over the 2 s
/// (the reference's own error: 0.03 / 0.08 %). With the second-order kinematics at full gravity
/// (tips 10 % of the length) even 16 modes stay 2.0 / 2.9 % off over 1 s: an error that grows
/// with the amplitude (the next order of the beam kinematics, issue 11 note), neither the
/// reference nor the basis. With the default 3 modes at g/4: 2.6 / 1.5 % (the clamped basis
/// converges slowly on a free pin).
#[test]
fn soft_pendulum_at_small_amplitude_converges_to_the_chain() {
    let flex = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/soft_pendulum/soft_pendulum_flex.yaml"),
    )
    .unwrap()
    .replace("modes: 3", "modes: 8");
    assert_eq!(
        flex.matches("modes: 8").count(),
        2,
        "both links get 8 modes"
    );
    let path = std::env::temp_dir().join(format!("flexkane_pendulum8_{}.yaml", std::process::id()));
    std::fs::write(&path, flex).unwrap();
    let ours = simulate(
        "pendulum_g4",
        &[
            "robots/soft_pendulum/soft_pendulum.urdf",
            "--flex",
            path.to_str().unwrap(),
            "--gravity",
            "0,0,-2.4525",
            "--t-end",
            "2",
            "--rtol",
            "1e-7",
            "--atol",
            "1e-9",
        ],
    );
    let _ = std::fs::remove_file(&path);
    check(
        "soft_pendulum_g4",
        &ours,
        &["joint1", "joint2", "tip.link1.z", "tip.link2.z"],
        2.0,
        0.4,
    );
}
