//! Run a scenario file (or a bare URDF) the way `flexkane simulate` does, with the command's
//! overrides as a struct, and get the rows back in memory: the entry point of the Python package
//! (`flexkane.simulate`) and of any program that wants the CLI's numbers without its files.
//!
//! The run goes through the very code of the `simulate` command ([`run_scenario`]): the rows are
//! those of its `states.csv`, and when no output directory is asked for they are written to a
//! private temporary directory that is removed afterwards (the file is written with the shortest
//! digits that parse back to the same `f64`, so the rows read back are bit-identical to the
//! numbers the run computed).

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use flexkane_integrators::{IntegratorConfig, Method, Tolerance};
use serde_json::{json, Map, Value};

use super::job::{run_scenario, JobError, JobOptions};
use crate::output::table::Table;
use crate::output::OutputError;
use crate::sim::scenario::{
    default_integrator, default_integrator_for, MotorMode, Scenario, ScenarioError,
};

/// The overrides of `flexkane simulate`, one field per command-line option (`None` / empty /
/// `false`: keep the scenario's value).
#[derive(Clone, Debug, Default)]
pub struct Overrides {
    /// `--flex`: flexibility overlay (with a URDF input: the robot's overlay).
    pub flex: Option<PathBuf>,
    /// `--package-path` (added after the scenario's).
    pub package_paths: Vec<PathBuf>,
    /// `--t-end`: simulated duration \[s\].
    pub t_end: Option<f64>,
    /// `--integrator`: keeps the scenario's common settings, except that a scenario with the
    /// default integrator block (none given) gets the new method's defaults
    /// ([`crate::sim::scenario::default_integrator_for`]: radau5's rtol is 1e-2, the others'
    /// 1e-3).
    pub integrator: Option<Method>,
    /// `--rtol`.
    pub rtol: Option<f64>,
    /// `--atol` (scalar).
    pub atol: Option<f64>,
    /// `--atol-scaled`: the absolute tolerance as a fraction of each state component's
    /// characteristic magnitude (`Model::state_scale`) \[-\]; replaces `atol` when both are set.
    pub atol_scaled: Option<f64>,
    /// `--step`: fixed step \[s\] (adaptive methods then run at a constant step).
    pub step: Option<f64>,
    /// `--dt`: output sample interval \[s\].
    pub dt: Option<f64>,
    /// `--set NAME=VALUE`: initial coordinates [rad, m], in order.
    pub set: Vec<(String, f64)>,
    /// `--tau JOINT=VALUE`: constant torques [N·m] (motor side × gear ratio for flexible joints).
    pub tau: Vec<(String, f64)>,
    /// `--motors-locked`.
    pub motors_locked: bool,
    /// `--gravity X,Y,Z` [m/s²].
    pub gravity: Option<[f64; 3]>,
    /// `--out DIR`: write the outputs there (plots included unless `no_plots`).
    pub out: Option<PathBuf>,
    /// `--no-plots`.
    pub no_plots: bool,
}

/// A scenario after the overrides, the file it came from, and the overrides as recorded in
/// `summary.json` (`inputs.overrides`).
pub type Overridden = (Scenario, Option<PathBuf>, Map<String, Value>);

