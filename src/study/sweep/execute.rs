//! Running a planned sweep: the runs of a shard in parallel (each the `simulate` study in its
//! own `run_<i>/`), skipping those whose summary records the same inputs, and `sweep.csv` with
//! one row per run in run order.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use serde_json::{Map, Value};

use std::path::PathBuf;

use super::merge::shard_file_name;
use super::plan::{PreparedRun, Sweep};
use super::spec::{value_text, ShardError, SweepError, RECORD_PREFIX};
use crate::output::csv::{Field, TableWriter};
use crate::output::summary::Summary;
use crate::output::OutputError;
use crate::sim::StopReason;
use crate::study::job::{run_scenario, JobError, JobOptions};

impl Sweep {
    /// Write the `sweep.csv` row of run `index` from its summary.
    pub(super) fn write_row(
        &self,
        w: &mut TableWriter,
        index: usize,
        s: &Summary,
    ) -> Result<(), OutputError> {
        let texts: Vec<String> = self.runs[index].values.iter().map(value_text).collect();
        let (kind, detail) = stop_texts(&s.stop);
        let mut f: Vec<Field> = vec![Field::U64(index as u64)];
        f.extend(texts.iter().map(|t| Field::Str(t)));
        f.push(Field::Str(kind));
        f.push(Field::Str(&detail));
        f.push(Field::F64(s.final_time));
        f.push(Field::U64(s.integrator.accepted_steps));
        f.push(Field::U64(s.integrator.rejected_steps));
        f.push(Field::U64(s.integrator.f_evals));
        f.push(
            s.energy_drift
                .map_or(Field::Str(""), |d| Field::F64(d.max_abs_drift)),
        );
        for l in &self.tip_links {
            f.push(
                s.max_tip
                    .iter()
                    .find(|t| t.link == *l)
                    .map_or(Field::Str(""), |t| Field::F64(t.max_norm)),
            );
        }
        w.write_row(&f)
    }

    /// The existing summary of a run, if it matches `record` and the run was not interrupted.
    pub(super) fn existing(&self, prep: &PreparedRun) -> Option<Summary> {
        let s = Summary::read(self.run_dir(prep.index).join(crate::output::SUMMARY_JSON)).ok()?;
        let rec: Map<String, Value> = s
            .inputs
            .overrides
            .iter()
            .filter(|(k, _)| k.starts_with(RECORD_PREFIX))
            .map(|(k, v)| (k.clone(), v.clone()))
            .collect();
        (rec == prep.record && s.stop != StopReason::Interrupted).then_some(s)
    }

    /// Run the sweep (or one shard of it) and write its table. See [`ExecOptions`].
    pub fn execute(&self, opts: &ExecOptions<'_>) -> Result<SweepOutcome, SweepError> {
        let (shard, shards) = opts.shard.unwrap_or((0, 1));
        if shards == 0 || shard >= shards {
            return Err(ShardError::Range { shard, shards }.into());
        }
        let mine: Vec<usize> = (0..self.runs.len())
            .filter(|i| i % shards == shard)
            .collect();
        crate::output::create_dir(&self.dir)?;
        let results: Mutex<Vec<RunOutcome>> = Mutex::new(Vec::with_capacity(mine.len()));
        let done = AtomicUsize::new(0);
        let jobs = opts
            .jobs
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .max(1);
        // Workers pull the next run from a shared counter (the order of `sweep.csv` is the run
        // order whatever the thread count).
        let next = AtomicUsize::new(0);
        std::thread::scope(|scope| {
            for _ in 0..jobs.min(mine.len()) {
                scope.spawn(|| loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(&i) = mine.get(k) else { break };
                    let outcome = self.run_one(i, opts);
                    let n = done.fetch_add(1, Ordering::SeqCst) + 1;
                    if let Some(cb) = opts.on_done {
                        cb(n, mine.len(), &outcome);
                    }
                    if let Ok(mut r) = results.lock() {
                        r.push(outcome);
                    }
                });
            }
        });
        let mut results = results.into_inner().unwrap_or_default();
        results.sort_by_key(|r| r.index);

