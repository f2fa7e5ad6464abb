//! Everything flexkane writes: the streaming CSV time histories ([`csv`]), the run summary
//! ([`summary`]) and the plots ([`plot`]).
//!
//! The simulation driver owns the loop; this module only turns states into files. A
//! [`csv::StatesWriter`] takes one row per output sample (no heap allocation per row), keeps the
//! file flushed at least once per second of wall time and on drop, and tracks the largest tip
//! deflection and the energy drift as it goes, so a failed or interrupted run keeps its rows and
//! its summary can still be written. The same inputs give byte-identical CSV files (deterministic
//! number formatting, see [`csv::format_f64`]).
//!
//! # Files
//!
//! All files go to the run's output directory (`--out DIR`). Units are SI: lengths \[m\], angles
//! \[rad\], times \[s\], torques [N·m] (forces \[N\] on prismatic joints), energies \[J\].
//!
//! ## `states.csv` ([`STATES_CSV`], written by [`csv::StatesWriter`])
//! One row per output sample, exactly on the requested time grid. Columns, in this order:
//! - `t` — simulated time \[s\].
//! - one column per generalized coordinate, named and ordered as
//!   [`crate::model::CoordinateLayout::names`]: motor angles `J.motor` of flexible joints
//!   (link side, rotor angle / gear ratio) \[rad\], joint coordinates `J` (link-side angle θ \[rad\],
//!   or displacement \[m\] for a prismatic joint), modal coordinates `L.y1 … L.zm` of flexible links
//!   \[m\] (tip deflection of that mode alone with the default normalization).
//! - `<name>_dot` for each coordinate, same order: generalized speeds [rad/s] or [m/s].
//! - `tau.<joint>` for every moving joint (tree order): the applied generalized force on the
//!   joint's actuated coordinate — the motor coordinate of a flexible joint, the joint coordinate of
//!   a rigid one — [N·m] or \[N\].
//! - `tip.<link>.y`, `tip.<link>.z` for every flexible link (tree order): elastic displacement of
//!   the beam tip (x = L) relative to the undeformed neutral axis, components along the beam
//!   frame's y and z axes \[m\].
//! - `energy.total` — kinetic + gravitational + bending + joint-spring energy \[J\]
//!   ([`crate::kane::Energy::total`]).
//!
//! Numbers are written in the shortest form that reads back to the same `f64` (see
//! [`csv::format_f64`]); non-finite values as `NaN`, `inf`, `-inf`.
//!
//! ## `rigid/` ([`RIGID_DIR`])
//! With `--compare-rigid`: `rigid/states.csv` and `rigid/summary.json`, the same files for the
//! rigid counterpart ([`crate::Model::rigid_counterpart`]), which has no motor or modal
//! coordinates and no tip columns.
//!
//! ## `summary.json` ([`SUMMARY_JSON`], [`summary::Summary`])
//! Pretty-printed JSON object:
//! - `version` — flexkane version that wrote it.
//! - `inputs` — `robot` (URDF path), `flexibility` (overlay path or null), `scenario` (path or
//!   null), `integrator` `{ name, settings }` (settings as given: rtol/atol or step, …),
//!   `overrides` (command-line or sweep overrides, name → value; omitted when empty).
//! - `model` — `name`, `dof`, `bodies`, `joints`, `flexible_joints`, `flexible_links`, `modes`.
//! - `integrator` — `accepted_steps`, `rejected_steps`, `f_evals`, `jacobian_evals`,
//!   `factorizations`, `newton_iterations`, `mass_evals`, `newton_failures`, `residual_evals`
//!   (counts).
//! - `wall_time` \[s\] and `output_time` \[s\], the part of it spent on the output samples'
//!   energy and `states.csv` rows (and `tracking.csv` rows for `track`; the only fields that differ between two identical runs),
//!   `final_time` \[s\] (simulated time reached).
//! - `stop` — the same [`crate::sim::StopReason`] for every command: `{ "kind": "completed" }`,
//!   `{ "kind": "interrupted" }`, `{ "kind": "collision", "link_a", "link_b", "depth" \[m\] }`,
//!   `{ "kind": "controller_failure", "controller", "joint"?, "t"?, "message" }`,
//!   `{ "kind": "non_finite", "component" (coordinate name, `_dot` for a rate), "t"?, "message"? }`
//!   or `{ "kind": "integrator_failure", "cause" (step_size_underflow, newton_failure,
//!   max_steps, mass_matrix, invalid_state, system, settings), "t"?, "message" }`.
//! - `energy_drift` — for undamped, unforced runs: `initial` and `final` total energy \[J\],
//!   `max_abs_drift` = max |E(t) − E(0)| over the samples \[J\], `max_rel_drift` = that over |E(0)|
//!   [-] (null when E(0) = 0); null otherwise.
//! - `max_tip` — per flexible link: `link`, `max_norm` = max over the samples of
//!   √(y² + z²) \[m\], `max_abs_y`, `max_abs_z` \[m\], `t_max_norm` \[s\] (sample time of `max_norm`).
//! - `extra` ([`summary::Extra`]) — the results of the optional blocks: `collisions` (a
//!   `collision:` block), `tracking` and `thresholds_exceeded` (`track`), each present when run;
//!   omitted when empty.
//!
//! ## Plots ([`plot::plot_states`]), each as `.png` and `.svg`
//! - `theta` — one panel per moving joint: joint coordinate θ vs t \[rad\] (or \[m\]); the paper's
//!   Figs. 3–5. With the rigid counterpart: flexible solid, rigid dashed.
//! - `theta_dot` — one panel per moving joint: dθ/dt vs t [rad/s]; the paper's Figs. 6–8.
//! - `tip_<link>` — per flexible link, a 2 × 2 grid: tip deflection along beam y and z \[m\]
//!   (top) and their rates [m/s] (bottom, central finite differences of the sampled
//!   deflection); the paper's Figs. 9–10. The rigid counterpart has no deflection and is not drawn.
//! - `flexkane plot states.csv --columns a,b` ([`plot::plot_columns`]) — one panel per named
//!   column vs t, to `<stem>.png` / `<stem>.svg`.
//!
//! ## `replay.html` ([`replay::REPLAY_HTML`], [`replay::write_replay`])
//! One self-contained HTML page with a 3D replay of the run (robot geometry, flexible links drawn
//! bent from the beam kinematics, the rigid ghost, contacts, the reference trail, a time slider
//! and a tip-deflection plot); written beside the plots by `simulate` and `track`, or by
//! `flexkane replay RUN_DIR`. `#t=SECONDS` opens it paused at that time.
//!
//! ## Other tables ([`csv::TableWriter`], same number format)
//! - `tracking.csv` (trajectory tracking): `t`, then per joint the reference, the error, the
//!   desired and the allocated torque, and the QP status.
//! - `collisions.csv` (collision checking): `t`, `link_a`, `link_b`, penetration `depth` \[m\],
//!   witness points in the world frame \[m\].
//! - `sweep.csv` (`flexkane sweep`): one row per run: the swept parameter values, then summary
//!   fields.

