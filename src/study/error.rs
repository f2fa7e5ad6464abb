//! The errors of a study that cannot start or cannot write its outputs (simulate, track, sweep
//! runs). Every variant is typed: the loader's diagnostics, the scenario's key path and
//! position, the dynamics' coordinate, the integrator's setting, the output file and its cause.
//! Imports nothing from the runners.

use thiserror::Error;

use crate::control::ControlError;
use crate::io::LoadError;
use crate::output::OutputError;
use crate::sim::inputs::InputError;
use crate::sim::scenario::ScenarioError;
use crate::sim::SimulatorError;

/// A scenario value a runner cannot use, named by its key path (`reference.duration`,
/// `allocation.effort.joint2`, …) with what was expected.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SpecError {
    /// A key the block needs is missing.
    #[error("{key}: required{}", if what.is_empty() { String::new() } else { format!(" {what}") })]
    Missing {
        /// Key path.
        key: &'static str,
        /// For what, with the unit (e.g. `for a quintic reference [s]`).
        what: &'static str,
    },
    /// A key names a joint the model does not have (or a fixed one).
    #[error(
        "{key}: no moving joint of that name{}",
        if joints.is_empty() { String::new() } else { format!("; joints are: {}", joints.join(", ")) }
    )]
    UnknownJoint {
        /// Key path, ending with the name given.
        key: String,
        /// The model's moving joints (empty: not listed in the message).
        joints: Vec<String>,
    },
    /// A block a tracking study needs is missing.
    #[error("{block}: a tracking scenario needs a {block} block")]
    MissingBlock {
        /// The block.
        block: &'static str,
    },
    /// A value out of range or keys that do not go together.
    #[error("{key}: {message}")]
    Invalid {
        /// Key path.
        key: &'static str,
        /// What was expected.
        message: String,
    },
}

/// A job that could not start or write its outputs.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum JobError {
    /// The robot did not load (all diagnostics inside).
    #[error("{0}")]
    Load(#[from] LoadError),
    /// The scenario is not valid for this command (e.g. a block it does not run).
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// A scenario value the runner cannot use (key path and what was expected).
    #[error("error: {0}")]
    Spec(#[from] SpecError),
    /// The `inputs:` block (constant torques, a torque series file).
    #[error("{0}")]
    Inputs(#[from] InputError),
    /// A control block that cannot be built (reference, shaping, gains, controller, the static
    /// equilibrium of the start).
    #[error("error: {0}")]
    Control(#[from] ControlError),
    /// The simulator cannot be set up (integrator settings, intervals, control setup).
    #[error("error: {0}")]
    Simulator(#[from] SimulatorError),
    /// An output file could not be created or written (names the file).
    #[error("{0}")]
    Output(#[from] OutputError),
    /// A dynamics evaluation refused its inputs (e.g. a state of the wrong length).
    #[error("{0}")]
    Dynamics(#[from] crate::kane::DynamicsError),
    /// The integrator settings do not fit this system (e.g. a per-component atol of the wrong
    /// length).
    #[error("error: integrator: {0}")]
    Integrator(#[from] flexkane_integrators::SettingsError),
    /// The collision geometry or environment could not be built (a missing mesh names the
    /// file).
    #[error("error: collision: {0}")]
    Collision(#[from] crate::collision::CollisionError),
    /// The initial state names a coordinate the model does not have, or has a bad value.
    #[error("{0}")]
    State(#[from] crate::state::StateError),
}
