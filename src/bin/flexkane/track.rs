//! `flexkane track`: a trajectory-tracking study (scenario + reference, controller, allocation,
//! thresholds).

use std::path::PathBuf;
use std::process::ExitCode;

use clap::Args;
use flexkane::sim::scenario::Runner;
use flexkane::sim::Scenario;
use flexkane::study::job::JobError;
use flexkane::study::track::{run_tracking, TrackOptions};

use crate::common::out;
use crate::common::{report_load_error, EXIT_INVALID};
use crate::simulate::RunOverrides;

/// Exit code when a threshold of the scenario is exceeded.
pub const EXIT_THRESHOLD: u8 = 5;

/// Arguments of `flexkane track`.
#[derive(Debug, Args)]
pub struct TrackArgs {
    /// A tracking scenario: a simulate scenario plus `reference`, `controller`, optional
    /// `allocation` and `thresholds`.
    #[arg(value_name = "SCENARIO.yaml")]
    pub scenario: PathBuf,
    /// The run overrides, as `simulate` takes them (`--tau` torques act as a disturbance on
    /// top of the controller's).
    #[command(flatten)]
    pub run: RunOverrides,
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
    let mut overrides = serde_json::Map::new();
    args.run.apply(&mut s, &mut overrides);
    let checked = s
        .check_blocks(&args.scenario, Runner::Track)
        .and_then(|()| s.validate(&args.scenario));
    if let Err(e) = checked {
        eprintln!("{e}");
        return ExitCode::from(EXIT_INVALID);
    }
    let stop = crate::common::stop_on_ctrl_c();
    let bar = crate::common::Progress::new(args.run.quiet);
    let mut progress = |t: f64, t_end: f64| bar.update(t, t_end);
    let opts = TrackOptions {
        stop: Some(&stop),
        progress: Some(&mut progress),
        overrides,
    };
    let result = run_tracking(&s, Some(args.scenario.clone()), opts);
    bar.finish();
    match result {
        Ok(r) => {
            out!(
                "{}: {} s simulated in {:.3} s wall; stop: {}",
                r.dir.display(),
                r.summary.final_time,
                r.summary.wall_time,
                r.summary.stop
            );
            if let Some(m) = &r.metrics {
                for (k, j) in m.joints.iter().enumerate() {
                    out!(
                        "{j}: rms error {:.3e} rad, max error {:.3e} rad",
                        m.rms_error[k],
                        m.max_error[k]
                    );
                }
                for (k, l) in m.links.iter().enumerate() {
                    out!(
                        "{l}: max tip {:.3e} m, residual vibration (RMS tip after t = {} s) {:.3e} m",
                        m.max_tip_deflection[k], m.motion_end, m.residual_tip_rms[k]
                    );
                }
                for (k, a) in m.actuators.iter().enumerate() {
                    out!("{a}: time at effort limit {:.3} s", m.time_at_limit[k]);
                }
                out!(
                    "control ticks {}, QP failures {}, statuses {:?}",
                    m.ticks,
                    m.qp_failures,
                    m.qp_status
                );
            }
            if s.output.plots {
                crate::replay::hook(&r.dir, &s.package_paths);
            }
            for e in &r.exceeded {
                eprintln!("threshold exceeded: {e}");
            }
            if let Some(code) = crate::common::stop_exit_code(&r.summary.stop) {
                eprintln!(
                    "the run stopped early at t = {} s: {} (rows so far are kept)",
                    r.summary.final_time, r.summary.stop
                );
                ExitCode::from(code)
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
