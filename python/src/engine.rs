//! The binding's one point of contact with the library's time stepping (`flexkane::sim`): a
//! [`Session`] that advances a state under held torques across calls, and [`track`], a
//! controller at a rate. Everything here is plain Rust (no Python types) so it runs with the
//! interpreter lock released; re-point these when the library's `Simulator` changes.
//!
//! A [`Session`] owns a library [`Simulator`] on the shared model (a `Simulator<'static>`, which
//! is `Send`) and keeps it from one `advance_to` to the next: one integrator session (step size,
//! error history, Jacobian, factorization) until the Python simulator is reset or runs `track`.
//! New torques are handed to it as a control tick hands them to its own loop
//! ([`Simulator::set_input`]: the method is told that its right-hand side stepped); unchanged
//! torques are no event at all. [`track`] builds a simulator for the call, one session over all
//! its ticks. The library simulator's clock starts at 0: the offset `t0` of its start on the
//! Python clock is added back here.

use std::sync::Arc;

use flexkane::control::{
    AllocationConfig, ControlError, Controller, Measurement, RefSample, Reference, Sensing,
    TrackingMetrics,
};
use flexkane::sim::{
    ConstantTorque, ControlRate, ControlSpec, ModelRef, RobotSystem, Simulator, SimulatorError,
    StopReason, TorqueInput,
};
use flexkane::Model;
use flexkane_integrators::{Flow, IntegratorConfig, Stats};
use nalgebra::DVector;

/// Time, coordinates, rates and counters of a simulation between calls.
#[derive(Clone, Debug)]
pub struct State {
    /// Time \[s\].
    pub t: f64,
    /// Coordinates (model order).
    pub q: DVector<f64>,
    /// Rates.
    pub v: DVector<f64>,
    /// Integrator counters accumulated since the last reset.
    pub stats: Stats,
    /// Control ticks since the last reset.
    pub ticks: usize,
}

/// What the stepping needs besides the state.
pub struct Setup<'a> {
    /// The model (gravity already applied).
    pub model: &'a Arc<Model>,
    /// Integrator and settings.
    pub config: &'a IntegratorConfig,
    /// Motors held by their brakes (motor coordinates and rigid joints fixed).
    pub motors_locked: bool,
}

/// Why a call ended, as `summary.json`'s `stop` (`kind` and a message).
#[derive(Clone, Debug, PartialEq)]
pub struct Stop {
    /// `completed`, `interrupted`, `integrator_failure`, `non_finite` or `controller_failure`.
    pub kind: &'static str,
    /// What happened (empty when completed).
    pub message: String,
}

impl Stop {
    fn of(status: &StopReason) -> Self {
        let kind = match status {
            StopReason::Completed => "completed",
            StopReason::Interrupted => "interrupted",
            StopReason::NonFinite { .. } => "non_finite",
            StopReason::ControllerFailure { .. } => "controller_failure",
            StopReason::Collision { .. } => "collision",
            StopReason::Event { .. } => "event",
            _ => "integrator_failure",
        };
        let message = match status {
            StopReason::Completed => String::new(),
            other => other.to_string(),
        };
        Stop { kind, message }
    }

    /// True when the requested time was reached.
    pub fn completed(&self) -> bool {
        self.kind == "completed"
    }
}

fn system<'m>(model: impl Into<ModelRef<'m>>, motors_locked: bool) -> RobotSystem<'m> {
    let mut s = RobotSystem::new(model);
    if motors_locked {
        s.lock_motors();
    }
    s
}

/// One integrator session under held torques, kept across `advance_to` calls.
pub struct Session {
    sim: Simulator<'static>,
    /// Python time of the library simulator's t = 0 \[s\].
    t0: f64,
    /// The generalized forces held now (length dof).
    tau: DVector<f64>,
}

impl Session {
    /// A session starting at `state` (its time is the session's t = 0) under `tau`.
    fn start(setup: &Setup<'_>, state: &State, tau: &DVector<f64>) -> Result<Self, SimulatorError> {
        let sys = system(Arc::clone(setup.model), setup.motors_locked)
            .with_input(Box::new(ConstantTorque(tau.clone())));
        Ok(Session {
            sim: Simulator::new(sys, setup.config, &state.q, &state.v)?,
            t0: state.t,
            tau: tau.clone(),
        })
    }
}

/// Advance `state` to `t_end` \[s\] with the generalized forces `tau` (length dof) held over the
/// interval, in `session` (started here when there is none). On failure the state is the last
/// one reached (the session restarts from it at the next call).
pub fn advance(
    setup: &Setup<'_>,
    state: &mut State,
    session: &mut Option<Session>,
    t_end: f64,
    tau: &DVector<f64>,
) -> Result<Stop, SimulatorError> {
    let s = match session.take() {
        Some(mut s) => {
            if s.tau != *tau {
                s.sim.set_input(Box::new(ConstantTorque(tau.clone())));
                s.tau.copy_from(tau);
            }
            s
        }
        None => Session::start(setup, state, tau)?,
    };
    let s = session.insert(s);
    let r = s.sim.advance_to(t_end - s.t0);
    let stop = Stop::of(&r.status);
    state.t = if stop.completed() { t_end } else { s.t0 + r.t };
    state.q.copy_from(&r.q);
    state.v.copy_from(&r.v);
    state.stats += r.stats;
    Ok(stop)
}

