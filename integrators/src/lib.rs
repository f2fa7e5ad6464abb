//! # flexkane-integrators
//!
//! A pluggable integrator layer: explicit, implicit, structural and stiff methods behind one
//! [`Integrator`] trait, and a shared [`Driver`] that does step-size control, exact landing on
//! output and stop times, event location and statistics. It depends on nalgebra, serde and faer
//! (the dense factorizations of larger models, [`linalg`]).
//!
//! ```
//! use flexkane_integrators::prelude::*;
//! use nalgebra::{DMatrix, DVector};
//!
//! /// y' = −y.
//! struct Decay;
//! impl OdeSystem for Decay {
//!     fn dim(&self) -> usize { 1 }
//!     fn rhs(&mut self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) -> Result<(), SystemError> {
//!         dy[0] = -y[0];
//!         Ok(())
//!     }
//! }
//!
//! let mut config = IntegratorConfig::new("radau5".parse().unwrap());
//! config.common.rtol = 1e-8;
//! config.common.atol = Tolerance::Scalar(1e-10);
//! let mut driver = Driver::from_config(&config).unwrap();
//! let mut sys = Decay;
//! let mut handle = SystemHandle::first_order(&mut sys);
//! let sol = driver
//!     .solve(&mut handle, 0.0, &DVector::from_element(1, 1.0), 1.0, &mut RunOptions::default())
//!     .unwrap();
//! assert_eq!(sol.summary.t, 1.0);
//! assert!((sol.summary.y[0] - (-1.0f64).exp()).abs() < 1e-7);
//! ```
//!
//! See the crate README for the methods table, settings and the stiff test results.

// Numerical kernels index several arrays in lockstep; index loops read like the formulas.
#![allow(clippy::needless_range_loop)]

pub mod driver;
pub mod error;
pub mod integrator;
pub mod linalg;
pub mod methods;
pub mod problems;
pub mod settings;
pub mod system;

pub use driver::{
    Direction, Driver, Event, Flow, RunFailure, RunOptions, RunSummary, Sample, SampleKind,
    Solution, SolveFailure, Status,
};
pub use error::{IntegratorError, SettingsError, SystemError};
pub use integrator::{
    Integrator, MethodInfo, Needs, RejectReason, Stats, Step, StepOutcome, Tolerances, Use,
};
pub use methods::{build, Method, UnknownMethod};
pub use settings::{
    CommonSettings, GeneralizedAlphaSettings, HhtSettings, IntegratorConfig, NewmarkSettings,
    Radau5Settings, ScaledTolerance, Tolerance,
};
pub use system::{OdeSystem, SecondOrderAdapter, SecondOrderSystem, SystemHandle};

/// The names a user needs.
pub mod prelude {
    pub use crate::{
        Direction, Driver, Event, Flow, Integrator, IntegratorConfig, IntegratorError, Method,
        OdeSystem, RunOptions, SampleKind, SecondOrderSystem, Status, SystemError, SystemHandle,
        Tolerance,
    };
}
