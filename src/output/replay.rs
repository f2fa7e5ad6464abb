//! `replay.html`: a run shown in 3D, as one self-contained HTML file (the `flexkane replay`
//! command, and by default beside the plots of every `simulate` and `track` run).
//!
//! [`write_replay`] reads a run directory — `summary.json` for the robot, flexibility and scenario
//! paths, `states.csv`, and when present `rigid/states.csv`, `collisions.csv` and
//! `tracking.csv` — loads the model again, and computes per displayed frame, with the library's
//! kinematics ([`crate::kane::forward_kinematics`], [`crate::kane::Data::pose_world`]) and the
//! links' modal data ([`BeamModes::displacement`], [`BeamModes::rotation`]):
//! - the world pose of every body (position \[m\], unit quaternion), in the world frame;
//! - for every flexible link, at `stations` equally spaced points `x_s` of its neutral axis, the
//!   elastic displacement \[m\] and the small rotation vector \[rad\] of the cross-section, in the
//!   body frame;
//! - the rigid counterpart's body poses (`rigid/`), the reference's tool point (`tracking.csv`:
//!   the rigid model at the reference joint angles), the contacts of `collisions.csv`.
//!
//! The page (`assets/replay/`, a small hand-written WebGL renderer, no dependency) draws each
//! body's geometry — URDF visual meshes (STL, OBJ, COLLADA through [`crate::collision::load_mesh`]),
//! primitives, or a capsule along the link's axis when it has none — and bends a flexible link's
//! geometry vertex by vertex along the deflected neutral axis: a vertex at body-frame point `P`
//! with projection `x` on the axis goes to `x0(x) + m·d(x) + exp(m·r(x))·(P − x0(x))`, with `d`,
//! `r` interpolated linearly between the two neighbouring stations and `m` the magnification
//! (×1, ×5, ×20); at `m = 1` and at a station this is exactly the library's beam kinematics.
//!
//! # Safety of the file
//! Meshes are embedded as parsed vertices and triangles, never as file bytes (a path that is not
//! a readable mesh is drawn as a capsule, with a warning that names the path but not the
//! parser's message); every string from the inputs is inside one JSON data block with `<`, `>`
//! and `&` escaped, and the page puts strings into the DOM with `textContent` only; a
//! `Content-Security-Policy` of `default-src 'none'` with the hashes of the page's own script and
//! style forbids any request and any other script.

use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use nalgebra::{DVector, Isometry3, Translation3, UnitQuaternion, Vector3};
use serde_json::{json, Value};

use super::summary::Summary;
use super::table::Table;
use super::OutputError;
use crate::collision::{load_mesh, CollisionEnv, ObstacleShape, TriangleMesh};
use crate::io::{load_robot, resolve_mesh_path, LoadError, LoadOptions, LoadedRobot};
use crate::model::{BeamModes, GeometryModel, GeometryObject, GeometryRole, Model, Shape};

/// Default file name of the replay in a run directory.
pub const REPLAY_HTML: &str = "replay.html";

const TEMPLATE_HTML: &str = include_str!("../../assets/replay/replay.html");
const TEMPLATE_JS: &str = include_str!("../../assets/replay/replay.js");
const TEMPLATE_CSS: &str = include_str!("../../assets/replay/replay.css");

/// Options of [`write_replay`].
#[derive(Clone, Debug)]
pub struct ReplayOptions {
    /// Output file; default `RUN_DIR/replay.html`.
    pub out: Option<PathBuf>,
    /// Directories searched for `package://` mesh URIs, before the scenario's own.
    pub package_paths: Vec<PathBuf>,
    /// At most this many frames are embedded; longer runs are decimated with a constant stride
    /// (stated on the page). Default 4000.
    pub max_frames: usize,
    /// Stations per flexible link along its neutral axis (both ends included). Default 17.
    pub stations: usize,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        ReplayOptions {
            out: None,
            package_paths: Vec::new(),
            max_frames: 4000,
            stations: 17,
        }
    }
}

/// What [`write_replay`] wrote.
#[derive(Clone, Debug)]
pub struct ReplayReport {
    /// The HTML file.
    pub path: PathBuf,
    /// Its size \[bytes\].
    pub bytes: usize,
    /// Rows of `states.csv`.
    pub rows: usize,
    /// Frames embedded.
    pub frames: usize,
    /// Decimation stride (1: every row).
    pub stride: usize,
    /// Problems that did not stop the replay (unreadable meshes, missing optional files).
    pub warnings: Vec<String>,
}

/// A replay that could not be built.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// A file of the run could not be read.
    #[error("{0}")]
    Output(#[from] OutputError),
    /// The robot recorded in the summary did not load.
    #[error("{0}")]
    Load(#[from] LoadError),
    /// The robot file recorded in `summary.json` (`inputs.robot`) is not there.
    #[error(
        "{}: the robot {} recorded in inputs.robot is not found (relative paths resolve \
         against inputs.working_dir, or the current directory when that is not recorded)",
        summary.display(),
        robot.display()
    )]
    RobotNotFound {
        /// The run's `summary.json`.
        summary: PathBuf,
        /// The robot path it records, resolved as the replay looked for it.
        robot: PathBuf,
    },
    /// `states.csv` has a header but no rows.
    #[error("{}: no rows: nothing to replay", path.display())]
    NoRows {
        /// The states file.
        path: PathBuf,
    },
    /// A table of the run lacks a column the replay reads (e.g. `t`).
    #[error("{}: no column \"{column}\"", path.display())]
    MissingColumn {
        /// The table's file.
        path: PathBuf,
        /// The column looked for.
        column: String,
    },
    /// A states table lacks the column of a coordinate of the robot (the robot or its
    /// flexibility file changed after the run).
    #[error(
        "{}: no column \"{coordinate}\" for coordinate {coordinate} of the robot (was the robot \
         or its flexibility file changed after the run?)",
        path.display()
    )]
    MissingCoordinate {
        /// The table's file.
        path: PathBuf,
        /// The coordinate's name (also the column looked for).
        coordinate: String,
    },
    /// A CSV file of the run (`collisions.csv`, `tracking.csv`) could not be parsed.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The parser's error (carries the line).
        source: ::csv::Error,
    },
    /// A row of a CSV file of the run has a field that is not a number where one is needed.
    #[error("{}:{line}: {problem}", path.display())]
    BadRow {
        /// The file.
        path: PathBuf,
        /// The row's line in the file (the header is line 1).
        line: usize,
        /// What is wrong, e.g. `t is not a number`.
        problem: String,
    },
    /// The recorded states do not fit the robot (a dynamics evaluation refused them).
    #[error("{0}")]
    Dynamics(#[from] crate::kane::DynamicsError),
}

/// Build the replay of the run in `run_dir` and write it (see the [module docs](self)).
pub fn write_replay(run_dir: &Path, opts: &ReplayOptions) -> Result<ReplayReport, ReplayError> {
    let (html, mut report) = build_replay(run_dir, opts)?;
    let path = opts
        .out
        .clone()
        .unwrap_or_else(|| run_dir.join(REPLAY_HTML));
    std::fs::write(&path, &html).map_err(|source| OutputError::Io {
        path: path.clone(),
        source,
    })?;
    report.path = path;
    Ok(report)
}