pub mod csv;
#[cfg(feature = "plots")]
pub mod plot;
pub mod replay;
pub mod summary;
pub mod table;

use std::path::PathBuf;

use thiserror::Error;

pub use self::csv::{format_f64, Field, StatesWriter, TableWriter};
pub use self::summary::{
    EnergyDrift, Inputs, IntegratorInfo, IntegratorStats, ModelCounts, StopReason, Summary, TipMax,
};

/// Create `dir` and its parents ([`OutputError::CreateDir`] naming it on failure).
pub fn create_dir(dir: &std::path::Path) -> Result<(), OutputError> {
    std::fs::create_dir_all(dir).map_err(|source| OutputError::CreateDir {
        path: dir.to_path_buf(),
        source,
    })
}

/// Default name of the time-history file in the output directory.
pub const STATES_CSV: &str = "states.csv";
/// Subdirectory of the output directory that holds the rigid counterpart's [`STATES_CSV`] and
/// [`SUMMARY_JSON`] (`--compare-rigid`).
pub const RIGID_DIR: &str = "rigid";
/// Default name of the run summary in the output directory.
pub const SUMMARY_JSON: &str = "summary.json";

/// Errors of the output layer. Every variant names the file it concerns.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum OutputError {
    /// Creating, writing, reading or flushing a file failed.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A directory could not be created.
    #[error("{}: cannot create: {source}", path.display())]
    CreateDir {
        /// The directory.
        path: PathBuf,
        /// The operating-system error.
        source: std::io::Error,
    },
    /// A row was given a slice of the wrong length.
    #[error("{}: {what} has {got} entries, expected {expected}", path.display())]
    Length {
        /// The file being written.
        path: PathBuf,
        /// Which argument, e.g. `q`.
        what: &'static str,
        /// Expected length.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// A CSV file could not be parsed.
    #[error("{}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// The parser's error (carries the line).
        source: ::csv::Error,
    },
    /// A CSV cell is not a number.
    #[error("{}: line {line}, column \"{column}\": \"{value}\" is not a number", path.display())]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// Line number (1-based; the header is line 1).
        line: u64,
        /// Column name.
        column: String,
        /// The cell's text.
        value: String,
    },
    /// A CSV row has a different number of fields than the header.
    #[error("{}: line {line} has {got} fields, the header has {expected}", path.display())]
    RaggedRow {
        /// The file.
        path: PathBuf,
        /// Line number (1-based).
        line: u64,
        /// Header length.
        expected: usize,
        /// Fields in the row.
        got: usize,
    },
    /// A requested column is not in the file.
    #[error("{}: no column \"{column}\" (columns: {available})", path.display())]
    MissingColumn {
        /// The file.
        path: PathBuf,
        /// The column asked for.
        column: String,
        /// The file's columns, comma separated.
        available: String,
    },
    /// There is nothing to plot (no rows, no columns requested, or no joints found).
    #[error("{}: {message}", path.display())]
    NothingToPlot {
        /// The file.
        path: PathBuf,
        /// What is missing.
        message: String,
    },
    /// Reading or writing JSON failed.
    #[error("{}: {source}", path.display())]
    Json {
        /// The file.
        path: PathBuf,
        /// The serializer's error.
        source: serde_json::Error,
    },
    /// Drawing a plot failed.
    #[error("{}: drawing failed: {message}", path.display())]
    Draw {
        /// The image file.
        path: PathBuf,
        /// The drawing backend's message.
        message: String,
    },
}
