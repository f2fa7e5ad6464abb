//! Parameter sweeps: one scenario run over a grid or a list of parameter values, in parallel,
//! one summary row per run in `sweep.csv`, shardable over machines, resumable.
//!
//! ```yaml
//! scenario: fall.yaml                  # relative to the sweep file (required)
//! mode: grid                           # grid: cartesian product (default); list: zip of equal-length lists
//! parameters:                          # parameter path → values, in this order
//!   joints.joint2.stiffness: [1.0e5, 1.0e6]                 # a list
//!   links.link2.flexural_rigidity: { from: 1.0e6, to: 4.0e6, count: 4 }   # evenly spaced, ends included
//!   joints.joint3.damping: { from: 1.0, to: 100.0, count: 3, log: true }  # log-spaced
//!   integrator.method: { values: [radau5, dopri5] }
//!   duration: [0.5]                    # a one-value list fixes a setting for every run
//! output: { dir: out/sweep }           # relative to the sweep file [default: out/<sweep file stem>]
//! ```
//!
//! # Parameter paths
//! - `joints.<joint>.<key>` (`stiffness`, `damping`, `gear_ratio`, `rotor_inertia`),
//!   `links.<link>.<key>` (`flexural_rigidity`, `flexural_rigidity_y|z`, `modes`, `modes_y|z`,
//!   `mass_per_length`, `length`, `damping_ratio`, `geometric_stiffening`, …) and
//!   `flexibility.<key>` (`geometric_stiffening`, `gravity`) change the **flexibility overlay**:
//!   each run gets its own copy, `run_<i>/flexibility.yaml` — the scenario's overlay (or an empty
//!   one) with these keys set — and the robot is loaded from it by the ordinary loader. So every
//!   value is validated as a hand-written overlay would be, and everything derived from it (modal
//!   integrals, motor coordinates, reflected inertias) is rebuilt by the model builder, not patched.
//!   Setting a key removes its per-direction variants from that link (`flexural_rigidity` replaces
//!   `flexural_rigidity_y` and `_z`) so the swept value is the one that acts.
//! - Any other path is a **scenario** key, as in the scenario file: `duration`, `gravity`,
//!   `initial.q.<coordinate>`, `initial.v.<coordinate>`, `inputs.torques.<joint>`,
//!   `inputs.motors`, `integrator.method`, `integrator.common.rtol`, `output.dt`, ….
//!   `robot`, `flexibility`, `package_paths` and `output.dir` cannot be swept.
//!
//! Joint, link and coordinate names are checked against the scenario's robot, and every run's
//! scenario is built and validated before the first run starts.
//!
//! # Run order, outputs, shards
//! Runs are numbered 0, 1, … in a deterministic order: in `grid` mode the last parameter varies
//! fastest (nested loops in the order written); in `list` mode run `i` takes the `i`-th value of
//! every list. Run `i` writes the job's outputs (`states.csv`, `summary.json`, plots when
//! enabled) to `<dir>/run_<i>/`. `sweep.csv` has one row per run, sorted by run index: `run`,
//! one column per parameter, `stop`, `stop_detail`, `final_time`, `steps`, `rejected_steps`,
//! `f_evals`, `energy_drift` (max |E − E0| \[J\], empty for damped or forced runs) and
//! `max_tip.<link>` \[m\] per flexible link. Every column is a deterministic function of the
//! inputs, so the same sweep gives a byte-identical `sweep.csv` whatever the thread count or
//! sharding; the wall times, which are not, go to `timing.csv` (`run`, `wall_time`, `skipped`).
//!
//! A shard `I/N` (0 ≤ I < N) runs the runs with index ≡ I (mod N) (round robin, so each shard
//! gets a similar mix of parameters) and writes `sweep.shard-I-of-N.csv`; [`merge_shards`]
//! concatenates the shard files in run order into `sweep.csv`, after checking that they cover
//! every run exactly once.
//!
//! # Re-running
//! Each run records in its `summary.json` (`inputs.overrides`) its index, its parameter values and
//! a hash of everything that determines its result (the run's scenario and the bytes of the URDF,
//! the overlay and the torque series). A run whose `summary.json` exists with the same record is
//! skipped and its row is rebuilt from the summary — unless it was interrupted (Ctrl-C), which
//! runs again.

use std::collections::BTreeSet;
use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Mutex;

use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::{Deserialize, Deserializer};
use serde_json::{json, Map, Value};

use super::inputs::actuated_coordinate;
use super::job::{run_scenario, JobError, JobOptions};
use super::scenario::{Scenario, ScenarioError};
use super::StopReason;
use crate::io::{load_robot, LoadError, LoadOptions};
use crate::model::Model;
use crate::output::csv::{Field, TableWriter};
use crate::output::summary::Summary;
use crate::output::OutputError;
// The joint and link keys a sweep may set: all those of the flexibility overlay.
use crate::io::{FLEX_JOINT_KEYS as JOINT_KEYS, FLEX_LINK_KEYS as LINK_KEYS};

/// Top-level keys of the flexibility overlay (`flexibility.<key>`).
const FLEX_TOP_KEYS: &[&str] = &["gravity", "geometric_stiffening"];

/// Prefix of the sweep's entries in a run's `summary.json` `inputs.overrides`.
const RECORD_PREFIX: &str = "sweep.";

/// How the value lists combine into runs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SweepMode {
    /// Cartesian product of all lists (last parameter fastest).
    #[default]
    Grid,
    /// Zip: run `i` takes the `i`-th value of every list (all lists of equal length).
    List,
}

/// The `output` block of a sweep file.
#[derive(Clone, Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepOutput {
    /// Output directory (relative to the sweep file).
    #[serde(default)]
    pub dir: Option<PathBuf>,
}

