//! The shared driver: step-size control (PI controller with safety factor and bounds, or the
//! method's own suggestion), exact landing on output and stop times, event location, statistics,
//! streaming of samples to a caller callback, and clean interruption.

use std::sync::atomic::{AtomicBool, Ordering};

use nalgebra::DVector;
use thiserror::Error;

use crate::error::{IntegratorError, SettingsError};
use crate::integrator::{first_non_finite, Integrator, MethodInfo, Stats, Step, Use};
use crate::settings::{CommonSettings, IntegratorConfig};
use crate::system::SystemHandle;

/// Which zero crossings of an event function count.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Direction {
    /// g goes from negative to non-negative.
    Rising,
    /// g goes from positive to non-positive.
    Falling,
    /// Either way.
    #[default]
    Either,
}

/// A root function g(t, y) \[units of g\].
pub type RootFn<'a> = Box<dyn FnMut(f64, &DVector<f64>) -> f64 + 'a>;

/// An event: a root function g(t, y) whose zero crossing is located inside the step (by the
/// Illinois variant of regula falsi on the dense output) to within `time_tol` \[s\].
pub struct Event<'a> {
    g: RootFn<'a>,
    /// Which crossings count. Default: either direction.
    pub direction: Direction,
    /// Stop the run at the event. Default: true.
    pub terminal: bool,
    /// Width of the final bracket of the event time \[s\]. Default 1e-10 s. The reported event
    /// time is the bracket end after the crossing.
    pub time_tol: f64,
}

impl<'a> Event<'a> {
    /// A terminal event on g, either direction, time tolerance 1e-10 s.
    pub fn new(g: impl FnMut(f64, &DVector<f64>) -> f64 + 'a) -> Self {
        Self {
            g: Box::new(g),
            direction: Direction::Either,
            terminal: true,
            time_tol: 1e-10,
        }
    }
    /// Sets the direction.
    pub fn direction(mut self, d: Direction) -> Self {
        self.direction = d;
        self
    }
    /// Sets whether the event stops the run.
    pub fn terminal(mut self, terminal: bool) -> Self {
        self.terminal = terminal;
        self
    }
    /// Sets the time tolerance \[s\].
    pub fn time_tol(mut self, tol: f64) -> Self {
        self.time_tol = tol;
        self
    }
    fn eval(&mut self, t: f64, y: &DVector<f64>) -> f64 {
        (self.g)(t, y)
    }
}

/// What a sample is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleKind {
    /// The initial state at t0.
    Initial,
    /// A requested output time in (t0, t_end).
    Output,
    /// The end of an accepted step (only with `every_step`).
    Step,
    /// An event (index into `RunOptions::events`).
    Event(usize),
    /// The final state (t_end, the terminal event time, or where the run was interrupted).
    Final,
}

/// One output sample handed to the callback.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'s> {
    /// Time \[s\].
    pub t: f64,
    /// State at t.
    pub y: &'s DVector<f64>,
    /// What it is.
    pub kind: SampleKind,
}

/// The callback's answer.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    Continue,
    /// Stop cleanly after this sample (the run returns `Status::Interrupted`).
    Stop,
}

/// Options of one run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Output times \[s\], non-decreasing, in [t0, t_end]. Those equal to t0 or t_end are covered
    /// by the Initial and Final samples.
    pub output_times: Vec<f64>,
    /// Also emit a sample at the end of every accepted step.
    pub every_step: bool,
    /// Events to locate.
    pub events: Vec<Event<'a>>,
    /// Checked before each step: when set, the run stops cleanly (Ctrl-C).
    pub stop: Option<&'a AtomicBool>,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Status {
    /// Reached t_end.
    Completed,
    /// A terminal event fired.
    Event {
        /// Index of the event.
        index: usize,
        /// Located time \[s\].
        t: f64,
    },
    /// Stopped by the stop flag or the callback.
    Interrupted,
    /// Failed (see [`RunFailure::error`]).
    Failed,
}

/// What a run computed.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSummary {
    /// Time reached \[s\].
    pub t: f64,
    /// State at `t`.
    pub y: DVector<f64>,
    /// How the run ended.
    pub status: Status,
    /// Counters of the run.
    pub stats: Stats,
    /// Samples delivered to the callback.
    pub samples: usize,
    /// The step size \[s\] the controller would take next.
    pub next_step: f64,
}

/// A failed run: the error (with its time) and what had been computed (the last good state,
/// the statistics; the samples were already delivered to the callback).
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{error}")]
pub struct RunFailure {
    /// What went wrong.
    #[source]
    pub error: IntegratorError,
    /// State reached before the failure and statistics (status `Failed`).
    pub partial: Box<RunSummary>,
}

/// Samples collected by [`Driver::solve`].
#[derive(Debug, Clone, PartialEq)]
pub struct Solution {
    /// Times \[s\] of the samples (initial, outputs, events, final).
    pub t: Vec<f64>,
    /// States.
    pub y: Vec<DVector<f64>>,
    /// Kinds.
    pub kind: Vec<SampleKind>,
    /// The run summary.
    pub summary: RunSummary,
}

