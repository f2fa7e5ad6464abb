//! Trajectory tracking: references, controllers, torque allocation, input shaping and the
//! metrics of a tracking study. The [`crate::sim::Simulator`] runs them in the loop.
//!
//! Data flow at each control tick: the [`reference::Reference`] gives the desired link-side joint
//! angles, rates and accelerations; the simulator builds a [`Measurement`] of the kind chosen
//! for the study ([`Sensing`]); the [`Controller`] returns desired generalized forces per joint
//! (link-side units, on each joint's actuated coordinate: the motor coordinate of a flexible
//! joint, the joint coordinate of a rigid one); the [`allocation::Allocator`] turns them into
//! actuator efforts within their limits (a clarabel QP); the efforts are held constant until the
//! next tick (zero-order hold).
//!
//! # Joint order
//! Every per-joint vector (references, measurements, controller outputs) lists the model's moving
//! joints in tree order ([`JointMap`]).

pub mod allocation;
pub mod controller;
pub mod gravity;
pub mod metrics;
pub mod reference;
pub mod shaping;

pub use allocation::{Actuator, AllocationConfig, AllocationOutcome, Allocator, QpStatus};
pub use controller::{
    pd_gains, static_equilibrium, ComputedTorque, Controller, FlexibleFeedforward, Gains,
    Measurement, MotorPd, Output, Sensing,
};
pub use gravity::gravity;
pub use metrics::{MetricsRecorder, TrackingMetrics};
pub use reference::{CubicSpline, Quintic, RefSample, Reference, SplineEnds, TipIk, Trapezoidal};
pub use shaping::{Shaped, Shaper, ShaperKind};

use nalgebra::DVector;
use thiserror::Error;

use crate::model::Model;

/// Errors of the control layer (bad inputs; numerical outcomes of the QP are statuses, not
/// errors: see [`QpStatus`]).
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum ControlError {
    /// A vector has the wrong length.
    #[error("{what} has length {got}, expected {expected}")]
    Dimension {
        /// Which input.
        what: String,
        /// Length given.
        got: usize,
        /// Length expected.
        expected: usize,
    },
    /// An invalid parameter (non-finite, non-positive where a positive value is needed, …).
    #[error("invalid {what}: {reason}")]
    Invalid {
        /// Which parameter.
        what: String,
        /// Why.
        reason: String,
    },
    /// A name that is not a joint (or column) of the model.
    #[error("unknown joint \"{0}\"")]
    UnknownJoint(String),
    /// A CSV reference file could not be read.
    #[error("reference CSV {path}: {message}")]
    Csv {
        /// File.
        path: String,
        /// What went wrong (with the row where known).
        message: String,
    },
    /// The controller needs a signal the chosen sensing does not provide.
    #[error(
        "controller \"{controller}\" needs {needs}, which sensing {sensing:?} does not provide"
    )]
    Sensing {
        /// Controller name.
        controller: String,
        /// What it needs.
        needs: String,
        /// The sensing chosen.
        sensing: Sensing,
    },
    /// The inverse kinematics of a tip reference did not converge.
    #[error("inverse kinematics did not converge at t = {t} s (residual {residual:e} m)")]
    Ik {
        /// Reference time \[s\].
        t: f64,
        /// Position residual \[m\].
        residual: f64,
    },
    /// The QP could not be set up (clarabel rejected the data).
    #[error("allocation QP setup failed: {0}")]
    QpSetup(String),
    /// A dynamics evaluation failed (the typed cause: a mass matrix not positive definite with
    /// its coordinate and pivot, a state of the wrong length, …).
    #[error("dynamics: {0}")]
    Dynamics(#[from] crate::kane::DynamicsError),
    /// The static-equilibrium solve met a singular tangent stiffness (the robot has a
    /// configuration-independent direction, e.g. an unloaded free joint, on its unknowns).
    #[error("static equilibrium: singular tangent stiffness")]
    SingularEquilibrium,
    /// The controller returned a NaN or infinite output.
    #[error(
        "controller \"{controller}\" returned a non-finite output for joint {joint} at t = {t} s"
    )]
    NonFiniteOutput {
        /// Controller name.
        controller: String,
        /// The joint (or actuator) of the first non-finite entry.
        joint: String,
        /// Time of the tick \[s\].
        t: f64,
    },
}

