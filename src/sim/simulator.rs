//! [`Simulator`]: the one-struct facade of a simulation with a controller in the loop, in the
//! style of Drake's `Simulator::AdvanceTo`.
//!
//! It owns the [`RobotSystem`], a [`Driver`] (any [`IntegratorConfig`]), the state `y = [q; v]`
//! and optionally a control loop ([`ControlSpec`]): a [`Controller`] run at its own rate with a
//! zero-order hold between ticks. At every tick the controller sees the reference and the
//! measurement, the allocation QP turns its output into actuator efforts, and the integrator
//! goes on to the next tick in one session across every tick and every advance: the driver
//! keeps its step size, error history, Jacobian and factorization, and is only told that the
//! held input stepped ([`Driver::input_changed`]); steps end exactly on the ticks.
//! [`ControlRate::Continuous`] evaluates the controller
//! inside every right-hand-side evaluation instead (no hold, efforts only saturated: no QP and no
//! rate limits) — the idealized loop in which a perfect model tracks to the integration
//! tolerance.
//!
//! A control loop run outside the simulator (the Python package's loop around `advance_to`)
//! hands each new held input over with [`Simulator::set_input`]: the same session goes on, told
//! of the step as at a control tick, so such a loop takes the very steps of the simulator's own
//! loop at that rate.
//!
//! A simulator borrows its model (`RobotSystem::new(&model)`, a `Simulator<'m>`) or shares it
//! (`RobotSystem::new(Arc::new(model))`: with owned inputs and controller a `Simulator<'static>`,
//! which can be kept in a long-lived object); it is `Send`.
//!
//! Samples go to a per-sample callback on an exact time grid. A failed step ends the advance
//! with what was computed (the state reached, statistics) and why ([`StopReason`]: a
//! controller that fails or returns NaN gives [`StopReason::ControllerFailure`] naming the
//! controller and the joint).
//!
//! ```no_run
//! use flexkane::prelude::*;
//! # fn demo(model: &Model) -> Result<(), Box<dyn std::error::Error>> {
//! let n = model.n_joints();
//! let theta0 = DVector::zeros(n);
//! let reference = Quintic::new(theta0.clone(), DVector::from_element(n, 0.3), 0.5, 2.0)?;
//! let controller = flexkane::control::ComputedTorque::new(model, Gains::bandwidth(n, 20.0, 1.0))?;
//! let spec = ControlSpec::new(Box::new(controller), Box::new(reference), Sensing::Motor, ControlRate::Period(1e-3))
//!     .with_allocation(AllocationConfig::one_per_joint(model));
//! // Start at rest in static equilibrium at the start angles (springs and beams deflected as
//! // gravity holds them); from q = 0 the robot would sag before the reference moves.
//! let (q0, _holding_torques) = static_equilibrium(model, &theta0)?;
//! let v0 = DVector::zeros(model.dof());
//! let mut sim = Simulator::with_control(RobotSystem::new(model), &IntegratorConfig::default(), &q0, &v0, spec)?;
//! sim.set_sample_interval(0.01)?;
//! let result = sim.advance_to(4.0);
//! println!("{} at t = {}", result.status, result.t);
//! println!("{:?}", sim.metrics());
//! # Ok(()) }
//! ```

use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

use flexkane_integrators::{
    Driver, Flow, IntegratorConfig, SampleKind, SettingsError, Stats, Status, SystemHandle,
};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;
use thiserror::Error;

use super::inputs::TorqueInput;
use super::status::StopReason;
use super::system::{lock, ModelRef, RobotSystem, SharedInput};
use crate::control::{
    allocation::QpStatus, controller::Output, AllocationConfig, Allocator, ControlError,
    Controller, JointMap, Measurement, MetricsRecorder, RefSample, Reference, Sensing,
    TrackingMetrics,
};
use crate::model::Model;

/// A simulator that cannot be set up.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SimulatorError {
    /// Bad integrator settings.
    #[error("integrator settings: {0}")]
    Settings(#[from] SettingsError),
    /// Bad control setup (dimensions, sensing, QP).
    #[error("control: {0}")]
    Control(#[from] ControlError),
    /// A state vector has the wrong length.
    #[error("{what} has length {got}, the model has {expected} coordinates")]
    Dimension {
        /// Which vector.
        what: &'static str,
        /// Length given.
        got: usize,
        /// Length expected.
        expected: usize,
    },
    /// An invalid time or interval.
    #[error("invalid {what}: {value}")]
    Time {
        /// Which one.
        what: &'static str,
        /// The value given \[s\].
        value: f64,
    },
}

/// How often the controller runs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ControlRate {
    /// Every `period` \[s\], zero-order hold in between.
    Period(f64),
    /// At every right-hand-side evaluation (idealized continuous control).
    Continuous,
}

/// What the control loop consists of.
pub struct ControlSpec<'m> {
    /// The controller.
    pub controller: Box<dyn Controller + 'm>,
    /// The reference (link-side joint angles, [`JointMap`] order).
    pub reference: Box<dyn Reference + 'm>,
    /// What the controller measures.
    pub sensing: Sensing,
    /// How often it runs.
    pub rate: ControlRate,
    /// The allocation QP; `None`: desired forces applied as they are (no limits).
    pub allocation: Option<AllocationConfig>,
    /// Generalized forces added to the controller's (length dof) \[N·m, N\]: a disturbance
    /// the controller does not know of (a scenario's `inputs:` under `track`).
    pub disturbance: Option<Box<dyn TorqueInput + 'm>>,
}