/// A failed [`Driver::solve`]: the error and everything collected before it.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{error}")]
pub struct SolveFailure {
    /// What went wrong (carries the time).
    #[source]
    pub error: IntegratorError,
    /// The samples collected before the failure; `partial.summary` holds the last good state
    /// and the statistics (status `Failed`).
    pub partial: Box<Solution>,
}

/// Runs an [`Integrator`] on a system: a whole run with [`Driver::run`], or incrementally
/// ([`Driver::start`], then [`Driver::step`] / [`Driver::advance_to`] as often as needed, with
/// [`Driver::input_changed`] where a held input steps), in the style of diffsol's `step` and
/// Drake's `AdvanceTo`.
pub struct Driver {
    integrator: Box<dyn Integrator>,
    settings: CommonSettings,
    initialized: Option<usize>,
    last_h: Option<f64>,
    session: Option<Session>,
}

/// Step-size control state of a started driver, kept across [`Driver::step`] /
/// [`Driver::advance_to`] / [`Driver::run`] calls until the next [`Driver::start`].
struct Session {
    tol: crate::integrator::Tolerances,
    fixed: bool,
    hold_h: bool,
    dense: bool,
    order: u32,
    k_exp: f64,
    alpha_pi: f64,
    beta_pi: f64,
    /// Next step size to try \[s\]; `None` until the first step is chosen.
    h_next: Option<f64>,
    err_prev: f64,
    last_rejected: bool,
    /// Step attempts in the current call.
    attempts: u64,
    /// Start of the last step attempt (of the last accepted step after an acceptance).
    t_old: f64,
    y_old: DVector<f64>,
    buf: DVector<f64>,
    /// An error closed the session.
    failed: bool,
    /// Consecutive attempts rejected because the system could not be evaluated at a trial
    /// stage (see [`MAX_SYSTEM_RETRIES`]).
    system_retries: u32,
}

/// How many times in a row an adaptive step is retried at a quarter of its size when the system
/// cannot be evaluated at one of its trial stages (for example a mass matrix that is not
/// positive definite at a stage far off the solution) before the run stops with that error.
/// 8 retries shrink the step by 4⁸ ≈ 6.6e4.
pub const MAX_SYSTEM_RETRIES: u32 = 8;

/// Buffers and counters of one [`Driver::run`].
struct RunState {
    samples: usize,
    buf: DVector<f64>,
    y_ev: DVector<f64>,
    y_new: DVector<f64>,
    out_idx: usize,
    /// The state of the sample at which the sink stopped the run.
    stop_y: DVector<f64>,
}

impl RunState {
    fn summary(
        &self,
        status: Status,
        t: f64,
        stopped: bool,
        next_step: f64,
        sys: &SystemHandle<'_>,
    ) -> RunSummary {
        RunSummary {
            t,
            y: if stopped { &self.stop_y } else { &self.buf }.clone(),
            status,
            stats: sys.stats,
            samples: self.samples,
            next_step,
        }
    }
}

/// How the stepping loop of [`Driver::run`] ended.
enum RunEnd {
    /// At t_end, by the stop flag, or at a terminal event: the final sample follows.
    Done(Status),
    /// The sink stopped the run at the sample at time `t`.
    Stopped { t: f64 },
}

/// Checks the dimensions and times of a run.
fn check_span(
    n: usize,
    t0: f64,
    y0: &DVector<f64>,
    t_end: f64,
    output_times: &[f64],
) -> Result<(), SettingsError> {
    if y0.len() != n {
        return Err(SettingsError::StateLength {
            given: y0.len(),
            expected: n,
        });
    }
    if !(t0.is_finite() && t_end.is_finite() && t_end >= t0) {
        return Err(SettingsError::TimeSpan(format!(
            "need finite t0 <= t_end, got t0 = {t0}, t_end = {t_end}"
        )));
    }
    let mut prev = t0;
    for &to in output_times {
        if !(to.is_finite() && to >= prev && to <= t_end) {
            return Err(SettingsError::TimeSpan(format!(
                "output times must be non-decreasing within [{t0}, {t_end}]; got {to}"
            )));
        }
        prev = to;
    }
    Ok(())
}

/// Smallest step resolvable at time t \[s\].
fn resolution(t: f64) -> f64 {
    1e-14 * t.abs().max(1.0)
}

impl Driver {
    /// A driver for `integrator` with the common settings (validated).
    pub fn new(
        integrator: Box<dyn Integrator>,
        settings: CommonSettings,
    ) -> Result<Self, SettingsError> {
        settings.validate()?;
        let info = integrator.info();
        if (!info.adaptive || settings.fixed_step) && settings.initial_step.is_none() {
            return Err(SettingsError::MissingStep { method: info.name });
        }
        Ok(Self {
            integrator,
            settings,
            initialized: None,
            last_h: None,
            session: None,
        })
    }