/// Build the replay page of the run in `run_dir` without writing it: the HTML text and the report
/// (whose `path` is the default output path).
pub fn build_replay(
    run_dir: &Path,
    opts: &ReplayOptions,
) -> Result<(String, ReplayReport), ReplayError> {
    let mut warnings = Vec::new();
    let summary = Summary::read(run_dir.join(super::SUMMARY_JSON))?;
    let run = load_run_robot(run_dir, &summary, opts, &mut warnings)?;
    let robot = &run.robot;
    let model = &robot.model;

    let states = Table::read(run_dir.join(super::STATES_CSV))?;
    let frames = pick_frames(&states, opts.max_frames)?;
    let (geometry, drawn_links) = robot_geometry(robot, &run.package_paths, &mut warnings);

    let stations = opts.stations.max(2);
    let flex = flexible_links(model);
    let flex_json = flexible_links_json(model, &flex, stations);
    let (poses, sections) = frame_kinematics(model, &states, &frames.picked, &flex, stations)?;
    let tips = tip_deflections(model, &states, &flex, &frames.picked, &mut warnings);
    let ghost = rigid_ghost(model, run_dir, &frames.times)?;
    let collisions = read_collisions(
        &run_dir.join("collisions.csv"),
        &frames.times,
        &mut warnings,
    )?;
    // The tracking reference's tool point.
    let reference = read_reference(
        model,
        &run_dir.join("tracking.csv"),
        &frames.times,
        &mut warnings,
    )?;
    let obstacles = run
        .scenario
        .as_ref()
        .map(|s| obstacles(s, robot_scale(model), &run.package_paths, &mut warnings))
        .unwrap_or_default();

    let scene = json!({
        "format": 1,
        "robot": model.name,
        "run": run_dir.display().to_string(),
        "integrator": summary.inputs.integrator.name,
        "final_time": summary.final_time,
        "stop": summary.stop.to_string(),
        "rows": frames.rows,
        "stride": frames.stride,
        "frames": frames.picked.len(),
        "times": b64_f64(&frames.times),
        "bodies": model.bodies.iter().enumerate().map(|(i, b)| json!({
            "name": b.name,
            "links": b.links.iter().map(|(n, _)| n.as_str()).collect::<Vec<_>>(),
            "parent": b.parent,
            "flexible": flex.iter().any(|(k, _)| *k == i),
        })).collect::<Vec<_>>(),
        "links": drawn_links,
        "geometry": geometry.iter().map(GeometryOut::to_json).collect::<Vec<_>>(),
        "flex": flex_json,
        "poses": b64_f32(&poses),
        "sections": b64_f32(&sections),
        "tips": tips,
        "ghost": ghost,
        "collisions": collisions,
        "reference": reference,
        "obstacles": obstacles,
        "warnings": warnings,
    });
    let html = render_html(&scene);
    let bytes = html.len();
    Ok((
        html,
        ReplayReport {
            path: run_dir.join(REPLAY_HTML),
            bytes,
            rows: frames.rows,
            frames: frames.picked.len(),
            stride: frames.stride,
            warnings,
        },
    ))
}

/// The robot of a run, loaded again as the run recorded it, with the scenario when it can still
/// be read.
struct RunRobot {
    robot: LoadedRobot,
    /// The run's scenario (package paths, obstacles), `None` when not recorded or not readable.
    scenario: Option<crate::sim::Scenario>,
    /// Directories searched for `package://` URIs: the options' first, then the scenario's.
    package_paths: Vec<PathBuf>,
}

/// Load the robot recorded in `summary` (`inputs.robot`, with the flexibility file of
/// `inputs.overrides.flexibility` or `inputs.flexibility`), and the scenario when it is still
/// there (a scenario that is missing or does not read is a warning: no obstacles shown).
fn load_run_robot(
    run_dir: &Path,
    summary: &Summary,
    opts: &ReplayOptions,
    warnings: &mut Vec<String>,
) -> Result<RunRobot, ReplayError> {
    let inputs = &summary.inputs;
    let robot_path = inputs.resolve(&inputs.robot);
    if !robot_path.is_file() {
        return Err(ReplayError::RobotNotFound {
            summary: run_dir.join(super::SUMMARY_JSON),
            robot: robot_path,
        });
    }
    // The scenario (when recorded and still there) gives package paths and the environment.
    let scenario = read_run_scenario(inputs, warnings);
    let mut package_paths = opts.package_paths.clone();
    if let Some(s) = &scenario {
        package_paths.extend(s.package_paths.iter().cloned());
    }
    let flexibility = inputs
        .overrides
        .get("flexibility")
        .and_then(Value::as_str)
        .map(PathBuf::from)
        .or_else(|| inputs.flexibility.clone())
        .map(|p| inputs.resolve(&p));
    let load = LoadOptions {
        flexibility,
        package_paths: package_paths.clone(),
        require_meshes: false,
    };
    let robot = load_robot(&robot_path, &load)?;
    Ok(RunRobot {
        robot,
        scenario,
        package_paths,
    })
}

/// The scenario recorded in `inputs.scenario`, or `None` (with a warning when it is recorded but
/// missing or unreadable).
fn read_run_scenario(
    inputs: &super::summary::Inputs,
    warnings: &mut Vec<String>,
) -> Option<crate::sim::Scenario> {
    let scenario_path = inputs.scenario.as_deref().map(|p| inputs.resolve(p));
    match &scenario_path {
        Some(p) if p.is_file() => match crate::sim::Scenario::from_file(p) {
            Ok(s) => Some(s),
            Err(e) => {
                warnings.push(format!(
                    "scenario {} not read ({e}): no obstacles shown",
                    p.display()
                ));
                None
            }
        },
        Some(p) => {
            warnings.push(format!(
                "scenario {} not found: no obstacles shown",
                p.display()
            ));
            None
        }
        None => None,
    }
}

/// The rows of `states.csv` shown as frames.
struct Frames {
    /// Rows of the table.
    rows: usize,
    /// Decimation stride (1: every row).
    stride: usize,
    /// The rows shown: every `stride`-th, and always the last.
    picked: Vec<usize>,
    /// Their times \[s\].
    times: Vec<f64>,
}

/// Choose the displayed rows of `states`: at most about `max_frames` (at least 2) with a
/// constant stride, the last row always included.
fn pick_frames(states: &Table, max_frames: usize) -> Result<Frames, ReplayError> {
    let rows = states.rows();
    if rows == 0 {
        return Err(ReplayError::NoRows {
            path: states.path().to_path_buf(),
        });
    }
    let times = column(states, "t")?;
    let max_frames = max_frames.max(2);
    let stride = rows.div_ceil(max_frames).max(1);
    let mut picked: Vec<usize> = (0..rows).step_by(stride).collect();
    if picked.last() != Some(&(rows - 1)) {
        picked.push(rows - 1);
    }
    let times = picked.iter().map(|&r| times[r]).collect();
    Ok(Frames {
        rows,
        stride,
        picked,
        times,
    })
}

