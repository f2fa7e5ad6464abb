//! The scenario file (YAML): what to simulate and how. Paths are relative to the file.
//!
//! ```yaml
//! robot: paper.urdf                 # URDF (required)
//! flexibility: paper_flex.yaml      # optional overlay
//! package_paths: [..]               # optional, for package:// meshes
//! gravity: [0, 0, -9.81]            # optional [m/s²], overrides the robot's
//! initial:                          # by coordinate name; missing = 0
//!   q: { joint2: -0.3 }             # a flexible joint given only as J starts with J.motor = J
//!   v: {}
//! duration: 10.0                    # \[s\]
//! integrator:                       # flexkane-integrators' IntegratorConfig
//!   method: radau5
//!   common: { rtol: 1.0e-6, atol: 1.0e-8 }
//! output: { dt: 0.01, dir: out/fall }
//! inputs:
//!   torques: { joint1: 0.0 }        # constant torques by joint name [N·m] (motor side × N for flexible joints)
//!   series: torques.csv             # CSV: column t \[s\], then joint names; linearly interpolated
//!   motors: free                    # or locked (motor coordinates held, as with brakes)
//! collision:                        # optional: link collision checks at each output sample
//!   env: env.yaml                   # obstacles, allowed pairs (see crate::study::collisions)
//!   stop_on_collision: false
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use flexkane_integrators::{IntegratorConfig, Method, ScaledTolerance, Tolerance};
use serde::{Deserialize, Serialize};

use super::spec::{AllocationSpec, CollisionConfig, ControllerSpec, ReferenceSpec, Thresholds};

/// A whole scenario.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// URDF file.
    pub robot: PathBuf,
    /// Flexibility YAML overlay.
    #[serde(default)]
    pub flexibility: Option<PathBuf>,
    /// Extra package roots for `package://` URIs.
    #[serde(default)]
    pub package_paths: Vec<PathBuf>,
    /// Gravity [m/s²] in the world frame (overrides the robot's and the overlay's).
    #[serde(default)]
    pub gravity: Option<[f64; 3]>,
    /// Initial state.
    #[serde(default)]
    pub initial: Initial,
    /// Simulated time \[s\].
    #[serde(default = "default_duration")]
    pub duration: f64,
    /// Integrator and its settings.
    #[serde(default = "default_integrator")]
    pub integrator: IntegratorConfig,
    /// Output sampling and directory.
    #[serde(default)]
    pub output: Output,
    /// Torques and motor state.
    #[serde(default)]
    pub inputs: Inputs,
    /// Tracking studies (`flexkane track`): the reference.
    #[serde(default)]
    pub reference: Option<ReferenceSpec>,
    /// Tracking studies: the controller.
    #[serde(default)]
    pub controller: Option<ControllerSpec>,
    /// Tracking studies: the torque-allocation QP.
    #[serde(default)]
    pub allocation: Option<AllocationSpec>,
    /// Tracking studies: thresholds (exit code 5 when exceeded).
    #[serde(default)]
    pub thresholds: Option<Thresholds>,
    /// Collision checking (none when absent).
    #[serde(default)]
    pub collision: Option<CollisionConfig>,
}

fn default_duration() -> f64 {
    5.0
}

/// The default integrator of a scenario: Radau IIA order 5 (stiff, adaptive, dense output) at
/// engineering tolerances, rtol 1e-2 ([`RADAU5_DEFAULT_RTOL`]) and `atol: {scaled: 1e-3}`: each
/// modal coordinate resolved to 1e-3 of its link's characteristic deflection
/// ([`Model::state_scale`]; README, "Integrators").
///
/// [`Model::state_scale`]: crate::Model::state_scale
pub fn default_integrator() -> IntegratorConfig {
    default_integrator_for(Method::Radau5)
}

/// The default integrator block for `method`: its own settings' defaults, rtol
/// [`default_rtol`] and `atol: {scaled: 1e-3}`. What a scenario without an `integrator` block
/// runs when the method is switched (`--integrator`, [`crate::study::api::Overrides::integrator`]).
pub fn default_integrator_for(method: Method) -> IntegratorConfig {
    let mut config = IntegratorConfig::new(method);
    config.common.rtol = default_rtol(method);
    config.common.atol = Tolerance::Scaled(ScaledTolerance {
        scaled: DEFAULT_ATOL_SCALED,
    });
    config
}

/// The default relative tolerance of `method` \[-\]: [`RADAU5_DEFAULT_RTOL`] for radau5,
/// [`DEFAULT_RTOL`] for every other method.
pub fn default_rtol(method: Method) -> f64 {
    match method {
        Method::Radau5 => RADAU5_DEFAULT_RTOL,
        _ => DEFAULT_RTOL,
    }
}