    /// A driver for a built-in method from its configuration block.
    pub fn from_config(config: &IntegratorConfig) -> Result<Self, SettingsError> {
        Self::new(crate::methods::build(config)?, config.common.clone())
    }

    /// The method's metadata.
    pub fn info(&self) -> MethodInfo {
        self.integrator.info()
    }

    /// The integrator.
    pub fn integrator(&self) -> &dyn Integrator {
        self.integrator.as_ref()
    }

    /// The common settings.
    pub fn settings(&self) -> &CommonSettings {
        &self.settings
    }

    /// Gives the characteristic magnitude of every state component (its units; e.g. from the
    /// model), against which an absolute tolerance [`Tolerance::Scaled`] is resolved. Other
    /// tolerances are left as they are. Takes effect at the next start.
    ///
    /// [`Tolerance::Scaled`]: crate::Tolerance::Scaled
    pub fn set_state_scale(&mut self, scale: &[f64]) {
        self.settings.atol = self.settings.atol.resolve(scale);
    }

    /// Checks that the method's needs are met by the system.
    pub fn check(&self, sys: &mut SystemHandle<'_>) -> Result<(), SettingsError> {
        let info = self.integrator.info();
        if info.needs.second_order && !sys.is_second_order() {
            return Err(SettingsError::Unmet {
                method: info.name,
                what: "the second-order form M(q)·v' = f(t, q, v)".into(),
            });
        }
        if info.needs.mass_matrix && !sys.is_second_order() {
            return Err(SettingsError::Unmet {
                method: info.name,
                what: "a mass matrix M(q)".into(),
            });
        }
        Ok(())
    }

    fn probe_jacobian(
        &self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        let info = self.integrator.info();
        if info.needs.jacobian == Use::Required {
            let n = y0.len();
            let mut j = nalgebra::DMatrix::zeros(n, n);
            let mut f = DVector::zeros(n);
            sys.rhs(t0, y0, &mut f)?;
            let analytic = sys.jacobian(t0, y0, Some(&f), &mut j)?;
            if !analytic {
                return Err(SettingsError::Unmet {
                    method: info.name,
                    what: "an analytic Jacobian".into(),
                }
                .into());
            }
        }
        Ok(())
    }

    /// Hairer's starting-step heuristic (Solving ODEs I, §II.4).
    fn initial_step(
        &self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        span: f64,
        order: u32,
        tol: &crate::integrator::Tolerances,
    ) -> Result<f64, IntegratorError> {
        let n = y0.len();
        let mut f0 = DVector::zeros(n);
        let mut f1 = DVector::zeros(n);
        sys.rhs(t0, y0, &mut f0)?;
        let sc: Vec<f64> = (0..n)
            .map(|i| tol.atol[i] + tol.rtol * y0[i].abs())
            .collect();
        let rms = |v: &DVector<f64>| -> f64 {
            if n == 0 {
                return 0.0;
            }
            ((0..n).map(|i| (v[i] / sc[i]).powi(2)).sum::<f64>() / n as f64).sqrt()
        };
        let d0 = rms(y0);
        let d1 = rms(&f0);
        let hmax = self.settings.max_step.unwrap_or(f64::INFINITY).min(span);
        let mut h0 = if d0 < 1e-5 || d1 < 1e-5 {
            1e-6
        } else {
            0.01 * d0 / d1
        };
        h0 = h0.min(hmax);
        let y1 = y0 + h0 * &f0;
        sys.rhs(t0 + h0, &y1, &mut f1)?;
        let d2 = rms(&(&f1 - &f0)) / h0;
        let dm = d1.max(d2);
        let h1 = if dm <= 1e-15 {
            (h0 * 1e-3).max(1e-6)
        } else {
            (0.01 / dm).powf(1.0 / (order as f64 + 1.0))
        };
        let h = (100.0 * h0).min(h1).min(hmax);
        Ok(if h.is_finite() && h > 0.0 { h } else { 1e-6 })
    }

    /// Checks (t0, y0) against the system and the method, then initializes the integrator (first
    /// use, or a new dimension) or resets it (cheap), and opens a stepping session.
    fn begin(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        let n = sys.dim();
        if y0.len() != n {
            return Err(SettingsError::StateLength {
                given: y0.len(),
                expected: n,
            }
            .into());
        }
        if !t0.is_finite() {
            return Err(
                SettingsError::TimeSpan(format!("need a finite start time, got {t0}")).into(),
            );
        }
        if let Some(c) = first_non_finite(y0) {
            return Err(IntegratorError::NonFinite {
                t: t0,
                component: c,
            });
        }
        self.check(sys)?;
        let tol = self.settings.tolerances(n)?;
        self.probe_jacobian(sys, t0, y0)?;
        let info = self.integrator.info();
        let old = self.session.take();
        let start = if self.initialized == Some(n) {
            self.integrator.reset(sys, t0, y0)
        } else {
            self.integrator.init(sys, t0, y0, &tol)
        };
        if let Err(e) = start {
            self.initialized = None;
            return Err(e);
        }
        self.initialized = Some(n);
        let k_exp = (info.error_order.unwrap_or(info.order) + 1) as f64;
        let reuse = old.filter(|s| s.y_old.len() == n).map(|s| (s.y_old, s.buf));
        let (mut y_old, buf) = reuse.unwrap_or_else(|| (DVector::zeros(n), DVector::zeros(n)));
        y_old.copy_from(y0);
        self.session = Some(Session {
            tol,
            fixed: !info.adaptive || self.settings.fixed_step,
            // Structural methods reuse their factorized iteration matrix while h is unchanged.
            hold_h: info.needs.second_order && info.needs.jacobian != Use::No,
            dense: info.dense_output,
            order: info.order,
            k_exp,
            beta_pi: self.settings.pi_beta / k_exp,
            alpha_pi: (1.0 - 0.75 * self.settings.pi_beta) / k_exp,
            h_next: None,
            err_prev: 1e-4,
            last_rejected: false,
            attempts: 0,
            t_old: t0,
            y_old,
            buf,
            failed: false,
            system_retries: 0,
        });
        Ok(())
    }