/// The values of one parameter as written.
#[derive(Clone, Debug, PartialEq)]
pub enum ParamSpec {
    /// Explicit values (a list, `{values: [...]}` or a single scalar).
    Values(Vec<Value>),
    /// `count` values from `from` to `to`, ends included; log-spaced with `log: true`. Interior
    /// values are rounded to 12 significant digits.
    Range {
        /// First value.
        from: f64,
        /// Last value.
        to: f64,
        /// Number of values (≥ 1).
        count: usize,
        /// Geometric instead of arithmetic spacing (`from`, `to` > 0).
        log: bool,
    },
}

impl ParamSpec {
    /// The values, in order.
    pub fn values(&self) -> Result<Vec<Value>, String> {
        match self {
            ParamSpec::Values(v) if v.is_empty() => Err("empty list of values".into()),
            ParamSpec::Values(v) => Ok(v.clone()),
            ParamSpec::Range {
                from,
                to,
                count,
                log,
            } => {
                if !(from.is_finite() && to.is_finite()) {
                    return Err("`from` and `to` must be finite".into());
                }
                if *count == 0 {
                    return Err("`count` must be at least 1".into());
                }
                if *log && !(*from > 0.0 && *to > 0.0) {
                    return Err("`log: true` needs positive `from` and `to`".into());
                }
                let n = *count;
                Ok((0..n)
                    .map(|k| {
                        let x = if n == 1 {
                            *from
                        } else if k == n - 1 {
                            *to
                        } else {
                            let s = k as f64 / (n - 1) as f64;
                            if *log {
                                (from.ln() + s * (to.ln() - from.ln())).exp()
                            } else {
                                from + s * (to - from)
                            }
                        };
                        // 12 significant digits: 1e5…1e7 in 3 gives 1e6, not 999999.9999999998.
                        json!(format!("{x:.11e}").parse::<f64>().unwrap_or(x))
                    })
                    .collect())
            }
        }
    }
}

impl<'de> Deserialize<'de> for ParamSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = ParamSpec;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str(
                    "a list of values, a single value, {values: [...]} or {from, to, count[, log]}",
                )
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<ParamSpec, A::Error> {
                let mut v = Vec::new();
                while let Some(x) = seq.next_element::<Value>()? {
                    v.push(x);
                }
                Ok(ParamSpec::Values(v))
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<ParamSpec, A::Error> {
                const FIELDS: &[&str] = &["values", "from", "to", "count", "log"];
                let (mut values, mut from, mut to, mut count, mut log) =
                    (None, None, None, None, None);
                while let Some(k) = map.next_key::<String>()? {
                    match k.as_str() {
                        "values" => values = Some(map.next_value::<Vec<Value>>()?),
                        "from" => from = Some(map.next_value::<f64>()?),
                        "to" => to = Some(map.next_value::<f64>()?),
                        "count" => count = Some(map.next_value::<usize>()?),
                        "log" => log = Some(map.next_value::<bool>()?),
                        other => return Err(de::Error::unknown_field(other, FIELDS)),
                    }
                }
                match (values, from, to, count) {
                    (Some(v), None, None, None) if log.is_none() => Ok(ParamSpec::Values(v)),
                    (None, Some(from), Some(to), Some(count)) => {
                        Ok(ParamSpec::Range { from, to, count, log: log.unwrap_or(false) })
                    }
                    _ => Err(de::Error::custom("expected either `values: [...]` or all of `from`, `to`, `count` (and optionally `log`)")),
                }
            }
            fn visit_bool<E: de::Error>(self, x: bool) -> Result<ParamSpec, E> {
                Ok(ParamSpec::Values(vec![json!(x)]))
            }
            fn visit_i64<E: de::Error>(self, x: i64) -> Result<ParamSpec, E> {
                Ok(ParamSpec::Values(vec![json!(x)]))
            }
            fn visit_u64<E: de::Error>(self, x: u64) -> Result<ParamSpec, E> {
                Ok(ParamSpec::Values(vec![json!(x)]))
            }
            fn visit_f64<E: de::Error>(self, x: f64) -> Result<ParamSpec, E> {
                Ok(ParamSpec::Values(vec![json!(x)]))
            }
            fn visit_str<E: de::Error>(self, x: &str) -> Result<ParamSpec, E> {
                Ok(ParamSpec::Values(vec![json!(x)]))
            }
        }
        d.deserialize_any(V)
    }
}

/// The parameters in the order written.
#[derive(Clone, Debug, Default)]
struct Params(Vec<(String, ParamSpec)>);

impl<'de> Deserialize<'de> for Params {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Params;
            fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
                f.write_str("a mapping of parameter path to values")
            }
            fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Params, A::Error> {
                let mut v: Vec<(String, ParamSpec)> = Vec::new();
                while let Some(k) = map.next_key::<String>()? {
                    if v.iter().any(|(n, _)| *n == k) {
                        return Err(de::Error::custom(format!("parameter `{k}` given twice")));
                    }
                    let spec = map.next_value::<ParamSpec>()?;
                    v.push((k, spec));
                }
                Ok(Params(v))
            }
        }
        d.deserialize_map(V)
    }
}

/// The sweep file as written.
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SweepFile {
    scenario: PathBuf,
    #[serde(default)]
    mode: SweepMode,
    parameters: Params,
    #[serde(default)]
    output: SweepOutput,
}

