//! Errors of the integrator layer. Every error raised while integrating carries the time \[s\]
//! at which it happened.

use thiserror::Error;

/// An error reported by a system while evaluating its right-hand side, mass matrix, forces or
/// tangents (e.g. a non-finite state, a mass matrix that is not positive definite).
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SystemError {
    /// The state handed to the system is not usable.
    #[error("invalid state: {0}")]
    InvalidState(String),
    /// A value the system was given or computed (state, acceleration, force) is NaN or
    /// infinite; the message says which.
    #[error("{0}")]
    NonFinite(String),
    /// A value the system was given or computed is NaN or infinite, at a known coordinate.
    #[error("{quantity} of coordinate \"{name}\" is not finite")]
    NonFiniteCoordinate {
        /// What it is ("position", "speed", "acceleration", "generalized force").
        quantity: &'static str,
        /// Index of the coordinate (into q; a rate is index `dim + i` of y = [q; v] only in
        /// the integrator's own `NonFinite`).
        coordinate: usize,
        /// Its name.
        name: String,
    },
    /// The mass matrix is not positive definite: the Cholesky pivot of a coordinate is not
    /// positive.
    #[error(
        "mass matrix not positive definite at coordinate {index} (\"{name}\"): pivot {pivot:e}"
    )]
    NotPositiveDefinite {
        /// Coordinate index where the factorization failed.
        index: usize,
        /// Its name.
        name: String,
        /// The offending pivot.
        pivot: f64,
    },
    /// The mass matrix could not be factorized for the Jacobian (a system without coordinate
    /// names: the index of the coordinate whose pivot is not positive).
    #[error("mass matrix is not positive definite at t = {t:e} (pivot of coordinate {index})")]
    MassMatrix {
        /// Time \[s\].
        t: f64,
        /// Coordinate index where the factorization failed.
        index: usize,
    },
    /// Any other failure, with a message.
    #[error("{0}")]
    Other(String),
}

impl From<String> for SystemError {
    fn from(s: String) -> Self {
        SystemError::Other(s)
    }
}

impl From<&str> for SystemError {
    fn from(s: &str) -> Self {
        SystemError::Other(s.to_string())
    }
}

/// A settings value outside its valid range, or settings that do not fit the system.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum SettingsError {
    /// A field is out of its valid range.
    #[error("setting `{field}` = {value} is invalid: {reason}")]
    OutOfRange {
        /// Field name as written in the scenario file.
        field: &'static str,
        /// The offending value.
        value: String,
        /// What the valid range is.
        reason: String,
    },
    /// The per-component absolute tolerance does not have one entry per state component.
    #[error("atol has {given} components but the system state has {expected}")]
    ToleranceLength {
        /// Entries given.
        given: usize,
        /// State dimension.
        expected: usize,
    },
    /// `atol: {scaled: …}` reached a driver that was given no state scales.
    #[error(
        "atol {{scaled: {scaled}}} needs the characteristic magnitude of every state component; \
         the driver was given none (Driver::set_state_scale)"
    )]
    UnresolvedScale {
        /// The fraction given.
        scaled: f64,
    },
    /// The initial state does not have the system's dimension.
    #[error("initial state has {given} components but the system state has {expected}")]
    StateLength {
        /// Components given.
        given: usize,
        /// State dimension.
        expected: usize,
    },
    /// A fixed-step method was selected without giving its step.
    #[error("method `{method}` is fixed-step: set `initial_step` (the step size [s])")]
    MissingStep {
        /// Method name.
        method: String,
    },
    /// The method needs something that the system does not provide.
    #[error("method `{method}` needs {what}, which the system does not provide")]
    Unmet {
        /// Method name.
        method: String,
        /// What is missing (e.g. "the second-order form M(q)·v' = f(t, q, v)").
        what: String,
    },
    /// The requested time span or output times are not usable.
    #[error("invalid time span: {0}")]
    TimeSpan(String),
    /// Incremental stepping without a started session (never started, or closed by an error):
    /// call `Driver::start` first.
    #[error(
        "the driver has no state to step from: call Driver::start first (again after a failure)"
    )]
    NotStarted,
}

/// An error raised while integrating. Each variant carries the time \[s\] where it happened.
#[derive(Debug, Clone, PartialEq, Error)]
#[non_exhaustive]
pub enum IntegratorError {
    /// The step size fell below the minimum step (or below the resolution of t).
    #[error("step size underflow at t = {t:.9e} s: h = {h:.3e} s")]
    StepSizeUnderflow {
        /// Time \[s\].
        t: f64,
        /// Step size \[s\] that was too small.
        h: f64,
    },
    /// The Newton iteration of an implicit method failed (fixed-step methods cannot retry with a
    /// smaller step).
    #[error("Newton iteration failed at t = {t:.9e} s (h = {h:.3e} s): {reason}")]
    NewtonFailure {
        /// Time \[s\] at the start of the step.
        t: f64,
        /// Step size \[s\].
        h: f64,
        /// Why (diverged, too many iterations, singular iteration matrix).
        reason: String,
    },
    /// The state became non-finite (NaN or infinite).
    #[error("non-finite state at t = {t:.9e} s in component {component}")]
    NonFinite {
        /// Time \[s\] of the step end where the state was found non-finite.
        t: f64,
        /// Index of the first non-finite component of y.
        component: usize,
    },
    /// The maximum number of steps was reached before the stop time.
    #[error("maximum number of steps ({steps}) reached at t = {t:.9e} s")]
    MaxSteps {
        /// Time \[s\] reached.
        t: f64,
        /// Steps taken (accepted + rejected).
        steps: u64,
    },
    /// The system reported an error.
    #[error("system error at t = {t:.9e} s: {error}")]
    System {
        /// Time \[s\] of the failing evaluation.
        t: f64,
        /// What the system reported.
        error: SystemError,
    },
    /// Settings were invalid or do not fit the system (checked before the first step).
    #[error(transparent)]
    Settings(#[from] SettingsError),
}
