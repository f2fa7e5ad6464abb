//! Arguments and helpers shared by every subcommand that loads a robot.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use flexkane::io::{load_robot, LoadError, LoadOptions, LoadedRobot};

/// `println!` that ends quietly on a closed stdout (`flexkane simulate … | head -1`), as Unix
/// tools do: a write error is ignored instead of panicking (the files are written already).
macro_rules! out {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout(), $($arg)*);
    }};
}
pub(crate) use out;

/// Exit code for invalid input files.
pub const EXIT_INVALID: u8 = 3;

/// Exit code of a run that stopped early (integrator failure, non-finite state, Ctrl-C,
/// collision with `stop_on_collision`).
pub const EXIT_RUN_FAILED: u8 = 4;

/// Exit code of a run whose controller failed or returned a non-finite output.
pub const EXIT_CONTROLLER_FAILED: u8 = 6;

/// The exit code of a run's stop status, the same for every command: `None` when it completed,
/// [`EXIT_CONTROLLER_FAILED`] for a controller failure, [`EXIT_RUN_FAILED`] for any other early
/// stop.
pub fn stop_exit_code(stop: &flexkane::sim::StopReason) -> Option<u8> {
    match stop {
        flexkane::sim::StopReason::Completed => None,
        flexkane::sim::StopReason::ControllerFailure { .. } => Some(EXIT_CONTROLLER_FAILED),
        _ => Some(EXIT_RUN_FAILED),
    }
}

/// The robot to load: a URDF, an optional flexibility overlay and package paths.
#[derive(Debug, Clone, Args)]
pub struct RobotArgs {
    /// The robot's URDF file (may carry inline <flexibility> elements).
    #[arg(value_name = "ROBOT.urdf")]
    pub urdf: PathBuf,
    /// Flexibility YAML overlay; its values override the inline ones key by key.
    #[arg(long = "flex", value_name = "FLEX.yaml")]
    pub flex: Option<PathBuf>,
    /// Directory searched for package:// mesh URIs (repeatable; ROS_PACKAGE_PATH is searched
    /// after these).
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
}

impl RobotArgs {
    /// Load options for these arguments.
    pub fn options(&self, require_meshes: bool) -> LoadOptions {
        LoadOptions {
            flexibility: self.flex.clone(),
            package_paths: self.package_path.clone(),
            require_meshes,
        }
    }

    /// Load the robot (meshes not required).
    pub fn load(&self) -> Result<LoadedRobot, LoadError> {
        load_robot(&self.urdf, &self.options(false))
    }
}

/// Print a load error's diagnostics to stderr and return exit code 3.
pub fn report_load_error(e: &LoadError) -> ExitCode {
    for d in &e.diagnostics {
        eprintln!("{d}");
    }
    let n = e.errors().count();
    eprintln!(
        "{n} error{}: the robot was not loaded",
        if n == 1 { "" } else { "s" }
    );
    ExitCode::from(EXIT_INVALID)
}

/// A flag set by Ctrl-C, for a run to stop cleanly at its next sample (rows and summary kept,
/// exit code 4). A second Ctrl-C while stopping exits at once with 130, as usual.
pub fn stop_on_ctrl_c() -> std::sync::Arc<std::sync::atomic::AtomicBool> {
    use std::sync::atomic::{AtomicBool, Ordering};
    let stop = std::sync::Arc::new(AtomicBool::new(false));
    let flag = std::sync::Arc::clone(&stop);
    // Fails only if a handler is already set (a second run in the same process): keep that one.
    let _ = ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            std::process::exit(130);
        }
    });
    stop
}

/// The progress bar of a long run on stderr: simulated time and rate against real time, shown
/// only when stderr is a terminal, `--quiet` is off and the run has taken over a second.
pub struct Progress {
    bar: indicatif::ProgressBar,
    show: bool,
    started: std::time::Instant,
}

impl Progress {
    /// A hidden bar that [`Progress::update`] reveals after one second.
    pub fn new(quiet: bool) -> Self {
        Self {
            bar: indicatif::ProgressBar::hidden(),
            show: !quiet && std::io::IsTerminal::is_terminal(&std::io::stderr()),
            started: std::time::Instant::now(),
        }
    }

    /// The run has reached `t` of `t_end` \[s\].
    pub fn update(&self, t: f64, t_end: f64) {
        let wall = self.started.elapsed().as_secs_f64();
        if !self.show || wall <= 1.0 {
            return;
        }
        if self.bar.is_hidden() {
            self.bar
                .set_draw_target(indicatif::ProgressDrawTarget::stderr());
            self.bar.set_length(1000);
            self.bar.set_style(
                indicatif::ProgressStyle::with_template("{bar:40} t = {msg}")
                    .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
        }
        self.bar.set_position((1000.0 * t / t_end) as u64);
        self.bar
            .set_message(format!("{t:.3} / {t_end} s ({:.2}× real time)", t / wall));
    }

    /// Removes the bar (before the run's report is printed).
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}
