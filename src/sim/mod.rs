//! Simulation: scenario files, torque inputs, the robot as an integrable system, and the run
//! that turns them into outputs.

pub mod api;
pub mod collisions;
pub mod error;
pub mod inputs;
pub mod job;
pub mod run;
pub mod scenario;
pub mod simulator;
pub mod spec;
pub mod status;
pub mod sweep;
pub mod system;
pub mod track;

pub use inputs::{actuated_coordinate, ConstantTorque, TorqueInput, TorqueSeries, ZeroTorque};
pub use run::{run, run_sampled, run_with_driver, RunReport, SampleView};
pub use scenario::{Scenario, ScenarioError};
pub use simulator::{
    AdvanceResult, ControlRate, ControlSpec, ControlView, SimSample, Simulator, SimulatorError,
};
pub use status::{FailureCause, StopReason};
pub use system::{lock, Hold, ModelRef, Motion, RobotSystem, SharedInput};
