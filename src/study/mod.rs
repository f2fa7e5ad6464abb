//! Studies: the commands' pipelines, each configuration of one flow — prepare (load the robot,
//! apply the overrides, set the initial state) → run (the [`crate::sim::Simulator`]) → sinks
//! (`states.csv`, `tracking.csv`, `collisions.csv`, `summary.json`, plots, through
//! [`crate::output`]).
//!
//! - [`job`]: `flexkane simulate` (a scenario, optionally beside its rigid counterpart);
//! - [`track`]: `flexkane track` (a controller in the loop, tracking metrics, thresholds);
//! - [`sweep`]: `flexkane sweep` (a parameter grid over a scenario, in parallel, resumable);
//! - [`collisions`]: the collision sink of a run (`collision:` block);
//! - [`api`]: the `simulate` study with its rows in memory (the Python package's entry);
//! - [`error`]: [`JobError`], the typed errors of all of them.

pub mod api;
pub mod collisions;
pub mod error;
pub mod job;
pub mod plots;
pub mod sweep;
pub mod track;

pub use error::{JobError, SpecError};
