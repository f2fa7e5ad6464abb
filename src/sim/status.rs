//! [`StopReason`]: why a run ended, the one status every command (simulate, track, sweep) and
//! the library ([`super::Simulator`]) report, in `summary.json` (`stop`) and
//! `sweep.csv` (`stop`, `stop_detail`). This module imports nothing from the runners.

use flexkane_integrators::{IntegratorError, SystemError};
use serde::{Deserialize, Serialize};

use crate::control::ControlError;

/// Why a run ended. Serialized with a `kind` tag, e.g. `{ "kind": "completed" }`,
/// `{ "kind": "non_finite", "component": "link2.z1_dot", "t": 1.25 }`,
/// `{ "kind": "integrator_failure", "cause": "step_size_underflow", "t": 3.1, "message": "…" }`,
/// `{ "kind": "controller_failure", "controller": "motor-pd", "joint": "joint2", "message": "…" }`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
#[non_exhaustive]
pub enum StopReason {
    /// The requested end time was reached.
    Completed,
    /// The user interrupted the run (Ctrl-C) or the sample sink stopped it.
    Interrupted,
    /// A terminal event stopped the run.
    Event {
        /// Index of the event.
        index: usize,
    },
    /// A collision stopped the run (`stop_on_collision`).
    Collision {
        /// First link of the colliding pair.
        link_a: String,
        /// Second link (or obstacle) of the pair.
        link_b: String,
        /// Penetration depth \[m\].
        depth: f64,
    },
    /// The controller failed or returned a non-finite output.
    ControllerFailure {
        /// The controller's name.
        controller: String,
        /// The joint whose output was not finite, when that is what happened.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        joint: Option<String>,
        /// Time of the failing tick \[s\].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        t: Option<f64>,
        /// The controller's error.
        message: String,
    },
    /// A state component (or an acceleration or force computed from the state) became NaN or
    /// infinite.
    NonFinite {
        /// The coordinate: its name (`joint2.motor`, `link2.z1`), with `_dot` for a rate.
        component: String,
        /// When \[s\].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        t: Option<f64>,
        /// The integrator's or the system's message.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        message: Option<String>,
    },
    /// The integrator gave up.
    IntegratorFailure {
        /// Why, as a type.
        cause: FailureCause,
        /// When \[s\].
        #[serde(default, skip_serializing_if = "Option::is_none")]
        t: Option<f64>,
        /// The integrator's message.
        message: String,
    },
}

/// The typed cause of an integrator failure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum FailureCause {
    /// The step size fell below the minimum (or the resolution of t).
    StepSizeUnderflow,
    /// The Newton iteration of a fixed-step implicit method failed.
    NewtonFailure,
    /// `max_steps` reached.
    MaxSteps,
    /// The mass matrix was not positive definite.
    MassMatrix,
    /// The system rejected the state.
    InvalidState,
    /// Another system error.
    System,
    /// Settings that do not fit the system.
    Settings,
}

impl FailureCause {
    /// The snake_case name (as serialized).
    pub fn name(self) -> &'static str {
        match self {
            FailureCause::StepSizeUnderflow => "step_size_underflow",
            FailureCause::NewtonFailure => "newton_failure",
            FailureCause::MaxSteps => "max_steps",
            FailureCause::MassMatrix => "mass_matrix",
            FailureCause::InvalidState => "invalid_state",
            FailureCause::System => "system",
            FailureCause::Settings => "settings",
        }
    }
}

/// Name of first-order state component `i` of y = [q; v] for coordinate names `names`.
fn component_name(names: &[String], i: usize) -> String {
    let n = names.len();
    match (names.get(i), i.checked_sub(n).and_then(|j| names.get(j))) {
        (Some(q), _) => q.clone(),
        (None, Some(v)) => format!("{v}_dot"),
        _ => format!("y[{i}]"),
    }
}

impl StopReason {
    /// True for [`StopReason::Completed`].
    pub fn is_completed(&self) -> bool {
        matches!(self, StopReason::Completed)
    }