/// The default relative tolerance of every method but radau5 \[-\].
pub const DEFAULT_RTOL: f64 = 1e-3;
/// The default relative tolerance of radau5 \[-\]. RADAU5 tightens the tolerances it is
/// given (Hairer's transformation, `integrators/src/methods/radau5.rs`): it keeps the local
/// error below atol' + rtol'·|y| with rtol' = 0.1·rtol^(2/3) and atol' = atol·rtol'/rtol, so
/// at 1e-2 the relative part is 4.6e-3 and the absolute part 0.46 of the given atol (at 1e-3:
/// 1e-3 and the atol itself). Against the converged references every test stays within its
/// bar (brakes on 0.41 → 0.51 %, at one tenth of g 0.29 → 0.40 %, the fall 0.56 → 0.58 %) at
/// about four fifths of the work (README, "Default tolerances"); the other
/// methods take rtol as it is, and at 1e-2 lose it (dopri5 on the paper robot held by its
/// brakes: 926 % against 3.2 % at 1e-3).
pub const RADAU5_DEFAULT_RTOL: f64 = 1e-2;
/// The default absolute tolerance of a scenario, as a fraction of each state component's
/// characteristic magnitude \[-\].
pub const DEFAULT_ATOL_SCALED: f64 = 1e-3;

/// Initial coordinates and speeds by name.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Initial {
    /// Coordinates [rad, m].
    #[serde(default)]
    pub q: BTreeMap<String, f64>,
    /// Speeds [rad/s, m/s].
    #[serde(default)]
    pub v: BTreeMap<String, f64>,
}

/// Output settings.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Output {
    /// Sample interval \[s\].
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Output directory (relative to the scenario file).
    #[serde(default = "default_dir")]
    pub dir: PathBuf,
    /// Write PNG/SVG plots (default: when the crate is built with its `plots` feature, as it is
    /// by default).
    #[serde(default = "plots_default")]
    pub plots: bool,
}

fn default_dt() -> f64 {
    0.01
}
fn default_dir() -> PathBuf {
    PathBuf::from("out")
}
fn plots_default() -> bool {
    cfg!(feature = "plots")
}

impl Default for Output {
    fn default() -> Self {
        Output {
            dt: default_dt(),
            dir: default_dir(),
            plots: plots_default(),
        }
    }
}

/// Inputs.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inputs {
    /// Constant torques by joint name.
    #[serde(default)]
    pub torques: BTreeMap<String, f64>,
    /// Torque time series CSV (column `t`, then joint names).
    #[serde(default)]
    pub series: Option<PathBuf>,
    /// Motors free (default) or locked.
    #[serde(default)]
    pub motors: MotorMode,
}

/// Whether the motors turn in a simulation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum MotorMode {
    /// Motors turn under the applied torques and the joint springs (default).
    #[default]
    Free,
    /// Motor coordinates of flexible joints and rigid joints held at their initial positions with
    /// zero speed (brakes, or a very stiff position servo).
    Locked,
}

/// A scenario file that cannot be read.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ScenarioError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {source}")]
    Io {
        /// File.
        path: PathBuf,
        /// Cause.
        source: std::io::Error,
    },
    /// Malformed YAML or a wrong key (with its line).
    #[error("{path}:{line}:{column}: error: {message}")]
    Parse {
        /// File.
        path: PathBuf,
        /// 1-based line (0 when unknown).
        line: usize,
        /// 1-based column (0 when unknown).
        column: usize,
        /// What the parser said (names the key).
        message: String,
    },
    /// A block the command does not run (rejected rather than silently dropped).
    #[error(
        "{}: error: {}: `flexkane {command}` does not run {}; {hint}",
        path.display(),
        blocks.join(", "),
        if blocks.len() == 1 { "this block" } else { "these blocks" }
    )]
    Unsupported {
        /// File.
        path: PathBuf,
        /// The blocks, e.g. `controller`.
        blocks: Vec<String>,
        /// The command that was asked to run it.
        command: &'static str,
        /// What runs it instead (the command line).
        hint: String,
    },
    /// A value out of range.
    #[error("{path}: error: {element}: {message}")]
    Invalid {
        /// File.
        path: PathBuf,
        /// The key, e.g. `output.dt`.
        element: String,
        /// What is wrong and what is expected.
        message: String,
    },
}

/// The commands that run a scenario, for [`Scenario::check_blocks`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Runner {
    /// `flexkane simulate` (and every run of a sweep): initial state, inputs, collision.
    Simulate,
    /// `flexkane track`: the tracking blocks, `inputs` torques as a disturbance; no locked
    /// motors, no `collision` yet.
    Track,
}

impl Inputs {
    /// Whether any input is given (torques, a series, locked motors).
    pub fn is_given(&self) -> bool {
        !self.torques.is_empty() || self.series.is_some() || self.motors != MotorMode::Free
    }
}

impl Scenario {
    /// The tracking blocks present (`reference`, `controller`, `allocation`, `thresholds`).
    pub fn tracking_blocks(&self) -> Vec<String> {
        [
            ("reference", self.reference.is_some()),
            ("controller", self.controller.is_some()),
            ("allocation", self.allocation.is_some()),
            ("thresholds", self.thresholds.is_some()),
        ]
        .into_iter()
        .filter(|(_, given)| *given)
        .map(|(name, _)| name.to_string())
        .collect()
    }

