//! # flexkane
//!
//! Dynamics of robots whose links bend and whose joints twist: N flexible links (Euler–Bernoulli
//! beams described by assumed modes) driven through flexible joints (torsional spring, gearbox,
//! rotor), with equations of motion by Kane's method, after *Dynamic analysis of flexible-link and
//! flexible-joint robots* (eqs. 1–39), generalized to trees and mixed rigid/flexible robots.
//!
//! Data flows one way: files ([`io`]) → [`model::Model`] (built once) → [`kane`] (free functions
//! over a reusable [`kane::Data`] workspace) → integrators → outputs.
//!
//! - [`io::load_robot`]: a URDF plus its flexibility overlay → [`Model`] (diagnostics with file,
//!   line and element on failure).
//! - [`kane`]: `forward_dynamics`, `inverse_dynamics`, `mass_matrix`, `energy`, … on
//!   `(model, data, q, v)`; [`control::gravity()`] for gravity compensation.
//! - [`sim::Simulator`]: the one stepper (`advance_to(t)`, a [`control::Controller`] at its own
//!   rate, a per-sample callback), ending with a [`sim::StopReason`];
//! - [`study`]: the `simulate`, `track` and `sweep` pipelines (prepare → the simulator → the
//!   sinks of [`output`], which writes the files).
//! - [`integrators`] (the `flexkane-integrators` crate, re-exported): the methods and the
//!   [`integrators::Driver`].
//!
//! `use flexkane::prelude::*;` brings what the public signatures use (nalgebra, the
//! integrator configuration, the model, the controller and simulator types), so a crate that
//! depends on flexkane alone can write a controller: `examples/custom_controller.rs`.

pub mod error;
pub mod model;

pub use error::ModelError;
pub use model::Model;

pub mod collision;
pub mod control;
pub mod io;
pub mod kane;
pub mod output;
pub mod sim;
pub mod state;
pub mod study;

pub use flexkane_integrators as integrators;
pub use nalgebra;

/// What a library user needs in one import: the nalgebra types and the integrators crate the
/// public signatures use, the model and its loader, the dynamics workspace, the controller and
/// simulator types.
pub mod prelude {
    pub use crate::control::{
        gravity, static_equilibrium, AllocationConfig, ControlError, Controller, Gains, JointMap,
        Measurement, Output, Quintic, RefSample, Reference, Sensing, TrackingMetrics,
    };
    pub use crate::io::{load_robot, LoadError, LoadOptions};
    pub use crate::kane::{self, Data, DynamicsError};
    pub use crate::sim::{
        AdvanceResult, ControlRate, ControlSpec, RobotSystem, SimSample, Simulator, StopReason,
    };
    pub use crate::{integrators, nalgebra, Model, ModelError};
    pub use flexkane_integrators::{Flow, IntegratorConfig, Method, Stats, Tolerance};
    pub use nalgebra::{DMatrix, DVector, Vector3};
}