    /// The `kind` tag (as serialized).
    pub fn kind(&self) -> &'static str {
        match self {
            StopReason::Completed => "completed",
            StopReason::Interrupted => "interrupted",
            StopReason::Event { .. } => "event",
            StopReason::Collision { .. } => "collision",
            StopReason::ControllerFailure { .. } => "controller_failure",
            StopReason::NonFinite { .. } => "non_finite",
            StopReason::IntegratorFailure { .. } => "integrator_failure",
        }
    }

    /// The status of a run that ended on `e`, with the state components named after the
    /// model's coordinates `names` (y = [q; v]).
    pub fn from_integrator_error(e: &IntegratorError, names: &[String]) -> StopReason {
        let message = e.to_string();
        let failure = |cause, t| StopReason::IntegratorFailure {
            cause,
            t,
            message: message.clone(),
        };
        match e {
            IntegratorError::NonFinite { t, component } => StopReason::NonFinite {
                component: component_name(names, *component),
                t: Some(*t),
                message: Some(message.clone()),
            },
            IntegratorError::System { t, error } => match error {
                SystemError::NonFiniteCoordinate { coordinate, .. } => StopReason::NonFinite {
                    component: component_name(names, *coordinate),
                    t: Some(*t),
                    message: Some(message.clone()),
                },
                SystemError::NonFinite(_) => StopReason::NonFinite {
                    component: message.clone(),
                    t: Some(*t),
                    message: None,
                },
                SystemError::MassMatrix { .. } | SystemError::NotPositiveDefinite { .. } => {
                    failure(FailureCause::MassMatrix, Some(*t))
                }
                SystemError::InvalidState(_) => failure(FailureCause::InvalidState, Some(*t)),
                _ => failure(FailureCause::System, Some(*t)),
            },
            IntegratorError::StepSizeUnderflow { t, .. } => {
                failure(FailureCause::StepSizeUnderflow, Some(*t))
            }
            IntegratorError::NewtonFailure { t, .. } => {
                failure(FailureCause::NewtonFailure, Some(*t))
            }
            IntegratorError::MaxSteps { t, .. } => failure(FailureCause::MaxSteps, Some(*t)),
            IntegratorError::Settings(_) => failure(FailureCause::Settings, None),
            _ => failure(FailureCause::System, None),
        }
    }

    /// The status of a run whose controller `controller` failed with `e` at time `t` \[s\].
    pub fn controller_failure(controller: &str, e: &ControlError, t: Option<f64>) -> StopReason {
        let joint = match e {
            ControlError::NonFiniteOutput { joint, .. } => Some(joint.clone()),
            _ => None,
        };
        StopReason::ControllerFailure {
            controller: controller.to_string(),
            joint,
            t,
            message: e.to_string(),
        }
    }

    /// The detail of the status for a table cell (`sweep.csv`'s `stop_detail`): the message,
    /// the coordinate, the colliding pair; empty for a completed or interrupted run.
    pub fn detail(&self) -> String {
        match self {
            StopReason::Completed | StopReason::Interrupted => String::new(),
            StopReason::Event { index } => index.to_string(),
            StopReason::Collision {
                link_a,
                link_b,
                depth,
            } => format!("{link_a}/{link_b} depth {depth:e} m"),
            StopReason::ControllerFailure {
                controller,
                message,
                ..
            } => format!("{controller}: {message}"),
            StopReason::NonFinite { component, .. } => component.clone(),
            StopReason::IntegratorFailure { cause, message, .. } => {
                format!("{}: {message}", cause.name())
            }
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StopReason::Completed => write!(f, "completed"),
            StopReason::Interrupted => write!(f, "interrupted"),
            StopReason::Event { index } => write!(f, "terminal event {index}"),
            StopReason::Collision {
                link_a,
                link_b,
                depth,
            } => write!(
                f,
                "collision of {link_a} and {link_b} (depth {depth:.3e} m)"
            ),
            StopReason::ControllerFailure {
                controller,
                message,
                ..
            } => write!(f, "controller failure ({controller}): {message}"),
            StopReason::NonFinite {
                component, message, ..
            } => match message {
                Some(m) => write!(f, "non-finite state: {component} ({m})"),
                None => write!(f, "non-finite state: {component}"),
            },
            StopReason::IntegratorFailure { message, .. } => {
                write!(f, "integrator failure: {message}")
            }
        }
    }
}