    /// Sets the first step size of a session that has none yet: the fixed step, the configured
    /// `initial_step`, the last step of the previous session, or Hairer's heuristic over `span`.
    fn ensure_h(&mut self, sys: &mut SystemHandle<'_>, span: f64) -> Result<f64, IntegratorError> {
        let s = self.session.as_ref().ok_or(SettingsError::NotStarted)?;
        if let Some(h) = s.h_next {
            return Ok(h);
        }
        let (fixed, order) = (s.fixed, s.order);
        let h_nominal = self.settings.initial_step;
        let h = if fixed {
            h_nominal.expect("checked in Driver::new")
        } else if let Some(h) = h_nominal.or(self.last_h) {
            h
        } else {
            let y0 = self.integrator.y().clone();
            let t0 = self.integrator.t();
            let tol = self
                .session
                .as_ref()
                .map(|s| s.tol.clone())
                .expect("started");
            self.initial_step(sys, t0, &y0, span.max(f64::MIN_POSITIVE), order, &tol)?
        };
        if let Some(s) = self.session.as_mut() {
            s.h_next = Some(h);
        }
        Ok(h)
    }

    /// One step attempt towards `target` (clipped there, or stretched up to 1 % to land on it).
    /// Returns whether it was accepted; on failure the error and the step size tried. The state
    /// before the attempt is kept in the session (`t_old`, `y_old`): after an accepted attempt it
    /// is the start of the last step (for interpolation), after a failure the last good state.
    fn attempt(
        &mut self,
        sys: &mut SystemHandle<'_>,
        target: f64,
    ) -> Result<bool, (IntegratorError, f64)> {
        let s = self.session.as_mut().expect("a started session");
        let integ = &mut self.integrator;
        let t = integ.t();
        s.t_old = t;
        s.y_old.copy_from(integ.y());
        let h_next = s.h_next.expect("first step set by ensure_h");
        if s.attempts >= self.settings.max_steps {
            let e = IntegratorError::MaxSteps {
                t,
                steps: s.attempts,
            };
            return Err((e, h_next));
        }
        let h_max = self.settings.max_step.unwrap_or(f64::INFINITY);
        let h_min = self.settings.min_step;
        let h_pre = h_next.min(h_max);
        let mut h = h_pre;
        let mut clipped = false;
        if t + 1.01 * h >= target {
            h = target - t;
            clipped = true;
        }
        if !clipped && (h < h_min || h < resolution(t)) {
            return Err((IntegratorError::StepSizeUnderflow { t, h }, h));
        }
        let t_new = if clipped { target } else { t + h };
        s.attempts += 1;
        let outcome = match integ.attempt_step(sys, Step { h, t_end: t_new }) {
            Ok(o) => o,
            // A trial stage of an adaptive step left the region where the system is defined:
            // reject the attempt like a too-large error and retry from the last accepted state
            // at a quarter of the step (the error stands if that keeps failing).
            Err(e @ IntegratorError::System { .. })
                if !s.fixed && s.system_retries < MAX_SYSTEM_RETRIES =>
            {
                let hn = h * 0.25;
                if hn < h_min.max(resolution(t)) {
                    return Err((e, h));
                }
                integ.reset(sys, t, &s.y_old).map_err(|e| (e, h))?;
                s.system_retries += 1;
                sys.stats.rejected_steps += 1;
                s.last_rejected = true;
                s.h_next = Some(hn);
                return Ok(false);
            }
            Err(e) => return Err((e, h)),
        };
        s.system_retries = 0;
        if !outcome.accepted {
            sys.stats.rejected_steps += 1;
            let mut hn = if let Some(hs) = outcome.suggested_h {
                hs
            } else if let Some(err) = outcome.error_norm.filter(|e| e.is_finite()) {
                h * (self.settings.safety * err.powf(-1.0 / s.k_exp)).max(self.settings.fac_min)
            } else {
                h * self.settings.fac_min
            };
            if !hn.is_finite() || hn <= 0.0 {
                hn = h * self.settings.fac_min;
            }
            s.last_rejected = true;
            if hn < h_min.max(resolution(t)) {
                return Err((IntegratorError::StepSizeUnderflow { t, h: hn }, hn));
            }
            s.h_next = Some(hn);
            return Ok(false);
        }
        sys.stats.accepted_steps += 1;
        let t_new = integ.t();
        if let Some(c) = first_non_finite(integ.y()) {
            let e = IntegratorError::NonFinite {
                t: t_new,
                component: c,
            };
            return Err((e, h));
        }
        // Step size for the next step.
        let mut hn = if s.fixed {
            self.settings.initial_step.expect("fixed step")
        } else if let Some(hs) = outcome.suggested_h {
            hs
        } else {
            let err = outcome.error_norm.unwrap_or(0.0).max(1e-10);
            let mut fac = self.settings.safety * err.powf(-s.alpha_pi) * s.err_prev.powf(s.beta_pi);
            fac = fac.clamp(self.settings.fac_min, self.settings.fac_max);
            if s.last_rejected {
                fac = fac.min(1.0);
            }
            s.err_prev = err.max(1e-4);
            // Methods that reuse a factorization keep h for small increases, as RADAU5
            // does with quot1 = 1, quot2 = 1.2.
            if s.hold_h && (1.0..=1.2).contains(&fac) {
                h
            } else {
                h * fac
            }
        };
        if !s.fixed && clipped {
            hn = hn.max(h_pre);
        }
        s.last_rejected = false;
        s.h_next = Some(hn);
        Ok(true)
    }