    /// Checks that `runner` runs every block this scenario has: [`ScenarioError::Unsupported`]
    /// names the blocks it would drop and the command that runs them. `path` is the scenario
    /// file (for the message).
    pub fn check_blocks(&self, path: &Path, runner: Runner) -> Result<(), ScenarioError> {
        let unsupported = |blocks: Vec<String>, command, hint: String| {
            Err(ScenarioError::Unsupported {
                path: path.to_path_buf(),
                blocks,
                command,
                hint,
            })
        };
        match runner {
            Runner::Simulate => {
                let blocks = self.tracking_blocks();
                if !blocks.is_empty() {
                    return unsupported(
                        blocks,
                        "simulate",
                        format!(
                            "this is a tracking study: run it with `flexkane track {}`",
                            path.display()
                        ),
                    );
                }
            }
            Runner::Track => {
                if self.inputs.motors == MotorMode::Locked {
                    return unsupported(
                        vec!["inputs.motors: locked".to_string()],
                        "track",
                        "the brakes would hold the motors the controller drives: remove it, or \
                         run the robot without the tracking blocks with `flexkane simulate`"
                            .to_string(),
                    );
                }
                if self.collision.is_some() {
                    return unsupported(
                        vec!["collision".to_string()],
                        "track",
                        "collisions are not checked during tracking yet: remove the block, or \
                         check the robot without the tracking blocks with `flexkane simulate`"
                            .to_string(),
                    );
                }
            }
        }
        Ok(())
    }

    /// Read a scenario file; relative paths inside are resolved against its folder.
    pub fn from_file(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        let mut s = Scenario::from_str(&text, path)?;
        let base = path.parent().unwrap_or(Path::new("."));
        s.resolve_paths(base);
        Ok(s)
    }

    /// Parse scenario text (`path` is used in messages only; paths are left as written).
    pub fn from_str(text: &str, path: &Path) -> Result<Scenario, ScenarioError> {
        let s: Scenario = serde_norway::from_str(text).map_err(|e| {
            let (line, column) = e
                .location()
                .map(|l| (l.line(), l.column()))
                .unwrap_or((0, 0));
            ScenarioError::Parse {
                path: path.to_path_buf(),
                line,
                column,
                message: e.to_string(),
            }
        })?;
        s.validate(path)?;
        Ok(s)
    }

    /// A default scenario for a robot: released from rest under gravity, 5 s, Radau5.
    pub fn for_robot(robot: &Path, flexibility: Option<&Path>) -> Scenario {
        Scenario {
            robot: robot.to_path_buf(),
            flexibility: flexibility.map(Path::to_path_buf),
            package_paths: Vec::new(),
            gravity: None,
            initial: Initial::default(),
            duration: default_duration(),
            integrator: default_integrator(),
            output: Output::default(),
            inputs: Inputs::default(),
            reference: None,
            controller: None,
            allocation: None,
            thresholds: None,
            collision: None,
        }
    }

    fn resolve_paths(&mut self, base: &Path) {
        let fix = |p: &mut PathBuf| {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        };
        fix(&mut self.robot);
        if let Some(f) = &mut self.flexibility {
            fix(f);
        }
        for p in &mut self.package_paths {
            fix(p);
        }
        fix(&mut self.output.dir);
        if let Some(s) = &mut self.inputs.series {
            fix(s);
        }
        if let Some(f) = self.reference.as_mut().and_then(|r| r.file.as_mut()) {
            fix(f);
        }
        if let Some(c) = &mut self.collision {
            c.resolve_paths(base);
        }
    }

    /// Check value ranges (after overrides too).
    pub fn validate(&self, path: &Path) -> Result<(), ScenarioError> {
        let bad = |element: &str, message: String| ScenarioError::Invalid {
            path: path.to_path_buf(),
            element: element.into(),
            message,
        };
        if !(self.duration > 0.0 && self.duration.is_finite()) {
            return Err(bad(
                "duration",
                format!("must be positive and finite, got {}", self.duration),
            ));
        }
        if !(self.output.dt > 0.0 && self.output.dt.is_finite()) {
            return Err(bad(
                "output.dt",
                format!("must be positive and finite, got {}", self.output.dt),
            ));
        }
        if let Some(g) = self.gravity {
            if g.iter().any(|x| !x.is_finite()) {
                return Err(bad("gravity", "components must be finite".into()));
            }
        }
        self.integrator
            .validate()
            .map_err(|e| bad("integrator", e.to_string()))?;
        self.integrator
            .validate()
            .map_err(|e| bad("integrator", e.to_string()))?;
        if let Some(c) = &self.collision {
            c.validate().map_err(|(key, message)| bad(&key, message))?;
        }
        Ok(())
    }
}