/// Apply the run overrides of `o` (everything but `flex` and `package_paths`, which depend on
/// the input) to `s`, recording each in `rec` as `summary.json`'s `inputs.overrides` does
/// (`no_plots` is applied but not recorded: the CLI records it as `plots: false`). The one
/// implementation behind `flexkane simulate`, `flexkane track` and [`simulate`].
pub fn apply_run_overrides(s: &mut Scenario, o: &Overrides, rec: &mut Map<String, Value>) {
    if let Some(t) = o.t_end {
        s.duration = t;
        rec.insert("t_end".into(), json!(t));
    }
    if let Some(m) = o.integrator {
        if s.integrator == default_integrator() {
            // A scenario without an integrator block: the new method's own defaults (radau5's
            // rtol is not the others', `default_rtol`).
            s.integrator = default_integrator_for(m);
        } else {
            let common = s.integrator.common.clone();
            s.integrator = IntegratorConfig::new(m);
            s.integrator.common = common;
        }
        rec.insert("integrator".into(), json!(m.name()));
    }
    if let Some(r) = o.rtol {
        s.integrator.common.rtol = r;
        rec.insert("rtol".into(), json!(r));
    }
    if let Some(a) = o.atol {
        s.integrator.common.atol = Tolerance::Scalar(a);
        rec.insert("atol".into(), json!(a));
    }
    if let Some(f) = o.atol_scaled {
        s.integrator.common.atol =
            Tolerance::Scaled(flexkane_integrators::ScaledTolerance { scaled: f });
        rec.insert("atol".into(), json!({ "scaled": f }));
    }
    if let Some(h) = o.step {
        s.integrator.common.initial_step = Some(h);
        if s.integrator.method.is_adaptive() {
            s.integrator.common.fixed_step = true;
        }
        rec.insert("step".into(), json!(h));
    }
    if let Some(d) = o.dt {
        s.output.dt = d;
        rec.insert("dt".into(), json!(d));
    }
    for (n, v) in &o.set {
        s.initial.q.insert(n.clone(), *v);
        rec.insert(format!("set.{n}"), json!(v));
    }
    for (n, v) in &o.tau {
        s.inputs.torques.insert(n.clone(), *v);
        rec.insert(format!("tau.{n}"), json!(v));
    }
    if o.motors_locked {
        s.inputs.motors = MotorMode::Locked;
        rec.insert("motors".into(), json!("locked"));
    }
    if let Some(g) = o.gravity {
        s.gravity = Some(g);
        rec.insert("gravity".into(), json!(g));
    }
    if let Some(d) = &o.out {
        s.output.dir = d.clone();
        rec.insert("out".into(), json!(d));
    }
    if o.no_plots {
        s.output.plots = false;
    }
}

/// Build the scenario of `input` (a scenario YAML, or a `.urdf` run with the default scenario:
/// released from rest under gravity, 5 s, Radau5, outputs in `out/<stem>`) with the overrides
/// applied and validated, exactly as `flexkane simulate` does.
pub fn scenario_with_overrides(input: &Path, o: &Overrides) -> Result<Overridden, ScenarioError> {
    let is_urdf = input.extension().and_then(|e| e.to_str()) == Some("urdf");
    let (mut s, path) = if is_urdf {
        let mut s = Scenario::for_robot(input, o.flex.as_deref());
        s.output.dir = PathBuf::from("out").join(input.file_stem().unwrap_or_default());
        (s, None)
    } else {
        (Scenario::from_file(input)?, Some(input.to_path_buf()))
    };
    let mut rec = Map::new();
    if let (Some(f), false) = (&o.flex, is_urdf) {
        s.flexibility = Some(f.clone());
        rec.insert("flexibility".into(), json!(f));
    }
    s.package_paths.extend(o.package_paths.iter().cloned());
    apply_run_overrides(&mut s, o, &mut rec);
    s.validate(path.as_deref().unwrap_or(Path::new("command line")))?;
    Ok((s, path, rec))
}

/// What [`simulate`] gives back.
#[derive(Clone, Debug)]
pub struct SimulationRun {
    /// The `states.csv` header: `t`, coordinates, `<name>_dot`, `tau.<joint>`, `tip.<link>.y|z`,
    /// `energy.total`.
    pub columns: Vec<String>,
    /// The rows, row-major (`rows × columns.len()`), units as in `states.csv` (s, rad, m, N·m, J).
    pub values: Vec<f64>,
    /// The `summary.json` the run wrote (stop reason, statistics, wall time, …).
    pub summary: Value,
    /// Files written (empty when no output directory was asked for).
    pub files: Vec<PathBuf>,
}

impl SimulationRun {
    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.values.len() / self.columns.len().max(1)
    }

    /// True when the run reached its end time (`summary.stop.kind == "completed"`).
    pub fn completed(&self) -> bool {
        self.summary["stop"]["kind"] == "completed"
    }
}

