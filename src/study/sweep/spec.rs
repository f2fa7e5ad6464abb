//! The sweep file as written: its modes, parameter values and paths, and the errors of reading,
//! planning, running and merging a sweep. Where each parameter path goes (the overlay or the scenario) is decided
//! here, against the scenario's model.

use std::fmt;
use std::path::{Path, PathBuf};

use serde::de::{self, MapAccess, SeqAccess, Visitor};
use serde::Deserialize;
use serde::Deserializer;
use serde_json::{json, Value};

use crate::io::LoadError;
use crate::model::Model;
use crate::sim::inputs::actuated_coordinate;
use crate::sim::scenario::{Scenario, ScenarioError};
// The joint and link keys a sweep may set: all those of the flexibility overlay.
use crate::io::{FLEX_JOINT_KEYS as JOINT_KEYS, FLEX_LINK_KEYS as LINK_KEYS};

/// Top-level keys of the flexibility overlay (`flexibility.<key>`).
pub(super) const FLEX_TOP_KEYS: &[&str] = &["gravity", "geometric_stiffening"];

/// Prefix of the sweep's entries in a run's `summary.json` `inputs.overrides`.
pub(super) const RECORD_PREFIX: &str = "sweep.";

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
pub(super) struct Params(pub(super) Vec<(String, ParamSpec)>);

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
pub(super) struct SweepFile {
    pub(super) scenario: PathBuf,
    #[serde(default)]
    pub(super) mode: SweepMode,
    pub(super) parameters: Params,
    #[serde(default)]
    pub(super) output: SweepOutput,
}

/// A sweep that cannot be read, planned, run or merged.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SweepError {
    /// A file (the sweep file, the overlay, the robot's files) cannot be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// File.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// The scenario's flexibility overlay is not valid YAML.
    #[error("{}: not valid YAML: {source}", path.display())]
    Overlay {
        /// File.
        path: PathBuf,
        /// The parser's error (with its line).
        source: serde_norway::Error,
    },
    /// A file of the sweep's outputs cannot be created or written.
    #[error("{0}")]
    Output(#[from] crate::output::OutputError),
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
    #[error("run {index}: {source}")]
    Run {
        /// Run index.
        index: usize,
        /// What is wrong.
        source: RunError,
    },
    /// A bad `--shard` or an inconsistent set of shard files.
    #[error("{0}")]
    Shard(#[from] ShardError),
}

/// Why one run of a sweep cannot be prepared.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum RunError {
    /// The index is not one of the sweep's runs.
    #[error("no such run")]
    NoSuchRun,
    /// A parameter path goes through a scenario value that is not a mapping.
    #[error("{parameter}: `{key}` is not a mapping")]
    NotAMapping {
        /// The parameter path.
        parameter: String,
        /// The key whose value is not a mapping.
        key: String,
    },
    /// A value that does not convert to YAML for the overlay.
    #[error("{parameter}: {source}")]
    OverlayValue {
        /// The parameter path.
        parameter: String,
        /// The converter's error.
        source: serde_norway::Error,
    },
    /// The scenario with this run's values does not (de)serialize.
    #[error("scenario with this run's values: {0}")]
    Scenario(serde_json::Error),
    /// The overlay with this run's values does not serialize.
    #[error("flexibility overlay: {0}")]
    Overlay(serde_norway::Error),
    /// The scenario with this run's values is not valid.
    #[error("{0}")]
    Invalid(ScenarioError),
}

/// A shard that cannot run, or shard files that cannot be merged.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ShardError {
    /// Not `I/N` with 0 ≤ I < N.
    #[error("--shard {shard}/{shards}: expected I/N with 0 ≤ I < N")]
    Range {
        /// Index given.
        shard: usize,
        /// Count given.
        shards: usize,
    },
    /// The text of `--shard` is not `I/N`.
    #[error("{0}")]
    Syntax(ShardSyntax),
    /// No shard files in the directory.
    #[error("{}: no sweep.shard-I-of-N.csv files to merge", dir.display())]
    NoFiles {
        /// The sweep's directory.
        dir: PathBuf,
    },
    /// Shard files of different shard counts.
    #[error("{}: shard files of different shard counts {counts:?}; remove the stale ones", dir.display())]
    MixedCounts {
        /// The sweep's directory.
        dir: PathBuf,
        /// The counts found.
        counts: Vec<usize>,
    },
    /// Shard files missing.
    #[error("{}: shards {missing:?} of {count} are missing", dir.display())]
    Missing {
        /// The sweep's directory.
        dir: PathBuf,
        /// The missing shard indices.
        missing: Vec<usize>,
        /// The shard count.
        count: usize,
    },
    /// A shard file's header differs from the others'.
    #[error("{}: header differs from the other shards' (a different sweep?)", path.display())]
    Header {
        /// The shard file.
        path: PathBuf,
    },
    /// A row without a run index.
    #[error("{}:{line}: no run index", path.display())]
    NoRunIndex {
        /// The shard file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
    },
    /// The shard files do not hold every run exactly once.
    #[error("{}: the shard files hold {rows} rows for {runs} runs (missing runs: {missing:?}); run the missing shards first", dir.display())]
    Incomplete {
        /// The sweep's directory.
        dir: PathBuf,
        /// Rows found.
        rows: usize,
        /// Runs of the sweep.
        runs: usize,
        /// Runs without a row.
        missing: Vec<usize>,
    },
}

/// What is wrong with the text of `--shard I/N`.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ShardSyntax {
    /// No `/`.
    #[error("expected I/N (e.g. 0/4), got \"{0}\"")]
    NotAFraction(String),
    /// The index is not a number.
    #[error("\"{0}\" is not a shard index")]
    Index(String),
    /// The count is not a number.
    #[error("\"{0}\" is not a shard count")]
    Count(String),
    /// Out of range.
    #[error("shard {0}/{1}: expected 0 ≤ I < N")]
    Range(usize, usize),
}

/// Where a parameter goes.
#[derive(Clone, Debug, PartialEq)]
pub(super) enum Target {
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
    pub(super) target: Target,
}

/// 1-based line of the first line of `text` that starts (after indentation) with `key:`
/// (optionally quoted); 0 if none.
pub(super) fn line_of(text: &str, key: &str) -> usize {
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

/// Where a parameter path goes, checked against the model.
pub(super) fn classify(p: &str, model: &Model) -> Result<Target, String> {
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
pub(super) fn overlaps(a: &Target, b: &Target) -> bool {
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
