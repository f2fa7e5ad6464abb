//! `flexkane sweep`: a scenario over a grid or list of parameter values, in parallel, sharded,
//! resumable (file format and outputs: `flexkane::study::sweep`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use clap::Args;
use flexkane::study::sweep::{
    merge_shards, parse_shard, value_text, ExecOptions, RunOutcome, Sweep, SweepError,
};

use crate::common::out;
use crate::common::{report_load_error, EXIT_INVALID};
use crate::simulate::EXIT_RUN_FAILED;

/// Arguments of `flexkane sweep`.
#[derive(Debug, Args)]
pub struct SweepArgs {
    /// The sweep file: `scenario`, `parameters` (path → values), `mode` (grid|list), `output.dir`.
    #[arg(value_name = "SWEEP.yaml")]
    pub sweep: PathBuf,
    /// Worker threads [default: the machine's cores].
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    /// Run only part I of N (0 ≤ I < N): the runs with index ≡ I (mod N); writes
    /// sweep.shard-I-of-N.csv (e.g. --shard $SLURM_ARRAY_TASK_ID/$SLURM_ARRAY_TASK_COUNT).
    #[arg(long, value_name = "I/N", value_parser = parse_shard)]
    pub shard: Option<(usize, usize)>,
    /// Do not run: concatenate the sweep.shard-I-of-N.csv files into sweep.csv in run order (also
    /// done automatically by the shard that completes the set).
    #[arg(long, conflicts_with = "shard")]
    pub merge: bool,
    /// Output directory (overrides the sweep file's output.dir).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Write the plots of every run (off by default).
    #[arg(long)]
    pub plots: bool,
    /// Re-run runs whose results exist.
    #[arg(long)]
    pub force: bool,
    /// List the runs and their parameter values, run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// No progress lines.
    #[arg(long)]
    pub quiet: bool,
}

fn report(e: &SweepError) -> ExitCode {
    match e {
        SweepError::Load(l) => report_load_error(l),
        other => {
            eprintln!("{other}");
            ExitCode::from(EXIT_INVALID)
        }
    }
}

/// Run `flexkane sweep`.
pub fn run(args: &SweepArgs) -> ExitCode {
    let mut sweep = match Sweep::from_file(&args.sweep) {
        Ok(s) => s,
        Err(e) => return report(&e),
    };
    if let Some(d) = &args.out {
        sweep.dir = d.clone();
    }
    if args.merge {
        return match merge_shards(&sweep.dir, sweep.runs.len()) {
            Ok(p) => {
                out!("wrote {}", p.display());
                ExitCode::SUCCESS
            }
            Err(e) => report(&e),
        };
    }
    if args.dry_run {
        let names: Vec<&str> = sweep.parameters.iter().map(|p| p.path.as_str()).collect();
        out!(
            "{} runs into {}; run, {}",
            sweep.runs.len(),
            sweep.dir.display(),
            names.join(", ")
        );
        for r in &sweep.runs {
            let v: Vec<String> = r.values.iter().map(value_text).collect();
            out!("{}, {}", r.index, v.join(", "));
        }
        return ExitCode::SUCCESS;
    }
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = Arc::clone(&stop);
        let _ = ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
        });
    }
    let quiet = args.quiet;
    let on_done = move |n: usize, total: usize, r: &RunOutcome| {
        if quiet {
            return;
        }
        match &r.result {
            Ok(s) if r.skipped => eprintln!(
                "[{n}/{total}] run_{}: exists, skipped ({})",
                r.index, s.stop
            ),
            Ok(s) => eprintln!(
                "[{n}/{total}] run_{}: {} s in {:.3} s wall, {} steps, {} f evals; stop: {}",
                r.index,
                s.final_time,
                s.wall_time,
                s.integrator.accepted_steps,
                s.integrator.f_evals,
                s.stop
            ),
            Err(e) => eprintln!("[{n}/{total}] run_{}: error: {e}", r.index),
        }
    };
    let opts = ExecOptions {
        jobs: args.jobs,
        shard: args.shard,
        plots: args.plots,
        force: args.force,
        stop: Some(&stop),
        on_done: Some(&on_done),
    };
    let outcome = match sweep.execute(&opts) {
        Ok(o) => o,
        Err(e) => return report(&e),
    };
    out!(
        "wrote {} ({} runs)",
        outcome.csv.display(),
        outcome.runs.iter().filter(|r| r.result.is_ok()).count()
    );
    if let Some((_, n)) = args.shard.filter(|s| s.1 > 1) {
        // The shard that completes the set merges; with shards still missing this is a no-op.
        if let Ok(p) = merge_shards(&sweep.dir, sweep.runs.len()) {
            out!("all {n} shards done: wrote {}", p.display());
        }
    }
    let errors: Vec<&RunOutcome> = outcome.errors().collect();
    let early: Vec<&RunOutcome> = outcome.stopped_early().collect();
    for r in &errors {
        if let Err(e) = &r.result {
            eprintln!("run_{}: could not run: {e}", r.index);
        }
    }
    if stop.load(Ordering::SeqCst) {
        eprintln!("interrupted: the runs not finished run again next time");
        return ExitCode::from(EXIT_RUN_FAILED);
    }
    if !errors.is_empty() {
        return ExitCode::from(EXIT_INVALID);
    }
    if !early.is_empty() {
        let idx: Vec<String> = early.iter().map(|r| r.index.to_string()).collect();
        eprintln!(
            "{} run(s) stopped early: {} (see their summary.json)",
            early.len(),
            idx.join(", ")
        );
        return ExitCode::from(EXIT_RUN_FAILED);
    }
    ExitCode::SUCCESS
}
