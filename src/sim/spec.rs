//! The optional blocks of a scenario file, as data: the tracking study's `reference`,
//! `controller`, `allocation` and `thresholds` (run by [`crate::study::track`]; the YAML is documented
//! there) and the `collision:` block (run by [`crate::study::collisions`], documented there). Like
//! [`super::scenario`], this module imports nothing from the runners.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::collision::{CollisionEnv, CollisionError, CollisionOptions, Obstacle, ObstacleShape};

/// The reference block.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// quintic, trapezoidal or csv.
    pub kind: ReferenceKind,
    /// Start time \[s\].
    #[serde(default)]
    pub start: f64,
    /// Duration \[s\] (quintic).
    #[serde(default)]
    pub duration: Option<f64>,
    /// Start angles by joint \[rad\] (default: the initial state).
    #[serde(default)]
    pub from: BTreeMap<String, f64>,
    /// Goal angles by joint \[rad\].
    #[serde(default)]
    pub to: BTreeMap<String, f64>,
    /// Speed bound [rad/s] (trapezoidal).
    #[serde(default)]
    pub max_velocity: Option<f64>,
    /// Acceleration bound [rad/s²] (trapezoidal).
    #[serde(default)]
    pub max_acceleration: Option<f64>,
    /// CSV file (csv).
    #[serde(default)]
    pub file: Option<PathBuf>,
    /// Input shaping.
    #[serde(default)]
    pub shaping: Option<ShapingSpec>,
    /// Number of modes to shape (default 1).
    #[serde(default)]
    pub shaping_modes: Option<usize>,
}

/// Kinds of reference.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ReferenceKind {
    /// Minimum-jerk point-to-point move.
    Quintic,
    /// Trapezoidal velocity profile.
    Trapezoidal,
    /// Natural cubic spline through a CSV time series.
    Csv,
}

/// Input shaping choice.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "lowercase")]
pub enum ShapingSpec {
    /// No shaping.
    None,
    /// Zero vibration.
    Zv,
    /// Zero vibration and derivative.
    Zvd,
}

/// The controller block.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which controller.
    pub kind: ControllerKind,
    /// Control rate \[Hz\]; `None`: continuous.
    #[serde(default)]
    pub rate: Option<f64>,
    /// PD bandwidth [rad/s].
    #[serde(default = "default_bandwidth")]
    pub bandwidth: f64,
    /// PD damping ratio [-].
    #[serde(default = "default_damping")]
    pub damping: f64,
    /// What is measured.
    #[serde(default)]
    pub sensing: SensingSpec,
}

fn default_bandwidth() -> f64 {
    10.0
}
fn default_damping() -> f64 {
    1.0
}

/// Controllers.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum ControllerKind {
    /// Motor-side PD with gravity compensation.
    MotorPd,
    /// Computed torque on the rigid model.
    ComputedTorque,
    /// Feedforward from the flexible model through the joint springs, plus PD.
    FlexibleFeedforward,
}

/// Measurement choice.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub enum SensingSpec {
    /// Motor angles and rates (encoders).
    #[default]
    Motor,
    /// Link-side angles and rates.
    Link,
    /// Motor encoders plus tip deflections.
    MotorAndTip,
    /// The full state.
    Full,
}

/// The allocation block.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AllocationSpec {
    /// Effort limit overrides [N·m] by joint.
    #[serde(default)]
    pub effort: BTreeMap<String, f64>,
    /// Torque-rate limits [N·m/s] by joint.
    #[serde(default)]
    pub rate: BTreeMap<String, f64>,
    /// Weights by joint.
    #[serde(default)]
    pub weights: BTreeMap<String, f64>,
    /// Regularisation.
    #[serde(default)]
    pub regularization: Option<f64>,
    /// Actuators with their allocation-matrix columns, when they are not one per joint (e.g. two
    /// motors on one joint): `[{name, joints: {joint: gain}, effort, rate}]`. Replaces the default
    /// one actuator per joint; `effort`/`rate` above then do not apply.
    #[serde(default)]
    pub actuators: Vec<ActuatorSpec>,
}

/// One actuator of an explicit allocation matrix.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ActuatorSpec {
    /// Name (for outputs).
    pub name: String,
    /// Generalized force per unit effort on each joint it drives [-].
    pub joints: BTreeMap<String, f64>,
    /// Effort limit [N·m] (link side).
    #[serde(default)]
    pub effort: Option<f64>,
    /// Rate limit [N·m/s].
    #[serde(default)]
    pub rate: Option<f64>,
}

