//! The errors of a study that cannot start or cannot write its outputs (simulate, track,
//! sweep runs). Imports nothing from the runners.

use crate::io::LoadError;

use super::scenario::ScenarioError;

/// A job that could not start or write its outputs.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum JobError {
    /// The robot did not load (all diagnostics inside).
    #[error("{0}")]
    Load(#[from] LoadError),
    /// The scenario is not valid for this command (e.g. a block it does not run).
    #[error("{0}")]
    Scenario(#[from] ScenarioError),
    /// Bad scenario contents (initial state, inputs, integrator settings).
    #[error("{0}")]
    Input(String),
    /// An output file could not be written.
    #[error("{0}")]
    Output(String),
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