/// A sweep that cannot be read, planned, run or merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A file cannot be read or written.
    #[error("{path}: {message}")]
    Io {
        /// File.
        path: PathBuf,
        /// What failed.
        message: String,
    },
    /// Malformed YAML or an unknown key (with its line).
    #[error("{path}:{line}:{column}: error: {message}")]
    Parse {
        /// Sweep file.
        path: PathBuf,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column (0 when unknown).
        column: usize,
        /// What the parser said.
        message: String,
    },
    /// A parameter path that does not exist, or values that do not fit it.
    #[error("{path}:{line}: error: parameters.{parameter}: {message}")]
    Parameter {
        /// Sweep file.
        path: PathBuf,
        /// 1-based line of the parameter (0 when not found).
        line: usize,
        /// The parameter path.
        parameter: String,
        /// What is wrong.
        message: String,
    },
    /// The base scenario is invalid.
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The base robot does not load.
    #[error("{0}")]
    Load(#[from] LoadError),
    /// One run's scenario (after setting its parameters) is invalid.
    #[error("run {index}: {message}")]
    Run {
        /// Run index.
        index: usize,
        /// What is wrong.
        message: String,
    },
    /// A bad `--shard` or an inconsistent set of shard files.
    #[error("{0}")]
    Shard(String),
}

/// Where a parameter goes.
#[derive(Clone, Debug, PartialEq)]
enum Target {
    /// The flexibility overlay: the key path inside it (`["joints", "joint2", "stiffness"]`).
    Overlay(Vec<String>),
    /// The scenario (its JSON form): the key path.
    Scenario(Vec<String>),
}

/// One parameter of a sweep.
#[derive(Clone, Debug)]
pub struct Parameter {
    /// Its path as written (`joints.joint2.stiffness`).
    pub path: String,
    /// Its values, in order.
    pub values: Vec<Value>,
    target: Target,
}

/// One run of a sweep: its index and its value of each parameter (same order as
/// [`Sweep::parameters`]).
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Index in the run order.
    pub index: usize,
    /// Values, one per parameter.
    pub values: Vec<Value>,
}

/// A planned sweep: the base scenario, the parameters and the runs.
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The sweep file.
    pub path: PathBuf,
    /// The base scenario file.
    pub scenario_path: PathBuf,
    /// The base scenario (paths resolved).
    pub scenario: Scenario,
    /// How the lists combine.
    pub mode: SweepMode,
    /// The parameters, in the order written.
    pub parameters: Vec<Parameter>,
    /// The runs, in run order.
    pub runs: Vec<RunSpec>,
    /// Output directory.
    pub dir: PathBuf,
    /// Flexible links whose max |tip| is a column (base model's, then those the sweep names).
    pub tip_links: Vec<String>,
    /// The base overlay (`Null` when the scenario has none).
    overlay: serde_norway::Value,
    /// Hash of the input files (URDF, overlay, torque series).
    files_hash: u64,
}

/// A run ready to start: its scenario and what it records.
#[derive(Clone, Debug)]
pub struct PreparedRun {
    /// Run index.
    pub index: usize,
    /// The run's scenario (output in `run_<i>/`).
    pub scenario: Scenario,
    /// Text of the run's flexibility overlay, when it has its own.
    pub overlay: Option<String>,
    /// The record written into the summary's `inputs.overrides`.
    pub record: Map<String, Value>,
}

/// 64-bit FNV-1a (stable across platforms and versions, unlike `DefaultHasher`).
fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= u64::from(*b);
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}
const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

/// 1-based line of the first line of `text` that starts (after indentation) with `key:`
/// (optionally quoted); 0 if none.
fn line_of(text: &str, key: &str) -> usize {
    for (i, line) in text.lines().enumerate() {
        let t = line.trim_start();
        for k in [key.to_string(), format!("\"{key}\""), format!("'{key}'")] {
            if let Some(rest) = t.strip_prefix(&k) {
                if rest.trim_start().starts_with(':') {
                    return i + 1;
                }
            }
        }
    }
    0
}

/// The value as a short display string (numbers by the CSV format, strings bare).
pub fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Number(n) => match n.as_f64() {
            Some(x) if n.is_f64() => {
                let mut s = String::new();
                crate::output::csv::format_f64(&mut s, x);
                s
            }
            _ => n.to_string(),
        },
        other => other.to_string(),
    }
}