impl<'m> ControlSpec<'m> {
    /// A loop without allocation (add it with [`ControlSpec::with_allocation`]).
    pub fn new(
        controller: Box<dyn Controller + 'm>,
        reference: Box<dyn Reference + 'm>,
        sensing: Sensing,
        rate: ControlRate,
    ) -> Self {
        ControlSpec {
            controller,
            reference,
            sensing,
            rate,
            allocation: None,
            disturbance: None,
        }
    }

    /// Add the generalized forces of `input` to the controller's (a disturbance).
    pub fn with_disturbance(mut self, input: Box<dyn TorqueInput + 'm>) -> Self {
        self.disturbance = Some(input);
        self
    }

    /// Allocate through this QP.
    pub fn with_allocation(mut self, allocation: AllocationConfig) -> Self {
        self.allocation = Some(allocation);
        self
    }
}

/// The control signals of the last tick, as seen by a sample.
#[derive(Clone, Copy, Debug)]
pub struct ControlView<'a> {
    /// Time of the last tick \[s\].
    pub tick_time: f64,
    /// Reference at the sample time (not the tick time).
    pub reference: &'a RefSample,
    /// Desired generalized force per joint [N·m] (controller output of the last tick).
    pub desired: &'a DVector<f64>,
    /// Allocated actuator efforts [N·m].
    pub efforts: &'a DVector<f64>,
    /// Generalized force per joint produced by the efforts (`B·u`) [N·m].
    pub applied: &'a DVector<f64>,
    /// QP status of the last tick.
    pub status: QpStatus,
}

/// One output sample.
#[derive(Clone, Copy, Debug)]
pub struct SimSample<'a> {
    /// The model simulated (for the by-name readers below).
    pub model: &'a Model,
    /// Time \[s\].
    pub t: f64,
    /// Coordinates.
    pub q: &'a DVector<f64>,
    /// Rates.
    pub v: &'a DVector<f64>,
    /// Applied generalized forces (length dof) at this sample.
    pub tau: &'a DVector<f64>,
    /// Control signals (with a control loop).
    pub control: Option<ControlView<'a>>,
    /// False for the extra samples at the end of accepted steps
    /// ([`Simulator::set_every_step`]); true for the grid samples and the end samples.
    pub on_grid: bool,
}

impl SimSample<'_> {
    /// The coordinate named `name` (`joint2`, `joint2.motor`, `link1.y1`, …) \[rad, m\], `None`
    /// for an unknown name.
    pub fn coordinate(&self, name: &str) -> Option<f64> {
        self.model.coordinates.index(name).map(|i| self.q[i])
    }

    /// The tip deflection of the flexible link `link` (a URDF link name) at this sample, `None`
    /// when the model has no such flexible link.
    pub fn tip_deflection(&self, link: &str) -> Option<crate::kane::TipDeflection> {
        crate::kane::tip_deflection_of(self.model, self.q, link)
    }

    /// The tip deflections of every flexible link at this sample
    /// ([`crate::kane::tip_deflections`], in the order of [`Model::flexible_bodies`]).
    pub fn tip_deflections(&self) -> impl Iterator<Item = crate::kane::TipDeflection> + '_ {
        crate::kane::tip_deflections_of(self.model, self.q)
    }
}

/// What an advance computed.
#[derive(Clone, Debug, Serialize)]
pub struct AdvanceResult {
    /// How it ended: [`StopReason::Completed`] when `t_end` was reached.
    pub status: StopReason,
    /// Time reached \[s\].
    pub t: f64,
    /// Coordinates reached.
    pub q: DVector<f64>,
    /// Rates reached.
    pub v: DVector<f64>,
    /// Integrator counters of this advance.
    #[serde(skip)]
    pub stats: Stats,
    /// Control ticks in this advance.
    pub ticks: usize,
    /// Samples delivered in this advance.
    pub samples: usize,
}

struct ControlLoop<'m> {
    controller: Box<dyn Controller + 'm>,
    reference: Box<dyn Reference + 'm>,
    allocator: Option<Allocator>,
    continuous: bool,
    period: f64,
    model: ModelRef<'m>,
    map: JointMap,
    meas: Measurement,
    tick_ref: RefSample,
    sample_ref: RefSample,
    desired: DVector<f64>,
    efforts: DVector<f64>,
    /// The controller's joint forces (first `n_joints` entries of `desired`), for the QP.
    desired_joints: DVector<f64>,
    applied: DVector<f64>,
    tau: DVector<f64>,
    efforts_limits: Vec<Option<f64>>,
    status: QpStatus,
    tick_time: f64,
    first: bool,
    metrics: MetricsRecorder,
    error: Option<ControlError>,
    /// Time of the tick that failed \[s\].
    error_t: Option<f64>,
    /// Actuator names (allocation order).
    actuator_names: Vec<String>,
    /// The disturbance input and its buffer.
    disturbance: Option<(Box<dyn TorqueInput + 'm>, DVector<f64>)>,
    /// `B⁺` (n_actuators × n_joints).
    split: DMatrix<f64>,
    scratch: DVector<f64>,
}