/// The drawables of every body (body frame; meshes found through `package_paths`, then
/// `ROS_PACKAGE_PATH`), and the sorted names of the URDF links they draw.
fn robot_geometry(
    robot: &LoadedRobot,
    package_paths: &[PathBuf],
    warnings: &mut Vec<String>,
) -> (Vec<GeometryOut>, Vec<String>) {
    let model = &robot.model;
    let urdf_dir = robot.urdf_dir().to_path_buf();
    let mut env_paths = package_paths.to_vec();
    if let Some(env) = std::env::var_os("ROS_PACKAGE_PATH") {
        env_paths.extend(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()));
    }
    let resolve = |uri: &str| resolve_mesh_path(uri, &urdf_dir, &env_paths);
    let mut geometry = Vec::new();
    let mut drawn_links = Vec::new();
    for bi in 0..model.bodies.len() {
        for m in body_meshes(model, bi, &robot.geometry, &resolve, warnings) {
            drawn_links.push(m.link.clone());
            geometry.push(m);
        }
    }
    drawn_links.sort();
    drawn_links.dedup();
    (geometry, drawn_links)
}

/// The flexible bodies of `model` (with at least one modal coordinate) and their modes.
fn flexible_links(model: &Model) -> Vec<(usize, &BeamModes)> {
    model
        .bodies
        .iter()
        .enumerate()
        .filter_map(|(i, b)| match (&b.modes, b.mode_coords) {
            (Some(m), (_, n)) if n > 0 => Some((i, m)),
            _ => None,
        })
        .collect()
}

/// The page's description of each flexible link: body, link name, neutral axis (origin \[m\],
/// unit axis, length \[m\], body frame), station count and the beam's bending directions `y`,
/// `z` (body frame).
fn flexible_links_json(model: &Model, flex: &[(usize, &BeamModes)], stations: usize) -> Vec<Value> {
    flex.iter()
        .map(|(i, m)| {
            let b = &model.bodies[*i];
            let beam_rot = b.beam.as_ref().map(|x| x.rotation).unwrap_or_default();
            json!({
                "body": i,
                "name": link_name(model, *i),
                "origin": v3(&m.origin),
                "axis": v3(&m.axis),
                "length": m.length,
                "stations": stations,
                "beam_y": v3(&(beam_rot * Vector3::y())),
                "beam_z": v3(&(beam_rot * Vector3::z())),
            })
        })
        .collect()
}

/// Per displayed frame: the world pose of every body (7 values: position \[m\], quaternion
/// x, y, z, w) and, for every flexible link at its `stations` equally spaced stations, the elastic
/// displacement \[m\] and section rotation vector \[rad\] (body frame), as `f32`.
fn frame_kinematics(
    model: &Model,
    states: &Table,
    picked: &[usize],
    flex: &[(usize, &BeamModes)],
    stations: usize,
) -> Result<(Vec<f32>, Vec<f32>), ReplayError> {
    let q_index = coordinate_columns(model, states)?;
    let mut poses = Vec::with_capacity(picked.len() * model.bodies.len() * 7);
    let mut sections = Vec::with_capacity(picked.len() * flex.len() * stations * 6);
    let mut data = crate::kane::Data::new(model);
    let mut q = DVector::zeros(model.dof());
    let points: Vec<Vec<_>> = flex
        .iter()
        .map(|(_, m)| {
            (0..stations)
                .map(|s| m.axis_point(m.length * s as f64 / (stations - 1) as f64))
                .collect()
        })
        .collect();
    for &r in picked {
        for (k, col) in q_index.iter().enumerate() {
            q[k] = col[r];
        }
        crate::kane::forward_kinematics(model, &mut data, &q)?;
        push_poses(model, &data, &mut poses);
        let qs = q.as_slice();
        for ((i, m), points) in flex.iter().zip(&points) {
            let (ms, mn) = model.bodies[*i].mode_coords;
            let e = &qs[ms..ms + mn];
            for p in points {
                let d = m.displacement_at(p, e);
                let rv = m.rotation_at(p, e);
                sections.extend([d.x, d.y, d.z, rv.x, rv.y, rv.z].map(|c| c as f32));
            }
        }
    }
    Ok((poses, sections))
}

/// The tip deflections \[m\] (beam frame `y`, `z`, columns `tip.LINK.y/z` of `states.csv`) of
/// every flexible link per displayed frame, for the plot; a link without those columns is a
/// warning.
fn tip_deflections(
    model: &Model,
    states: &Table,
    flex: &[(usize, &BeamModes)],
    picked: &[usize],
    warnings: &mut Vec<String>,
) -> Vec<Value> {
    let mut tips = Vec::new();
    for (i, _) in flex {
        let name = link_name(model, *i);
        let y = states.column(&format!("tip.{name}.y"));
        let z = states.column(&format!("tip.{name}.z"));
        let (y, z) = match (y, z) {
            (Some(y), Some(z)) => (y, z),
            _ => {
                warnings.push(format!(
                    "states.csv has no tip.{name}.y/z columns: no tip plot"
                ));
                continue;
            }
        };
        let mut buf = Vec::with_capacity(picked.len() * 2);
        for &r in picked {
            buf.push(y[r] as f32);
            buf.push(z[r] as f32);
        }
        tips.push(json!({ "link": name, "yz": b64_f32(&buf) }));
    }
    tips
}

/// The rigid counterpart as a ghost, when the run has `rigid/states.csv`: its body poses (as in
/// [`frame_kinematics`]) at the row nearest to each frame time, up to where the rigid run ends.
fn rigid_ghost(
    model: &Model,
    run_dir: &Path,
    frame_times: &[f64],
) -> Result<Option<Value>, ReplayError> {
    let rigid_path = run_dir.join(super::RIGID_DIR).join(super::STATES_CSV);
    if !rigid_path.is_file() {
        return Ok(None);
    }
    let rigid = model.rigid_counterpart();
    let table = Table::read(&rigid_path)?;
    let rt = column(&table, "t")?;
    let cols = coordinate_columns(&rigid, &table)?;
    let mut rdata = crate::kane::Data::new(&rigid);
    let mut rq = DVector::zeros(rigid.dof());
    let mut gp = Vec::with_capacity(frame_times.len() * rigid.bodies.len() * 7);
    let mut shown = 0usize;
    for &t in frame_times {
        let Some(r) = nearest_row(rt, t) else { break };
        for (k, col) in cols.iter().enumerate() {
            rq[k] = col[r];
        }
        crate::kane::forward_kinematics(&rigid, &mut rdata, &rq)?;
        push_poses(&rigid, &rdata, &mut gp);
        shown += 1;
    }
    Ok(Some(json!({ "frames": shown, "poses": b64_f32(&gp) })))
}

