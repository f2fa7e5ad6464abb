//! Parameter sweeps: one scenario run over a grid or a list of parameter values, in parallel,
//! one summary row per run in `sweep.csv`, shardable over machines, resumable.
//!
//! ```yaml
//! scenario: fall.yaml                  # relative to the sweep file (required)
//! mode: grid                           # grid: cartesian product (default); list: zip of equal-length lists
//! parameters:                          # parameter path → values, in this order
//!   joints.joint2.stiffness: [1.0e5, 1.0e6]                 # a list
//!   links.link2.flexural_rigidity: { from: 1.0e6, to: 4.0e6, count: 4 }   # evenly spaced, ends included
//!   joints.joint3.damping: { from: 1.0, to: 100.0, count: 3, log: true }  # log-spaced
//!   integrator.method: { values: [radau5, dopri5] }
//!   duration: [0.5]                    # a one-value list fixes a setting for every run
//! output: { dir: out/sweep }           # relative to the sweep file [default: out/<sweep file stem>]
//! ```
//!
//! # Parameter paths
//! - `joints.<joint>.<key>` (`stiffness`, `damping`, `gear_ratio`, `rotor_inertia`),
//!   `links.<link>.<key>` (`flexural_rigidity`, `flexural_rigidity_y|z`, `modes`, `modes_y|z`,
//!   `mass_per_length`, `length`, `damping_ratio`, `geometric_stiffening`, …) and
//!   `flexibility.<key>` (`geometric_stiffening`, `gravity`) change the **flexibility overlay**:
//!   each run gets its own copy, `run_<i>/flexibility.yaml` — the scenario's overlay (or an empty
//!   one) with these keys set — and the robot is loaded from it by the ordinary loader. So every
//!   value is validated as a hand-written overlay would be, and everything derived from it (modal
//!   integrals, motor coordinates, reflected inertias) is rebuilt by the model builder, not patched.
//!   Setting a key removes its per-direction variants from that link (`flexural_rigidity` replaces
//!   `flexural_rigidity_y` and `_z`) so the swept value is the one that acts.
//! - Any other path is a **scenario** key, as in the scenario file: `duration`, `gravity`,
//!   `initial.q.<coordinate>`, `initial.v.<coordinate>`, `inputs.torques.<joint>`,
//!   `inputs.motors`, `integrator.method`, `integrator.common.rtol`, `output.dt`, ….
//!   `robot`, `flexibility`, `package_paths` and `output.dir` cannot be swept.
//!
//! Joint, link and coordinate names are checked against the scenario's robot, and every run's
//! scenario is built and validated before the first run starts.
//!
//! # Run order, outputs, shards
//! Runs are numbered 0, 1, … in a deterministic order: in `grid` mode the last parameter varies
//! fastest (nested loops in the order written); in `list` mode run `i` takes the `i`-th value of
//! every list. Run `i` writes the job's outputs (`states.csv`, `summary.json`, plots when
//! enabled) to `<dir>/run_<i>/`. `sweep.csv` has one row per run, sorted by run index: `run`,
//! one column per parameter, `stop`, `stop_detail`, `final_time`, `steps`, `rejected_steps`,
//! `f_evals`, `energy_drift` (max |E − E0| \[J\], empty for damped or forced runs) and
//! `max_tip.<link>` \[m\] per flexible link. Every column is a deterministic function of the
//! inputs, so the same sweep gives a byte-identical `sweep.csv` whatever the thread count or
//! sharding; the wall times, which are not, go to `timing.csv` (`run`, `wall_time`, `skipped`).
//!
//! A shard `I/N` (0 ≤ I < N) runs the runs with index ≡ I (mod N) (round robin, so each shard
//! gets a similar mix of parameters) and writes `sweep.shard-I-of-N.csv`; [`merge_shards`]
//! concatenates the shard files in run order into `sweep.csv`, after checking that they cover
//! every run exactly once.
//!
//! # Re-running
//! Each run records in its `summary.json` (`inputs.overrides`) its index, its parameter values and
//! a hash of everything that determines its result (the run's scenario and the bytes of the URDF,
//! the overlay and the torque series). A run whose `summary.json` exists with the same record is
//! skipped and its row is rebuilt from the summary — unless it was interrupted (Ctrl-C), which
//! runs again.

//!
//! # Layout
//! [`spec`]: the file as written and its errors; [`plan`]: the runs and each run's scenario;
//! [`execute`]: running them (in parallel, resumable) into `sweep.csv`; [`merge`]: shards.

pub mod execute;
pub mod merge;
pub mod plan;
pub mod spec;

pub use execute::{ExecOptions, RunOutcome, SweepOutcome};
pub use merge::{merge_shards, parse_shard, shard_file_name};
pub use plan::{PreparedRun, RunSpec, Sweep};
pub use spec::{
    value_text, ParamSpec, Parameter, ShardError, ShardSyntax, SweepError, SweepMode, SweepOutput,
};