fn saturate(u: &mut DVector<f64>, limits: &[Option<f64>]) {
    for (j, e) in limits.iter().enumerate() {
        if let Some(e) = e {
            u[j] = u[j].clamp(-e, *e);
        }
    }
}

impl<'m> ControlLoop<'m> {
    /// What a failed tick holds: zero at a periodic tick (the advance stops there), NaN in
    /// continuous mode, so that the dynamics evaluation inside the step fails at once and the
    /// advance ends there too (reported as the controller failure).
    fn poison(&self) -> f64 {
        if self.continuous {
            f64::NAN
        } else {
            0.0
        }
    }

    /// Run the controller at (t, q, v) and set the held generalized forces.
    fn tick(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>, record: bool) {
        self.meas.update(&self.model, &self.map, t, q, v);
        self.reference.sample(t, &mut self.tick_ref);
        if let Err(e) = self.controller.compute(
            t,
            self.reference.as_ref(),
            &self.tick_ref,
            &self.meas,
            &mut self.desired,
        ) {
            if self.error.is_none() {
                self.error = Some(e);
            }
            self.desired.fill(self.poison());
        }
        if let Some(i) = self.desired.iter().position(|x| !x.is_finite()) {
            if self.error.is_none() {
                let joint = match self.controller.output() {
                    Output::ActuatorEfforts => self.actuator_names.get(i),
                    _ => self.map.names.get(i),
                };
                self.error = Some(ControlError::NonFiniteOutput {
                    controller: self.controller.name().to_string(),
                    joint: joint.cloned().unwrap_or_else(|| format!("#{i}")),
                    t,
                });
            }
            self.desired.fill(self.poison());
        }
        if self.error.is_some() && self.error_t.is_none() {
            self.error_t = Some(t);
        }
        let nj = self.desired_joints.len();
        self.desired_joints.copy_from(&self.desired.rows(0, nj));
        let output = self.controller.output();
        let allocate = output == Output::JointForces && !self.continuous;
        match self.allocator.as_mut() {
            Some(a) if allocate => {
                if self.first {
                    // The rate limit starts from the first desired efforts (the robot was holding).
                    self.scratch
                        .gemv(1.0, &self.split, &self.desired_joints, 0.0);
                    saturate(&mut self.scratch, &self.efforts_limits);
                    let _ = a.reset(&self.scratch);
                }
                let out = a.allocate(&self.desired_joints, self.period, &mut self.efforts);
                self.status = out.status;
                a.joint_forces(&self.efforts, &mut self.applied);
            }
            Some(a) => {
                // Efforts given directly, or continuous control (least-squares split): saturate only.
                if output == Output::ActuatorEfforts {
                    for j in 0..self.efforts.len() {
                        self.efforts[j] = self.desired.get(j).copied().unwrap_or(0.0);
                    }
                } else {
                    self.efforts
                        .gemv(1.0, &self.split, &self.desired_joints, 0.0);
                }
                saturate(&mut self.efforts, &self.efforts_limits);
                self.status = QpStatus::Skipped;
                a.joint_forces(&self.efforts, &mut self.applied);
            }
            None => {
                self.efforts.copy_from(&self.desired);
                self.applied.copy_from(&self.desired);
                self.status = QpStatus::Skipped;
            }
        }
        self.tau.fill(0.0);
        for i in 0..self.map.len() {
            self.tau[self.map.actuated[i]] += self.applied[i];
        }
        self.first = false;
        self.tick_time = t;
        if record {
            self.metrics.record_tick(
                self.period,
                self.status,
                &self.efforts,
                &self.efforts_limits,
            );
        }
    }
}

impl ControlLoop<'_> {
    /// The controller-failure status for `e`.
    fn failure(&self, e: &ControlError) -> StopReason {
        StopReason::controller_failure(self.controller.name(), e, self.error_t)
    }
}

/// The torque input of a controlled system: the held forces, or the controller itself in
/// continuous mode.
struct ControlInput<'m>(Arc<Mutex<ControlLoop<'m>>>);

impl TorqueInput for ControlInput<'_> {
    fn torques(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>, tau: &mut DVector<f64>) {
        let mut l = lock(&self.0);
        if l.continuous {
            l.tick(t, q, v, false);
        }
        match l.disturbance.as_mut() {
            Some((d, buf)) => {
                d.torques(t, q, v, buf);
                tau.copy_from(buf);
                *tau += &l.tau;
            }
            None => tau.copy_from(&l.tau),
        }
    }
}

/// A simulation: model, system, driver, state and optional control loop.
pub struct Simulator<'m> {
    model: ModelRef<'m>,
    system: RobotSystem<'m>,
    driver: Driver,
    t: f64,
    y: DVector<f64>,
    q: DVector<f64>,
    v: DVector<f64>,
    tau: DVector<f64>,
    control: Option<Arc<Mutex<ControlLoop<'m>>>>,
    t_origin: f64,
    sample_dt: Option<f64>,
    next_sample: u64,
    next_tick: u64,
    started: bool,
    stop: Option<&'m AtomicBool>,
    stats: Stats,
    output_times: Vec<f64>,
    /// Start the driver again at the next advance (after an interruption by the sink).
    restart: bool,
    /// The input was replaced ([`Simulator::set_input`]): tell the driver at the next advance.
    input_stepped: bool,
    /// The state of the sample at which the sink stopped the last advance.
    y_stop: DVector<f64>,
    /// Also deliver a sample at the end of every accepted step.
    every_step: bool,
    /// Also deliver a sample at the end time of every advance that is off the grid.
    end_samples: bool,
}