/// The page: the template with its script, style and the scene data inlined, under a
/// Content-Security-Policy that allows only that script and that style.
pub fn render_html(scene: &Value) -> String {
    let data = escape_json_for_html(&scene.to_string());
    let csp = format!(
        "default-src 'none'; script-src 'sha256-{}'; style-src 'sha256-{}'; img-src data:; \
         base-uri 'none'; form-action 'none'",
        base64(&sha256(TEMPLATE_JS.as_bytes())),
        base64(&sha256(TEMPLATE_CSS.as_bytes()))
    );
    // One pass over the template: inserted text is never scanned for markers again.
    let mut out = String::with_capacity(TEMPLATE_HTML.len() + data.len() + TEMPLATE_JS.len());
    let mut rest = TEMPLATE_HTML;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let Some(len) = rest[start..].find("}}") else {
            break;
        };
        let key = &rest[start + 2..start + len];
        match key {
            "CSP" => out.push_str(&csp),
            "STYLE" => out.push_str(TEMPLATE_CSS),
            "SCRIPT" => out.push_str(TEMPLATE_JS),
            "DATA" => out.push_str(&data),
            other => {
                out.push_str("{{");
                out.push_str(other);
                out.push_str("}}");
            }
        }
        rest = &rest[start + len + 2..];
    }
    out.push_str(rest);
    out
}

/// JSON text made safe inside an HTML `<script type="application/json">` element: `<`, `>` and
/// `&` (which only occur inside JSON strings) become `\u003c`, `\u003e`, `\u0026`, so no
/// `</script>` or `<!--` can close or change the element.
pub fn escape_json_for_html(json: &str) -> String {
    let mut s = String::with_capacity(json.len());
    for c in json.chars() {
        match c {
            '<' => s.push_str("\\u003c"),
            '>' => s.push_str("\\u003e"),
            '&' => s.push_str("\\u0026"),
            '\u{2028}' => s.push_str("\\u2028"),
            '\u{2029}' => s.push_str("\\u2029"),
            c => s.push(c),
        }
    }
    s
}

fn column<'a>(t: &'a Table, name: &str) -> Result<&'a [f64], ReplayError> {
    t.column(name).ok_or_else(|| ReplayError::MissingColumn {
        path: t.path().to_path_buf(),
        column: name.to_string(),
    })
}

/// The column of every coordinate of `model`, in coordinate order.
fn coordinate_columns<'a>(model: &Model, t: &'a Table) -> Result<Vec<&'a [f64]>, ReplayError> {
    model
        .coordinates
        .names
        .iter()
        .map(|n| {
            t.column(n).ok_or_else(|| ReplayError::MissingCoordinate {
                path: t.path().to_path_buf(),
                coordinate: n.clone(),
            })
        })
        .collect()
}

/// [`ReplayError::Csv`] for `path`.
fn csv_error(path: &Path, source: ::csv::Error) -> ReplayError {
    ReplayError::Csv {
        path: path.to_path_buf(),
        source,
    }
}

/// [`ReplayError::BadRow`] for record `record` (0-based, after the header) of `path`.
fn bad_row(path: &Path, record: usize, problem: String) -> ReplayError {
    ReplayError::BadRow {
        path: path.to_path_buf(),
        line: record + 2,
        problem,
    }
}

/// The row of `times` nearest to `t`, or `None` when `t` is past the last row by more than half
/// a sample (a rigid run that stopped earlier).
fn nearest_row(times: &[f64], t: f64) -> Option<usize> {
    let n = times.len();
    if n == 0 {
        return None;
    }
    let i = times.partition_point(|&x| x < t);
    let best = if i == 0 {
        0
    } else if i >= n {
        n - 1
    } else if (times[i] - t).abs() < (t - times[i - 1]).abs() {
        i
    } else {
        i - 1
    };
    let step = if n > 1 {
        (times[n - 1] - times[0]) / (n - 1) as f64
    } else {
        0.0
    };
    (t <= times[n - 1] + 0.5 * step + 1e-12).then_some(best)
}

fn push_poses(model: &Model, data: &crate::kane::Data, out: &mut Vec<f32>) {
    for i in 0..model.bodies.len() {
        let p = data.pose_world(i);
        let t = p.translation.vector;
        let r = p.rotation.coords; // (x, y, z, w)
        out.extend([t.x, t.y, t.z, r.x, r.y, r.z, r.w].map(|c| c as f32));
    }
}

/// Name of the first URDF link of a body (the body's own link).
fn link_name(model: &Model, body: usize) -> String {
    let b = &model.bodies[body];
    b.links
        .first()
        .map(|(n, _)| n.clone())
        .unwrap_or_else(|| b.name.clone())
}