/// Thresholds: exceeded → exit code 5.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Thresholds {
    /// RMS tracking error \[rad\], any joint.
    #[serde(default)]
    pub rms_error: Option<f64>,
    /// Max tracking error \[rad\].
    #[serde(default)]
    pub max_error: Option<f64>,
    /// Residual RMS tip deflection after the motion \[m\], any link.
    #[serde(default)]
    pub residual_vibration: Option<f64>,
    /// Allowed QP failures.
    #[serde(default)]
    pub qp_failures: Option<usize>,
}

/// The `collision:` block of a scenario (see the module docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CollisionConfig {
    /// Environment YAML (obstacles, allowed pairs); relative to the scenario file.
    #[serde(default)]
    pub env: Option<PathBuf>,
    /// SRDF file whose `<disable_collisions>` pairs are allowed; relative to the scenario file.
    #[serde(default)]
    pub srdf: Option<PathBuf>,
    /// Obstacles given in the scenario itself (added to the environment file's).
    #[serde(default)]
    pub obstacles: Vec<Obstacle>,
    /// Pairs of names (links or obstacles) never checked (added to the environment file's).
    #[serde(default)]
    pub allowed_pairs: Vec<[String; 2]>,
    /// Distances are reported for pairs closer than this \[m\] (default 0.05 m, as
    /// [`CollisionOptions::margin`]).
    #[serde(default = "default_margin")]
    pub margin: f64,
    /// Compute every pair's distance however far (slower; default false).
    #[serde(default)]
    pub exact: bool,
    /// Replace each mesh by its bounding box, with a warning (default false).
    #[serde(default)]
    pub no_meshes: bool,
    /// Slabs per flexible link along its beam (default 8, as [`CollisionOptions::flex_segments`]).
    #[serde(default = "default_segments")]
    pub flex_segments: usize,
    /// End the run at the first sample in contact, with [`crate::sim::StopReason::Collision`] (default
    /// false: record contacts and go on).
    #[serde(default)]
    pub stop_on_collision: bool,
    /// Check at every accepted integrator step too. Not supported yet (the run's sample sink
    /// sees output samples only): `true` is rejected when the scenario is read.
    #[serde(default)]
    pub every_step: bool,
}

fn default_margin() -> f64 {
    CollisionOptions::default().margin
}

fn default_segments() -> usize {
    CollisionOptions::default().flex_segments
}

impl Default for CollisionConfig {
    fn default() -> Self {
        CollisionConfig {
            env: None,
            srdf: None,
            obstacles: Vec::new(),
            allowed_pairs: Vec::new(),
            margin: default_margin(),
            exact: false,
            no_meshes: false,
            flex_segments: default_segments(),
            stop_on_collision: false,
            every_step: false,
        }
    }
}

impl CollisionConfig {
    /// Make relative paths (environment, SRDF, inline mesh obstacles) relative to `base`.
    pub fn resolve_paths(&mut self, base: &Path) {
        for p in [&mut self.env, &mut self.srdf].into_iter().flatten() {
            if p.is_relative() {
                *p = base.join(&*p);
            }
        }
        for ob in &mut self.obstacles {
            if let ObstacleShape::Mesh { file, .. } = &mut ob.shape {
                let is_uri = file.starts_with("package://") || file.starts_with("file://");
                if !is_uri && Path::new(file.as_str()).is_relative() {
                    *file = base.join(&*file).display().to_string();
                }
            }
        }
    }

    /// Check value ranges; `Err((key, message))` names the offending key under `collision.`.
    pub fn validate(&self) -> Result<(), (String, String)> {
        if !(self.margin >= 0.0 && self.margin.is_finite()) {
            return Err((
                "collision.margin".into(),
                format!("must be non-negative and finite [m], got {}", self.margin),
            ));
        }
        if self.flex_segments == 0 || self.flex_segments > 1000 {
            return Err((
                "collision.flex_segments".into(),
                format!("must be between 1 and 1000, got {}", self.flex_segments),
            ));
        }
        Ok(())
    }

    /// The collision options this block asks for.
    pub fn options(&self) -> CollisionOptions {
        CollisionOptions {
            margin: self.margin,
            exact_distances: self.exact,
            no_meshes: self.no_meshes,
            flex_segments: self.flex_segments,
            ..CollisionOptions::default()
        }
    }

    /// The environment: the `env` file (if any), then the inline obstacles and allowed pairs,
    /// then the SRDF's pairs.
    pub fn environment(&self) -> Result<CollisionEnv, CollisionError> {
        let mut env = match &self.env {
            Some(p) => CollisionEnv::from_file(p)?,
            None => CollisionEnv::default(),
        };
        env.obstacles.extend(self.obstacles.iter().cloned());
        env.allowed_pairs.extend(self.allowed_pairs.iter().cloned());
        if let Some(s) = &self.srdf {
            env.add_srdf(s)?;
        }
        Ok(env)
    }
}