        let (csv, timing) = if shards == 1 {
            (self.dir.join("sweep.csv"), self.dir.join("timing.csv"))
        } else {
            (
                self.dir.join(shard_file_name(shard, shards)),
                self.dir
                    .join(format!("timing.shard-{shard}-of-{shards}.csv")),
            )
        };
        let mut w = TableWriter::create(&csv, &self.header())?;
        let mut t = TableWriter::create(&timing, &["run", "wall_time", "skipped"])?;
        for r in &results {
            if let Ok(s) = &r.result {
                self.write_row(&mut w, r.index, s)?;
                t.write_row(&[
                    Field::U64(r.index as u64),
                    Field::F64(s.wall_time),
                    Field::U64(u64::from(r.skipped)),
                ])?;
            }
        }
        w.finish()?;
        t.finish()?;
        Ok(SweepOutcome { csv, runs: results })
    }

    /// Run (or skip) one run.
    pub(super) fn run_one(&self, index: usize, opts: &ExecOptions<'_>) -> RunOutcome {
        let result = (|| {
            let prep = self.prepare(index, opts.plots).map_err(|e| e.to_string())?;
            if !opts.force {
                if let Some(s) = self.existing(&prep) {
                    return Ok((s, true));
                }
            }
            if opts.stop.is_some_and(|s| s.load(Ordering::SeqCst)) {
                return Err("not started: the sweep was interrupted".to_string());
            }
            let dir = self.run_dir(index);
            std::fs::create_dir_all(&dir)
                .map_err(|e| format!("{}: cannot create: {e}", dir.display()))?;
            // A stale summary must not survive a failed re-run.
            let _ = std::fs::remove_file(dir.join(crate::output::SUMMARY_JSON));
            if let Some(t) = &prep.overlay {
                let f = dir.join("flexibility.yaml");
                std::fs::write(&f, t).map_err(|e| format!("{}: cannot write: {e}", f.display()))?;
            }
            let jo = JobOptions {
                scenario_path: Some(self.scenario_path.clone()),
                stop: opts.stop,
                overrides: prep.record.clone(),
                ..Default::default()
            };
            match run_scenario(&prep.scenario, jo) {
                Ok(r) => Ok((r.summary, false)),
                Err(JobError::Load(e)) => Err(e.to_string()),
                Err(e) => Err(e.to_string()),
            }
        })();
        match result {
            Ok((s, skipped)) => RunOutcome {
                index,
                skipped,
                result: Ok(s),
            },
            Err(e) => RunOutcome {
                index,
                skipped: false,
                result: Err(e),
            },
        }
    }
}

/// The `stop` and `stop_detail` cells of a stop reason.
pub(super) fn stop_texts(s: &StopReason) -> (&'static str, String) {
    (s.kind(), s.detail())
}

/// Options of [`Sweep::execute`].
#[derive(Default)]
pub struct ExecOptions<'a> {
    /// Worker threads [default: the machine's cores].
    pub jobs: Option<usize>,
    /// Run only shard `(I, N)`: the runs with index ≡ I (mod N); 0 ≤ I < N.
    pub shard: Option<(usize, usize)>,
    /// Write plots for every run (off by default: they cost more than a short run).
    pub plots: bool,
    /// Re-run runs whose results exist.
    pub force: bool,
    /// Set to stop: running runs end cleanly (interrupted), the rest do not start.
    pub stop: Option<&'a AtomicBool>,
    /// Called when a run finishes (or is skipped or fails): (finished so far, runs in this
    /// shard, outcome). Called from worker threads.
    #[allow(clippy::type_complexity)]
    pub on_done: Option<&'a (dyn Fn(usize, usize, &RunOutcome) + Sync)>,
}

/// How one run ended.
#[derive(Debug)]
pub struct RunOutcome {
    /// Run index.
    pub index: usize,
    /// True when the results existed and the run was skipped.
    pub skipped: bool,
    /// Its summary, or why it could not run (bad input, unwritable output).
    pub result: Result<Summary, String>,
}

/// What [`Sweep::execute`] did.
#[derive(Debug)]
pub struct SweepOutcome {
    /// The table written (`sweep.csv` or the shard's file).
    pub csv: PathBuf,
    /// The runs of this shard, by index.
    pub runs: Vec<RunOutcome>,
}

impl SweepOutcome {
    /// Runs that could not run at all.
    pub fn errors(&self) -> impl Iterator<Item = &RunOutcome> {
        self.runs.iter().filter(|r| r.result.is_err())
    }

    /// Runs that ran but stopped early.
    pub fn stopped_early(&self) -> impl Iterator<Item = &RunOutcome> {
        self.runs
            .iter()
            .filter(|r| r.result.as_ref().is_ok_and(|s| !s.stop.is_completed()))
    }
}