fn v3(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// One drawable: a triangle mesh in its body's frame.
struct GeometryOut {
    body: usize,
    link: String,
    what: &'static str,
    color: [f64; 4],
    mesh: TriangleMesh,
}

impl GeometryOut {
    fn to_json(&self) -> Value {
        let pos: Vec<f32> = self
            .mesh
            .vertices
            .iter()
            .flat_map(|v| [v.x as f32, v.y as f32, v.z as f32])
            .collect();
        let idx: Vec<u32> = self.mesh.triangles.iter().flatten().copied().collect();
        json!({
            "body": self.body,
            "link": self.link,
            "kind": self.what,
            "color": self.color,
            "positions": b64_f32(&pos),
            "indices": b64_u32(&idx),
        })
    }
}

/// The segment a body's capsule is drawn along when it has no geometry (body frame): the beam of
/// a flexible link, else from the joint to the first child's joint, else to twice the centre of
/// mass (the far end of a uniform link).
fn body_segment(model: &Model, bi: usize) -> (Vector3<f64>, Vector3<f64>) {
    let b = &model.bodies[bi];
    if let Some(m) = &b.modes {
        return (m.origin, m.origin + m.axis * m.length);
    }
    if let Some(c) = b.children.first() {
        if let Some(j) = &model.bodies[*c].joint {
            return (Vector3::zeros(), j.origin.translation.vector);
        }
    }
    (Vector3::zeros(), b.inertia.com * 2.0)
}

/// Size of the robot \[m\] (for the radius of default capsules).
fn robot_scale(model: &Model) -> f64 {
    let mut s: f64 = 0.0;
    for i in 0..model.bodies.len() {
        let (a, b) = body_segment(model, i);
        s += (b - a).norm();
    }
    s.max(0.1)
}

/// The drawables of body `bi`: for each of its URDF links, the visual elements (else the
/// collision elements), else one capsule along the body's segment.
fn body_meshes(
    model: &Model,
    bi: usize,
    geometry: &GeometryModel,
    resolve: &dyn Fn(&str) -> Result<PathBuf, String>,
    warnings: &mut Vec<String>,
) -> Vec<GeometryOut> {
    let b = &model.bodies[bi];
    let flexible = b.modes.as_ref().is_some_and(|m| !m.is_empty());
    // Subdivision along a flexible link's axis, so its geometry bends smoothly.
    let h = b.modes.as_ref().map(|m| m.length / 48.0);
    let axis = b.modes.as_ref().map(|m| m.axis);
    let default_color = if flexible {
        [0.85, 0.55, 0.25, 1.0]
    } else {
        [0.62, 0.64, 0.7, 1.0]
    };
    let mut out = Vec::new();
    for (link_name, link_pose) in &b.links {
        let mut elements: Vec<&GeometryObject> =
            geometry.of_link(link_name, GeometryRole::Visual).collect();
        if elements.is_empty() {
            elements = geometry
                .of_link(link_name, GeometryRole::Collision)
                .collect();
        }
        for element in elements {
            let pose = link_pose * element.origin;
            let color = material_color(element.color).unwrap_or(default_color);
            let local = match primitive_mesh(
                &element.shape,
                h,
                axis.map(|a| pose.inverse_transform_vector(&a)),
            ) {
                Some(m) => Some(("primitive", m)),
                None => match &element.shape {
                    Shape::Mesh {
                        uri: filename,
                        scale,
                    } => {
                        let scale = scale.unwrap_or(Vector3::repeat(1.0));
                        match resolve(filename).and_then(|p| load_mesh(&p).map(|m| (p, m))) {
                            Ok((_, m)) if scale.iter().all(|s| s.is_finite() && *s != 0.0) => {
                                Some(("mesh", m.scaled(&scale)))
                            }
                            _ => {
                                // The parser's message is not shown: it could quote the file.
                                warnings.push(format!(
                                    "link \"{link_name}\": mesh \"{filename}\" is not a readable \
                                     STL, OBJ or COLLADA file: drawn as a capsule"
                                ));
                                None
                            }
                        }
                    }
                    _ => {
                        warnings.push(format!(
                            "link \"{link_name}\": invalid primitive dimensions: drawn as a capsule"
                        ));
                        None
                    }
                },
            };
            if let Some((what, mut m)) = local {
                for v in &mut m.vertices {
                    *v = pose.transform_point(&(*v).into()).coords;
                }
                if let (Some(h), Some(a)) = (h, axis) {
                    if what == "mesh" {
                        m = subdivide_along(m, &a, h);
                    }
                }
                out.push(GeometryOut {
                    body: bi,
                    link: link_name.clone(),
                    what,
                    color,
                    mesh: m,
                });
            }
        }
    }
    if out.is_empty() {
        out.push(default_capsule(model, bi, flexible, default_color));
    }
    out
}

/// The drawable of body `bi` when it has no geometry: a capsule along its segment
/// ([`body_segment`], body frame; finely ringed when `flexible`, so it bends smoothly), or a
/// sphere when the segment is empty; radius from the robot's size \[m\].
fn default_capsule(model: &Model, bi: usize, flexible: bool, color: [f64; 4]) -> GeometryOut {
    let (a, c) = body_segment(model, bi);
    let len = (c - a).norm();
    let r = 0.012 * robot_scale(model);
    let mesh = if len > 1e-9 {
        let dir = (c - a) / len;
        let rot = UnitQuaternion::rotation_between(&Vector3::z(), &dir).unwrap_or_else(|| {
            UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
        });
        let pose = Isometry3::from_parts(Translation3::from((a + c) * 0.5), rot);
        let rings = if flexible { 48 } else { 2 };
        let mut m = capsule(r, len * 0.5, rings);
        for v in &mut m.vertices {
            *v = pose.transform_point(&(*v).into()).coords;
        }
        m
    } else {
        sphere(r * 1.5, 12, 16)
    };
    GeometryOut {
        body: bi,
        link: link_name(model, bi),
        what: "capsule",
        color,
        mesh,
    }
}

/// A material's RGBA when every channel is finite, clamped to [0, 1].
fn material_color(c: Option<[f64; 4]>) -> Option<[f64; 4]> {
    let c = c?;
    c.iter()
        .all(|x| x.is_finite())
        .then(|| c.map(|x| x.clamp(0.0, 1.0)))
}

/// Segments needed to keep pieces of `extent` along the axis under `h`.
fn segments(extent: f64, h: Option<f64>, min: usize) -> usize {
    match h {
        Some(h) if h > 0.0 => ((extent / h).ceil() as usize).clamp(min, 96),
        _ => min,
    }
}

/// A URDF primitive tessellated in its own frame; `h` and `axis` (in the primitive's frame) ask
/// for pieces no longer than `h` along that axis. `None` for a mesh or invalid dimensions.
fn primitive_mesh(g: &Shape, h: Option<f64>, axis: Option<Vector3<f64>>) -> Option<TriangleMesh> {
    let ok = |x: f64| x.is_finite() && x > 0.0;
    let along = |v: Vector3<f64>| axis.map_or(0.0, |a| a.dot(&v).abs());
    match g {
        Shape::Box { size } => {
            let s = *size;
            if !s.iter().all(|x| ok(*x)) {
                return None;
            }
            let n = [
                segments(s.x * along(Vector3::x()), h, 1),
                segments(s.y * along(Vector3::y()), h, 1),
                segments(s.z * along(Vector3::z()), h, 1),
            ];
            Some(box_mesh(s * 0.5, n))
        }
        Shape::Cylinder { radius, length } => {
            if !(ok(*radius) && ok(*length)) {
                return None;
            }
            let rings = segments(length * along(Vector3::z()), h, 1);
            Some(cylinder(*radius, length * 0.5, rings))
        }
        Shape::Capsule { radius, length } => {
            if !(ok(*radius) && ok(*length)) {
                return None;
            }
            let rings = segments(length * along(Vector3::z()), h, 1);
            Some(capsule(*radius, length * 0.5, rings))
        }
        Shape::Sphere { radius } => ok(*radius).then(|| sphere(*radius, 16, 24)),
        Shape::Mesh { .. } => None,
    }
}

/// A box of half extents `h` with `n` segments per axis on its faces.
fn box_mesh(h: Vector3<f64>, n: [usize; 3]) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    // Each face: fixed axis a at side s, spanned by axes u, v (right-handed with the outward normal).
    for (a, u, v) in [(0usize, 1usize, 2usize), (1, 2, 0), (2, 0, 1)] {
        for s in [-1.0, 1.0] {
            let base = m.vertices.len() as u32;
            let (nu, nv) = (n[u], n[v]);
            for i in 0..=nu {
                for j in 0..=nv {
                    let mut p = Vector3::zeros();
                    p[a] = s * h[a];
                    p[u] = -h[u] + 2.0 * h[u] * i as f64 / nu as f64;
                    p[v] = -h[v] + 2.0 * h[v] * j as f64 / nv as f64;
                    m.vertices.push(p);
                }
            }
            let id = |i: usize, j: usize| base + (i * (nv + 1) + j) as u32;
            for i in 0..nu {
                for j in 0..nv {
                    let (p00, p10, p11, p01) =
                        (id(i, j), id(i + 1, j), id(i + 1, j + 1), id(i, j + 1));
                    if s > 0.0 {
                        m.triangles.push([p00, p10, p11]);
                        m.triangles.push([p00, p11, p01]);
                    } else {
                        m.triangles.push([p00, p11, p10]);
                        m.triangles.push([p00, p01, p11]);
                    }
                }
            }
        }
    }
    m
}

const SIDES: usize = 24;

