//! `flexkane track`: a trajectory-tracking study (scenario + reference, controller, allocation,
//! thresholds).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use flexkane::sim::job::JobError;
use flexkane::sim::track::{run_tracking, TrackOptions};
use flexkane::sim::Scenario;

use crate::common::{report_load_error, EXIT_INVALID};
use crate::simulate::EXIT_RUN_FAILED;

/// Exit code when a threshold of the scenario is exceeded.
pub const EXIT_THRESHOLD: u8 = 5;

/// Arguments of `flexkane track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// A tracking scenario: a simulate scenario plus `reference`, `controller`, optional
    /// `allocation` and `thresholds`.
    #[arg(value_name = "SCENARIO.yaml")]
    pub scenario: PathBuf,
    /// Output directory (overrides the scenario's).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Simulated duration \[s\] (overrides the scenario's).
    #[arg(long = "t-end", value_name = "T")]
    pub t_end: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Run `flexkane track`.
pub fn run(args: &TrackArgs) -> ExitCode {
    let mut s = match Scenario::from_file(&args.scenario) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_INVALID);
        }
    };
    if let Some(d) = &args.out {
        s.output.dir = d.clone();
    }
    if let Some(t) = args.t_end {
        s.duration = t;
    }
    let stop = crate::common::stop_on_ctrl_c();
    let bar = crate::common::Progress::new(args.quiet);
    let mut progress = |t: f64, t_end: f64| bar.update(t, t_end);
    let opts = TrackOptions {
        stop: Some(&stop),
        progress: Some(&mut progress),
    };
    let result = run_tracking(&s, Some(args.scenario.clone()), opts);
    bar.finish();
    match result {
        Ok(r) => {
            println!(
                "{}: {} s simulated in {:.3} s wall; stop: {}",
                r.dir.display(),
                r.summary.final_time,
                r.summary.wall_time,
                r.summary.stop
            );
            if let Some(m) = &r.metrics {
                for (k, j) in m.joints.iter().enumerate() {
                    println!(
                        "{j}: rms error {:.3e} rad, max error {:.3e} rad",
                        m.rms_error[k], m.max_error[k]
                    );
                }
                for (k, l) in m.links.iter().enumerate() {
                    println!(
                        "{l}: max tip {:.3e} m, residual vibration (RMS tip after t = {} s) {:.3e} m",
                        m.max_tip_deflection[k], m.motion_end, m.residual_tip_rms[k]
                    );
                }
                for (k, a) in m.actuators.iter().enumerate() {
                    println!("{a}: time at effort limit {:.3} s", m.time_at_limit[k]);
                }
                println!(
                    "control ticks {}, QP failures {}, statuses {:?}",
                    m.ticks, m.qp_failures, m.qp_status
                );
            }
            if s.output.plots {
                crate::replay::hook(&r.dir, &s.package_paths);
            }
            for e in &r.exceeded {
                eprintln!("threshold exceeded: {e}");
            }
            if !r.summary.stop.is_completed() {
                eprintln!(
                    "the run stopped early: {} (rows so far are kept)",
                    r.summary.stop
                );
                ExitCode::from(EXIT_RUN_FAILED)
            } else if !r.exceeded.is_empty() {
                ExitCode::from(EXIT_THRESHOLD)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(JobError::Load(e)) => report_load_error(&e),
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_INVALID)
        }
    }
}
