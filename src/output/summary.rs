//! `summary.json`: what was run, how the integrator fared, how and when the run ended, and the
//! headline numbers (energy drift, largest tip deflection). Field list with units in the
//! [module docs](super).
//!
//! [`Summary`] is `Serialize` for writing and `Deserialize` so a sweep can read back existing
//! results and skip runs that are done ([`Summary::read`]).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use super::OutputError;
use crate::collision::tracker::CollisionSummary;
use crate::control::TrackingMetrics;
use crate::model::{CoordKind, Model};

/// The run summary. Build it with [`Summary::new`], fill in what the run produced, then
/// [`Summary::write`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Version of flexkane that wrote the file (`CARGO_PKG_VERSION`).
    #[serde(default)]
    pub version: String,
    /// What was run.
    pub inputs: Inputs,
    /// Size of the model.
    pub model: ModelCounts,
    /// Integrator work counters.
    pub integrator: IntegratorStats,
    /// Wall-clock time of the run \[s\] (simulation and output, not model loading).
    pub wall_time: f64,
    /// Of `wall_time`, the part spent on the output samples \[s\]: their energy and their
    /// `states.csv` rows (`simulate`, each run of `sweep`), and their `tracking.csv` rows
    /// (`track`); 0 when read from a summary written before the field existed. The integration
    /// alone took `wall_time − output_time`, which is what `scripts/pareto.py` compares with
    /// MuJoCo's stepping loop (that loop leaves its samples' kinematics out).
    #[serde(default)]
    pub output_time: f64,
    /// Simulated time reached \[s\]: the requested end time, or where the run stopped.
    pub final_time: f64,
    /// Why the run ended.
    pub stop: StopReason,
    /// Energy drift over the output samples, for undamped, unforced runs; `None` otherwise.
    pub energy_drift: Option<EnergyDrift>,
    /// Largest tip deflection per flexible link (tree order) over the output samples.
    pub max_tip: Vec<TipMax>,
    /// Results of the optional blocks (collision clearances, tracking metrics).
    #[serde(default, skip_serializing_if = "Extra::is_empty")]
    pub extra: Extra,
}

/// Results of a run's optional blocks (`extra` in `summary.json`): each present when the run
/// had the block.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Extra {
    /// The `collision:` block's clearances and contacts (`simulate`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub collisions: Option<CollisionSummary>,
    /// The thresholds exceeded, one message each (`track`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub thresholds_exceeded: Option<Vec<String>>,
    /// The tracking metrics (`track`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracking: Option<TrackingMetrics>,
}

impl Extra {
    /// No block's results.
    pub fn is_empty(&self) -> bool {
        self.collisions.is_none() && self.thresholds_exceeded.is_none() && self.tracking.is_none()
    }
}

impl Summary {
    /// A summary of a run of `model` that has not produced anything yet: zero counters and times,
    /// stop reason [`StopReason::Completed`], no energy drift, no tip maxima.
    pub fn new(inputs: Inputs, model: &Model) -> Self {
        Summary {
            version: env!("CARGO_PKG_VERSION").to_string(),
            inputs,
            model: ModelCounts::of(model),
            integrator: IntegratorStats::default(),
            wall_time: 0.0,
            output_time: 0.0,
            final_time: 0.0,
            stop: StopReason::Completed,
            energy_drift: None,
            max_tip: Vec::new(),
            extra: Extra::default(),
        }
    }

    /// The summary as pretty-printed JSON (two-space indent, trailing newline). Non-finite
    /// numbers become `null`.
    pub fn to_json(&self) -> Result<String, serde_json::Error> {
        let mut s = serde_json::to_string_pretty(self)?;
        s.push('\n');
        Ok(s)
    }

    /// Writes the summary to `path` as pretty JSON (replacing the file).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), OutputError> {
        let path = path.as_ref();
        let json = self.to_json().map_err(|source| OutputError::Json {
            path: path.to_path_buf(),
            source,
        })?;
        std::fs::write(path, json).map_err(|source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        })
    }

    /// Reads a summary written by [`Summary::write`].
    pub fn read(path: impl AsRef<Path>) -> Result<Self, OutputError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|source| OutputError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|source| OutputError::Json {
            path: path.to_path_buf(),
            source,
        })
    }
}

/// What was run.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    /// The URDF file.
    pub robot: PathBuf,
    /// The flexibility overlay, if one was given.
    pub flexibility: Option<PathBuf>,
    /// The scenario file, if one was given.
    pub scenario: Option<PathBuf>,
    /// The integrator and its settings.
    pub integrator: IntegratorInfo,
    /// Values overridden on the command line or by a sweep, name → value (e.g.
    /// `"joint2.stiffness": 1e5`).
    #[serde(default, skip_serializing_if = "Map::is_empty")]
    pub overrides: Map<String, Value>,
    /// The working directory the run was started from (absolute), against which the relative
    /// paths above resolve (so a replay can find them from anywhere). Absent in summaries of
    /// older versions.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub working_dir: Option<PathBuf>,
}

impl Inputs {
    /// `path` as recorded, or resolved against [`Inputs::working_dir`] when it is relative and
    /// not found from the current directory.
    pub fn resolve(&self, path: &std::path::Path) -> PathBuf {
        match &self.working_dir {
            Some(w) if path.is_relative() && !path.exists() => w.join(path),
            _ => path.to_path_buf(),
        }
    }
}

/// The integrator used and its settings, as the scenario gave them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IntegratorInfo {
    /// Method name, as in the scenario file (e.g. `radau5`).
    pub name: String,
    /// Its settings (e.g. `{ "rtol": 1e-6, "atol": 1e-9 }` or `{ "step": 1e-4 }`).
    pub settings: Value,
}