/// A simulator can move to another thread (with `'static` parts: a shared model, owned inputs
/// and controller), e.g. to integrate inside a Python object with the interpreter lock released.
const _: fn() = || {
    fn send<T: Send>() {}
    send::<Simulator<'static>>();
};

impl<'m> Simulator<'m> {
    /// A simulator without controller (the system's own input drives it), starting at t = 0
    /// from (q0, v0). Held coordinates are set to their prescribed positions and speeds.
    pub fn new(
        system: RobotSystem<'m>,
        config: &IntegratorConfig,
        q0: &DVector<f64>,
        v0: &DVector<f64>,
    ) -> Result<Self, SimulatorError> {
        config.validate()?;
        let driver = Driver::from_config(config)?;
        Self::with_driver(system, driver, q0, v0)
    }

    /// [`Simulator::new`] with a driver built by the caller, e.g. around a user-defined
    /// integrator (`Driver::new(Box::new(MyMethod), settings)`).
    pub fn with_driver(
        system: RobotSystem<'m>,
        mut driver: Driver,
        q0: &DVector<f64>,
        v0: &DVector<f64>,
    ) -> Result<Self, SimulatorError> {
        let model = system.model_ref();
        let n = model.dof();
        driver.set_state_scale(&model.state_scale());
        for (what, x) in [("q0", q0), ("v0", v0)] {
            if x.len() != n {
                return Err(SimulatorError::Dimension {
                    what,
                    got: x.len(),
                    expected: n,
                });
            }
        }
        let mut y = DVector::zeros(2 * n);
        y.rows_mut(0, n).copy_from(q0);
        y.rows_mut(n, n).copy_from(v0);
        for (c, held) in system.held_state(0.0) {
            match held {
                None => y[n + c] = 0.0,
                Some((p, s)) => {
                    y[c] = p;
                    y[n + c] = s;
                }
            }
        }
        Ok(Simulator {
            model,
            system,
            driver,
            t: 0.0,
            y,
            q: DVector::zeros(n),
            v: DVector::zeros(n),
            tau: DVector::zeros(n),
            control: None,
            t_origin: 0.0,
            sample_dt: None,
            next_sample: 0,
            next_tick: 0,
            started: false,
            stop: None,
            stats: Stats::default(),
            output_times: Vec::new(),
            restart: false,
            input_stepped: false,
            y_stop: DVector::zeros(2 * n),
            every_step: false,
            end_samples: false,
        })
    }

    /// A simulator with a control loop; the system's torque input is replaced by the loop's.
    pub fn with_control(
        system: RobotSystem<'m>,
        config: &IntegratorConfig,
        q0: &DVector<f64>,
        v0: &DVector<f64>,
        spec: ControlSpec<'m>,
    ) -> Result<Self, SimulatorError> {
        let shared = system.model_ref();
        let model: &Model = &shared;
        let map = JointMap::new(model);
        let nj = map.len();
        if spec.reference.dim() != nj {
            return Err(ControlError::Dimension {
                what: "reference".into(),
                got: spec.reference.dim(),
                expected: nj,
            }
            .into());
        }
        spec.controller.check_sensing(spec.sensing)?;
        let (continuous, period) = match spec.rate {
            ControlRate::Continuous => (true, 0.0),
            ControlRate::Period(p) => {
                if !(p > 0.0 && p.is_finite()) {
                    return Err(SimulatorError::Time {
                        what: "control period",
                        value: p,
                    });
                }
                (false, p)
            }
        };
        let allocator = match spec.allocation {
            Some(c) => {
                if c.n_joints != nj {
                    return Err(ControlError::Dimension {
                        what: "allocation joints".into(),
                        got: c.n_joints,
                        expected: nj,
                    }
                    .into());
                }
                Some(Allocator::new(c)?)
            }
            None => None,
        };
        let (names, limits): (Vec<String>, Vec<Option<f64>>) = match &allocator {
            Some(a) => a
                .config()
                .actuators
                .iter()
                .map(|x| (x.name.clone(), x.effort))
                .unzip(),
            None => (map.names.clone(), vec![None; nj]),
        };
        let n_act = names.len();
        let split = match &allocator {
            Some(a) => {
                let b = a.matrix();
                match (b * b.transpose()).try_inverse() {
                    Some(inv) => b.transpose() * inv,
                    None => b.transpose(),
                }
            }
            None => DMatrix::identity(nj, nj),
        };
        let motion_end = spec.reference.end_time();
        let lp = ControlLoop {
            meas: Measurement::new(model, spec.sensing),
            controller: spec.controller,
            reference: spec.reference,
            allocator,
            continuous,
            period,
            model: shared.clone(),
            tick_ref: RefSample::zeros(nj),
            sample_ref: RefSample::zeros(nj),
            desired: DVector::zeros(nj.max(n_act)),
            efforts: DVector::zeros(n_act),
            desired_joints: DVector::zeros(nj),
            applied: DVector::zeros(nj),
            tau: DVector::zeros(model.dof()),
            efforts_limits: limits,
            status: QpStatus::Skipped,
            tick_time: f64::NAN,
            first: true,
            metrics: MetricsRecorder::new(model, motion_end, names.clone()),
            error: None,
            error_t: None,
            actuator_names: names,
            disturbance: spec.disturbance.map(|d| (d, DVector::zeros(model.dof()))),
            split,
            scratch: DVector::zeros(n_act),
            map,
        };
        let rc = Arc::new(Mutex::new(lp));
        let system = system.with_input(Box::new(ControlInput(Arc::clone(&rc))));
        let mut sim = Simulator::new(system, config, q0, v0)?;
        sim.control = Some(rc);
        Ok(sim)
    }

