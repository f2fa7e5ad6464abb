//! `flexkane replay`: a run directory as one self-contained HTML file with a 3D replay.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use flexkane::output::replay::{describe, write_replay, ReplayError, ReplayOptions};

use crate::common::{report_load_error, EXIT_INVALID};

/// Arguments of `flexkane replay`.
#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// A run directory written by `simulate` or `track` (summary.json, states.csv; rigid/,
    /// collisions.csv and tracking.csv when present).
    #[arg(value_name = "RUN_DIR")]
    pub run_dir: PathBuf,
    /// Output file [default: RUN_DIR/replay.html].
    #[arg(long, value_name = "FILE.html")]
    pub out: Option<PathBuf>,
    /// Directory searched for package:// URIs (repeatable; the scenario's are searched after).
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// At most this many frames are embedded; longer runs are decimated (stride shown on the
    /// page).
    #[arg(long, value_name = "N", default_value_t = 4000)]
    pub max_frames: usize,
}

/// Run `flexkane replay`.
pub fn run(args: &ReplayArgs) -> ExitCode {
    let opts = ReplayOptions {
        out: args.out.clone(),
        package_paths: args.package_path.clone(),
        max_frames: args.max_frames,
        ..ReplayOptions::default()
    };
    match replay(&args.run_dir, &opts) {
        Ok(()) => ExitCode::SUCCESS,
        Err(ReplayError::Load(e)) => report_load_error(&e),
        Err(e) => {
            eprintln!("error: replay: {e}");
            ExitCode::from(EXIT_INVALID)
        }
    }
}

/// Write the replay of `run_dir` and report it on stdout (warnings on stderr): the default hook
/// of `simulate` and `track`.
pub fn replay(run_dir: &Path, opts: &ReplayOptions) -> Result<(), ReplayError> {
    let r = write_replay(run_dir, opts)?;
    for w in &r.warnings {
        eprintln!("warning: replay: {w}");
    }
    println!("wrote {}", describe(&r));
    Ok(())
}

/// The default replay of a `simulate` or `track` run (skipped with `--no-plots`, or
/// `output.plots: false`): a replay that cannot be built is a warning, not a failed run.
pub fn hook(run_dir: &Path, package_paths: &[PathBuf]) {
    let opts = ReplayOptions {
        package_paths: package_paths.to_vec(),
        ..ReplayOptions::default()
    };
    if let Err(e) = replay(run_dir, &opts) {
        eprintln!("warning: replay not written: {e}");
    }
}