impl Sweep {
    /// Read and plan a sweep file: parse it (unknown keys are errors with their line), read the
    /// base scenario and its robot, check every parameter path against them, expand the runs and
    /// build and validate each run's scenario.
    pub fn from_file(path: &Path) -> Result<Sweep, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|e| SweepError::Io {
            path: path.to_path_buf(),
            message: format!("cannot read: {e}"),
        })?;
        let file: SweepFile = serde_norway::from_str(&text).map_err(|e| {
            let (line, column) = e
                .location()
                .map(|l| (l.line(), l.column()))
                .unwrap_or((0, 0));
            SweepError::Parse {
                path: path.to_path_buf(),
                line,
                column,
                message: e.to_string(),
            }
        })?;
        let base = path.parent().unwrap_or(Path::new("."));
        let scenario_path = base.join(&file.scenario);
        let scenario = Scenario::from_file(&scenario_path)?;
        let load = LoadOptions {
            flexibility: scenario.flexibility.clone(),
            package_paths: scenario.package_paths.clone(),
            require_meshes: false,
        };
        let model = load_robot(&scenario.robot, &load)?.model;
        let bad = |p: &str, message: String| SweepError::Parameter {
            path: path.to_path_buf(),
            line: line_of(&text, p),
            parameter: p.to_string(),
            message,
        };

        if file.parameters.0.is_empty() {
            return Err(SweepError::Parse {
                path: path.to_path_buf(),
                line: line_of(&text, "parameters"),
                column: 0,
                message: "`parameters` is empty: give at least one parameter path with its values"
                    .into(),
            });
        }
        let mut parameters = Vec::new();
        for (p, spec) in &file.parameters.0 {
            let target = classify(p, &model).map_err(|m| bad(p, m))?;
            let values = spec.values().map_err(|m| bad(p, m))?;
            parameters.push(Parameter {
                path: p.clone(),
                values,
                target,
            });
        }
        for (i, a) in parameters.iter().enumerate() {
            for b in &parameters[..i] {
                if overlaps(&a.target, &b.target) {
                    return Err(bad(&a.path, format!("sets the same value as `{}`", b.path)));
                }
            }
        }
        let runs = expand(&parameters, file.mode).map_err(|m| bad(&parameters[0].path, m))?;

        let dir = match &file.output.dir {
            Some(d) => base.join(d),
            None => base.join("out").join(path.file_stem().unwrap_or_default()),
        };
        let overlay = match &scenario.flexibility {
            Some(f) => {
                let t = std::fs::read_to_string(f).map_err(|e| SweepError::Io {
                    path: f.clone(),
                    message: format!("cannot read: {e}"),
                })?;
                serde_norway::from_str(&t).map_err(|e| SweepError::Io {
                    path: f.clone(),
                    message: format!("not valid YAML: {e}"),
                })?
            }
            None => serde_norway::Value::Null,
        };
        let mut files_hash = FNV_OFFSET;
        for f in [Some(&scenario.robot), scenario.inputs.series.as_ref()]
            .into_iter()
            .flatten()
        {
            let bytes = std::fs::read(f).map_err(|e| SweepError::Io {
                path: f.clone(),
                message: format!("cannot read: {e}"),
            })?;
            fnv(&mut files_hash, &bytes);
        }
        let mut tip_links: Vec<String> = model
            .flexible_bodies()
            .map(|(_, b)| b.name.clone())
            .collect();
        for p in &parameters {
            if let Target::Overlay(k) = &p.target {
                if k[0] == "links" && !tip_links.contains(&k[1]) {
                    tip_links.push(k[1].clone());
                }
            }
        }
        // Tree order, as summary.json lists them.
        tip_links.sort_by_key(|l| model.bodies.iter().position(|b| b.name == *l));

        let sweep = Sweep {
            path: path.to_path_buf(),
            scenario_path,
            scenario,
            mode: file.mode,
            parameters,
            runs,
            dir,
            tip_links,
            overlay,
            files_hash,
        };
        // Every run's scenario must be valid before anything runs.
        for r in &sweep.runs {
            sweep.prepare(r.index, false)?;
        }
        Ok(sweep)
    }

    /// Directory of run `index`.
    pub fn run_dir(&self, index: usize) -> PathBuf {
        self.dir.join(format!("run_{index}"))
    }

    /// The scenario of run `index` (outputs in [`Sweep::run_dir`], plots as asked), the text of
    /// its overlay and its record.
    pub fn prepare(&self, index: usize, plots: bool) -> Result<PreparedRun, SweepError> {
        let run = self.runs.get(index).ok_or_else(|| SweepError::Run {
            index,
            message: "no such run".into(),
        })?;
        let fail = |message: String| SweepError::Run { index, message };
        let mut sj = serde_json::to_value(&self.scenario).map_err(|e| fail(e.to_string()))?;
        let mut overlay = self.overlay.clone();
        let mut overlay_changed = false;
        let mut record = Map::new();
        record.insert(format!("{RECORD_PREFIX}run"), json!(index));
        for (p, v) in self.parameters.iter().zip(&run.values) {
            record.insert(format!("{RECORD_PREFIX}{}", p.path), v.clone());
            match &p.target {
                Target::Scenario(keys) => set_json(&mut sj, keys, v.clone())
                    .map_err(|m| fail(format!("{}: {m}", p.path)))?,
                Target::Overlay(keys) => {
                    let yv =
                        serde_norway::to_value(v).map_err(|e| fail(format!("{}: {e}", p.path)))?;
                    set_yaml(&mut overlay, keys, yv);
                    overlay_changed = true;
                }
            }
        }
        let mut scenario: Scenario = serde_json::from_value(sj)
            .map_err(|e| fail(format!("scenario with this run's values: {e}")))?;
        let dir = self.run_dir(index);
        scenario.output.dir = dir.clone();
        scenario.output.plots = plots;
        let overlay_text = if overlay_changed {
            let t = serde_norway::to_string(&overlay)
                .map_err(|e| fail(format!("flexibility overlay: {e}")))?;
            scenario.flexibility = Some(dir.join("flexibility.yaml"));
            Some(t)
        } else {
            None
        };
        scenario
            .validate(&self.path)
            .map_err(|e| fail(e.to_string()))?;

        // The hash: every input of the result, paths excluded (so a moved folder still matches).
        let mut h = self.files_hash;
        let mut canon = serde_json::to_value(&scenario).map_err(|e| fail(e.to_string()))?;
        if let Some(m) = canon.as_object_mut() {
            for k in ["robot", "flexibility", "package_paths"] {
                m.remove(k);
            }
            if let Some(o) = m.get_mut("output").and_then(Value::as_object_mut) {
                o.remove("dir");
                o.remove("plots");
            }
            if let Some(i) = m.get_mut("inputs").and_then(Value::as_object_mut) {
                i.remove("series");
            }
        }
        fnv(&mut h, canon.to_string().as_bytes());
        let flex_text = match &overlay_text {
            Some(t) => t.clone(),
            None => serde_norway::to_string(&overlay).unwrap_or_default(),
        };
        fnv(&mut h, flex_text.as_bytes());
        record.insert(format!("{RECORD_PREFIX}hash"), json!(format!("{h:016x}")));
        Ok(PreparedRun {
            index,
            scenario,
            overlay: overlay_text,
            record,
        })
    }

    /// Column names of `sweep.csv`.
    pub fn header(&self) -> Vec<String> {
        let mut h = vec!["run".to_string()];
        h.extend(self.parameters.iter().map(|p| p.path.clone()));
        h.extend(
            [
                "stop",
                "stop_detail",
                "final_time",
                "steps",
                "rejected_steps",
                "f_evals",
                "energy_drift",
            ]
            .map(String::from),
        );
        h.extend(self.tip_links.iter().map(|l| format!("max_tip.{l}")));
        h
    }

    /// Write the `sweep.csv` row of run `index` from its summary.
    fn write_row(&self, w: &mut TableWriter, index: usize, s: &Summary) -> Result<(), OutputError> {
        let texts: Vec<String> = self.runs[index].values.iter().map(value_text).collect();
        let (kind, detail) = stop_texts(&s.stop);
        let mut f: Vec<Field> = vec![Field::U64(index as u64)];
        f.extend(texts.iter().map(|t| Field::Str(t)));
        f.push(Field::Str(kind));
        f.push(Field::Str(&detail));
        f.push(Field::F64(s.final_time));
        f.push(Field::U64(s.integrator.accepted_steps));
        f.push(Field::U64(s.integrator.rejected_steps));
        f.push(Field::U64(s.integrator.f_evals));
        f.push(
            s.energy_drift
                .map_or(Field::Str(""), |d| Field::F64(d.max_abs_drift)),
        );
        for l in &self.tip_links {
            f.push(
                s.max_tip
                    .iter()
                    .find(|t| t.link == *l)
                    .map_or(Field::Str(""), |t| Field::F64(t.max_norm)),
            );
        }
        w.write_row(&f)
    }

    /// The existing summary of a run, if it matches `record` and the run was not interrupted.
    fn existing(&self, prep: &PreparedRun) -> Option<Summary> {
        let s = Summary::read(self.run_dir(prep.index).join(crate::output::SUMMARY_JSON)).ok()?;
        let rec: Map<String, Value> = s
            .inputs
            .overrides
            .iter()
            .filter(|(k, _)| k.starts_with(RECORD_PREFIX))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        (rec == prep.record && s.stop != StopReason::Interrupted).then_some(s)
    }

    /// Run the sweep (or one shard of it) and write its table. See [`ExecOptions`].
    pub fn execute(&self, opts: &ExecOptions<'_>) -> Result<SweepOutcome, SweepError> {
        let (shard, shards) = opts.shard.unwrap_or((0, 1));
        if shards == 0 || shard >= shards {
            return Err(SweepError::Shard(format!(
                "--shard {shard}/{shards}: expected I/N with 0 ≤ I < N"
            )));
        }
        let mine: Vec<usize> = (0..self.runs.len())
            .filter(|i| i % shards == shard)
            .collect();
        std::fs::create_dir_all(&self.dir).map_err(|e| SweepError::Io {
            path: self.dir.clone(),
            message: format!("cannot create: {e}"),
        })?;
        let results: Mutex<Vec<RunOutcome>> = Mutex::new(Vec::with_capacity(mine.len()));
        let done = std::sync::atomic::AtomicUsize::new(0);
        let jobs = opts
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| SweepError::Shard(format!("cannot start {jobs} threads: {e}")))?;
        pool.install(|| {
            use rayon::prelude::*;
            mine.par_iter().for_each(|&i| {
                let outcome = self.run_one(i, opts);
                let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                if let Some(cb) = opts.on_done {
                    cb(n, mine.len(), &outcome);
                }
                if let Ok(mut r) = results.lock() {
                    r.push(outcome);
                }
            });
        });
        let mut results = results.into_inner().unwrap_or_default();
        results.sort_by_key(|r| r.index);

        let (csv, timing) = if shards == 1 {
            (self.dir.join("sweep.csv"), self.dir.join("timing.csv"))
        } else {
            (
                self.dir.join(shard_file_name(shard, shards)),
                self.dir
                    .join(format!("timing.shard-{shard}-of-{shards}.csv")),
            )
        };
        let io = |e: OutputError| SweepError::Io {
            path: csv.clone(),
            message: e.to_string(),
        };
        let mut w = TableWriter::create(&csv, &self.header()).map_err(io)?;
        let mut t = TableWriter::create(&timing, &["run", "wall_time", "skipped"]).map_err(io)?;
        for r in &results {
            if let Ok(s) = &r.result {
                self.write_row(&mut w, r.index, s).map_err(io)?;
                t.write_row(&[
                    Field::U64(r.index as u64),
                    Field::F64(s.wall_time),
                    Field::U64(u64::from(r.skipped)),
                ])
                .map_err(io)?;
            }
        }
        w.finish().map_err(io)?;
        t.finish().map_err(io)?;
        Ok(SweepOutcome { csv, runs: results })
    }

    /// Run (or skip) one run.
    fn run_one(&self, index: usize, opts: &ExecOptions<'_>) -> RunOutcome {
        let result = (|| {
            let prep = self.prepare(index, opts.plots).map_err(|e| e.to_string())?;
            if !opts.force {
                if let Some(s) = self.existing(&prep) {
                    return Ok((s, true));
                }
            }
            if opts.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Err("not started: the sweep was interrupted".to_string());
            }
            let dir = self.run_dir(index);
            std::fs::create_dir_all(&dir)
                .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
            // A stale summary must not survive a failed re-run.
            let _ = std::fs::remove_file(dir.join(crate::output::SUMMARY_JSON));
            if let Some(t) = &prep.overlay {
                let f = dir.join("flexibility.yaml");
                std::fs::write(&f, t).map_err(|e| format!("{}: cannot write: {e}", f.display()))?;
            }
            let jo = JobOptions {
                scenario_path: Some(self.scenario_path.clone()),
                stop: opts.stop,
                overrides: prep.record.clone(),
                ..Default::default()
            };
            match run_scenario(&prep.scenario, jo) {
                Ok(r) => Ok((r.summary, false)),
                Err(JobError::Load(e)) => Err(e.to_string()),
                Err(e) => Err(e.to_string()),
            }
        })();
        match result {
            Ok((s, skipped)) => RunOutcome {
                index,
                skipped,
                result: Ok(s),
            },
            Err(e) => RunOutcome {
                index,
                skipped: false,
                result: Err(e),
            },
        }
    }
}

