//! Simulation: the scenario schema, torque inputs, the robot as an integrable system, and the
//! [`Simulator`], the one stepper every run goes through. Imports nothing from the studies
//! ([`crate::study`]) or the output files ([`crate::output`]).

pub mod inputs;
pub mod scenario;
pub mod simulator;
pub mod spec;
pub mod status;
pub mod system;

pub use inputs::{
    actuated_coordinate, scenario_torques, ConstantTorque, InputError, SeriesError, TorqueInput,
    TorqueSeries, ZeroTorque,
};
pub use scenario::{Scenario, ScenarioError};
pub use simulator::{
    AdvanceResult, ControlRate, ControlSpec, ControlView, SimSample, Simulator, SimulatorError,
};
pub use status::{FailureCause, StopReason};
pub use system::{lock, Hold, ModelRef, Motion, RobotSystem, SharedInput};
