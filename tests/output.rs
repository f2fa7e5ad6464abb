//! The output layer: what `states.csv`, the other tables, `summary.json` and the plots contain.
//!
//! Invariants checked: the `states.csv` header lists `t`, the coordinates in layout order, their
//! `_dot` rates, `tau.<joint>` for every moving joint (fixed joints excluded), `tip.<link>.y/z`
//! for every flexible link and `energy.total`, for a model with flexible and rigid joints and
//! links; every written number reads back (through the `csv` crate) to the bit-identical `f64`,
//! non-finite values included, and the tip columns equal the dynamics' own
//! `kane::tip_deflections` at the same state; two runs with the same inputs give byte-identical
//! files (CSV and plots); rows are on disk after the writer is dropped by a panicking run, and
//! within a second of wall time while it is still alive; the summary survives a JSON round trip
//! and its energy drift matches a hand computation; the plots of a short simulated fall of the
//! paper's robot (flexible and its rigid counterpart) are structurally valid PNG files (signature,
//! every chunk's CRC, IHDR size, IEND) with far more image data than a blank image of the same
//! size, and well-formed SVG files with one panel per joint and the rigid overlay where (and only where) the
//! rigid file has the column; asking `plot_columns` for a missing column is an error naming it.

mod common;

use std::path::{Path, PathBuf};

use flexkane::kane;
use flexkane::model::*;
use flexkane::output::csv::StatesWriter;
use flexkane::output::plot::{self, PlotOptions, Table};
use flexkane::output::{
    EnergyDrift, Field, Inputs, IntegratorInfo, OutputError, StopReason, Summary, TableWriter,
};
use nalgebra::{DVector, Vector3};

