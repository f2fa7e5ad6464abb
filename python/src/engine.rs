//! The binding's one point of contact with the library's time stepping (`flexkane::sim`):
//! advancing a state under held torques and running a controller at a rate. Everything here is
//! plain Rust (no Python types) so it runs with the interpreter lock released; re-point these
//! two functions when the library's `Simulator` changes.
//!
//! Both build a [`Simulator`] for the call from the current state (the library's simulator
//! borrows its model and is not `Send`, so it cannot live inside a Python object): the
//! simulator's clock starts at 0 and the offset `t0` is added back here.

use flexkane::control::{ControlError, Controller, Measurement, RefSample, Reference, Sensing};
use flexkane::sim::{
    ConstantTorque, ControlRate, ControlSpec, RobotSystem, Simulator, SimulatorError, StopReason,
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
    pub model: &'a Model,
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

fn system<'a>(setup: &Setup<'a>) -> RobotSystem<'a> {
    let mut s = RobotSystem::new(setup.model);
    if setup.motors_locked {
        s.lock_motors();
    }
    s
}

/// Advance `state` to `t_end` \[s\] with the generalized forces `tau` (length dof) held over the
/// interval. On failure the state is the last one reached.
pub fn advance(
    setup: &Setup<'_>,
    state: &mut State,
    t_end: f64,
    tau: &DVector<f64>,
) -> Result<Stop, SimulatorError> {
    let sys = system(setup).with_input(Box::new(ConstantTorque(tau.clone())));
    let mut sim = Simulator::new(sys, setup.config, &state.q, &state.v)?;
    let r = sim.advance_to(t_end - state.t);
    let stop = Stop::of(&r.status);
    state.t = if stop.completed() {
        t_end
    } else {
        state.t + r.t
    };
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

/// Run `law` every `period` \[s\] (zero-order hold) from `state` to `t_end`, appending a row
/// `[t, q, v, tau per joint]` every `dt` \[s\] (from `state.t`, the first row at `state.t`) to
/// `rows`. `actuated[j]` is the coordinate joint `j`'s actuator acts on.
#[allow(clippy::too_many_arguments)]
pub fn track(
    setup: &Setup<'_>,
    state: &mut State,
    t_end: f64,
    law: &mut dyn JointLaw,
    period: f64,
    dt: f64,
    actuated: &[usize],
    rows: &mut Vec<f64>,
) -> Result<Stop, SimulatorError> {
    let nj = actuated.len();
    let t0 = state.t;
    let spec = ControlSpec::new(
        Box::new(LawController { law, t0 }),
        Box::new(NoReference(nj)),
        Sensing::Full,
        ControlRate::Period(period),
    );
    let mut sim = Simulator::with_control(system(setup), setup.config, &state.q, &state.v, spec)?;
    sim.set_sample_interval(dt)?;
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
    Ok(stop)
}
