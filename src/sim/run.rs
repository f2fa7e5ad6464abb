//! One simulation run: a [`RobotSystem`] advanced by a driver from the integrators crate, with
//! samples delivered on an exact time grid to a caller's sink (which writes rows as they come).
//!
//! Nothing is lost on failure: every sample already delivered stays delivered, and the returned
//! [`RunReport`] says how far the run got and why it stopped.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use flexkane_integrators::{
    build, Driver, Flow, IntegratorConfig, RunOptions, SampleKind, Stats, Status, SystemHandle,
};
use nalgebra::DVector;
use serde::Serialize;

use super::system::{lock, RobotSystem};
use crate::kane::{self, Data};
use crate::model::Model;

pub use super::status::StopReason;

/// What a run computed, besides the samples already delivered.
#[derive(Clone, Debug, Serialize)]
pub struct RunReport {
    /// Simulated time reached \[s\].
    pub t_final: f64,
    /// Why the run stopped.
    pub stop: StopReason,
    /// Integrator counters.
    #[serde(skip)]
    pub stats: Stats,
    /// Wall-clock time of the run \[s\].
    pub wall_time: f64,
    /// Samples delivered.
    pub samples: usize,
    /// Total energy at the start and the end \[J\], and the largest |E(t) − E(0)| over the samples.
    pub energy_initial: f64,
    /// Total energy at the last sample \[J\].
    pub energy_final: f64,
    /// Largest absolute energy deviation over the samples \[J\].
    pub energy_max_deviation: f64,
}

/// One sample handed to the sink.
pub struct SampleView<'a> {
    /// Time \[s\].
    pub t: f64,
    /// Coordinates.
    pub q: &'a DVector<f64>,
    /// Speeds.
    pub v: &'a DVector<f64>,
    /// Applied generalized forces at this sample.
    pub tau: &'a DVector<f64>,
    /// Total mechanical energy \[J\].
    pub energy: f64,
    /// True for samples on the output grid (initial, `k·dt`, final); false for the extra samples
    /// at the end of accepted steps that [`run_sampled`] delivers with `every_step`.
    pub on_grid: bool,
}

/// Run `system` from (q0, v0) at t = 0 to `t_end`, delivering samples every `dt` (exactly on the
/// grid `k·dt`, plus the final time) to `sink`. `stop` ends the run cleanly when set.
#[allow(clippy::too_many_arguments)]
pub fn run(
    system: &mut RobotSystem<'_>,
    config: &IntegratorConfig,
    q0: &DVector<f64>,
    v0: &DVector<f64>,
    t_end: f64,
    dt: f64,
    stop: Option<&AtomicBool>,
    sink: &mut dyn FnMut(&SampleView<'_>) -> Flow,
) -> Result<RunReport, flexkane_integrators::SettingsError> {
    run_sampled(system, config, q0, v0, t_end, dt, false, stop, sink)
}

/// [`run`], also delivering a sample at the end of every accepted integrator step when
/// `every_step` is set (those have `on_grid == false`).
#[allow(clippy::too_many_arguments)]
pub fn run_sampled(
    system: &mut RobotSystem<'_>,
    config: &IntegratorConfig,
    q0: &DVector<f64>,
    v0: &DVector<f64>,
    t_end: f64,
    dt: f64,
    every_step: bool,
    stop: Option<&AtomicBool>,
    sink: &mut dyn FnMut(&SampleView<'_>) -> Flow,
) -> Result<RunReport, flexkane_integrators::SettingsError> {
    let integrator = build(config)?;
    let mut driver = Driver::new(integrator, config.common.clone())?;
    Ok(run_driver(
        system,
        &mut driver,
        q0,
        v0,
        t_end,
        dt,
        every_step,
        stop,
        sink,
    ))
}

/// [`run`] with a driver built by the caller, e.g. around a user-defined integrator
/// (`Driver::new(Box::new(MyMethod), settings)`).
#[allow(clippy::too_many_arguments)]
pub fn run_with_driver(
    system: &mut RobotSystem<'_>,
    driver: &mut Driver,
    q0: &DVector<f64>,
    v0: &DVector<f64>,
    t_end: f64,
    dt: f64,
    stop: Option<&AtomicBool>,
    sink: &mut dyn FnMut(&SampleView<'_>) -> Flow,
) -> RunReport {
    run_driver(system, driver, q0, v0, t_end, dt, false, stop, sink)
}

#[allow(clippy::too_many_arguments)]
fn run_driver(
    system: &mut RobotSystem<'_>,
    driver: &mut Driver,
    q0: &DVector<f64>,
    v0: &DVector<f64>,
    t_end: f64,
    dt: f64,
    every_step: bool,
    stop: Option<&AtomicBool>,
    sink: &mut dyn FnMut(&SampleView<'_>) -> Flow,
) -> RunReport {
    let start = Instant::now();
    let shared = system.model_ref();
    let model: &Model = &shared;
    let n = model.dof();
    let mut y0 = DVector::zeros(2 * n);
    y0.rows_mut(0, n).copy_from(q0);
    y0.rows_mut(n, n).copy_from(v0);
    let steps = (t_end / dt).round() as usize;
    let mut output_times: Vec<f64> = (1..=steps)
        .map(|k| k as f64 * dt)
        .filter(|&t| t < t_end)
        .collect();
    output_times.dedup();
    let mut opts = RunOptions {
        output_times,
        stop,
        every_step,
        ..Default::default()
    };
    let mut energy_data = Data::new(model);
    let (mut q, mut v) = (DVector::zeros(n), DVector::zeros(n));
    let mut tau = DVector::zeros(n);
    let mut e0 = None;
    let mut e_last = 0.0;
    let mut e_dev: f64 = 0.0;
    let mut samples = 0usize;
    let input = system.input();
    let result = {
        let mut handle = SystemHandle::second_order(system);
        driver.run(&mut handle, 0.0, &y0, t_end, &mut opts, &mut |s| {
            q.copy_from(&s.y.rows(0, n));
            v.copy_from(&s.y.rows(n, n));
            lock(&input).torques(s.t, &q, &v, &mut tau);
            let e = kane::energy(model, &mut energy_data, &q, &v)
                .expect("the energy workspace and the samples are the model's")
                .total;
            let e_ref = *e0.get_or_insert(e);
            e_dev = e_dev.max((e - e_ref).abs());
            e_last = e;
            samples += 1;
            sink(&SampleView {
                t: s.t,
                q: &q,
                v: &v,
                tau: &tau,
                energy: e,
                on_grid: !matches!(s.kind, SampleKind::Step | SampleKind::Event(_)),
            })
        })
    };
    let (t_final, stop, stats) = match result {
        Ok(summary) => {
            let stop = match summary.status {
                Status::Completed => StopReason::Completed,
                Status::Interrupted => StopReason::Interrupted,
                Status::Event { index, .. } => StopReason::Event { index },
                Status::Failed => StopReason::IntegratorFailure {
                    cause: super::status::FailureCause::System,
                    t: Some(summary.t),
                    message: "failed".into(),
                },
            };
            (summary.t, stop, summary.stats)
        }
        Err(failure) => {
            let stop = StopReason::from_integrator_error(&failure.error, &model.coordinates.names);
            (failure.partial.t, stop, failure.partial.stats)
        }
    };
    RunReport {
        t_final,
        stop,
        stats,
        wall_time: start.elapsed().as_secs_f64(),
        samples,
        energy_initial: e0.unwrap_or(0.0),
        energy_final: e_last,
        energy_max_deviation: e_dev,
    }
}