/// The `stop` and `stop_detail` cells of a stop reason.
fn stop_texts(s: &StopReason) -> (&'static str, String) {
    (s.kind(), s.detail())
}

/// Options of [`Sweep::execute`].
#[derive(Default)]
pub struct ExecOptions<'a> {
    /// Worker threads [default: the machine's cores].
    pub jobs: Option<usize>,
    /// Run only shard `(I, N)`: the runs with index ≡ I (mod N); 0 ≤ I < N.
    pub shard: Option<(usize, usize)>,
    /// Write plots for every run (off by default: they cost more than a short run).
    pub plots: bool,
    /// Re-run runs whose results exist.
    pub force: bool,
    /// Set to stop: running runs end cleanly (interrupted), the rest do not start.
    pub stop: Option<&'a AtomicBool>,
    /// Called when a run finishes (or is skipped or fails): (finished so far, runs in this
    /// shard, outcome). Called from worker threads.
    #[allow(clippy::type_complexity)]
    pub on_done: Option<&'a (dyn Fn(usize, usize, &RunOutcome) + Sync)>,
}

/// How one run ended.
#[derive(Debug)]
pub struct RunOutcome {
    /// Run index.
    pub index: usize,
    /// True when the results existed and the run was skipped.
    pub skipped: bool,
    /// Its summary, or why it could not run (bad input, unwritable output).
    pub result: Result<Summary, String>,
}