/// A surface of revolution about z through the profile points (radius, z), closed at the ends
/// when the end radius is zero.
fn revolve(profile: &[(f64, f64)]) -> TriangleMesh {
    let mut m = TriangleMesh::default();
    for &(r, z) in profile {
        for k in 0..SIDES {
            let a = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
            m.vertices.push(Vector3::new(r * a.cos(), r * a.sin(), z));
        }
    }
    for i in 0..profile.len() - 1 {
        for k in 0..SIDES {
            let k1 = (k + 1) % SIDES;
            let a = (i * SIDES + k) as u32;
            let b = (i * SIDES + k1) as u32;
            let c = ((i + 1) * SIDES + k1) as u32;
            let d = ((i + 1) * SIDES + k) as u32;
            m.triangles.push([a, b, c]);
            m.triangles.push([a, c, d]);
        }
    }
    m
}

/// Cylinder along z, centred, with `rings` segments along its length and end caps.
fn cylinder(r: f64, half: f64, rings: usize) -> TriangleMesh {
    let mut profile = vec![(0.0, -half)];
    for i in 0..=rings {
        profile.push((r, -half + 2.0 * half * i as f64 / rings as f64));
    }
    profile.push((0.0, half));
    revolve(&profile)
}

/// Capsule along z: a cylinder of half length `half` with hemispherical ends.
fn capsule(r: f64, half: f64, rings: usize) -> TriangleMesh {
    const LAT: usize = 6;
    let mut profile = Vec::new();
    for i in 0..=LAT {
        let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::FRAC_PI_2 * i as f64 / LAT as f64;
        profile.push((r * a.cos(), -half + r * a.sin()));
    }
    for i in 1..rings {
        profile.push((r, -half + 2.0 * half * i as f64 / rings as f64));
    }
    for i in 0..=LAT {
        let a = std::f64::consts::FRAC_PI_2 * i as f64 / LAT as f64;
        profile.push((r * a.cos(), half + r * a.sin()));
    }
    revolve(&profile)
}

fn sphere(r: f64, lat: usize, _lon: usize) -> TriangleMesh {
    let profile: Vec<(f64, f64)> = (0..=lat)
        .map(|i| {
            let a = -std::f64::consts::FRAC_PI_2 + std::f64::consts::PI * i as f64 / lat as f64;
            (r * a.cos(), r * a.sin())
        })
        .collect();
    revolve(&profile)
}

/// Weld coincident vertices, then split at its midpoint every edge that spans more than `h`
/// along `axis`, re-triangulating each triangle by how many of its edges were split (1 → 2,
/// 2 → 3, 3 → 4 triangles; a split edge is split in both its triangles, so no crack opens);
/// repeated until no edge is longer than `h` along the axis, at most 8 rounds and while the mesh
/// has under 100 000 triangles. A coarse mesh on a flexible link then bends with its beam, and
/// only where it is long along the beam does it grow.
fn subdivide_along(mesh: TriangleMesh, axis: &Vector3<f64>, h: f64) -> TriangleMesh {
    // Weld (STL files repeat every vertex per triangle).
    let mut map: HashMap<[u64; 3], u32> = HashMap::new();
    let mut verts = Vec::new();
    let mut remap = Vec::with_capacity(mesh.vertices.len());
    for v in &mesh.vertices {
        let key = [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()];
        let id = *map.entry(key).or_insert_with(|| {
            verts.push(*v);
            (verts.len() - 1) as u32
        });
        remap.push(id);
    }
    let mut tris: Vec<[u32; 3]> = mesh
        .triangles
        .iter()
        .map(|t| t.map(|i| remap[i as usize]))
        .collect();
    for _ in 0..8 {
        if tris.len() >= 100_000 {
            break;
        }
        let mut mids: HashMap<(u32, u32), u32> = HashMap::new();
        let mut next = Vec::with_capacity(tris.len() * 2);
        for t in &tris {
            let mut m = [None; 3]; // m[k]: midpoint of edge (t[k], t[k+1])
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                let span = (verts[a as usize] - verts[b as usize]).dot(axis).abs();
                if span > h {
                    let key = (a.min(b), a.max(b));
                    m[k] = Some(*mids.entry(key).or_insert_with(|| {
                        verts.push((verts[a as usize] + verts[b as usize]) * 0.5);
                        (verts.len() - 1) as u32
                    }));
                }
            }
            let n = m.iter().flatten().count();
            // Rotate so that the pattern is canonical: one split on edge 0, two on edges 0, 1.
            let r = match n {
                1 => (0..3).find(|&k| m[k].is_some()).unwrap_or(0),
                2 => (0..3).find(|&k| m[(k + 2) % 3].is_none()).unwrap_or(0),
                _ => 0,
            };
            let v = |k: usize| t[(k + r) % 3];
            let mm = |k: usize| m[(k + r) % 3].unwrap_or(0);
            match n {
                0 => next.push(*t),
                1 => next.extend([[v(0), mm(0), v(2)], [mm(0), v(1), v(2)]]),
                2 => next.extend([
                    [mm(0), v(1), mm(1)],
                    [v(0), mm(0), mm(1)],
                    [v(0), mm(1), v(2)],
                ]),
                _ => next.extend([
                    [v(0), mm(0), mm(2)],
                    [mm(0), v(1), mm(1)],
                    [mm(2), mm(1), v(2)],
                    [mm(0), mm(1), mm(2)],
                ]),
            }
        }
        let done = mids.is_empty();
        tris = next;
        if done {
            break;
        }
    }
    TriangleMesh {
        vertices: verts,
        triangles: tris,
    }
}

/// Contacts of `collisions.csv`, each at the displayed frame nearest its time.
fn read_collisions(
    path: &Path,
    frame_times: &[f64],
    warnings: &mut Vec<String>,
) -> Result<Vec<Value>, ReplayError> {
    if !path.is_file() {
        return Ok(Vec::new());
    }
    let mut rdr = match csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
    {
        Ok(r) => r,
        Err(e) => {
            warnings.push(format!(
                "{}: not read ({e}): no contacts shown",
                path.display()
            ));
            return Ok(Vec::new());
        }
    };
    let header: Vec<String> = rdr
        .headers()
        .map_err(|source| csv_error(path, source))?
        .iter()
        .map(str::to_string)
        .collect();
    let col = |n: &str| header.iter().position(|h| h == n);
    let (Some(ct), Some(ca), Some(cb), Some(cd)) =
        (col("t"), col("link_a"), col("link_b"), col("depth"))
    else {
        warnings.push(format!(
            "{}: expected columns t, link_a, link_b, depth: no contacts shown",
            path.display()
        ));
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|source| csv_error(path, source))?;
        let num = |c: usize| rec.get(c).and_then(|s| s.parse::<f64>().ok());
        let (Some(t), Some(depth)) = (num(ct), num(cd)) else {
            return Err(bad_row(path, i, "t and depth must be numbers".to_string()));
        };
        let Some(frame) = nearest_row(frame_times, t) else {
            continue;
        };
        out.push(json!({
            "frame": frame,
            "a": rec.get(ca).unwrap_or_default(),
            "b": rec.get(cb).unwrap_or_default(),
            "depth": depth,
        }));
        if out.len() >= 200_000 {
            warnings.push(format!(
                "{}: more than 200000 contacts; the rest not shown",
                path.display()
            ));
            break;
        }
    }
    Ok(out)
}