/// A fresh, empty scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR"))
        .join("output-tests")
        .join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn read_csv(path: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let mut r = csv::Reader::from_path(path).unwrap();
    let header = r.headers().unwrap().iter().map(str::to_string).collect();
    let rows = r
        .records()
        .map(|rec| rec.unwrap().iter().map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn strings(v: &[&str]) -> Vec<String> {
    v.iter().map(|s| s.to_string()).collect()
}

/// A flexible link carrying a fixed payload (a body with no coordinate and no actuator), then a
/// rigid joint.
fn payload_model() -> Model {
    let mut b = ModelBuilder::new("payload");
    b.root("base", RigidInertia::zero());
    let j1 = common::flexible(
        Joint::revolute("shoulder", common::at(0.0, 0.0, 0.0), Vector3::z()),
        400.0,
        50.0,
        1e-4,
    );
    b.add_body(
        BodySpec::new("beam", 0, j1, common::rod(1.0, 1.0))
            .with_beam(Beam::along_x(1.0, 50.0, 1.0, 1, 1)),
    );
    b.add_body(BodySpec::new(
        "tool",
        1,
        Joint::fixed("tool_mount", common::at(1.0, 0.0, 0.0)),
        common::rod(0.2, 0.1),
    ));
    b.add_body(BodySpec::new(
        "finger",
        2,
        Joint::revolute("finger_joint", common::at(0.1, 0.0, 0.0), Vector3::y()),
        common::rod(0.1, 0.1),
    ));
    b.build().unwrap()
}

#[test]
fn header_lists_coordinates_rates_torques_tips_and_energy() {
    let model = common::mixed_tree();
    // Written out from the layout rules (motors, joints, modes; y modes before z modes), not
    // copied from the model.
    let coords = [
        "j1.motor", "j4.motor", "j1", "j2", "j3", "j4", "j5", "trunk.y1", "trunk.y2", "trunk.z1",
        "arm_a.y1", "arm_a.z1", "arm_a.z2",
    ];
    assert_eq!(model.coordinates.names, strings(&coords));
    let mut expected = vec!["t".to_string()];
    expected.extend(strings(&coords));
    expected.extend(coords.iter().map(|c| format!("{c}_dot")));
    expected.extend(strings(&["tau.j1", "tau.j2", "tau.j3", "tau.j4", "tau.j5"]));
    expected.extend(strings(&[
        "tip.trunk.y",
        "tip.trunk.z",
        "tip.arm_a.y",
        "tip.arm_a.z",
        "energy.total",
    ]));
    assert_eq!(StatesWriter::header(&model), expected);

    let dir = scratch("header");
    let path = dir.join("states.csv");
    let w = StatesWriter::create(&model, &path).unwrap();
    assert_eq!(w.columns(), expected.as_slice());
    drop(w);
    let (header, rows) = read_csv(&path);
    assert_eq!(header, expected);
    assert!(rows.is_empty());

    // A fixed joint has no coordinate and no torque column; its flexible parent has tips.
    let model = payload_model();
    let expected = strings(&[
        "t",
        "shoulder.motor",
        "shoulder",
        "finger_joint",
        "beam.y1",
        "beam.z1",
        "shoulder.motor_dot",
        "shoulder_dot",
        "finger_joint_dot",
        "beam.y1_dot",
        "beam.z1_dot",
        "tau.shoulder",
        "tau.finger_joint",
        "tip.beam.y",
        "tip.beam.z",
        "energy.total",
    ]);
    assert_eq!(StatesWriter::header(&model), expected);
}

/// One written sample: t, q, v, tau, energy.
type Row = (f64, DVector<f64>, DVector<f64>, DVector<f64>, f64);

/// Rows of random states with the true energy, plus rows with special values.
fn write_states(model: &Model, path: &Path, rows: usize, seed: u64) -> Vec<Row> {
    let mut rng = common::Lcg(seed);
    let mut data = kane::Data::new(model);
    let mut w = StatesWriter::create(model, path).unwrap();
    let mut written = Vec::new();
    for i in 0..rows {
        let (mut q, mut v) = common::random_state(model, &mut rng);
        let mut tau = rng.vector(model.dof(), 50.0);
        let t = i as f64 * 1e-3;
        let mut e = kane::energy(model, &mut data, &q, &v).unwrap().total;
        match i {
            3 => {
                q[0] = 1e-300;
                v[1] = -0.0;
                tau[6] = 2.5e17;
            }
            4 => {
                v[2] = f64::NAN;
                e = f64::INFINITY;
                tau[0] = f64::NEG_INFINITY;
            }
            _ => {}
        }
        w.write_row(t, q.as_slice(), v.as_slice(), tau.as_slice(), e)
            .unwrap();
        written.push((t, q, v, tau, e));
    }
    w.finish().unwrap();
    written
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan())
}

#[test]
fn rows_read_back_to_the_written_values() {
    let model = common::mixed_tree();
    let dir = scratch("round_trip");
    let path = dir.join("states.csv");
    let written = write_states(&model, &path, 40, 7);
    let (header, rows) = read_csv(&path);
    assert_eq!(rows.len(), written.len());
    let n = model.dof();
    // Actuated coordinate of each joint: motor for the flexible j1 and j4, the joint itself for
    // the others (indices from the layout asserted in the header test).
    let actuated = [0, 3, 4, 1, 6];
    for (row, (t, q, v, tau, e)) in rows.iter().zip(&written) {
        let x: Vec<f64> = row.iter().map(|c| c.parse().unwrap()).collect();
        assert_eq!(x.len(), header.len());
        assert!(same(x[0], *t));
        for i in 0..n {
            assert!(
                same(x[1 + i], q[i]),
                "{} = {} vs {}",
                header[1 + i],
                x[1 + i],
                q[i]
            );
            assert!(same(x[1 + n + i], v[i]), "{}", header[1 + n + i]);
        }
        for (k, &c) in actuated.iter().enumerate() {
            assert!(same(x[1 + 2 * n + k], tau[c]), "{}", header[1 + 2 * n + k]);
        }
        let tips: Vec<_> = kane::tip_deflections(&model, q).unwrap().collect();
        assert_eq!(tips.len(), 2);
        for (k, tip) in tips.iter().enumerate() {
            let (y, z) = (x[1 + 2 * n + 5 + 2 * k], x[2 + 2 * n + 5 + 2 * k]);
            let scale = tip.displacement_beam.norm().max(1e-300);
            assert!(
                (y - tip.displacement_beam.y).abs() <= 1e-13 * scale,
                "tip y {y} vs {}",
                tip.displacement_beam.y
            );
            assert!(
                (z - tip.displacement_beam.z).abs() <= 1e-13 * scale,
                "tip z {z} vs {}",
                tip.displacement_beam.z
            );
        }
        assert!(same(*x.last().unwrap(), *e));
    }
    // The special values are written in their documented forms.
    let text = std::fs::read_to_string(&path).unwrap();
    let line4: Vec<&str> = text.lines().nth(4).unwrap().split(',').collect();
    assert_eq!(line4[1], "1e-300");
    assert_eq!(line4[1 + n + 1], "-0");
    assert_eq!(line4[1 + 2 * n + 4], "2.5e17");
    let line5: Vec<&str> = text.lines().nth(5).unwrap().split(',').collect();
    assert_eq!(line5[1 + n + 2], "NaN");
    assert_eq!(line5[1 + 2 * n], "-inf");
    assert_eq!(*line5.last().unwrap(), "inf");
}

#[test]
fn same_inputs_give_byte_identical_files() {
    let model = common::mixed_tree();
    let dir = scratch("identical");
    write_states(&model, &dir.join("a.csv"), 25, 11);
    write_states(&model, &dir.join("b.csv"), 25, 11);
    let (a, b) = (
        std::fs::read(dir.join("a.csv")).unwrap(),
        std::fs::read(dir.join("b.csv")).unwrap(),
    );
    assert!(a.len() > 25 * 100);
    assert_eq!(a, b);
}

#[test]
fn wrong_lengths_are_errors_and_write_nothing() {
    let model = common::mixed_tree();
    let dir = scratch("lengths");
    let path = dir.join("states.csv");
    let mut w = StatesWriter::create(&model, &path).unwrap();
    let n = model.dof();
    let (q, short) = (vec![0.0; n], vec![0.0; n - 1]);
    let err = w.write_row(0.0, &q, &q, &short, 0.0).unwrap_err();
    assert!(
        matches!(err, OutputError::Length { what: "tau", expected, got, .. } if expected == n && got == n - 1)
    );
    assert!(
        err.to_string().contains("tau has 12 entries, expected 13"),
        "{err}"
    );
    assert!(w.write_row(0.0, &short, &q, &q, 0.0).is_err());
    assert_eq!(w.rows(), 0);
    w.write_row(0.0, &q, &q, &q, 0.0).unwrap();
    assert_eq!(w.finish().unwrap().rows, 1);
    assert_eq!(read_csv(&path).1.len(), 1);
}

#[test]
fn rows_survive_a_run_that_panics() {
    let model = common::mixed_tree();
    let dir = scratch("panic");
    let path = dir.join("states.csv");
    let (m, p) = (model.clone(), path.clone());
    // A "run" that writes 200 rows and then fails hard, without finishing the writer.
    let result = std::thread::spawn(move || {
        let mut w = StatesWriter::create(&m, &p).unwrap();
        let x = vec![0.5; m.dof()];
        for i in 0..200 {
            w.write_row(i as f64 * 0.01, &x, &x, &x, -1.0).unwrap();
        }
        panic!("integrator blew up");
    })
    .join();
    assert!(result.is_err());
    let (_, rows) = read_csv(&path);
    assert_eq!(rows.len(), 200);
    assert_eq!(rows[199][0], (199.0 * 0.01_f64).to_string());
}

#[test]
fn rows_reach_the_disk_within_a_second_while_the_writer_lives() {
    let model = common::mixed_tree();
    let dir = scratch("interval");
    let path = dir.join("states.csv");
    let created = std::time::Instant::now();
    let mut w = StatesWriter::create(&model, &path).unwrap();
    let x = vec![0.25; model.dof()];
    for i in 0..10 {
        w.write_row(i as f64, &x, &x, &x, 3.0).unwrap();
    }
    // Ten short rows sit in the 64 KiB buffer (unless a stalled machine took a second already).
    if created.elapsed() < std::time::Duration::from_millis(900) {
        assert_eq!(read_csv(&path).1.len(), 0);
    }
    std::thread::sleep(std::time::Duration::from_millis(1100));
    w.flush_if_due().unwrap();
    assert_eq!(read_csv(&path).1.len(), 10);
    for i in 10..20 {
        w.write_row(i as f64, &x, &x, &x, 3.0).unwrap();
    }
    std::thread::sleep(std::time::Duration::from_millis(1100));
    // The next row itself triggers the flush.
    w.write_row(20.0, &x, &x, &x, 3.0).unwrap();
    assert_eq!(read_csv(&path).1.len(), 21);
    drop(w);
}

#[test]
fn writer_tracks_energy_drift_and_tip_maxima() {
    let mut b = ModelBuilder::new("one");
    b.root("base", RigidInertia::zero());
    b.add_body(
        BodySpec::new(
            "arm",
            0,
            Joint::revolute("j", common::at(0.0, 0.0, 0.0), Vector3::z()),
            common::rod(1.0, 2.0),
        )
        .with_beam(Beam::along_x(2.0, 10.0, 0.5, 1, 1)),
    );
    let model = b.build().unwrap();
    assert_eq!(model.coordinates.names, strings(&["j", "arm.y1", "arm.z1"]));
    let dir = scratch("drift");
    let mut w = StatesWriter::create(&model, dir.join("states.csv")).unwrap();
    let zero = [0.0; 3];
    // With the default normalization a modal coordinate is the tip deflection of its mode, so
    // the tip is (y1, z1).
    let samples = [
        (0.0, 0.0, 0.0, 10.0),
        (0.1, 0.03, -0.04, 10.5),
        (0.2, -0.06, 0.0, 9.0),
        (0.3, f64::NAN, 0.0, f64::NAN),
        (0.4, 0.01, 0.02, 9.8),
    ];
    for (t, y, z, e) in samples {
        w.write_row(t, &[0.0, y, z], &zero, &zero, e).unwrap();
    }
    let totals = w.finish().unwrap();
    assert_eq!(totals.rows, 5);
    let d = totals.energy_drift.unwrap();
    assert_eq!((d.initial, d.final_, d.max_abs_drift), (10.0, 9.8, 1.0));
    assert!((d.max_rel_drift.unwrap() - 0.1).abs() < 1e-15);
    assert_eq!(EnergyDrift::of_series(samples.iter().map(|s| s.3)), Some(d));
    let tip = &totals.max_tip[0];
    assert_eq!(tip.link, "arm");
    assert!(
        (tip.max_norm - 0.06).abs() < 1e-12 && tip.t_max_norm == 0.2,
        "{tip:?}"
    );
    assert!(
        (tip.max_abs_y - 0.06).abs() < 1e-12 && (tip.max_abs_z - 0.04).abs() < 1e-12,
        "{tip:?}"
    );
    let (header, rows) = read_csv(&dir.join("states.csv"));
    let col = header.iter().position(|h| h == "tip.arm.y").unwrap();
    let y: f64 = rows[1][col].parse().unwrap();
    assert!((y - 0.03).abs() < 1e-12, "tip.arm.y = {y}");
}

#[test]
fn table_writer_quotes_text_and_checks_widths() {
    let dir = scratch("table");
    let path = dir.join("collisions.csv");
    let mut w = TableWriter::create(&path, &["t", "link_a", "link_b", "depth", "step"]).unwrap();
    w.write_row(&[
        Field::F64(0.125),
        "forearm".into(),
        "wall, north \"A\"".into(),
        1.5e-7.into(),
        42_u64.into(),
    ])
    .unwrap();
    w.write_row(&[
        Field::F64(0.25),
        "base".into(),
        "floor".into(),
        Field::F64(0.0),
        Field::I64(-1),
    ])
    .unwrap();
    let err = w.write_row(&[Field::F64(1.0)]).unwrap_err();
    assert!(
        err.to_string().contains("row has 1 entries, expected 5"),
        "{err}"
    );
    assert!(w.write_f64_row(&[1.0, 2.0]).is_err());
    assert_eq!(w.finish().unwrap(), 2);
    let (header, rows) = read_csv(&path);
    assert_eq!(header, strings(&["t", "link_a", "link_b", "depth", "step"]));
    assert_eq!(
        rows[0],
        strings(&["0.125", "forearm", "wall, north \"A\"", "1.5e-7", "42"])
    );
    assert_eq!(rows[1], strings(&["0.25", "base", "floor", "0", "-1"]));
}

#[test]
fn summary_round_trips_through_json() {
    let model = common::paper(2, false);
    let inputs = Inputs {
        robot: "robots/paper/paper.urdf".into(),
        flexibility: Some("robots/paper/flex.yaml".into()),
        scenario: Some("robots/paper/fall.yaml".into()),
        integrator: IntegratorInfo {
            name: "radau5".into(),
            settings: serde_json::json!({ "rtol": 1e-6, "atol": 1e-9 }),
        },
        overrides: serde_json::Map::new(),
        working_dir: Some("/home/user/flexkane".into()),
    };
    let mut s = Summary::new(inputs, &model);
    assert_eq!(
        (
            s.model.dof,
            s.model.joints,
            s.model.flexible_joints,
            s.model.flexible_links,
            s.model.modes
        ),
        (14, 3, 3, 2, 8)
    );
    s.integrator.accepted_steps = 1234;
    s.integrator.newton_iterations = 4000;
    s.wall_time = 0.42;
    s.final_time = 3.25;
    s.stop = StopReason::NonFinite {
        component: "link2.z1_dot".into(),
        t: None,
        message: None,
    };
    s.energy_drift = EnergyDrift::of_series([100.0, 100.001, 99.998]);
    s.extra.thresholds_exceeded = Some(vec!["rms_error.joint2: 0.02 > threshold 0.01".into()]);
    let dir = scratch("summary");
    let path = dir.join("summary.json");
    s.write(&path).unwrap();
    let back = Summary::read(&path).unwrap();
    assert_eq!(back, s);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    assert_eq!(
        json["stop"],
        serde_json::json!({ "kind": "non_finite", "component": "link2.z1_dot" })
    );
    assert_eq!(json["energy_drift"]["final"], 99.998);
    assert_eq!(json["inputs"]["integrator"]["settings"]["rtol"], 1e-6);
    assert_eq!(json["version"], env!("CARGO_PKG_VERSION"));
    assert!(json["inputs"].get("overrides").is_none());
    let completed = serde_json::to_value(StopReason::Completed).unwrap();
    assert_eq!(completed, serde_json::json!({ "kind": "completed" }));
    let collision: StopReason = serde_json::from_str(
        r#"{"kind":"collision","link_a":"link3","link_b":"floor","depth":0.002}"#,
    )
    .unwrap();
    assert_eq!(
        collision,
        StopReason::Collision {
            link_a: "link3".into(),
            link_b: "floor".into(),
            depth: 0.002
        }
    );
    assert!(matches!(
        Summary::read(dir.join("missing.json")),
        Err(OutputError::Io { .. })
    ));
}

/// Simulates `model` released from rest at `q0` (motors equal to their joints) with the tests'
/// RK4 and writes a states file sampled every `dt`.
fn fall(model: &Model, set: &[(&str, f64)], t_end: f64, dt: f64, h: f64, path: &Path) {
    let n = model.dof();
    let mut q = DVector::zeros(n);
    for (name, value) in set {
        for c in [name.to_string(), format!("{name}.motor")] {
            if let Some(i) = model.coordinates.index(&c) {
                q[i] = *value;
            }
        }
    }
    let mut v = DVector::zeros(n);
    let tau = DVector::zeros(n);
    let mut data = kane::Data::new(model);
    let mut w = StatesWriter::create(model, path).unwrap();
    let steps = (dt / h).round() as usize;
    let samples = (t_end / dt).round() as usize;
    for k in 0..=samples {
        if k > 0 {
            common::rk4(model, &mut q, &mut v, &tau, h, steps);
        }
        let e = kane::energy(model, &mut data, &q, &v).unwrap().total;
        w.write_row(k as f64 * dt, q.as_slice(), v.as_slice(), tau.as_slice(), e)
            .unwrap();
    }
    w.finish().unwrap();
}

const CRC_POLY: u32 = 0xEDB8_8320;

fn crc32(bytes: &[u8]) -> u32 {
    let mut c = 0xFFFF_FFFF_u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 == 1 {
                (c >> 1) ^ CRC_POLY
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// Checks the PNG structure (signature, every chunk's CRC, IHDR first, IDAT present, IEND last)
/// and returns (width, height, compressed image bytes).
fn png_info(path: &Path) -> (u32, u32, usize) {
    let b = std::fs::read(path).unwrap();
    assert_eq!(
        &b[..8],
        b"\x89PNG\r\n\x1a\n",
        "{}: not a PNG",
        path.display()
    );
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    let (mut pos, mut kinds, mut idat) = (8, Vec::new(), 0);
    while pos < b.len() {
        let len = be(pos) as usize;
        let kind = &b[pos + 4..pos + 8];
        assert_eq!(
            crc32(&b[pos + 4..pos + 8 + len]),
            be(pos + 8 + len),
            "{}: bad CRC",
            path.display()
        );
        if kind == b"IDAT" {
            idat += len;
        }
        kinds.push(kind.to_vec());
        pos += 12 + len;
    }
    assert_eq!(pos, b.len());
    assert_eq!(kinds.first().unwrap(), b"IHDR");
    assert_eq!(kinds.last().unwrap(), b"IEND");
    assert!(idat > 0);
    (be(16), be(20), idat)
}

/// Compressed size of a blank white PNG of this size, drawn by the same backend.
fn blank_png_idat(dir: &Path, size: (u32, u32)) -> usize {
    use plotters::prelude::*;
    let path = dir.join("blank.png");
    {
        let root = BitMapBackend::new(&path, size).into_drawing_area();
        root.fill(&WHITE).unwrap();
        root.present().unwrap();
    }
    png_info(&path).2
}

#[test]
fn plots_of_the_paper_fall_are_valid_images() {
    let model = common::paper(1, false);
    let rigid = model.rigid_counterpart();
    let dir = scratch("plots");
    let (flex_csv, rigid_csv) = (dir.join("states.csv"), dir.join("states_rigid.csv"));
    let pose = [("joint2", 0.3), ("joint3", -0.2)];
    fall(&model, &pose, 0.2, 2e-3, 1e-4, &flex_csv);
    fall(&rigid, &pose, 0.2, 2e-3, 1e-4, &rigid_csv);
    let table = Table::read(&flex_csv).unwrap();
    assert_eq!(table.rows(), 101);
    assert_eq!(table.joints(), vec!["joint1", "joint2", "joint3"]);
    assert_eq!(table.flexible_links(), vec!["link1", "link2"]);
    // The fall moves the links and bends link 2: the figures have something to show.
    let th2 = table.column("joint2").unwrap();
    assert!(
        (th2[100] - th2[0]).abs() > 1e-3,
        "joint2 moved {}",
        th2[100] - th2[0]
    );
    assert!(table
        .column("tip.link2.z")
        .unwrap()
        .iter()
        .any(|z| z.abs() > 1e-5));

    let out = dir.join("figures");
    std::fs::create_dir_all(&out).unwrap();
    let opts = PlotOptions::for_model(&model);
    let files = plot::plot_states(&flex_csv, Some(&rigid_csv), &out, &opts).unwrap();
    let names: Vec<String> = files
        .iter()
        .map(|f| f.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    let stems = ["theta", "theta_dot", "tip_link1", "tip_link2"];
    let expected: Vec<String> = stems
        .iter()
        .flat_map(|s| [format!("{s}.png"), format!("{s}.svg")])
        .collect();
    assert_eq!(names, expected);

    // theta and theta_dot: three panels of 300 px under a 50 px title; tip figures: 2 × 2.
    let blank = blank_png_idat(&dir, (1000, 950));
    for stem in ["theta", "theta_dot"] {
        let (w, h, idat) = png_info(&out.join(format!("{stem}.png")));
        assert_eq!((w, h), (1000, 950));
        assert!(
            idat > 5 * blank,
            "{stem}.png: {idat} bytes of image data, a blank image has {blank}"
        );
    }
    for stem in ["tip_link1", "tip_link2"] {
        let (w, h, _) = png_info(&out.join(format!("{stem}.png")));
        assert_eq!((w, h), (1000, 650));
    }

    let svg = |stem: &str| std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap();
    let rigid_color = "#C8281E";
    // Every SVG is well-formed XML with an <svg> root of the figure's size.
    for (stem, height) in [
        ("theta", "950"),
        ("theta_dot", "950"),
        ("tip_link1", "650"),
        ("tip_link2", "650"),
    ] {
        let text = svg(stem);
        let doc = roxmltree::Document::parse(&text).unwrap_or_else(|e| panic!("{stem}.svg: {e}"));
        let root = doc.root_element();
        assert_eq!(root.tag_name().name(), "svg");
        assert_eq!(
            (root.attribute("width"), root.attribute("height")),
            (Some("1000"), Some(height)),
            "{stem}"
        );
        assert!(
            root.descendants()
                .filter(|n| n.has_tag_name("polyline"))
                .count()
                > 10,
            "{stem}: no lines"
        );
    }
    let theta = svg("theta");
    for k in ["₁", "₂", "₃"] {
        assert_eq!(
            theta.matches(&format!("Time history of θ{k}")).count(),
            1,
            "panel θ{k}"
        );
    }
    // Rigid overlay: dashed, so many short polylines in the rigid colour, in every joint panel.
    assert!(
        theta.matches(rigid_color).count() > 30,
        "rigid overlay missing"
    );
    let text_lines = |svg: &str, text: &str| svg.lines().filter(|l| l.trim() == text).count();
    assert_eq!(text_lines(&theta, "rigid"), 3, "one legend entry per panel");
    let dot = svg("theta_dot");
    assert!(dot.contains("dθ₂/dt [rad/s]") && dot.contains("t [s]"));
    // The rigid file has no tip columns: nothing of it in the tip figures.
    let tip = svg("tip_link2");
    assert!(!tip.contains(rigid_color));
    for title in [
        "Tip deflection y",
        "Tip deflection z",
        "Tip deflection velocity y",
        "Tip deflection velocity z",
    ] {
        assert_eq!(text_lines(&tip, title), 1, "{title}");
    }

    // The same inputs draw the same bytes.
    let again = dir.join("again");
    std::fs::create_dir_all(&again).unwrap();
    plot::plot_states(&flex_csv, Some(&rigid_csv), &again, &opts).unwrap();
    for name in &expected {
        assert_eq!(
            std::fs::read(out.join(name)).unwrap(),
            std::fs::read(again.join(name)).unwrap(),
            "{name}"
        );
    }

    // Any columns, one panel each.
    let files = plot::plot_columns(
        &flex_csv,
        &["joint2.motor", "link2.z1_dot"],
        &out.join("custom"),
    )
    .unwrap();
    assert_eq!(files, vec![out.join("custom.png"), out.join("custom.svg")]);
    assert_eq!(png_info(&files[0]).0, 1000);
    assert_eq!(
        text_lines(&svg("custom"), "link2.z1_dot"),
        2,
        "panel title and axis label"
    );
}

#[test]
fn a_missing_column_is_an_error_naming_it() {
    let model = common::paper(1, false);
    let dir = scratch("missing");
    let path = dir.join("states.csv");
    write_states(&model, &path, 3, 5);
    let err = plot::plot_columns(&path, &["joint1", "joint9_dot"], &dir.join("x")).unwrap_err();
    match &err {
        OutputError::MissingColumn {
            column, available, ..
        } => {
            assert_eq!(column, "joint9_dot");
            assert!(available.contains("joint1_dot"));
        }
        other => panic!("unexpected error {other:?}"),
    }
    let msg = err.to_string();
    assert!(
        msg.contains("no column \"joint9_dot\"") && msg.contains("states.csv"),
        "{msg}"
    );
    assert!(!dir.join("x.png").exists());
    assert!(matches!(
        plot::plot_columns(&path, &[] as &[&str], &dir.join("x")),
        Err(OutputError::NothingToPlot { .. })
    ));
}

#[test]
fn a_row_cut_short_by_a_killed_run_is_dropped_and_bad_cells_are_named() {
    let model = common::paper(1, false);
    let dir = scratch("truncated");
    let path = dir.join("states.csv");
    write_states(&model, &path, 6, 3);
    let mut text = std::fs::read_to_string(&path).unwrap();
    text.push_str("0.006,1.5,2.");
    std::fs::write(&path, &text).unwrap();
    let table = Table::read(&path).unwrap();
    assert_eq!(table.rows(), 6);
    plot::plot_columns(&path, &["joint1"], &dir.join("j1")).unwrap();

    std::fs::write(&path, "t,a\n0,1\n0.1,x1\n").unwrap();
    let err = Table::read(&path).unwrap_err();
    assert!(
        err.to_string()
            .contains("line 3, column \"a\": \"x1\" is not a number"),
        "{err}"
    );
}