/// What [`Sweep::execute`] did.
#[derive(Debug)]
pub struct SweepOutcome {
    /// The table written (`sweep.csv` or the shard's file).
    pub csv: PathBuf,
    /// The runs of this shard, by index.
    pub runs: Vec<RunOutcome>,
}

impl SweepOutcome {
    /// Runs that could not run at all.
    pub fn errors(&self) -> impl Iterator<Item = &RunOutcome> {
        self.runs.iter().filter(|r| r.result.is_err())
    }

    /// Runs that ran but stopped early.
    pub fn stopped_early(&self) -> impl Iterator<Item = &RunOutcome> {
        self.runs
            .iter()
            .filter(|r| r.result.as_ref().is_ok_and(|s| !s.stop.is_completed()))
    }
}

/// File name of shard `i` of `n`: `sweep.shard-<i>-of-<n>.csv`.
pub fn shard_file_name(i: usize, n: usize) -> String {
    format!("sweep.shard-{i}-of-{n}.csv")
}

/// Parse `I/N`.
pub fn parse_shard(s: &str) -> Result<(usize, usize), String> {
    let (i, n) = s
        .split_once('/')
        .ok_or_else(|| format!("expected I/N (e.g. 0/4), got \"{s}\""))?;
    let i: usize = i
        .trim()
        .parse()
        .map_err(|_| format!("\"{i}\" is not a shard index"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("\"{n}\" is not a shard count"))?;
    if n == 0 || i >= n {
        return Err(format!("shard {i}/{n}: expected 0 ≤ I < N"));
    }
    Ok((i, n))
}

/// Concatenate the shard tables `sweep.shard-*-of-N.csv` in `dir` into `sweep.csv` in run order
/// (rows copied verbatim). `runs` is the sweep's run count: every run must appear exactly once.
/// Returns the path written.
pub fn merge_shards(dir: &Path, runs: usize) -> Result<PathBuf, SweepError> {
    let io = |p: &Path, e: std::io::Error| SweepError::Io {
        path: p.to_path_buf(),
        message: e.to_string(),
    };
    let mut files: Vec<(usize, usize, PathBuf)> = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(|e| io(dir, e))? {
        let entry = entry.map_err(|e| io(dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let parsed = name
            .strip_prefix("sweep.shard-")
            .and_then(|r| r.strip_suffix(".csv"))
            .and_then(|r| {
                let (i, n) = r.split_once("-of-")?;
                Some((i.parse::<usize>().ok()?, n.parse::<usize>().ok()?))
            });
        if let Some((i, n)) = parsed {
            files.push((i, n, entry.path()));
        }
    }
    let counts: BTreeSet<usize> = files.iter().map(|f| f.1).collect();
    let n = match counts.len() {
        0 => {
            return Err(SweepError::Shard(format!(
                "{}: no sweep.shard-I-of-N.csv files to merge",
                dir.display()
            )))
        }
        1 => counts.into_iter().next().unwrap_or(1),
        _ => {
            return Err(SweepError::Shard(format!(
                "{}: shard files of different shard counts {counts:?}; remove the stale ones",
                dir.display()
            )))
        }
    };
    files.sort();
    let have: Vec<usize> = files.iter().map(|f| f.0).collect();
    let missing: Vec<usize> = (0..n).filter(|i| !have.contains(i)).collect();
    if !missing.is_empty() {
        return Err(SweepError::Shard(format!(
            "{}: shards {missing:?} of {n} are missing",
            dir.display()
        )));
    }
    let mut header: Option<String> = None;
    let mut rows: Vec<(usize, String)> = Vec::new();
    for (_, _, p) in &files {
        let text = std::fs::read_to_string(p).map_err(|e| io(p, e))?;
        let mut lines = text.lines();
        let h = lines.next().unwrap_or("").to_string();
        match &header {
            None => header = Some(h),
            Some(h0) if *h0 != h => {
                return Err(SweepError::Shard(format!(
                    "{}: header differs from the other shards' (a different sweep?)",
                    p.display()
                )))
            }
            Some(_) => {}
        }
        for (k, l) in lines.enumerate() {
            let idx = l
                .split(',')
                .next()
                .and_then(|x| x.parse::<usize>().ok())
                .ok_or_else(|| {
                    SweepError::Shard(format!("{}:{}: no run index", p.display(), k + 2))
                })?;
            rows.push((idx, l.to_string()));
        }
    }
    rows.sort_by_key(|r| r.0);
    let got: Vec<usize> = rows.iter().map(|r| r.0).collect();
    let expected: Vec<usize> = (0..runs).collect();
    if got != expected {
        let missing: Vec<usize> = expected
            .iter()
            .copied()
            .filter(|i| !got.contains(i))
            .collect();
        return Err(SweepError::Shard(format!(
            "{}: the shard files hold {} rows for {runs} runs (missing runs: {missing:?}); run the missing shards first",
            dir.display(),
            got.len()
        )));
    }
    let mut out = header.unwrap_or_default();
    out.push('\n');
    for (_, l) in rows {
        out.push_str(&l);
        out.push('\n');
    }
    let path = dir.join("sweep.csv");
    std::fs::write(&path, out).map_err(|e| io(&path, e))?;
    Ok(path)
}

/// Where a parameter path goes, checked against the model.
fn classify(p: &str, model: &Model) -> Result<Target, String> {
    let keys: Vec<String> = p.split('.').map(str::to_string).collect();
    if keys.iter().any(String::is_empty) {
        return Err("empty component in the parameter path".into());
    }
    let joints: Vec<&str> = model.joints().map(|(_, j)| j.name.as_str()).collect();
    let links: Vec<&str> = model
        .bodies
        .iter()
        .skip(1)
        .map(|b| b.name.as_str())
        .collect();
    match keys[0].as_str() {
        "joints" => {
            if keys.len() != 3 {
                return Err("expected joints.<joint>.<key>".into());
            }
            if !joints.contains(&keys[1].as_str()) {
                return Err(format!(
                    "no moving joint \"{}\" in the robot; joints are: {}",
                    keys[1],
                    joints.join(", ")
                ));
            }
            if !JOINT_KEYS.contains(&keys[2].as_str()) {
                return Err(format!(
                    "unknown joint key \"{}\"; expected one of: {}",
                    keys[2],
                    JOINT_KEYS.join(", ")
                ));
            }
            Ok(Target::Overlay(keys))
        }
        "links" => {
            if keys.len() != 3 {
                return Err("expected links.<link>.<key>".into());
            }
            if !links.contains(&keys[1].as_str()) {
                return Err(format!(
                    "no link \"{}\" that can be flexible in the robot; links are: {}",
                    keys[1],
                    links.join(", ")
                ));
            }
            if !LINK_KEYS.contains(&keys[2].as_str()) {
                return Err(format!(
                    "unknown link key \"{}\"; expected one of: {}",
                    keys[2],
                    LINK_KEYS.join(", ")
                ));
            }
            Ok(Target::Overlay(keys))
        }
        "flexibility" => {
            if keys.len() != 2 || !FLEX_TOP_KEYS.contains(&keys[1].as_str()) {
                return Err(format!(
                    "expected flexibility.<key> with key one of: {}",
                    FLEX_TOP_KEYS.join(", ")
                ));
            }
            Ok(Target::Overlay(keys[1..].to_vec()))
        }
        "robot" | "flexibility_file" | "package_paths" => Err(format!(
            "`{}` cannot be swept (sweep its values instead)",
            keys[0]
        )),
        _ => {
            if p == "output.dir" || p == "output.plots" {
                return Err("set by the sweep (`output.dir` of the sweep file, `--plots`)".into());
            }
            // Map-valued scenario keys: the last component is a name.
            let names = |what: &str, ok: bool, list: String| {
                if ok {
                    Ok(Target::Scenario(keys.clone()))
                } else {
                    Err(format!("no {what} \"{}\" in the robot; {list}", keys[2]))
                }
            };
            match (
                keys[0].as_str(),
                keys.get(1).map(String::as_str),
                keys.len(),
            ) {
                ("initial", Some("q" | "v"), 3) => names(
                    "coordinate",
                    model.coordinates.index(&keys[2]).is_some(),
                    format!("coordinates are: {}", model.coordinates.names.join(", ")),
                ),
                ("inputs", Some("torques"), 3) => names(
                    "moving joint",
                    actuated_coordinate(model, &keys[2]).is_some(),
                    format!("joints are: {}", joints.join(", ")),
                ),
                _ => {
                    // A struct path: it must exist in the scenario's serialized form.
                    let probe =
                        serde_json::to_value(Scenario::for_robot(Path::new("r.urdf"), None))
                            .unwrap_or_default();
                    let mut cur = &probe;
                    for (d, k) in keys.iter().enumerate() {
                        match cur.as_object().and_then(|m| m.get(k)) {
                            Some(v) => cur = v,
                            None => {
                                let here = if d == 0 {
                                    "the scenario".to_string()
                                } else {
                                    format!("`{}`", keys[..d].join("."))
                                };
                                let known: Vec<String> = cur
                                    .as_object()
                                    .map(|m| m.keys().cloned().collect())
                                    .unwrap_or_default();
                                return Err(format!(
                                    "no parameter of that name: {here} has no key \"{k}\"{}; flexibility values are joints.<joint>.<key> and links.<link>.<key>",
                                    if known.is_empty() { String::new() } else { format!(" (keys: {})", known.join(", ")) }
                                ));
                            }
                        }
                    }
                    Ok(Target::Scenario(keys))
                }
            }
        }
    }
}

/// True when two targets set the same value (one path a prefix of the other, or a link's
/// `flexural_rigidity` against its `_y`/`_z`).
fn overlaps(a: &Target, b: &Target) -> bool {
    let (x, y) = match (a, b) {
        (Target::Overlay(x), Target::Overlay(y)) | (Target::Scenario(x), Target::Scenario(y)) => {
            (x, y)
        }
        _ => return false,
    };
    let n = x.len().min(y.len());
    if x[..n] == y[..n] {
        return true;
    }
    x.len() == 3
        && y.len() == 3
        && x[..2] == y[..2]
        && (x[2].starts_with(&format!("{}_", y[2])) || y[2].starts_with(&format!("{}_", x[2])))
}

/// The runs of a sweep in run order.
fn expand(params: &[Parameter], mode: SweepMode) -> Result<Vec<RunSpec>, String> {
    match mode {
        SweepMode::List => {
            let n = params[0].values.len();
            if let Some(p) = params.iter().find(|p| p.values.len() != n) {
                return Err(format!(
                    "mode: list needs lists of equal length: `{}` has {n} values, `{}` has {}",
                    params[0].path,
                    p.path,
                    p.values.len()
                ));
            }
            Ok((0..n)
                .map(|i| RunSpec {
                    index: i,
                    values: params.iter().map(|p| p.values[i].clone()).collect(),
                })
                .collect())
        }
        SweepMode::Grid => {
            let total = params
                .iter()
                .try_fold(1usize, |acc, p| acc.checked_mul(p.values.len()))
                .ok_or("too many runs")?;
            Ok((0..total)
                .map(|index| {
                    let mut rest = index;
                    let mut values = vec![Value::Null; params.len()];
                    for (k, p) in params.iter().enumerate().rev() {
                        values[k] = p.values[rest % p.values.len()].clone();
                        rest /= p.values.len();
                    }
                    RunSpec { index, values }
                })
                .collect())
        }
    }
}

/// Set `keys` in a JSON object tree (map keys may be new; the path was checked).
fn set_json(root: &mut Value, keys: &[String], v: Value) -> Result<(), String> {
    let mut cur = root;
    for k in &keys[..keys.len() - 1] {
        if cur.is_null() {
            *cur = Value::Object(Map::new());
        }
        cur = cur
            .as_object_mut()
            .ok_or_else(|| format!("`{k}` is not a mapping"))?
            .entry(k.clone())
            .or_insert(Value::Null);
    }
    if cur.is_null() {
        *cur = Value::Object(Map::new());
    }
    let m = cur.as_object_mut().ok_or("not a mapping")?;
    m.insert(keys[keys.len() - 1].clone(), v);
    Ok(())
}

/// Set `keys` in the overlay, creating mappings; the key goes last in its mapping (read last, so it
/// wins) and replaces its per-direction variants (`K_y`, `K_z`).
fn set_yaml(root: &mut serde_norway::Value, keys: &[String], v: serde_norway::Value) {
    use serde_norway::{Mapping, Value as Y};
    let mut cur = root;
    for k in &keys[..keys.len() - 1] {
        if !cur.is_mapping() {
            *cur = Y::Mapping(Mapping::new());
        }
        let m = match cur {
            Y::Mapping(m) => m,
            _ => unreachable!("made a mapping above"),
        };
        let key = Y::String(k.clone());
        if !m.get(&key).is_some_and(Y::is_mapping) {
            m.insert(key.clone(), Y::Mapping(Mapping::new()));
        }
        cur = m
            .get_mut(&key)
            .unwrap_or_else(|| unreachable!("inserted above"));
    }
    if !cur.is_mapping() {
        *cur = Y::Mapping(Mapping::new());
    }
    if let Y::Mapping(m) = cur {
        let last = &keys[keys.len() - 1];
        for k in [last.clone(), format!("{last}_y"), format!("{last}_z")] {
            m.remove(Y::String(k));
        }
        m.insert(Y::String(last.clone()), v);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn param(path: &str, n: usize) -> Parameter {
        Parameter {
            path: path.into(),
            values: (0..n).map(|i| json!(i)).collect(),
            target: Target::Scenario(vec![path.into()]),
        }
    }

    #[test]
    fn grid_order_is_nested_loops_last_fastest() {
        let runs = expand(&[param("a", 2), param("b", 3)], SweepMode::Grid).unwrap();
        let got: Vec<(i64, i64)> = runs
            .iter()
            .map(|r| (r.values[0].as_i64().unwrap(), r.values[1].as_i64().unwrap()))
            .collect();
        assert_eq!(got, vec![(0, 0), (0, 1), (0, 2), (1, 0), (1, 1), (1, 2)]);
        assert!(expand(&[param("a", 2), param("b", 3)], SweepMode::List).is_err());
        assert_eq!(
            expand(&[param("a", 3), param("b", 3)], SweepMode::List)
                .unwrap()
                .len(),
            3
        );
    }

    #[test]
    fn ranges_include_both_ends() {
        let v = ParamSpec::Range {
            from: 1.0,
            to: 100.0,
            count: 3,
            log: true,
        }
        .values()
        .unwrap();
        assert_eq!(v[0], json!(1.0));
        assert_eq!(v[1], json!(10.0));
        assert_eq!(v[2], json!(100.0));
        let v = ParamSpec::Range {
            from: 0.0,
            to: 1.0,
            count: 5,
            log: false,
        }
        .values()
        .unwrap();
        assert_eq!(
            v,
            vec![json!(0.0), json!(0.25), json!(0.5), json!(0.75), json!(1.0)]
        );
        assert!(ParamSpec::Range {
            from: 0.0,
            to: 1.0,
            count: 3,
            log: true
        }
        .values()
        .is_err());
    }

    #[test]
    fn overlay_key_replaces_directional_variants_and_goes_last() {
        let mut y: serde_norway::Value = serde_norway::from_str(
            "links:\n  link2:\n    flexural_rigidity_y: 1.0\n    modes: 2\n",
        )
        .unwrap();
        set_yaml(
            &mut y,
            &["links".into(), "link2".into(), "flexural_rigidity".into()],
            serde_norway::Value::from(5.0),
        );
        let text = serde_norway::to_string(&y).unwrap();
        assert!(!text.contains("flexural_rigidity_y"), "{text}");
        assert!(
            text.find("modes").unwrap() < text.find("flexural_rigidity").unwrap(),
            "{text}"
        );
    }
}
