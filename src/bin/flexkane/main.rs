//! The `flexkane` command line. A thin dispatcher: one module per subcommand.
//!
//! Exit codes: 0 success, 2 usage error (bad arguments), 3 invalid input (a robot, flexibility
//! or state file that cannot be loaded).

mod check;
mod collide;
mod common;
mod dynamics;
mod replay;
mod simulate;
mod sweep;
mod track;

use std::process::ExitCode;

use clap::{Parser, Subcommand};

/// Text appended to `--help`.
const EXIT_CODES: &str = "\
Exit codes:
  0  success (for `check`: the robot is valid)
  2  usage error (unknown option, missing argument)
  3  invalid input: the URDF or flexibility file has errors (each printed as
     FILE:LINE:COL: error: ELEMENT: MESSAGE)
  1  `collide`: some pair is in contact (see `flexkane collide --help`)
  4  a simulation stopped early (integrator failure, non-finite state, Ctrl-C,
     a collision with stop_on_collision); the rows computed so far are kept and
     summary.json says why
  5  `track`: a threshold of the scenario was exceeded
  6  the controller failed or returned a non-finite output (stop kind
     controller_failure in summary.json; rows so far are kept)";

/// Simulate robots with flexible links and flexible joints (Kane's method, assumed modes).
#[derive(Debug, Parser)]
#[command(name = "flexkane", version, after_help = EXIT_CODES)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Load a robot, check it and print its links, joints, flexible links, coordinates and DH
    /// parameters.
    #[command(after_help = EXIT_CODES)]
    Check(check::CheckArgs),
    /// Print the equations of motion at a state as JSON: coordinates, mass matrix, force f
    /// (M·accel = f), accelerations, energies, and with --accel the inverse-dynamics torques.
    #[command(after_help = EXIT_CODES)]
    Dynamics(dynamics::DynamicsArgs),
    /// Linearized natural frequencies and mode shapes about a configuration at rest.
    #[command(after_help = EXIT_CODES)]
    Modes(dynamics::ModesArgs),
    /// Run a scenario (or a robot with the default scenario): states.csv, summary.json, plots.
    /// Exit code 4 when the run stops early (its rows are kept).
    #[command(after_help = EXIT_CODES)]
    Simulate(simulate::SimulateArgs),
    /// Run a scenario over a grid or list of parameter values, in parallel (--jobs), one row per
    /// run in sweep.csv; --shard I/N for job arrays; existing runs are skipped.
    #[command(after_help = EXIT_CODES)]
    Sweep(sweep::SweepArgs),
    /// Plot a states.csv (paper-style figures, or --columns).
    Plot(simulate::PlotArgs),
    /// Check one state for self-collision and collision with an environment: colliding pairs
    /// with depth, and the distance of every checked pair. Exit code 1 when some pair touches.
    #[command(after_help = collide::COLLIDE_EXIT_CODES)]
    Collide(collide::CollideArgs),
    /// List the built-in integrators with order, adaptivity and requirements.
    Integrators,
    /// A trajectory-tracking study: states.csv, tracking.csv, metrics in summary.json.
    /// Exit code 5 when a threshold is exceeded, 4 when the run stops early, 6 when the
    /// controller fails.
    #[command(after_help = EXIT_CODES)]
    Track(track::TrackArgs),
    /// A run directory as one self-contained HTML file: the robot in 3D, flexible links drawn
    /// bent, the rigid ghost, contacts, the reference trail, a time slider (open it in a browser;
    /// `#t=SECONDS` opens it at that time).
    #[command(after_help = EXIT_CODES)]
    Replay(replay::ReplayArgs),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match cli.command {
        Command::Check(args) => check::run(&args),
        Command::Dynamics(args) => dynamics::run_dynamics(&args),
        Command::Modes(args) => dynamics::run_modes(&args),
        Command::Simulate(args) => simulate::run(&args),
        Command::Sweep(args) => sweep::run(&args),
        Command::Plot(args) => simulate::run_plot(&args),
        Command::Collide(args) => collide::run(&args),
        Command::Integrators => simulate::run_integrators(),
        Command::Track(args) => track::run(&args),
        Command::Replay(args) => replay::run(&args),
    }
}