/// The moving joints of a model in tree order, with their coordinate indices.
#[derive(Clone, Debug, PartialEq)]
pub struct JointMap {
    /// Joint names.
    pub names: Vec<String>,
    /// Index of each joint's coordinate (link-side angle θ).
    pub joint: Vec<usize>,
    /// Index of each joint's motor coordinate (flexible joints only).
    pub motor: Vec<Option<usize>>,
    /// Index of the coordinate each joint's actuator acts on (motor if flexible, else joint).
    pub actuated: Vec<usize>,
    /// Joint stiffness k [N·m/rad] (flexible joints only).
    pub stiffness: Vec<Option<f64>>,
    /// URDF effort limit [N·m] (link side), if any.
    pub effort: Vec<Option<f64>>,
}

impl JointMap {
    /// The joint map of `model`.
    pub fn new(model: &Model) -> Self {
        let mut m = JointMap {
            names: Vec::new(),
            joint: Vec::new(),
            motor: Vec::new(),
            actuated: Vec::new(),
            stiffness: Vec::new(),
            effort: Vec::new(),
        };
        for (i, j) in model.joints() {
            let b = &model.bodies[i];
            let Some(jc) = b.joint_coord else { continue };
            m.names.push(j.name.clone());
            m.joint.push(jc);
            m.motor.push(b.motor_coord);
            m.actuated.push(b.motor_coord.unwrap_or(jc));
            m.stiffness
                .push(j.drive.stiffness.filter(|_| b.motor_coord.is_some()));
            m.effort.push(j.limits.effort);
        }
        m
    }

    /// Number of moving joints.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// True for a model without moving joints.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    /// Position of a joint by name.
    pub fn index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A per-joint vector (this map's order, zero elsewhere) from `(joint, value)` pairs: link
    /// angles for a reference, gains, per-joint forces [rad, N·m, …].
    pub fn vector(&self, values: &[(&str, f64)]) -> Result<DVector<f64>, ControlError> {
        let mut x = DVector::zeros(self.len());
        for &(name, v) in values {
            let i = self
                .index(name)
                .ok_or_else(|| ControlError::UnknownJoint(name.to_string()))?;
            x[i] = v;
        }
        Ok(x)
    }
}

/// The model used by model-based controllers: the rigid counterpart of `model` (same joints,
/// rigid links and joints). With `armature` the rotor inertia `I_r·N²` stays on each joint's
/// diagonal (what a rigid model of the whole drive train sees); without it the rotors and the
/// URDF joint damping are removed (the link side alone, for the flexible-joint feedforward).
pub fn rigid_model(model: &Model, armature: bool) -> Model {
    let mut r = model.rigid_counterpart();
    if !armature {
        for b in r.bodies.iter_mut().skip(1) {
            if let Some(j) = b.joint.as_mut() {
                j.drive.rotor_inertia = 0.0;
                j.damping = 0.0;
            }
        }
    }
    r
}

pub(crate) fn check_len(what: &str, got: usize, expected: usize) -> Result<(), ControlError> {
    if got == expected {
        Ok(())
    } else {
        Err(ControlError::Dimension {
            what: what.to_string(),
            got,
            expected,
        })
    }
}

pub(crate) fn check_finite(what: &str, x: f64, positive: bool) -> Result<(), ControlError> {
    if !x.is_finite() || (positive && x <= 0.0) {
        return Err(ControlError::Invalid {
            what: what.to_string(),
            reason: format!(
                "{x} (must be finite{})",
                if positive { " and > 0" } else { "" }
            ),
        });
    }
    Ok(())
}