    /// Marks the session failed after an error (stepping needs [`Driver::start`] again).
    fn fail(&mut self) {
        if let Some(s) = self.session.as_mut() {
            s.failed = true;
        }
    }

    fn live_session(&self) -> Result<&Session, IntegratorError> {
        match &self.session {
            Some(s) if !s.failed => Ok(s),
            _ => Err(SettingsError::NotStarted.into()),
        }
    }

    /// Starts stepping at (t0, y0): checks the state and the method's needs, initializes the
    /// integrator (or resets it, cheaply, when it was used before on a system of the same size)
    /// and forgets the step history, except that the last step size of a previous session is the
    /// first guess (unless `initial_step` is set). The counters go on accumulating in
    /// `sys.stats`. Then [`Driver::step`] and [`Driver::advance_to`] go on from where the
    /// previous call stopped, keeping step size, error history, Jacobian, factorization and dense
    /// output; call `start` again only when the state jumps.
    pub fn start(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.begin(sys, t0, y0)
    }

    /// Whether a session is open and usable (started and not failed).
    pub fn is_started(&self) -> bool {
        self.live_session().is_ok()
    }

    /// Time \[s\] of the last good state (after a failure: where the failing step started).
    pub fn t(&self) -> f64 {
        match &self.session {
            Some(s) if s.failed => s.t_old,
            _ => self.integrator.t(),
        }
    }

    /// The last good state (after a failure: the state at the start of the failing step).
    pub fn y(&self) -> &DVector<f64> {
        match &self.session {
            Some(s) if s.failed => &s.y_old,
            _ => self.integrator.y(),
        }
    }

    /// The step size \[s\] the controller will try next, once known.
    pub fn next_step(&self) -> Option<f64> {
        self.session.as_ref().and_then(|s| s.h_next)
    }