    /// Deliver samples every `dt` \[s\] on the grid `k·dt` from the start (and none when not set).
    pub fn set_sample_interval(&mut self, dt: f64) -> Result<(), SimulatorError> {
        if !(dt > 0.0 && dt.is_finite()) {
            return Err(SimulatorError::Time {
                what: "sample interval",
                value: dt,
            });
        }
        self.sample_dt = Some(dt);
        self.next_sample = ((self.t - self.t_origin) / dt).ceil().max(0.0) as u64;
        Ok(())
    }

    /// Also deliver a sample (with `on_grid == false`) at the end of every accepted integrator
    /// step, after the grid samples inside that step: e.g. to check collisions at the
    /// integrator's own resolution.
    pub fn set_every_step(&mut self, every_step: bool) {
        self.every_step = every_step;
    }

    /// Also deliver a sample at the end time of every advance that is not on the sample grid
    /// (a run of 1.005 s sampled every 10 ms then ends with a sample at 1.005 s).
    pub fn set_end_samples(&mut self, end_samples: bool) {
        self.end_samples = end_samples;
    }

    /// Stop cleanly when `flag` is set (Ctrl-C).
    pub fn set_stop_flag(&mut self, flag: &'m AtomicBool) {
        self.stop = Some(flag);
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// Replace the torque input from the current time on (a held input that steps, e.g. the
    /// torques of a control loop run outside the simulator): the system's input, or with a
    /// control loop the disturbance added to the controller's forces. The integrator session goes
    /// on (step size, Jacobian, factorization kept); the next advance tells it that its
    /// right-hand side stepped ([`Driver::input_changed`]), as at a control tick.
    pub fn set_input(&mut self, input: Box<dyn TorqueInput + 'm>) {
        match &self.control {
            Some(c) => lock(c).disturbance = Some((input, DVector::zeros(self.model.dof()))),
            None => self.system.set_input(input),
        }
        self.input_stepped = true;
    }

    /// The system (e.g. to inspect the last evaluation).
    pub fn system(&self) -> &RobotSystem<'m> {
        &self.system
    }

    /// The driver (its method's [`Driver::info`], its settings).
    pub fn driver(&self) -> &Driver {
        &self.driver
    }

    /// Current time \[s\].
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Current state `[q; v]`.
    pub fn state(&self) -> &DVector<f64> {
        &self.y
    }

    /// Integrator counters accumulated over every advance.
    pub fn stats(&self) -> &Stats {
        &self.stats
    }

    /// Tracking metrics so far (with a control loop).
    pub fn metrics(&self) -> Option<TrackingMetrics> {
        self.control.as_ref().map(|c| lock(c).metrics.finish())
    }

    /// The first controller error, if any.
    pub fn controller_error(&self) -> Option<ControlError> {
        self.control.as_ref().and_then(|c| lock(c).error.clone())
    }

    /// Advance to `t_end` without a sample callback.
    pub fn advance_to(&mut self, t_end: f64) -> AdvanceResult {
        self.advance_to_with(t_end, &mut |_| Flow::Continue)
    }