/// Size of the model.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ModelCounts {
    /// Robot name.
    pub name: String,
    /// Generalized coordinates.
    pub dof: usize,
    /// Bodies, the root included (after merging fixed joints).
    pub bodies: usize,
    /// Moving joints.
    pub joints: usize,
    /// Joints with a torsional spring (and so a motor coordinate).
    pub flexible_joints: usize,
    /// Links with a beam.
    pub flexible_links: usize,
    /// Modal coordinates, all links together.
    pub modes: usize,
}

impl ModelCounts {
    /// Counts of `model`.
    pub fn of(model: &Model) -> Self {
        ModelCounts {
            name: model.name.clone(),
            dof: model.dof(),
            bodies: model.bodies.len(),
            joints: model.n_joints(),
            flexible_joints: model
                .bodies
                .iter()
                .filter(|b| b.motor_coord.is_some())
                .count(),
            flexible_links: model.flexible_bodies().count(),
            modes: model
                .coordinates
                .kinds
                .iter()
                .filter(|k| matches!(k, CoordKind::Mode { .. }))
                .count(),
        }
    }
}

/// Integrator work counters (filled in by the driver from the integrator's statistics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct IntegratorStats {
    /// Accepted steps.
    pub accepted_steps: u64,
    /// Rejected steps (error test or Newton failure).
    pub rejected_steps: u64,
    /// Right-hand-side (forward dynamics) evaluations (RADAU5 on a robot evaluates most of its
    /// stages as residuals instead: `residual_evals`).
    pub f_evals: u64,
    /// Jacobian evaluations.
    pub jacobian_evals: u64,
    /// LU factorizations of the iteration matrix.
    pub factorizations: u64,
    /// Newton iterations, all steps together.
    pub newton_iterations: u64,
    /// Mass-matrix evaluations (the implicit methods' iteration matrices of a second-order
    /// system; absent from summaries written before it was recorded).
    #[serde(default)]
    pub mass_evals: u64,
    /// Newton iterations that failed to converge (each rejected its step and retried it
    /// smaller; absent from summaries written before it was recorded).
    #[serde(default)]
    pub newton_failures: u64,
    /// Residual evaluations `M·a − f` by inverse dynamics (RADAU5's stages on a robot; absent
    /// from summaries written before it was recorded).
    #[serde(default)]
    pub residual_evals: u64,
}

impl From<&flexkane_integrators::Stats> for IntegratorStats {
    fn from(s: &flexkane_integrators::Stats) -> Self {
        IntegratorStats {
            accepted_steps: s.accepted_steps,
            rejected_steps: s.rejected_steps,
            f_evals: s.f_evals,
            jacobian_evals: s.jacobian_evals,
            factorizations: s.factorizations,
            newton_iterations: s.newton_iterations,
            mass_evals: s.mass_evals,
            newton_failures: s.newton_failures,
            residual_evals: s.residual_evals,
        }
    }
}

pub use crate::sim::StopReason;

/// Drift of the total mechanical energy over the output samples. For an undamped, unforced run
/// the energy is an invariant, so the drift measures the integration error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EnergyDrift {
    /// Total energy at the first sample \[J\].
    pub initial: f64,
    /// Total energy at the last sample \[J\].
    #[serde(rename = "final")]
    pub final_: f64,
    /// max |E(t) − E(0)| over the samples \[J\].
    pub max_abs_drift: f64,
    /// `max_abs_drift / |E(0)|` [-]; `None` when E(0) = 0.
    pub max_rel_drift: Option<f64>,
}

impl EnergyDrift {
    /// Drift of a series of total energies \[J\] (non-finite values skipped); `None` when there is
    /// no finite value.
    pub fn of_series(energies: impl IntoIterator<Item = f64>) -> Option<Self> {
        let mut it = energies.into_iter().filter(|e| e.is_finite());
        let initial = it.next()?;
        let (mut last, mut max) = (initial, 0.0_f64);
        for e in it {
            last = e;
            max = max.max((e - initial).abs());
        }
        Some(EnergyDrift {
            initial,
            final_: last,
            max_abs_drift: max,
            max_rel_drift: (initial != 0.0).then(|| max / initial.abs()),
        })
    }
}

/// Largest tip deflection of one flexible link over the output samples.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TipMax {
    /// Link name.
    pub link: String,
    /// max over the samples of √(y² + z²) \[m\] (beam-frame components of the tip displacement).
    pub max_norm: f64,
    /// max |y| \[m\].
    pub max_abs_y: f64,
    /// max |z| \[m\].
    pub max_abs_z: f64,
    /// Sample time of `max_norm` \[s\].
    pub t_max_norm: f64,
}

impl TipMax {
    /// No samples yet: all zero.
    pub fn new(link: &str) -> Self {
        TipMax {
            link: link.to_string(),
            max_norm: 0.0,
            max_abs_y: 0.0,
            max_abs_z: 0.0,
            t_max_norm: 0.0,
        }
    }

    /// Takes one sample at time `t` \[s\] with beam-frame deflection (y, z) \[m\]; non-finite samples
    /// are skipped.
    pub fn add(&mut self, t: f64, y: f64, z: f64) {
        if !(y.is_finite() && z.is_finite()) {
            return;
        }
        let n = y.hypot(z);
        if n > self.max_norm {
            self.max_norm = n;
            self.t_max_norm = t;
        }
        self.max_abs_y = self.max_abs_y.max(y.abs());
        self.max_abs_z = self.max_abs_z.max(z.abs());
    }
}
