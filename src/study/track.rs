//! A tracking study as `flexkane track` runs it: the simulate scenario plus `reference`,
//! `controller`, `allocation` and `thresholds`; writes `states.csv`, `tracking.csv` and
//! `summary.json` (with the tracking metrics under `extra.tracking`). The robot starts at rest in
//! static equilibrium under gravity at the `initial` link angles; PD gains are set from the
//! link-side inertia there for the requested bandwidth.
//!
//! ```yaml
//! reference:                      # link-side joint angles; joints left out stay at their start
//!   kind: quintic                 # quintic | trapezoidal | csv
//!   start: 0.5                    # \[s\]
//!   duration: 2.0                 # \[s\] (quintic)
//!   to: { joint2: 0.6, joint3: -0.4 }   # \[rad\]; `from` defaults to the initial state
//!   max_velocity: 0.5             # [rad/s] (trapezoidal), one value for every joint
//!   max_acceleration: 1.0         # [rad/s²] (trapezoidal)
//!   file: ref.csv                 # (csv) column t, then joint names; natural cubic spline
//!   shaping: zvd                  # optional none | zv | zvd: input shaping from the lowest linearized modes
//!   shaping_modes: 2              # how many modes (default 1)
//! controller:
//!   kind: flexible-feedforward    # motor-pd | computed-torque | flexible-feedforward
//!   rate: 1000.0                  # \[Hz\]; omit for continuous (idealized) control
//!   bandwidth: 10.0               # [rad/s] closed-loop bandwidth of the PD part
//!   damping: 1.0                  # [-]
//!   sensing: motor                # motor | link | motor-and-tip | full
//! allocation:                     # optional: the QP (clarabel); without it, desired forces are applied as they are
//!   effort: { joint2: 2.0e5 }     # [N·m] overrides of URDF <limit effort>
//!   rate: { joint2: 1.0e6 }       # [N·m/s] torque-rate limits
//!   weights: { joint2: 1.0 }
//!   regularization: 1.0e-6
//!   actuators:                    # optional explicit allocation matrix (more actuators than joints)
//!     - { name: shoulder_a, joints: { joint2: 1.0 }, effort: 1.0e5 }
//!     - { name: shoulder_b, joints: { joint2: 1.0 }, effort: 1.0e5 }
//! thresholds:                     # optional: exit code 5 when exceeded
//!   rms_error: 0.01               # \[rad\], any joint
//!   max_error: 0.05               # \[rad\]
//!   residual_vibration: 0.001     # \[m\], RMS tip deflection after the motion ends
//!   qp_failures: 0
//! ```

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use flexkane_integrators::Flow;
use nalgebra::{DVector, Vector3};

use super::error::{JobError, SpecError};
use crate::control::{
    pd_gains, static_equilibrium, AllocationConfig, ComputedTorque, CubicSpline,
    FlexibleFeedforward, Gains, JointMap, MotorPd, Quintic, Reference, Sensing, Shaped, Shaper,
    ShaperKind, TrackingMetrics, Trapezoidal,
};
use crate::io::{load_robot, LoadOptions};
use crate::model::Model;
use crate::output::csv::{Field, StatesWriter, TableWriter};
use crate::output::summary::{Inputs as SummaryInputs, IntegratorInfo, IntegratorStats, Summary};
use crate::sim::inputs::{scenario_torques, TorqueInput};
use crate::sim::scenario::Scenario;
use crate::sim::simulator::{ControlRate, ControlSpec, Simulator};
pub use crate::sim::spec::{
    ActuatorSpec, AllocationSpec, ControllerKind, ControllerSpec, ReferenceKind, ReferenceSpec,
    SensingSpec, ShapingSpec, Thresholds,
};
use crate::sim::system::RobotSystem;
use crate::state::NamedState;

/// How a tracking run is watched from outside: a stop flag and a progress callback (the CLI's
/// Ctrl-C handler and progress bar).
#[derive(Default)]
pub struct TrackOptions<'a> {
    /// Set to stop cleanly at the next output sample (rows and summary kept, stop reason
    /// `interrupted`).
    pub stop: Option<&'a AtomicBool>,
    /// Called at every output sample with (t, t_end) \[s\].
    pub progress: Option<&'a mut dyn FnMut(f64, f64)>,
    /// Command-line overrides, recorded in the summary (`inputs.overrides`).
    pub overrides: serde_json::Map<String, serde_json::Value>,
}