    /// Advance to `t_end` \[s\], delivering samples to `sink` (which may stop the run).
    ///
    /// One integrator session runs across every call and every control tick: the step size,
    /// the error history, the Jacobian and the factorization carry over, and the method is only
    /// told, at each tick and after [`Simulator::set_input`], that its held input stepped
    /// ([`Driver::input_changed`]). Steps end exactly on the ticks and on `t_end` (the input may
    /// be discontinuous there). The driver starts again from the
    /// current state only at the first advance, after a failure, and after an interruption by the
    /// sink (the state is then the one of the sample that stopped it).
    pub fn advance_to_with(
        &mut self,
        t_end: f64,
        sink: &mut dyn FnMut(&SimSample<'_>) -> Flow,
    ) -> AdvanceResult {
        let n = self.model.dof();
        let mut ticks = 0usize;
        let mut samples = 0usize;
        let input = self.system.input();
        let control = self.control.clone();
        let names = &self.model.coordinates.names;
        let mut ctx = SampleContext {
            model: &self.model,
            input: &input,
            control: control.as_ref(),
            q: &mut self.q,
            v: &mut self.v,
            tau: &mut self.tau,
            sample_dt: self.sample_dt,
            t_origin: self.t_origin,
            next_sample: &mut self.next_sample,
            samples: &mut samples,
            stopped_at: None,
            y_stop: &mut self.y_stop,
        };
        let mut handle = SystemHandle::second_order(&mut self.system);
        let driver = &mut self.driver;
        let (t, y) = (&mut self.t, &mut self.y);
        let status = 'outer: loop {
            if !(t_end.is_finite()) {
                break StopReason::IntegratorFailure {
                    cause: super::status::FailureCause::Settings,
                    t: Some(*t),
                    message: format!("invalid end time {t_end}"),
                };
            }
            // Control tick at the current time.
            let mut seg_end = t_end;
            let mut ticked = false;
            if let Some(c) = control.as_ref() {
                let mut l = lock(c);
                if !l.continuous {
                    let p = l.period;
                    let tk = self.t_origin + self.next_tick as f64 * p;
                    if *t >= tk - 1e-9 * p {
                        ctx.q.copy_from(&y.rows(0, n));
                        ctx.v.copy_from(&y.rows(n, n));
                        l.tick(*t, ctx.q, ctx.v, true);
                        ticks += 1;
                        ticked = true;
                        self.next_tick += 1;
                        if let Some(e) = &l.error {
                            break 'outer l.failure(e);
                        }
                    }
                    seg_end = seg_end.min(self.t_origin + self.next_tick as f64 * p);
                } else if !self.started {
                    ctx.q.copy_from(&y.rows(0, n));
                    ctx.v.copy_from(&y.rows(n, n));
                    l.tick(*t, ctx.q, ctx.v, false);
                }
            }
            // The integrator session: started once, told of each input step.
            let restart = self.restart || !driver.is_started();
            let begun = if restart {
                driver.start(&mut handle, *t, y)
            } else if ticked || self.input_stepped {
                driver.input_changed(&mut handle)
            } else {
                Ok(())
            };
            self.input_stepped = false;
            if let Err(e) = begun {
                break fail_status(&e, control.as_ref(), names);
            }
            self.restart = false;
            if !self.started {
                self.started = true;
                if ctx.on_grid(*t) && ctx.deliver(*t, y, true, sink) == Flow::Stop {
                    break StopReason::Interrupted;
                }
            }
            if *t >= t_end {
                // A tick due exactly at t_end runs at the start of the next advance.
                break StopReason::Completed;
            }
            grid_times(
                &mut self.output_times,
                self.sample_dt,
                self.t_origin,
                *ctx.next_sample,
                (*t, seg_end),
                (self.end_samples && seg_end == t_end).then_some(t_end),
            );
            let result = driver.advance_to_sampled(
                &mut handle,
                seg_end,
                &self.output_times,
                self.every_step,
                self.stop,
                &mut |s| ctx.deliver(s.t, s.y, s.kind != SampleKind::Step, sink),
            );
            *t = driver.t();
            y.copy_from(driver.y());
            match result {
                Ok(Status::Completed) => {}
                Ok(_) => {
                    if let Some(ts) = ctx.stopped_at {
                        // Stopped by the sink: the state is the sample's, and the driver, which
                        // stepped beyond it, starts again from there.
                        *t = ts;
                        y.copy_from(ctx.y_stop);
                        self.restart = true;
                    }
                    break StopReason::Interrupted;
                }
                Err(e) => break fail_status(&e, control.as_ref(), names),
            }
            if let Some(c) = control.as_ref() {
                let l = lock(c);
                if let Some(e) = &l.error {
                    break l.failure(e);
                }
            }
            if *t >= t_end {
                break StopReason::Completed;
            }
        };
        let stats = handle.stats;
        drop(handle);
        self.stats += stats;
        AdvanceResult {
            status,
            t: self.t,
            q: self.y.rows(0, n).into_owned(),
            v: self.y.rows(n, n).into_owned(),
            stats,
            ticks,
            samples,
        }
    }
}

/// The sample times of a segment (t, seg_end] \[s\] into `out`: the grid `t_origin + k·dt` from
/// index `next` on (one within rounding of `seg_end` is taken at `seg_end`), then `end` when it
/// is given and not already the last.
fn grid_times(
    out: &mut Vec<f64>,
    sample_dt: Option<f64>,
    t_origin: f64,
    next: u64,
    (t, seg_end): (f64, f64),
    end: Option<f64>,
) {
    out.clear();
    if let Some(dt) = sample_dt {
        let mut k = next;
        loop {
            let tg = t_origin + k as f64 * dt;
            if tg >= seg_end - 1e-9 * dt {
                if (tg - seg_end).abs() <= 1e-9 * dt {
                    out.push(seg_end);
                }
                break;
            }
            if tg > t + 1e-9 * dt {
                out.push(tg);
            }
            k += 1;
        }
    }
    if let Some(te) = end {
        if out.last() != Some(&te) {
            out.push(te);
        }
    }
}

/// The status of an advance that ended on an integrator error: a controller failure when the
/// controller failed first (its NaN reached the dynamics in continuous mode), else the error's.
fn fail_status(
    e: &flexkane_integrators::IntegratorError,
    control: Option<&Arc<Mutex<ControlLoop<'_>>>>,
    names: &[String],
) -> StopReason {
    if let Some(c) = control {
        let l = lock(c);
        if let Some(ce) = &l.error {
            return l.failure(ce);
        }
    }
    StopReason::from_integrator_error(e, names)
}