/// The reference's tool point per frame: the rigid model at the reference joint angles of
/// `tracking.csv` (columns `ref.JOINT`; other coordinates zero), end of the last body's segment.
fn read_reference(
    model: &Model,
    path: &Path,
    frame_times: &[f64],
    warnings: &mut Vec<String>,
) -> Result<Option<Value>, ReplayError> {
    if !path.is_file() {
        return Ok(None);
    }
    let mut rdr = match csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
    {
        Ok(r) => r,
        Err(e) => {
            warnings.push(format!(
                "{}: not read ({e}): no reference shown",
                path.display()
            ));
            return Ok(None);
        }
    };
    let header: Vec<String> = rdr
        .headers()
        .map_err(|source| csv_error(path, source))?
        .iter()
        .map(str::to_string)
        .collect();
    let rigid = model.rigid_counterpart();
    let mut cols = Vec::new();
    for (k, name) in rigid.coordinates.names.iter().enumerate() {
        if let Some(c) = header.iter().position(|h| h == &format!("ref.{name}")) {
            cols.push((k, c));
        }
    }
    let Some(ct) = header.iter().position(|h| h == "t") else {
        warnings.push(format!(
            "{}: no column t: no reference shown",
            path.display()
        ));
        return Ok(None);
    };
    if cols.is_empty() {
        return Ok(None);
    }
    let mut times = Vec::new();
    let mut qs = Vec::new();
    for (i, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|source| csv_error(path, source))?;
        let num = |c: usize| rec.get(c).and_then(|s| s.parse::<f64>().ok());
        let t = num(ct).ok_or_else(|| bad_row(path, i, "t is not a number".to_string()))?;
        let mut q = DVector::zeros(rigid.dof());
        for &(k, c) in &cols {
            q[k] = num(c)
                .ok_or_else(|| bad_row(path, i, format!("column {} is not a number", header[c])))?;
        }
        times.push(t);
        qs.push(q);
    }
    let last = rigid.bodies.len() - 1;
    let tool = body_segment(&rigid, last).1;
    let mut data = crate::kane::Data::new(&rigid);
    let mut pts = Vec::with_capacity(frame_times.len() * 3);
    for &t in frame_times {
        let Some(r) = nearest_row(&times, t) else {
            break;
        };
        crate::kane::forward_kinematics(&rigid, &mut data, &qs[r])?;
        let p = data.pose_world(last).transform_point(&tool.into());
        pts.extend([p.x as f32, p.y as f32, p.z as f32]);
    }
    Ok(Some(json!({
        "link": link_name(&rigid, last),
        "points": b64_f32(&pts),
        "count": pts.len() / 3,
    })))
}

/// The scenario's collision obstacles as world-frame meshes.
fn obstacles(
    s: &crate::sim::Scenario,
    scale: f64,
    package_paths: &[PathBuf],
    warnings: &mut Vec<String>,
) -> Vec<Value> {
    let Some(c) = &s.collision else {
        return Vec::new();
    };
    let mut list = Vec::new();
    if let Some(env) = &c.env {
        match CollisionEnv::from_file(env) {
            Ok(e) => {
                let dir = env.parent().unwrap_or(Path::new(".")).to_path_buf();
                list.extend(e.obstacles.into_iter().map(|o| (o, dir.clone())));
            }
            Err(e) => warnings.push(format!(
                "{}: not read ({e}): no obstacles shown",
                env.display()
            )),
        }
    }
    let sdir = s.robot.parent().unwrap_or(Path::new(".")).to_path_buf();
    list.extend(c.obstacles.iter().cloned().map(|o| (o, sdir.clone())));
    let mut out = Vec::new();
    for (o, dir) in list {
        let mesh = match &o.shape {
            ObstacleShape::Box(s) => {
                Some(box_mesh(Vector3::new(s[0], s[1], s[2]) * 0.5, [1, 1, 1]))
            }
            ObstacleShape::Sphere(r) => Some(sphere(*r, 16, 24)),
            ObstacleShape::Cylinder { radius, length } => Some(cylinder(*radius, length * 0.5, 1)),
            ObstacleShape::Capsule { radius, length } => Some(capsule(*radius, length * 0.5, 1)),
            ObstacleShape::HalfSpace { normal } => {
                let n = Vector3::new(normal[0], normal[1], normal[2]);
                let rot =
                    UnitQuaternion::rotation_between(&Vector3::z(), &n).unwrap_or_else(|| {
                        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
                    });
                // Drawn as a thin square slab of side 6 × the robot's size, its top 3 mm under
                // the surface (clear of the floor grid).
                let half = 3.0 * scale;
                let mut m = box_mesh(Vector3::new(half, half, 1e-3), [1, 1, 1]);
                for v in &mut m.vertices {
                    *v = rot * (*v - Vector3::new(0.0, 0.0, 4e-3));
                }
                Some(m)
            }
            ObstacleShape::Mesh { file, scale, .. } => {
                match resolve_mesh_path(file, &dir, package_paths).and_then(|p| load_mesh(&p)) {
                    Ok(m) => Some(m.scaled(&Vector3::new(scale[0], scale[1], scale[2]))),
                    Err(_) => {
                        warnings.push(format!(
                            "obstacle \"{}\": mesh \"{file}\" is not a readable mesh: not shown",
                            o.name
                        ));
                        None
                    }
                }
            }
        };
        let Some(mut m) = mesh else { continue };
        let pose = o.pose.isometry();
        for v in &mut m.vertices {
            *v = pose.transform_point(&(*v).into()).coords;
        }
        let pos: Vec<f32> = m
            .vertices
            .iter()
            .flat_map(|v| [v.x as f32, v.y as f32, v.z as f32])
            .collect();
        let idx: Vec<u32> = m.triangles.iter().flatten().copied().collect();
        let plane = matches!(o.shape, ObstacleShape::HalfSpace { .. });
        out.push(json!({
            "name": o.name,
            "plane": plane,
            "positions": b64_f32(&pos),
            "indices": b64_u32(&idx),
        }));
    }
    out
}

fn b64_f32(v: &[f32]) -> String {
    let mut bytes = Vec::with_capacity(v.len() * 4);
    for x in v {
        bytes.extend_from_slice(&x.to_le_bytes());
    }
    base64(&bytes)
}

fn b64_f64(v: &[f64]) -> String {
    let mut bytes = Vec::with_capacity(v.len() * 8);
    for x in v {
        bytes.extend_from_slice(&x.to_le_bytes());
    }
    base64(&bytes)
}

fn b64_u32(v: &[u32]) -> String {
    let mut bytes = Vec::with_capacity(v.len() * 4);
    for x in v {
        bytes.extend_from_slice(&x.to_le_bytes());
    }
    base64(&bytes)
}