/// What a tracking run produced.
#[derive(Debug)]
pub struct TrackResult {
    /// The summary written.
    pub summary: Summary,
    /// Tracking metrics.
    pub metrics: Option<TrackingMetrics>,
    /// Thresholds exceeded (messages).
    pub exceeded: Vec<String>,
    /// Output directory.
    pub dir: PathBuf,
}

fn joint_vector(
    map: &JointMap,
    values: &BTreeMap<String, f64>,
    base: &DVector<f64>,
    what: &str,
) -> Result<DVector<f64>, JobError> {
    let mut x = base.clone();
    for (name, v) in values {
        let i = map.index(name).ok_or_else(|| SpecError::UnknownJoint {
            key: format!("{what}.{name}"),
            joints: map.names.clone(),
        })?;
        x[i] = *v;
    }
    Ok(x)
}

fn build_reference(
    model: &Model,
    map: &JointMap,
    r: &ReferenceSpec,
    q0: &DVector<f64>,
) -> Result<Box<dyn Reference>, JobError> {
    let start = DVector::from_iterator(map.len(), map.joint.iter().map(|&c| q0[c]));
    let from = joint_vector(map, &r.from, &start, "reference.from")?;
    let to = joint_vector(map, &r.to, &from, "reference.to")?;
    let base: Box<dyn Reference> = match r.kind {
        ReferenceKind::Quintic => {
            let d = r.duration.ok_or(SpecError::Missing {
                key: "reference.duration",
                what: "for a quintic reference [s]",
            })?;
            Box::new(Quintic::new(from, to, r.start, d)?)
        }
        ReferenceKind::Trapezoidal => {
            let vm = r.max_velocity.ok_or(SpecError::Missing {
                key: "reference.max_velocity",
                what: "for a trapezoidal reference [rad/s]",
            })?;
            let am = r.max_acceleration.ok_or(SpecError::Missing {
                key: "reference.max_acceleration",
                what: "[rad/s²]",
            })?;
            let n = map.len();
            Box::new(Trapezoidal::new(
                from,
                to,
                r.start,
                &DVector::from_element(n, vm),
                &DVector::from_element(n, am),
            )?)
        }
        ReferenceKind::Csv => {
            let f = r.file.as_ref().ok_or(SpecError::Missing {
                key: "reference.file",
                what: "for a csv reference",
            })?;
            let cols: Vec<&str> = map.names.iter().map(String::as_str).collect();
            Box::new(CubicSpline::from_csv(f, &cols)?)
        }
    };
    let kind = match r.shaping {
        None | Some(ShapingSpec::None) => return Ok(base),
        Some(ShapingSpec::Zv) => ShaperKind::Zv,
        Some(ShapingSpec::Zvd) => ShaperKind::Zvd,
    };
    let (shaper, _freqs): (Shaper, Vec<f64>) =
        Shaper::from_modes(model, q0, kind, r.shaping_modes.unwrap_or(1), 0.0, 0.05)?;
    Ok(Box::new(Shaped::new(base, shaper)))
}