/// What delivering a sample needs: the buffers and the sample grid of a [`Simulator`].
struct SampleContext<'a, 'm> {
    model: &'a Model,
    input: &'a SharedInput<'m>,
    control: Option<&'a Arc<Mutex<ControlLoop<'m>>>>,
    q: &'a mut DVector<f64>,
    v: &'a mut DVector<f64>,
    tau: &'a mut DVector<f64>,
    sample_dt: Option<f64>,
    t_origin: f64,
    next_sample: &'a mut u64,
    samples: &'a mut usize,
    /// Time and state of the sample at which the sink stopped the run.
    stopped_at: Option<f64>,
    y_stop: &'a mut DVector<f64>,
}

impl SampleContext<'_, '_> {
    /// Whether `t` is the next grid time (within rounding).
    fn on_grid(&self, t: f64) -> bool {
        self.sample_dt.is_some_and(|dt| {
            let tg = self.t_origin + *self.next_sample as f64 * dt;
            (t - tg).abs() <= 1e-9 * dt
        })
    }

    /// Hands the sample at (t, y = [q; v]) to the sink, with the applied forces and the
    /// control signals. `on_grid` is false for the samples at step ends.
    fn deliver(
        &mut self,
        t: f64,
        y: &DVector<f64>,
        on_grid: bool,
        sink: &mut dyn FnMut(&SimSample<'_>) -> Flow,
    ) -> Flow {
        let n = self.model.dof();
        if on_grid && self.on_grid(t) {
            *self.next_sample += 1;
        }
        *self.samples += 1;
        self.q.copy_from(&y.rows(0, n));
        self.v.copy_from(&y.rows(n, n));
        lock(self.input).torques(t, self.q, self.v, self.tau);
        let flow = match self.control {
            Some(c) => {
                let mut l = lock(c);
                let l = &mut *l;
                l.reference.sample(t, &mut l.sample_ref);
                l.metrics
                    .record_sample(self.model, t, self.q, &l.sample_ref);
                let view = ControlView {
                    tick_time: l.tick_time,
                    reference: &l.sample_ref,
                    desired: &l.desired,
                    efforts: &l.efforts,
                    applied: &l.applied,
                    status: l.status,
                };
                sink(&SimSample {
                    model: self.model,
                    t,
                    q: self.q,
                    v: self.v,
                    tau: self.tau,
                    control: Some(view),
                    on_grid,
                })
            }
            None => sink(&SimSample {
                model: self.model,
                t,
                q: self.q,
                v: self.v,
                tau: self.tau,
                control: None,
                on_grid,
            }),
        };
        if flow == Flow::Stop {
            self.stopped_at = Some(t);
            self.y_stop.copy_from(y);
        }
        flow
    }
}

#[cfg(test)]
mod tests {
    use std::path::Path;
    use std::sync::Arc;

    use flexkane_integrators::{IntegratorConfig, Method};
    use nalgebra::DVector;

    use super::*;
    use crate::control::Quintic;
    use crate::io::{load_robot, LoadOptions};
    use crate::sim::ConstantTorque;

    fn paper() -> Model {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/paper");
        let opts = LoadOptions {
            flexibility: Some(dir.join("paper_flex.yaml")),
            ..Default::default()
        };
        load_robot(&dir.join("paper.urdf"), &opts).unwrap().model
    }

    /// A PD law on the actuated coordinates, from the full state.
    struct Pd {
        actuated: Vec<usize>,
    }

    impl Pd {
        fn law(&self, q: &DVector<f64>, v: &DVector<f64>, out: &mut DVector<f64>) {
            let target = [0.3, -0.2, 0.1];
            for (j, &c) in self.actuated.iter().enumerate() {
                out[j] = 4e5 * (target[j] - q[c]) - 6e4 * v[c];
            }
        }
    }

    impl Controller for Pd {
        fn name(&self) -> &str {
            "pd"
        }
        fn compute(
            &mut self,
            _t: f64,
            _reference: &dyn Reference,
            _sample: &RefSample,
            m: &Measurement,
            out: &mut DVector<f64>,
        ) -> Result<(), ControlError> {
            self.law(&m.q, &m.v, out);
            Ok(())
        }
    }

    /// Replacing the input between advances is a control tick of the same session: a loop
    /// outside the simulator (`set_input`, then `advance_to` the next tick) takes the very steps
    /// of the simulator's own control loop at that rate, bit for bit, and keeps its Jacobian
    /// across the ticks.
    #[test]
    fn set_input_between_advances_is_a_control_tick_of_one_session() {
        let model = paper();
        let map = JointMap::new(&model);
        let (n, nj) = (model.dof(), map.len());
        let pd = Pd {
            actuated: map.actuated.clone(),
        };
        let config = IntegratorConfig::new(Method::Radau5);
        let zero = DVector::zeros(n);
        let reference = Quintic::new(DVector::zeros(nj), DVector::zeros(nj), 0.0, 1.0).unwrap();
        let spec = ControlSpec::new(
            Box::new(Pd {
                actuated: map.actuated.clone(),
            }),
            Box::new(reference),
            Sensing::Full,
            ControlRate::Period(1e-3),
        );
        let mut inside =
            Simulator::with_control(RobotSystem::new(&model), &config, &zero, &zero, spec).unwrap();
        let ticks = 200;
        let r_inside = inside.advance_to(ticks as f64 * 1e-3);
        assert_eq!(r_inside.status, StopReason::Completed);
        assert_eq!(r_inside.ticks, ticks);

        let mut outside = Simulator::new(RobotSystem::new(&model), &config, &zero, &zero).unwrap();
        let (mut per_joint, mut tau) = (DVector::zeros(nj), DVector::zeros(n));
        for k in 0..ticks {
            let y = outside.state().clone();
            pd.law(
                &y.rows(0, n).into_owned(),
                &y.rows(n, n).into_owned(),
                &mut per_joint,
            );
            tau.fill(0.0);
            for (j, &c) in map.actuated.iter().enumerate() {
                tau[c] += per_joint[j];
            }
            outside.set_input(Box::new(ConstantTorque(tau.clone())));
            let r = outside.advance_to((k + 1) as f64 * 1e-3);
            assert_eq!(r.status, StopReason::Completed);
        }
        assert_eq!(outside.state(), inside.state());
        let (a, b) = (outside.stats(), inside.stats());
        assert_eq!(
            (
                a.accepted_steps,
                a.rejected_steps,
                a.jacobian_evals,
                a.factorizations
            ),
            (
                b.accepted_steps,
                b.rejected_steps,
                b.jacobian_evals,
                b.factorizations
            )
        );
        // Renewed by radau5's contraction test, not by the input changes: 81 Jacobians (each with
        // its M) for the 200 ticks (40 when M was formed at every attempt, outside the Jacobian).
        assert!(a.jacobian_evals * 2 < ticks as u64, "{a:?}");
    }

