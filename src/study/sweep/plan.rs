//! A planned sweep: the runs in their order (grid or list), and each run's scenario and
//! flexibility overlay with its parameter values set, validated before anything runs.

use std::path::{Path, PathBuf};

use serde_json::{json, Map, Value};

use super::spec::{
    classify, line_of, overlaps, Parameter, RunError, SweepError, SweepFile, SweepMode, Target,
    RECORD_PREFIX,
};
use crate::io::{load_robot, LoadOptions};
use crate::sim::scenario::Scenario;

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
    pub(super) overlay: serde_norway::Value,
    /// Hash of the input files (URDF, overlay, torque series).
    pub(super) files_hash: u64,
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
pub(super) fn fnv(h: &mut u64, bytes: &[u8]) {
    for b in bytes {
        *h ^= u64::from(*b);
        *h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
}

pub(super) const FNV_OFFSET: u64 = 0xcbf2_9ce4_8422_2325;

impl Sweep {
    /// Read and plan a sweep file: parse it (unknown keys are errors with their line), read the
    /// base scenario and its robot, check every parameter path against them, expand the runs and
    /// build and validate each run's scenario.
    pub fn from_file(path: &Path) -> Result<Sweep, SweepError> {
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Read {
            path: path.to_path_buf(),
            source,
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
                let t = std::fs::read_to_string(f).map_err(|source| SweepError::Read {
                    path: f.clone(),
                    source,
                })?;
                serde_norway::from_str(&t).map_err(|source| SweepError::Overlay {
                    path: f.clone(),
                    source,
                })?
            }
            None => serde_norway::Value::Null,
        };
        let mut files_hash = FNV_OFFSET;
        for f in [Some(&scenario.robot), scenario.inputs.series.as_ref()]
            .into_iter()
            .flatten()
        {
            let bytes = std::fs::read(f).map_err(|source| SweepError::Read {
                path: f.clone(),
                source,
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
        let fail = |source: RunError| SweepError::Run { index, source };
        let run = self
            .runs
            .get(index)
            .ok_or_else(|| fail(RunError::NoSuchRun))?;
        let mut sj =
            serde_json::to_value(&self.scenario).map_err(|e| fail(RunError::Scenario(e)))?;
        let mut overlay = self.overlay.clone();
        let mut overlay_changed = false;
        let mut record = Map::new();
        record.insert(format!("{RECORD_PREFIX}run"), json!(index));
        for (p, v) in self.parameters.iter().zip(&run.values) {
            record.insert(format!("{RECORD_PREFIX}{}", p.path), v.clone());
            match &p.target {
                Target::Scenario(keys) => set_json(&mut sj, keys, v.clone()).map_err(|key| {
                    fail(RunError::NotAMapping {
                        parameter: p.path.clone(),
                        key,
                    })
                })?,
                Target::Overlay(keys) => {
                    let yv = serde_norway::to_value(v).map_err(|source| {
                        fail(RunError::OverlayValue {
                            parameter: p.path.clone(),
                            source,
                        })
                    })?;
                    set_yaml(&mut overlay, keys, yv);
                    overlay_changed = true;
                }
            }
        }
        let mut scenario: Scenario =
            serde_json::from_value(sj).map_err(|e| fail(RunError::Scenario(e)))?;
        let dir = self.run_dir(index);
        scenario.output.dir = dir.clone();
        scenario.output.plots = plots;
        let overlay_text = if overlay_changed {
            let t = serde_norway::to_string(&overlay).map_err(|e| fail(RunError::Overlay(e)))?;
            scenario.flexibility = Some(dir.join("flexibility.yaml"));
            Some(t)
        } else {
            None
        };
        scenario
            .validate(&self.path)
            .map_err(|e| fail(RunError::Invalid(e)))?;

        // The hash: every input of the result, paths excluded (so a moved folder still matches).
        let mut h = self.files_hash;
        let mut canon = serde_json::to_value(&scenario).map_err(|e| fail(RunError::Scenario(e)))?;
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
}

/// The runs of a sweep in run order.
pub(super) fn expand(params: &[Parameter], mode: SweepMode) -> Result<Vec<RunSpec>, String> {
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

/// Set `keys` in a JSON object tree (map keys may be new; the path was checked); `Err(key)`
/// names the key whose value is not a mapping.
pub(super) fn set_json(root: &mut Value, keys: &[String], v: Value) -> Result<(), String> {
    let mut cur = root;
    let mut parent = String::from("(top level)");
    for k in &keys[..keys.len() - 1] {
        if cur.is_null() {
            *cur = Value::Object(Map::new());
        }
        cur = cur
            .as_object_mut()
            .ok_or_else(|| parent.clone())?
            .entry(k.clone())
            .or_insert(Value::Null);
        parent.clone_from(k);
    }
    if cur.is_null() {
        *cur = Value::Object(Map::new());
    }
    let m = cur.as_object_mut().ok_or(parent)?;
    m.insert(keys[keys.len() - 1].clone(), v);
    Ok(())
}

/// Set `keys` in the overlay, creating mappings; the key goes last in its mapping (read last, so it
/// wins) and replaces its per-direction variants (`K_y`, `K_z`).
pub(super) fn set_yaml(root: &mut serde_norway::Value, keys: &[String], v: serde_norway::Value) {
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
    use super::super::spec::ParamSpec;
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