fn allocation(
    model: &Model,
    map: &JointMap,
    a: &AllocationSpec,
) -> Result<AllocationConfig, JobError> {
    let mut cfg = AllocationConfig::one_per_joint(model);
    if !a.actuators.is_empty() {
        let mut actuators = Vec::with_capacity(a.actuators.len());
        for act in &a.actuators {
            let mut joints = Vec::with_capacity(act.joints.len());
            for (j, g) in &act.joints {
                let i = map.index(j).ok_or_else(|| SpecError::UnknownJoint {
                    key: format!("allocation.actuators.{}.joints.{j}", act.name),
                    joints: Vec::new(),
                })?;
                joints.push((i, *g));
            }
            actuators.push(crate::control::Actuator {
                name: act.name.clone(),
                joints,
                effort: act.effort,
                rate: act.rate,
            });
        }
        cfg.actuators = actuators;
        if !a.effort.is_empty() || !a.rate.is_empty() {
            return Err(SpecError::Invalid {
                key: "allocation",
                message:
                    "with `actuators`, give effort and rate limits on each actuator, not per joint"
                        .into(),
            }
            .into());
        }
    }
    for (what, values) in [
        ("effort", &a.effort),
        ("rate", &a.rate),
        ("weights", &a.weights),
    ] {
        for (name, v) in values {
            let i = map.index(name).ok_or_else(|| SpecError::UnknownJoint {
                key: format!("allocation.{what}.{name}"),
                joints: Vec::new(),
            })?;
            match what {
                "effort" => cfg.actuators[i].effort = Some(*v),
                "rate" => cfg.actuators[i].rate = Some(*v),
                _ => cfg.weights[i] = *v,
            }
        }
    }
    if let Some(r) = a.regularization {
        cfg.regularization = r;
    }
    Ok(cfg)
}

/// A tracking scenario made ready to run on a model, everything but its controller: the start,
/// the reference, the control rate, the allocation QP and the disturbance. [`run_tracking`] adds
/// the controller of the `controller` block; another runner (the Python package's
/// `Simulator.track`) adds its own.
pub struct TrackPlan {
    /// Start coordinates: at rest in static equilibrium under the model's gravity at the
    /// `initial` link angles (springs and beams deflected as gravity compensation holds them).
    pub q0: DVector<f64>,
    /// Start rates: the `initial` speeds.
    pub v0: DVector<f64>,
    /// The start's link angles, one per moving joint ([`JointMap`] order) \[rad\].
    pub theta0: DVector<f64>,
    /// The `reference` block (link-side joint angles), if there is one.
    pub reference: Option<Box<dyn Reference>>,
    /// The `controller` block's rate: `None` without the block, [`ControlRate::Continuous`]
    /// when the block gives no rate.
    pub rate: Option<ControlRate>,
    /// The `allocation` QP, if there is one.
    pub allocation: Option<AllocationConfig>,
    /// The `inputs` torques and series, added to the controller's forces (none when absent).
    pub disturbance: Option<Box<dyn TorqueInput>>,
}

impl TrackPlan {
    /// Prepare `s` on `model` (the scenario's robot, its `gravity` already applied).
    pub fn new(s: &Scenario, model: &Model) -> Result<Self, JobError> {
        let named = NamedState {
            q: s.initial.q.clone(),
            v: s.initial.v.clone(),
        };
        let (q_given, v0) = named.to_vectors(model, "initial")?;
        let map = JointMap::new(model);
        let theta0 = DVector::from_iterator(map.len(), map.joint.iter().map(|&c| q_given[c]));
        let (q0, _) = static_equilibrium(model, &theta0)?;
        let reference = match &s.reference {
            Some(r) => Some(build_reference(model, &map, r, &q0)?),
            None => None,
        };
        let rate = match s.controller.as_ref().map(|c| c.rate) {
            None => None,
            Some(Some(hz)) if hz > 0.0 && hz.is_finite() => Some(ControlRate::Period(1.0 / hz)),
            Some(Some(hz)) => {
                return Err(SpecError::Invalid {
                    key: "controller.rate",
                    message: format!("must be positive [Hz], got {hz}"),
                }
                .into())
            }
            Some(None) => Some(ControlRate::Continuous),
        };
        let allocation = match &s.allocation {
            Some(a) => Some(allocation(model, &map, a)?),
            None => None,
        };
        // Torques and series act as a disturbance on top of the controller's.
        let disturbance = if s.inputs.is_given() {
            Some(scenario_torques(s, model)?)
        } else {
            None
        };
        Ok(TrackPlan {
            q0,
            v0,
            theta0,
            reference,
            rate,
            allocation,
            disturbance,
        })
    }
}