    /// The by-name readers: a torque vector by joint (on the motor coordinate of a flexible
    /// joint), a per-joint vector, and a sample's coordinates and tip deflections by name, equal
    /// to the index-based values.
    #[test]
    fn by_name_helpers_equal_the_indexed_values() {
        let model = paper();
        let n = model.dof();
        let tau = model
            .torque_vector(&[("joint2", 50.0), ("joint3", -5.0)])
            .unwrap();
        let (m2, m3) = (
            model.coordinates.index("joint2.motor").unwrap(),
            model.coordinates.index("joint3.motor").unwrap(),
        );
        assert_eq!((tau[m2], tau[m3], tau.sum()), (50.0, -5.0, 45.0));
        assert!(model.torque_vector(&[("nope", 1.0)]).is_err());
        let map = JointMap::new(&model);
        let x = map.vector(&[("joint3", 0.25)]).unwrap();
        assert_eq!(x[map.index("joint3").unwrap()], 0.25);
        assert_eq!(x.sum(), 0.25);
        assert!(map.vector(&[("link2", 1.0)]).is_err());

        let mut q0 = DVector::zeros(n);
        q0[model.coordinates.index("joint2").unwrap()] = -0.3;
        let config = IntegratorConfig::new(Method::Radau5);
        let mut sim =
            Simulator::new(RobotSystem::new(&model), &config, &q0, &DVector::zeros(n)).unwrap();
        sim.set_sample_interval(0.01).unwrap();
        let mut checked = 0;
        let r = sim.advance_to_with(0.05, &mut |s| {
            let want = crate::kane::tip_deflection(&model, s.q, "link2")
                .unwrap()
                .unwrap();
            let got = s.tip_deflection("link2").unwrap();
            assert_eq!(got.displacement_beam, want.displacement_beam);
            assert_eq!(s.tip_deflections().count(), 2);
            assert!(s.tip_deflection("link3").is_none());
            let j2 = s.model.coordinates.index("joint2").unwrap();
            assert_eq!(s.coordinate("joint2"), Some(s.q[j2]));
            assert_eq!(s.coordinate("nope"), None);
            checked += 1;
            Flow::Continue
        });
        assert_eq!(r.status, StopReason::Completed);
        assert_eq!(checked, 6);
    }

    /// A simulator on a shared model is `'static` and `Send`: it runs on another thread. Advances
    /// under an unchanged input go on in one session: about the work of one advance, and its
    /// numbers to the integration tolerance (every advance ends a step on its end time).
    #[test]
    fn a_simulator_on_a_shared_model_runs_on_another_thread() {
        let model = Arc::new(paper());
        let n = model.dof();
        let mut q0 = DVector::zeros(n);
        q0[model.coordinates.index("joint2").unwrap()] = -0.3;
        let config = IntegratorConfig::new(Method::Radau5);
        let system = RobotSystem::new(Arc::clone(&model));
        let mut sim = Simulator::new(system, &config, &q0, &DVector::zeros(n)).unwrap();
        let whole = std::thread::spawn(move || {
            for k in 1..=100 {
                assert_eq!(
                    sim.advance_to(k as f64 * 1e-3).status,
                    StopReason::Completed
                );
            }
            (sim.state().clone(), sim.stats().jacobian_evals)
        });
        let (y, jacobians) = whole.join().unwrap();
        let mut once =
            Simulator::new(RobotSystem::new(&*model), &config, &q0, &DVector::zeros(n)).unwrap();
        once.advance_to(0.1);
        // The fall from rest refreshes the Jacobian at nearly every step (226 for 247 steps in
        // one advance); the 100 advances take about as many, not one more per call.
        assert!(
            jacobians <= once.stats().jacobian_evals * 6 / 5,
            "{jacobians}"
        );
        // Two step sequences (the advances end steps on every millisecond), one tolerance:
        // 4.6e-7 of the largest component.
        assert!((&y - once.state()).amax() < 1e-5 * once.state().amax());
    }
}