/// Why [`simulate`] gave no rows.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimulateError {
    /// The scenario file or an override is invalid (key path and position inside).
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// The robot did not load, the inputs are invalid, or an output could not be written.
    #[error("{0}")]
    Job(#[from] JobError),
    /// The rows or the summary could not be read back.
    #[error("{0}")]
    Output(#[from] OutputError),
    /// The temporary directory could not be created or read.
    #[error("{path}: {source}")]
    Io {
        /// The path.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
}

/// A temporary output directory, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<Self, SimulateError> {
        static COUNTER: AtomicU64 = AtomicU64::new(0);
        let nanos = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos());
        let name = format!(
            "flexkane-run-{}-{}-{nanos}",
            std::process::id(),
            COUNTER.fetch_add(1, Ordering::Relaxed)
        );
        let path = std::env::temp_dir().join(name);
        std::fs::create_dir_all(&path).map_err(|source| SimulateError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(TempDir(path))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Run `input` with the overrides as `flexkane simulate` does and return its rows and summary.
/// Without `overrides.out`, nothing is left on disk (and no plots are drawn). A run that stops
/// early (integrator failure, non-finite state, `stop` set, a collision with
/// `stop_on_collision`) still returns its rows: check [`SimulationRun::completed`].
pub fn simulate(
    input: &Path,
    overrides: &Overrides,
    stop: Option<&AtomicBool>,
) -> Result<SimulationRun, SimulateError> {
    let (mut scenario, path, recorded) = scenario_with_overrides(input, overrides)?;
    let temp = match &overrides.out {
        Some(_) => None,
        None => {
            let t = TempDir::new()?;
            scenario.output.dir = t.0.clone();
            scenario.output.plots = false;
            Some(t)
        }
    };
    let opts = JobOptions {
        scenario_path: path,
        compare_rigid: false,
        stop,
        progress: None,
        overrides: recorded,
    };
    let result = run_scenario(&scenario, opts)?;
    let table = Table::read(result.dir.join(crate::output::STATES_CSV))?;
    let summary_path = result.dir.join(crate::output::SUMMARY_JSON);
    let text = std::fs::read_to_string(&summary_path).map_err(|source| SimulateError::Io {
        path: summary_path.clone(),
        source,
    })?;
    let summary: Value = serde_json::from_str(&text).map_err(|e| SimulateError::Io {
        path: summary_path,
        source: std::io::Error::new(std::io::ErrorKind::InvalidData, e),
    })?;
    let columns = table.columns().to_vec();
    let n_rows = table.rows();
    let cols: Vec<&[f64]> = columns
        .iter()
        .map(|c| table.column(c).unwrap_or(&[]))
        .collect();
    let mut values = Vec::with_capacity(n_rows * columns.len());
    for r in 0..n_rows {
        values.extend(cols.iter().map(|c| c[r]));
    }
    let files = if temp.is_some() {
        Vec::new()
    } else {
        result.files
    };
    Ok(SimulationRun {
        columns,
        values,
        summary,
        files,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn urdf_run_in_memory_matches_the_cli_rows_and_leaves_no_files() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let urdf = root.join("robots/paper/paper.urdf");
        let o = Overrides {
            flex: Some(root.join("robots/paper/paper_flex.yaml")),
            t_end: Some(0.05),
            dt: Some(0.01),
            ..Default::default()
        };
        let run = simulate(&urdf, &o, None).expect("run");
        assert!(run.completed());
        assert_eq!(run.rows(), 6);
        assert_eq!(run.columns[0], "t");
        assert!(run.files.is_empty());
        // Same run written to a directory, as the CLI does: the same numbers, bit for bit.
        let dir = TempDir::new().expect("dir");
        let o2 = Overrides {
            out: Some(dir.0.clone()),
            no_plots: true,
            ..o
        };
        let written = simulate(&urdf, &o2, None).expect("run");
        assert_eq!(written.columns, run.columns);
        assert_eq!(written.values, run.values);
        let text = std::fs::read_to_string(dir.0.join("states.csv")).expect("csv");
        let last: Vec<f64> = text
            .lines()
            .last()
            .expect("row")
            .split(',')
            .map(|x| x.parse().expect("number"))
            .collect();
        assert_eq!(&run.values[5 * run.columns.len()..], &last[..]);
    }

    #[test]
    fn bad_override_is_a_scenario_error() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR"));
        let o = Overrides {
            t_end: Some(-1.0),
            ..Default::default()
        };
        let e = simulate(&root.join("robots/paper/fall.yaml"), &o, None).unwrap_err();
        assert!(e.to_string().contains("duration"), "{e}");
    }
}