/// Standard base64 (RFC 4648, with padding).
pub fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let n = (c[0] as u32) << 16
            | (*c.get(1).unwrap_or(&0) as u32) << 8
            | *c.get(2).unwrap_or(&0) as u32;
        s.push(A[(n >> 18) as usize & 63] as char);
        s.push(A[(n >> 12) as usize & 63] as char);
        s.push(if c.len() > 1 {
            A[(n >> 6) as usize & 63] as char
        } else {
            '='
        });
        s.push(if c.len() > 2 {
            A[n as usize & 63] as char
        } else {
            '='
        });
    }
    s
}

/// SHA-256 of `data` (FIPS 180-4), for the page's Content-Security-Policy hashes.
pub fn sha256(data: &[u8]) -> [u8; 32] {
    const K: [u32; 64] = [
        0x428a2f98, 0x71374491, 0xb5c0fbcf, 0xe9b5dba5, 0x3956c25b, 0x59f111f1, 0x923f82a4,
        0xab1c5ed5, 0xd807aa98, 0x12835b01, 0x243185be, 0x550c7dc3, 0x72be5d74, 0x80deb1fe,
        0x9bdc06a7, 0xc19bf174, 0xe49b69c1, 0xefbe4786, 0x0fc19dc6, 0x240ca1cc, 0x2de92c6f,
        0x4a7484aa, 0x5cb0a9dc, 0x76f988da, 0x983e5152, 0xa831c66d, 0xb00327c8, 0xbf597fc7,
        0xc6e00bf3, 0xd5a79147, 0x06ca6351, 0x14292967, 0x27b70a85, 0x2e1b2138, 0x4d2c6dfc,
        0x53380d13, 0x650a7354, 0x766a0abb, 0x81c2c92e, 0x92722c85, 0xa2bfe8a1, 0xa81a664b,
        0xc24b8b70, 0xc76c51a3, 0xd192e819, 0xd6990624, 0xf40e3585, 0x106aa070, 0x19a4c116,
        0x1e376c08, 0x2748774c, 0x34b0bcb5, 0x391c0cb3, 0x4ed8aa4a, 0x5b9cca4f, 0x682e6ff3,
        0x748f82ee, 0x78a5636f, 0x84c87814, 0x8cc70208, 0x90befffa, 0xa4506ceb, 0xbef9a3f7,
        0xc67178f2,
    ];
    let mut h: [u32; 8] = [
        0x6a09e667, 0xbb67ae85, 0x3c6ef372, 0xa54ff53a, 0x510e527f, 0x9b05688c, 0x1f83d9ab,
        0x5be0cd19,
    ];
    let mut msg = data.to_vec();
    let bits = (data.len() as u64).wrapping_mul(8);
    msg.push(0x80);
    while msg.len() % 64 != 56 {
        msg.push(0);
    }
    msg.extend_from_slice(&bits.to_be_bytes());
    for block in msg.chunks(64) {
        let mut w = [0u32; 64];
        for (i, c) in block.chunks(4).enumerate() {
            w[i] = u32::from_be_bytes([c[0], c[1], c[2], c[3]]);
        }
        for i in 16..64 {
            let s0 = w[i - 15].rotate_right(7) ^ w[i - 15].rotate_right(18) ^ (w[i - 15] >> 3);
            let s1 = w[i - 2].rotate_right(17) ^ w[i - 2].rotate_right(19) ^ (w[i - 2] >> 10);
            w[i] = w[i - 16]
                .wrapping_add(s0)
                .wrapping_add(w[i - 7])
                .wrapping_add(s1);
        }
        let mut v = h;
        for i in 0..64 {
            let s1 = v[4].rotate_right(6) ^ v[4].rotate_right(11) ^ v[4].rotate_right(25);
            let ch = (v[4] & v[5]) ^ (!v[4] & v[6]);
            let t1 = v[7]
                .wrapping_add(s1)
                .wrapping_add(ch)
                .wrapping_add(K[i])
                .wrapping_add(w[i]);
            let s0 = v[0].rotate_right(2) ^ v[0].rotate_right(13) ^ v[0].rotate_right(22);
            let maj = (v[0] & v[1]) ^ (v[0] & v[2]) ^ (v[1] & v[2]);
            let t2 = s0.wrapping_add(maj);
            v = [
                t1.wrapping_add(t2),
                v[0],
                v[1],
                v[2],
                v[3].wrapping_add(t1),
                v[4],
                v[5],
                v[6],
            ];
        }
        for (a, b) in h.iter_mut().zip(v) {
            *a = a.wrapping_add(b);
        }
    }
    let mut out = [0u8; 32];
    for (i, x) in h.iter().enumerate() {
        out[4 * i..4 * i + 4].copy_from_slice(&x.to_be_bytes());
    }
    out
}

/// A short text of the report, for the command line.
pub fn describe(r: &ReplayReport) -> String {
    let mut s = format!(
        "{} ({:.2} MB, {} frames",
        r.path.display(),
        r.bytes as f64 / 1e6,
        r.frames
    );
    if r.stride > 1 {
        let _ = write!(
            s,
            ", stride {}: one in {} of {} rows",
            r.stride, r.stride, r.rows
        );
    }
    s.push(')');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sha256_known_vectors() {
        let hex = |d: [u8; 32]| d.iter().map(|b| format!("{b:02x}")).collect::<String>();
        assert_eq!(
            hex(sha256(b"abc")),
            "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad"
        );
        assert_eq!(
            hex(sha256(b"")),
            "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855"
        );
        // Two blocks.
        assert_eq!(
            hex(sha256(
                b"abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"
            )),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1"
        );
    }

    #[test]
    fn base64_known_vectors() {
        assert_eq!(base64(b""), "");
        assert_eq!(base64(b"f"), "Zg==");
        assert_eq!(base64(b"fo"), "Zm8=");
        assert_eq!(base64(b"foo"), "Zm9v");
        assert_eq!(base64(b"foobar"), "Zm9vYmFy");
    }

    #[test]
    fn json_escaping_closes_no_element() {
        let s = serde_json::to_string(&json!({"n": "</script><script>alert(1)</script>&<!--"}))
            .unwrap();
        let e = escape_json_for_html(&s);
        assert!(!e.contains('<') && !e.contains('>') && !e.contains('&'));
        let back: Value = serde_json::from_str(&e).unwrap();
        assert_eq!(back["n"], "</script><script>alert(1)</script>&<!--");
    }

    #[test]
    fn subdivision_splits_long_edges_without_cracks() {
        let m = box_mesh(Vector3::new(1.0, 0.1, 0.1), [1, 1, 1]);
        let s = subdivide_along(m, &Vector3::x(), 0.3);
        let max = s
            .triangles
            .iter()
            .flat_map(|t| [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])])
            .map(|(a, b)| (s.vertices[a as usize].x - s.vertices[b as usize].x).abs())
            .fold(0.0, f64::max);
        assert!(max <= 0.3, "{max}");
        // Closed surface: every edge is shared by exactly two triangles.
        let mut count: HashMap<(u32, u32), usize> = HashMap::new();
        for t in &s.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                *count.entry((a.min(b), a.max(b))).or_default() += 1;
            }
        }
        assert!(count.values().all(|&c| c == 2));
    }
}