/// A constant zero reference: the controllers of the binding carry their own targets.
struct NoReference(usize);

impl Reference for NoReference {
    fn dim(&self) -> usize {
        self.0
    }
    fn start_time(&self) -> f64 {
        0.0
    }
    fn end_time(&self) -> f64 {
        0.0
    }
    fn sample(&self, _t: f64, out: &mut RefSample) {
        out.q.fill(0.0);
        out.v.fill(0.0);
        out.a.fill(0.0);
    }
}

/// A controller of the binding: `tau = f(t, q, v)` per joint (actuator side, [N·m] or \[N\]),
/// from the full state.
pub trait JointLaw: Send {
    /// Name in errors.
    fn name(&self) -> &str;
    /// Write one generalized force per moving joint into `out` (tree order).
    fn compute(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        out: &mut [f64],
    ) -> Result<(), String>;
}

/// The library [`Controller`] around a [`JointLaw`], with the clock offset.
struct LawController<'a> {
    law: &'a mut dyn JointLaw,
    t0: f64,
}

impl Controller for LawController<'_> {
    fn name(&self) -> &str {
        self.law.name()
    }
    fn compute(
        &mut self,
        t: f64,
        _reference: &dyn Reference,
        _sample: &RefSample,
        m: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        self.law
            .compute(self.t0 + t, &m.q, &m.v, out.as_mut_slice())
            .map_err(|reason| ControlError::Invalid {
                what: format!("controller \"{}\"", self.law.name()),
                reason,
            })?;
        if let Some(j) = out.iter().position(|x| !x.is_finite()) {
            return Err(ControlError::Invalid {
                what: format!("controller \"{}\"", self.law.name()),
                reason: format!("non-finite output {} for joint {j}", out[j]),
            });
        }
        Ok(())
    }
}

/// What a tracking scenario adds around the law (`flexkane::study::track::TrackPlan`): the
/// reference the metrics measure against, the allocation QP, a disturbance.
#[derive(Default)]
pub struct Extras {
    /// Link-side reference (for the tracking metrics; the law does not see it).
    pub reference: Option<Box<dyn Reference>>,
    /// The allocation QP between the law's forces and the robot.
    pub allocation: Option<AllocationConfig>,
    /// Generalized forces added to the law's.
    pub disturbance: Option<Box<dyn TorqueInput>>,
}

/// The control loop of a [`track`] call.
pub struct Loop<'a> {
    /// The law, run at every tick.
    pub law: &'a mut dyn JointLaw,
    /// Tick period \[s\].
    pub period: f64,
    /// Row interval \[s\].
    pub dt: f64,
    /// `actuated[j]`: the coordinate joint `j`'s actuator acts on.
    pub actuated: &'a [usize],
    /// A scenario's additions.
    pub extras: Extras,
}

/// How a [`track`] call ended.
pub struct Tracked {
    /// Why it ended.
    pub stop: Stop,
    /// Tracking metrics against the scenario's reference (with one).
    pub metrics: Option<TrackingMetrics>,
}

/// Run `lp.law` every `lp.period` \[s\] (zero-order hold) from `state` to `t_end`, appending a
/// row `[t, q, v, tau per joint]` every `lp.dt` \[s\] (from `state.t`, the first row at
/// `state.t`) to `rows`.
pub fn track(
    setup: &Setup<'_>,
    state: &mut State,
    t_end: f64,
    lp: Loop<'_>,
    rows: &mut Vec<f64>,
) -> Result<Tracked, SimulatorError> {
    let nj = lp.actuated.len();
    let t0 = state.t;
    let with_reference = lp.extras.reference.is_some();
    let reference = lp
        .extras
        .reference
        .unwrap_or_else(|| Box::new(NoReference(nj)));
    let mut spec = ControlSpec::new(
        Box::new(LawController { law: lp.law, t0 }),
        reference,
        Sensing::Full,
        ControlRate::Period(lp.period),
    );
    if let Some(a) = lp.extras.allocation {
        spec = spec.with_allocation(a);
    }
    if let Some(d) = lp.extras.disturbance {
        spec = spec.with_disturbance(d);
    }
    let model: &Model = setup.model;
    let sys = system(model, setup.motors_locked);
    let mut sim = Simulator::with_control(sys, setup.config, &state.q, &state.v, spec)?;
    sim.set_sample_interval(lp.dt)?;
    let actuated = lp.actuated;
    let r = sim.advance_to_with(t_end - t0, &mut |s| {
        rows.push(t0 + s.t);
        rows.extend(s.q.iter());
        rows.extend(s.v.iter());
        rows.extend(actuated.iter().map(|&c| s.tau[c]));
        Flow::Continue
    });
    let stop = Stop::of(&r.status);
    state.t = if stop.completed() { t_end } else { t0 + r.t };
    state.q.copy_from(&r.q);
    state.v.copy_from(&r.v);
    state.ticks += r.ticks;
    state.stats += r.stats;
    let metrics = if with_reference { sim.metrics() } else { None };
    Ok(Tracked { stop, metrics })
}