/// The thresholds of `th` that `m` exceeds, one message each (`flexkane track` exits with code 5
/// when there are any).
pub fn thresholds_exceeded(m: &TrackingMetrics, th: &Thresholds) -> Vec<String> {
    let mut exceeded = Vec::new();
    let check =
        |name: &str, vals: &[f64], labels: &[String], lim: Option<f64>, out: &mut Vec<String>| {
            if let Some(l) = lim {
                for (v, j) in vals.iter().zip(labels) {
                    if *v > l {
                        out.push(format!("{name} of {j}: {v:.6e} > threshold {l:.6e}"));
                    }
                }
            }
        };
    check(
        "rms_error",
        &m.rms_error,
        &m.joints,
        th.rms_error,
        &mut exceeded,
    );
    check(
        "max_error",
        &m.max_error,
        &m.joints,
        th.max_error,
        &mut exceeded,
    );
    check(
        "residual_vibration",
        &m.residual_tip_rms,
        &m.links,
        th.residual_vibration,
        &mut exceeded,
    );
    if let Some(l) = th.qp_failures {
        if m.qp_failures > l {
            exceeded.push(format!("qp_failures: {} > threshold {l}", m.qp_failures));
        }
    }
    exceeded
}

const NO_REFERENCE: SpecError = SpecError::MissingBlock { block: "reference" };
const NO_CONTROLLER: SpecError = SpecError::MissingBlock {
    block: "controller",
};

/// The control loop of a `controller` block over `plan`: PD gains from the link-side inertia at
/// the start pose for the requested bandwidth, the controller, its sensing, the plan's reference,
/// rate, allocation and disturbance.
fn control_spec(
    model: &Model,
    c: &ControllerSpec,
    plan: TrackPlan,
) -> Result<ControlSpec<'static>, JobError> {
    let gains: Gains = pd_gains(model, &plan.theta0, c.bandwidth, c.damping)?;
    let controller: Box<dyn crate::control::Controller> = match c.kind {
        ControllerKind::MotorPd => Box::new(MotorPd::new(model, gains)?),
        ControllerKind::ComputedTorque => Box::new(ComputedTorque::new(model, gains)?),
        ControllerKind::FlexibleFeedforward => Box::new(FlexibleFeedforward::new(model, gains)?),
    };
    let sensing = match c.sensing {
        SensingSpec::Motor => Sensing::Motor,
        SensingSpec::Link => Sensing::Link,
        SensingSpec::MotorAndTip => Sensing::MotorAndTip,
        SensingSpec::Full => Sensing::Full,
    };
    let reference = plan.reference.ok_or(NO_REFERENCE)?;
    let rate = plan.rate.ok_or(NO_CONTROLLER)?;
    let mut spec = ControlSpec::new(controller, reference, sensing, rate);
    if let Some(a) = plan.allocation {
        spec = spec.with_allocation(a);
    }
    if let Some(d) = plan.disturbance {
        spec = spec.with_disturbance(d);
    }
    Ok(spec)
}

/// The columns of `tracking.csv`: `t`, then per joint the reference, the error, the desired and
/// the allocated generalized force, then the QP status.
fn tracking_header(map: &JointMap) -> Vec<String> {
    let mut header = vec!["t".to_string()];
    for j in &map.names {
        header.extend([
            format!("ref.{j}"),
            format!("err.{j}"),
            format!("desired.{j}"),
            format!("allocated.{j}"),
        ]);
    }
    header.push("qp_status".into());
    header
}