    /// Takes one accepted step (retrying rejected attempts with smaller steps) that does not pass
    /// `t_stop` \[s\] (it lands exactly on it when the step would reach within 1 % of it).
    /// Returns the step's interval `(t_old, t)`; [`Driver::interpolate`] gives the state inside.
    pub fn step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t_stop: f64,
    ) -> Result<(f64, f64), IntegratorError> {
        self.live_session()?;
        let t = self.integrator.t();
        if !(t_stop.is_finite() && t_stop > t) {
            return Err(SettingsError::TimeSpan(format!(
                "the stop time must be finite and after t = {t}, got {t_stop}"
            ))
            .into());
        }
        self.ensure_h(sys, t_stop - t)?;
        if let Some(s) = self.session.as_mut() {
            s.attempts = 0;
        }
        loop {
            match self.attempt(sys, t_stop) {
                Ok(true) => break,
                Ok(false) => continue,
                Err((e, _)) => {
                    self.fail();
                    return Err(e);
                }
            }
        }
        let s = self.session.as_ref().expect("started");
        Ok((s.t_old, self.integrator.t()))
    }

    /// Advances to exactly `t_end` \[s\] (≥ the current time), delivering an
    /// [`SampleKind::Output`] sample at each of `output_times` in (t, t_end] (non-decreasing;
    /// earlier ones are skipped), from the dense output, or exactly at a step end. The step size,
    /// the error history and the method's state (Jacobian, factorization) carry over to the next
    /// call, as in Drake's `AdvanceTo`. Checks `stop` before each step attempt. At most
    /// `max_steps` attempts per call.
    ///
    /// Returns [`Status::Completed`] at t_end, or [`Status::Interrupted`] (stop flag, or the sink
    /// returned [`Flow::Stop`]: the state stays where it was reached, and a later call goes on
    /// from there). On an error the session is closed: [`Driver::t`] / [`Driver::y`] give the
    /// last good state.
    pub fn advance_to(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t_end: f64,
        output_times: &[f64],
        stop: Option<&AtomicBool>,
        sink: &mut dyn FnMut(&Sample<'_>) -> Flow,
    ) -> Result<Status, IntegratorError> {
        self.advance_to_sampled(sys, t_end, output_times, false, stop, sink)
    }

    /// [`Driver::advance_to`], also delivering a [`SampleKind::Step`] sample at the end of every
    /// accepted step when `every_step` is set (after the output samples of that step), as
    /// [`RunOptions::every_step`] does for [`Driver::run`].
    pub fn advance_to_sampled(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t_end: f64,
        output_times: &[f64],
        every_step: bool,
        stop: Option<&AtomicBool>,
        sink: &mut dyn FnMut(&Sample<'_>) -> Flow,
    ) -> Result<Status, IntegratorError> {
        self.live_session()?;
        let t0 = self.integrator.t();
        if !(t_end.is_finite() && t_end >= t0) {
            return Err(SettingsError::TimeSpan(format!(
                "need a finite end time after t = {t0}, got {t_end}"
            ))
            .into());
        }
        self.ensure_h(sys, t_end - t0)?;
        let dense = {
            let s = self.session.as_mut().expect("started");
            s.attempts = 0;
            s.dense
        };
        let mut out_idx = output_times.partition_point(|&to| to <= t0);
        let mut buf = self
            .session
            .as_mut()
            .map(|s| std::mem::take(&mut s.buf))
            .expect("started");
        let status = loop {
            let t = self.integrator.t();
            if t >= t_end {
                break Ok(Status::Completed);
            }
            if stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
                break Ok(Status::Interrupted);
            }
            let next_out = output_times.get(out_idx).copied().filter(|&to| to <= t_end);
            let target = match next_out {
                Some(to) if !dense => to,
                _ => t_end,
            };
            match self.attempt(sys, target) {
                Ok(true) => {}
                Ok(false) => continue,
                Err((e, _)) => {
                    self.fail();
                    break Err(e);
                }
            }
            let t_new = self.integrator.t();
            let mut stopped = false;
            while let Some(&to) = output_times.get(out_idx) {
                if to > t_end || to > t_new {
                    break;
                }
                if to == t_new {
                    buf.copy_from(self.integrator.y());
                } else {
                    self.interpolate(to, &mut buf);
                }
                out_idx += 1;
                let sample = Sample {
                    t: to,
                    y: &buf,
                    kind: SampleKind::Output,
                };
                if sink(&sample) == Flow::Stop {
                    stopped = true;
                    break;
                }
            }
            if stopped {
                break Ok(Status::Interrupted);
            }
            if every_step {
                buf.copy_from(self.integrator.y());
                let sample = Sample {
                    t: t_new,
                    y: &buf,
                    kind: SampleKind::Step,
                };
                if sink(&sample) == Flow::Stop {
                    break Ok(Status::Interrupted);
                }
            }
        };
        if let Some(s) = self.session.as_mut() {
            s.buf = buf;
        }
        status
    }

    /// Tells the method that the right-hand side changed discontinuously at the current time
    /// (a zero-order-hold input stepped) while the state is continuous: it refreshes what it
    /// cached of f(t, y) and keeps its step size, Jacobian and factorization
    /// ([`Integrator::input_changed`]). The driver's step-size history is kept too.
    pub fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        self.live_session()?;
        let r = self.integrator.input_changed(sys);
        if r.is_err() {
            self.fail();
        }
        r
    }

    /// The state at `tau` \[s\] inside the last accepted step (dense output, else linear
    /// interpolation; at or after its end, the end state) into `out`.
    pub fn interpolate(&self, tau: f64, out: &mut DVector<f64>) {
        match &self.session {
            Some(s) => self.state_at(tau, s.t_old, &s.y_old, out),
            None => out.copy_from(self.integrator.y()),
        }
    }

    /// Integrates from (t0, y0) to `t_end` (≥ t0), streaming samples to `sink`.
    ///
    /// The integrator is initialized on the first run (or when the dimension changes) and reset
    /// (cheaply) on later runs ([`Driver::start`]); the last step size is reused as the first
    /// guess unless `initial_step` is set. The counters in `sys.stats` are reset first. After a
    /// completed run the session stays open: [`Driver::advance_to`] goes on from `t_end`.
    ///
    /// On failure the error carries the time, the samples up to then have been delivered, and
    /// [`RunFailure::partial`] holds the last good state and the statistics.
    pub fn run(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        t_end: f64,
        opts: &mut RunOptions<'_>,
        sink: &mut dyn FnMut(&Sample<'_>) -> Flow,
    ) -> Result<RunSummary, RunFailure> {
        sys.stats = Stats::default();
        let fail0 = |e: IntegratorError, sys: &SystemHandle<'_>| RunFailure {
            error: e,
            partial: Box::new(RunSummary {
                t: t0,
                y: y0.clone(),
                status: Status::Failed,
                stats: sys.stats,
                samples: 0,
                next_step: 0.0,
            }),
        };
        if let Err(e) = check_span(sys.dim(), t0, y0, t_end, &opts.output_times) {
            return Err(fail0(e.into(), sys));
        }
        if let Err(e) = self.begin(sys, t0, y0) {
            return Err(fail0(e, sys));
        }
        let mut run = RunState {
            samples: 0,
            buf: DVector::zeros(y0.len()),
            y_ev: DVector::zeros(y0.len()),
            y_new: DVector::zeros(y0.len()),
            out_idx: 0,
            stop_y: DVector::zeros(y0.len()),
        };
        let r = self.run_loop(sys, t0, y0, t_end, opts, sink, &mut run);
        match r {
            Ok(RunEnd::Done(status)) => {
                let h_next = self.next_step().unwrap_or(0.0);
                if !self.session.as_ref().is_some_and(|s| s.fixed) {
                    self.last_h = Some(h_next);
                }
                let t_fin = self.integrator.t();
                run.buf.copy_from(self.integrator.y());
                run.samples += 1;
                let last = sink(&Sample {
                    t: t_fin,
                    y: &run.buf,
                    kind: SampleKind::Final,
                });
                let status = if last == Flow::Stop {
                    Status::Interrupted
                } else {
                    status
                };
                Ok(run.summary(status, t_fin, false, h_next, sys))
            }
            Ok(RunEnd::Stopped { t }) => {
                let h = self.next_step().unwrap_or(0.0);
                Ok(run.summary(Status::Interrupted, t, true, h, sys))
            }
            Err((error, h)) => {
                self.fail();
                let s = self.session.as_ref();
                let (t, y) = match s {
                    Some(s) => (s.t_old, s.y_old.clone()),
                    None => (t0, y0.clone()),
                };
                Err(RunFailure {
                    error,
                    partial: Box::new(RunSummary {
                        t,
                        y,
                        status: Status::Failed,
                        stats: sys.stats,
                        samples: run.samples,
                        next_step: h,
                    }),
                })
            }
        }
    }

    /// The stepping loop of [`Driver::run`]: samples, events, stop flag.
    #[allow(clippy::too_many_arguments)]
    fn run_loop(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        t_end: f64,
        opts: &mut RunOptions<'_>,
        sink: &mut dyn FnMut(&Sample<'_>) -> Flow,
        run: &mut RunState,
    ) -> Result<RunEnd, (IntegratorError, f64)> {
        macro_rules! emit {
            ($t:expr, $y:expr, $kind:expr) => {{
                run.samples += 1;
                if sink(&Sample {
                    t: $t,
                    y: $y,
                    kind: $kind,
                }) == Flow::Stop
                {
                    run.stop_y.copy_from($y);
                    return Ok(RunEnd::Stopped { t: $t });
                }
            }};
        }
        emit!(t0, y0, SampleKind::Initial);
        let mut g_prev: Vec<f64> = opts.events.iter_mut().map(|e| e.eval(t0, y0)).collect();
        self.ensure_h(sys, t_end - t0).map_err(|e| (e, 0.0))?;
        let dense = self.session.as_ref().expect("started").dense;
        while run.out_idx < opts.output_times.len() && opts.output_times[run.out_idx] <= t0 {
            run.out_idx += 1;
        }
        loop {
            let t = self.integrator.t();
            if t >= t_end {
                return Ok(RunEnd::Done(Status::Completed));
            }
            if let Some(flag) = opts.stop {
                if flag.load(Ordering::Relaxed) {
                    return Ok(RunEnd::Done(Status::Interrupted));
                }
            }
            let next_out = opts
                .output_times
                .get(run.out_idx)
                .copied()
                .filter(|&to| to < t_end);
            let target = match next_out {
                Some(to) if !dense => to,
                _ => t_end,
            };
            if !self.attempt(sys, target)? {
                continue;
            }
            let t_new = self.integrator.t();
            let (t, y_old) = {
                let s = self.session.as_ref().expect("started");
                (s.t_old, &s.y_old)
            };
            // Events.
            let mut fired: Vec<(f64, usize)> = Vec::new();
            if !opts.events.is_empty() {
                run.y_new.copy_from(self.integrator.y());
                for (i, ev) in opts.events.iter_mut().enumerate() {
                    let g_new = ev.eval(t_new, &run.y_new);
                    let g0 = g_prev[i];
                    let crossed = match ev.direction {
                        Direction::Rising => g0 < 0.0 && g_new >= 0.0,
                        Direction::Falling => g0 > 0.0 && g_new <= 0.0,
                        Direction::Either => {
                            (g0 < 0.0 && g_new >= 0.0) || (g0 > 0.0 && g_new <= 0.0)
                        }
                    };
                    g_prev[i] = g_new;
                    if crossed {
                        let ev_tol = ev.time_tol;
                        let integ = self.integrator.as_ref();
                        let y_new = &run.y_new;
                        let mut phi = |tau: f64, out: &mut DVector<f64>| -> f64 {
                            if tau >= t_new {
                                out.copy_from(y_new);
                            } else if !integ.dense_output(tau, out) {
                                let th = (tau - t) / (t_new - t);
                                for j in 0..out.len() {
                                    out[j] = (1.0 - th) * y_old[j] + th * y_new[j];
                                }
                            }
                            ev.eval(tau, out)
                        };
                        let tr = illinois(&mut phi, &mut run.buf, t, g0, t_new, g_new, ev_tol);
                        fired.push((tr, i));
                    }
                }
                fired.sort_by(|a, b| a.0.total_cmp(&b.0));
            }
            let mut stop_at: Option<(f64, usize)> = None;
            for &(tr, i) in &fired {
                // Outputs before the event.
                while let Some(&to) = opts.output_times.get(run.out_idx) {
                    if to >= t_end || to >= tr {
                        break;
                    }
                    self.interpolate(to, &mut run.buf);
                    emit!(to, &run.buf, SampleKind::Output);
                    run.out_idx += 1;
                }
                self.interpolate(tr, &mut run.y_ev);
                emit!(tr, &run.y_ev, SampleKind::Event(i));
                if opts.events[i].terminal {
                    stop_at = Some((tr, i));
                    break;
                }
            }
            if let Some((tr, i)) = stop_at {
                if tr < t_new {
                    self.integrator
                        .reset(sys, tr, &run.y_ev)
                        .map_err(|e| (e, self.next_step().unwrap_or(0.0)))?;
                }
                return Ok(RunEnd::Done(Status::Event { index: i, t: tr }));
            }
            // Outputs inside the step.
            while let Some(&to) = opts.output_times.get(run.out_idx) {
                if to >= t_end || to > t_new {
                    break;
                }
                if to == t_new {
                    run.buf.copy_from(self.integrator.y());
                } else {
                    self.interpolate(to, &mut run.buf);
                }
                emit!(to, &run.buf, SampleKind::Output);
                run.out_idx += 1;
            }
            if opts.every_step {
                run.buf.copy_from(self.integrator.y());
                emit!(t_new, &run.buf, SampleKind::Step);
            }
        }
    }

    /// State at τ inside the last accepted step \[t_old, t\]: dense output, else linear.
    fn state_at(&self, tau: f64, t_old: f64, y_old: &DVector<f64>, out: &mut DVector<f64>) {
        let t_new = self.integrator.t();
        if tau >= t_new {
            out.copy_from(self.integrator.y());
            return;
        }
        if !self.integrator.dense_output(tau, out) {
            let th = (tau - t_old) / (t_new - t_old);
            let y = self.integrator.y();
            for j in 0..out.len() {
                out[j] = (1.0 - th) * y_old[j] + th * y[j];
            }
        }
    }

    /// Runs and collects every sample (convenience over [`Driver::run`]); on failure the
    /// samples collected so far are kept in [`SolveFailure::partial`].
    pub fn solve(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        t_end: f64,
        opts: &mut RunOptions<'_>,
    ) -> Result<Solution, SolveFailure> {
        let mut ts = Vec::new();
        let mut ys = Vec::new();
        let mut kinds = Vec::new();
        let res = self.run(sys, t0, y0, t_end, opts, &mut |s| {
            ts.push(s.t);
            ys.push(s.y.clone());
            kinds.push(s.kind);
            Flow::Continue
        });
        match res {
            Ok(summary) => Ok(Solution {
                t: ts,
                y: ys,
                kind: kinds,
                summary,
            }),
            Err(f) => Err(SolveFailure {
                error: f.error,
                partial: Box::new(Solution {
                    t: ts,
                    y: ys,
                    kind: kinds,
                    summary: *f.partial,
                }),
            }),
        }
    }
}

/// Illinois (modified regula falsi) on φ over [a, b], where φ(a) ≠ 0 and φ(b) has the other
/// sign or is zero; returns the end of the final bracket on the far side of the crossing
/// (b − a ≤ tol).
fn illinois(
    phi: &mut dyn FnMut(f64, &mut DVector<f64>) -> f64,
    buf: &mut DVector<f64>,
    mut a: f64,
    mut fa: f64,
    mut b: f64,
    mut fb: f64,
    tol: f64,
) -> f64 {
    let sa = fa > 0.0;
    let mut side = 0i32;
    for _ in 0..200 {
        if b - a <= tol.max(resolution(b)) {
            break;
        }
        let mut c = if fb != fa {
            (a * fb - b * fa) / (fb - fa)
        } else {
            0.5 * (a + b)
        };
        if !(c > a && c < b) {
            c = 0.5 * (a + b);
        }
        let fc = phi(c, buf);
        if fc != 0.0 && (fc > 0.0) == sa {
            a = c;
            fa = fc;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            b = c;
            fb = fc;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    b
}
