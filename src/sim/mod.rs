//! Simulation: scenario files, torque inputs, the robot as an integrable system, and the run
//! that turns them into outputs.

pub mod api;
pub mod collisions;
pub mod inputs;
pub mod job;
pub mod run;
pub mod scenario;
pub mod simulator;
pub mod sweep;
pub mod system;
pub mod track;

pub use inputs::{actuated_coordinate, ConstantTorque, TorqueInput, TorqueSeries, ZeroTorque};
pub use run::{run, run_sampled, run_with_driver, RunReport, SampleView, StopReason};
pub use scenario::{Scenario, ScenarioError};
pub use simulator::{
    AdvanceResult, AdvanceStatus, ControlRate, ControlSpec, ControlView, SimSample, Simulator,
    SimulatorError,
};
pub use system::{Hold, Motion, RobotSystem, SharedInput};