/// Run a tracking scenario (its `reference` and `controller` blocks are required), watched by
/// `opts` (stop flag, progress).
pub fn run_tracking(
    s: &Scenario,
    scenario_path: Option<PathBuf>,
    mut opts: TrackOptions<'_>,
) -> Result<TrackResult, JobError> {
    let blocks_path = scenario_path
        .clone()
        .unwrap_or_else(|| PathBuf::from("scenario"));
    s.check_blocks(&blocks_path, crate::sim::scenario::Runner::Track)?;
    super::plots::check(s)?;
    if s.reference.is_none() {
        return Err(NO_REFERENCE.into());
    }
    let c = s.controller.as_ref().ok_or(NO_CONTROLLER)?;
    let load = LoadOptions {
        flexibility: s.flexibility.clone(),
        package_paths: s.package_paths.clone(),
        require_meshes: false,
    };
    let robot = load_robot(&s.robot, &load)?;
    let mut model = robot.model;
    if let Some(g) = s.gravity {
        model.gravity = Vector3::from(g);
    }
    let model = model;
    let map = JointMap::new(&model);
    let n = map.len();
    let plan = TrackPlan::new(s, &model)?;
    let (q0, v0) = (plan.q0.clone(), plan.v0.clone());
    let spec = control_spec(&model, c, plan)?;
    let dir = s.output.dir.clone();
    crate::output::create_dir(&dir)?;
    let mut sim = Simulator::with_control(RobotSystem::new(&model), &s.integrator, &q0, &v0, spec)?;
    sim.set_sample_interval(s.output.dt)?;
    let mut states = StatesWriter::create(&model, dir.join(crate::output::STATES_CSV))?;
    let mut tracking = TableWriter::create(dir.join("tracking.csv"), &tracking_header(&map))?;
    let mut energy_data = crate::kane::Data::new(&model);
    let mut out_err: Option<JobError> = None;
    let mut row: Vec<f64> = Vec::with_capacity(4 * n);
    let mut output_time = 0.0;
    let started = Instant::now();
    let result = sim.advance_to_with(s.duration, &mut |smp| {
        if let Some(p) = opts.progress.as_mut() {
            p(smp.t, s.duration);
        }
        let written = Instant::now();
        let e = match crate::kane::energy(&model, &mut energy_data, smp.q, smp.v) {
            Ok(e) => e.total,
            Err(err) => {
                out_err = Some(err.into());
                return Flow::Stop;
            }
        };
        if let Err(err) = states.write_row(
            smp.t,
            smp.q.as_slice(),
            smp.v.as_slice(),
            smp.tau.as_slice(),
            e,
        ) {
            out_err = Some(err.into());
            return Flow::Stop;
        }
        if let Some(cv) = smp.control {
            row.clear();
            for (k, &jc) in map.joint.iter().enumerate() {
                let rf = cv.reference.q[k];
                row.extend([rf, smp.q[jc] - rf, cv.desired[k], cv.applied[k]]);
            }
            let mut fields: Vec<Field<'_>> = vec![Field::F64(smp.t)];
            fields.extend(row.iter().map(|x| Field::F64(*x)));
            fields.push(Field::Str(cv.status.name()));
            if let Err(err) = tracking.write_row(&fields) {
                out_err = Some(err.into());
                return Flow::Stop;
            }
        }
        output_time += written.elapsed().as_secs_f64();
        if opts.stop.is_some_and(|f| f.load(Ordering::Relaxed)) {
            return Flow::Stop;
        }
        Flow::Continue
    });
    let wall_time = started.elapsed().as_secs_f64();
    if let Some(e) = out_err {
        return Err(e);
    }
    let max_tip = states.max_tip().to_vec();
    states.finish()?;
    tracking.finish()?;
    let metrics = sim.metrics();
    let inputs = SummaryInputs {
        robot: s.robot.clone(),
        flexibility: s.flexibility.clone(),
        scenario: scenario_path,
        integrator: IntegratorInfo {
            name: s.integrator.method.name().into(),
            settings: serde_json::to_value(&s.integrator).unwrap_or_default(),
        },
        overrides: std::mem::take(&mut opts.overrides),
        working_dir: std::env::current_dir().ok(),
    };
    let mut summary = Summary::new(inputs, &model);
    summary.integrator = IntegratorStats::from(sim.stats());
    summary.final_time = result.t;
    summary.wall_time = wall_time;
    summary.output_time = output_time;
    summary.max_tip = max_tip;
    summary.stop = result.status.clone();
    let exceeded = match (&metrics, &s.thresholds) {
        (Some(m), Some(th)) => thresholds_exceeded(m, th),
        _ => Vec::new(),
    };
    summary.extra.tracking = metrics.clone();
    summary.extra.thresholds_exceeded = Some(exceeded.clone());
    summary.write(dir.join(crate::output::SUMMARY_JSON))?;
    if s.output.plots && result.samples > 1 {
        super::plots::write(&model, &dir.join(crate::output::STATES_CSV), None, &dir)?;
    }
    Ok(TrackResult {
        summary,
        metrics,
        exceeded,
        dir,
    })
}
