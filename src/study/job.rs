//! A whole scenario run as the `simulate` command does it: load the robot, set the initial
//! state and the inputs, run, stream `states.csv`, write `summary.json` and the plots, and
//! optionally the rigid counterpart beside it (`rigid/states.csv`, overlaid on the plots). With a
//! `collision:` block, the robot is checked at every output sample (`collisions.csv`,
//! `extra.collisions` in the summary; see [`super::collisions`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use flexkane_integrators::Flow;
use nalgebra::{DVector, Vector3};

use super::collisions::CollisionMonitor;
use crate::io::{load_robot, LoadOptions};
use crate::kane::{self, Data};
use crate::model::{GeometryModel, Model};
use crate::output::create_dir;
use crate::output::csv::StatesWriter;
use crate::output::summary::{Inputs as SummaryInputs, IntegratorInfo, IntegratorStats, Summary};
use crate::sim::inputs::scenario_torques;
use crate::sim::scenario::{MotorMode, Scenario};
use crate::sim::{AdvanceResult, RobotSystem, Simulator};
use crate::state::NamedState;

/// Options of a job beyond the scenario.
#[derive(Default)]
pub struct JobOptions<'a> {
    /// The scenario file (recorded in the summary).
    pub scenario_path: Option<PathBuf>,
    /// Also run the rigid counterpart and overlay it.
    pub compare_rigid: bool,
    /// Set to stop cleanly (Ctrl-C).
    pub stop: Option<&'a AtomicBool>,
    /// Called at every sample with (t, t_end) \[s\] (progress display).
    pub progress: Option<&'a mut dyn FnMut(f64, f64)>,
    /// CLI overrides to record in the summary.
    pub overrides: serde_json::Map<String, serde_json::Value>,
}

/// Result of a job.
#[derive(Debug)]
pub struct JobResult {
    /// What was written to `summary.json`.
    pub summary: Summary,
    /// Output directory.
    pub dir: PathBuf,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Summary of the rigid counterpart's run, with `--compare-rigid`.
    pub rigid: Option<Summary>,
}

impl JobResult {
    /// True when the (flexible) run completed.
    pub fn completed(&self) -> bool {
        self.summary.stop.is_completed()
    }
}

pub use super::error::JobError;

/// What collision checking needs besides the model: the links' geometry and where its meshes
/// are.
struct RobotSource<'a> {
    geometry: &'a GeometryModel,
    urdf_dir: &'a Path,
    package_paths: &'a [PathBuf],
}

/// Run one model through a scenario into `dir`; returns the summary (also written).
#[allow(clippy::too_many_arguments)]
fn run_model(
    model: &Model,
    source: &RobotSource<'_>,
    s: &Scenario,
    q0: &DVector<f64>,
    v0: &DVector<f64>,
    dir: &Path,
    inputs: SummaryInputs,
    opts: &mut JobOptions<'_>,
) -> Result<(Summary, AdvanceResult), JobError> {
    create_dir(dir)?;
    let input = scenario_torques(s, model)?;
    let mut system = RobotSystem::new(model).with_input(input);
    if s.inputs.motors == MotorMode::Locked {
        // Held coordinates do not move (the simulator starts them at rest).
        system.lock_motors();
    }
    let mut writer = StatesWriter::create(model, dir.join(crate::output::STATES_CSV))?;
    let mut monitor = match &s.collision {
        Some(c) => Some(CollisionMonitor::new(
            model,
            source.geometry,
            source.urdf_dir,
            source.package_paths,
            c,
            &dir.join("collisions.csv"),
        )?),
        None => None,
    };
    let mut write_error = None;
    let mut collision_error = None;
    let t_end = s.duration;
    let every_step = s.collision.as_ref().is_some_and(|c| c.every_step);
    let start = Instant::now();
    let mut sim = Simulator::new(system, &s.integrator, q0, v0)?;
    sim.set_sample_interval(s.output.dt)?;
    sim.set_end_samples(true);
    sim.set_every_step(every_step);
    if let Some(flag) = opts.stop {
        sim.set_stop_flag(flag);
    }
    let mut energy_data = Data::new(model);
    let mut energy_error = None;
    let mut output_time = 0.0;
    let result = sim.advance_to_with(t_end, &mut |sample| {
        if sample.on_grid {
            let written = Instant::now();
            let energy = match kane::energy(model, &mut energy_data, sample.q, sample.v) {
                Ok(e) => e.total,
                Err(e) => {
                    energy_error = Some(e);
                    return Flow::Stop;
                }
            };
            if let Err(e) = writer.write_row(
                sample.t,
                sample.q.as_slice(),
                sample.v.as_slice(),
                sample.tau.as_slice(),
                energy,
            ) {
                write_error = Some(e);
                return Flow::Stop;
            }
            output_time += written.elapsed().as_secs_f64();
            if let Some(p) = opts.progress.as_mut() {
                p(sample.t, t_end);
            }
        }
        match monitor.as_mut().map(|m| m.sample(sample.t, sample.q)) {
            Some(Err(e)) => {
                collision_error = Some(e);
                Flow::Stop
            }
            Some(Ok(flow)) => flow,
            None => Flow::Continue,
        }
    });
    let wall_time = start.elapsed().as_secs_f64();
    if let Some(e) = energy_error {
        return Err(e.into());
    }
    if let Some(e) = write_error {
        return Err(JobError::Output(e));
    }
    if let Some(e) = collision_error {
        return Err(e);
    }
    let max_tip = writer.max_tip().to_vec();
    let drift = writer.energy_drift();
    writer.finish()?;
    let mut summary = Summary::new(inputs, model);
    summary.integrator = IntegratorStats::from(&result.stats);
    summary.wall_time = wall_time;
    summary.output_time = output_time;
    summary.final_time = result.t;
    summary.stop = result.status.clone();
    if let Some(m) = monitor {
        if let Some(reason) = m.stop_reason() {
            summary.stop = reason.clone();
        }
        summary.extra.collisions = Some(m.finish()?);
    }
    summary.max_tip = max_tip;
    // Energy drift is meaningful only when energy is an invariant.
    summary.energy_drift = if is_undamped(model, s) { drift } else { None };
    summary.write(dir.join(crate::output::SUMMARY_JSON))?;
    Ok((summary, result))
}

/// No damping anywhere and no applied torque: total energy is an invariant.
fn is_undamped(model: &Model, s: &Scenario) -> bool {
    let damped = model.bodies.iter().any(|b| {
        b.joint
            .as_ref()
            .is_some_and(|j| j.damping > 0.0 || j.drive.spring_damping > 0.0)
            || b.beam.as_ref().is_some_and(|x| {
                x.damping_ratio > 0.0
                    || (x.geometric_stiffening
                        && x.kinematics == crate::model::BeamKinematics::Linear)
            })
    });
    !damped && s.inputs.torques.values().all(|t| *t == 0.0) && s.inputs.series.is_none()
}

/// Run a scenario: outputs go to `scenario.output.dir`.
pub fn run_scenario(s: &Scenario, mut opts: JobOptions<'_>) -> Result<JobResult, JobError> {
    let blocks_path = opts
        .scenario_path
        .clone()
        .unwrap_or_else(|| PathBuf::from("scenario"));
    s.check_blocks(&blocks_path, crate::sim::scenario::Runner::Simulate)?;
    super::plots::check(s)?;
    let load = LoadOptions {
        flexibility: s.flexibility.clone(),
        package_paths: s.package_paths.clone(),
        require_meshes: false,
    };
    let robot = load_robot(&s.robot, &load)?;
    let urdf_dir = s.robot.parent().unwrap_or(Path::new(".")).to_path_buf();
    let crate::io::LoadedRobot {
        mut model,
        geometry,
        ..
    } = robot;
    let source = RobotSource {
        geometry: &geometry,
        urdf_dir: &urdf_dir,
        package_paths: &s.package_paths,
    };
    if let Some(g) = s.gravity {
        model.gravity = Vector3::from(g);
    }
    let named = NamedState {
        q: s.initial.q.clone(),
        v: s.initial.v.clone(),
    };
    let origin = opts
        .scenario_path
        .as_ref()
        .map(|p| p.display().to_string())
        .unwrap_or_else(|| "scenario".into());
    let (q0, v0) = named.to_vectors(&model, &format!("{origin}: initial"))?;
    let settings = serde_json::to_value(&s.integrator).unwrap_or_default();
    let inputs = SummaryInputs {
        robot: s.robot.clone(),
        flexibility: s.flexibility.clone(),
        scenario: opts.scenario_path.clone(),
        integrator: IntegratorInfo {
            name: s.integrator.method.name().to_string(),
            settings,
        },
        overrides: opts.overrides.clone(),
        working_dir: std::env::current_dir().ok(),
    };
    let dir = s.output.dir.clone();
    let (summary, _) = run_model(
        &model,
        &source,
        s,
        &q0,
        &v0,
        &dir,
        inputs.clone(),
        &mut opts,
    )?;
    let mut files = vec![
        dir.join(crate::output::STATES_CSV),
        dir.join(crate::output::SUMMARY_JSON),
    ];
    if s.collision.is_some() {
        files.push(dir.join("collisions.csv"));
    }
    let mut rigid_summary = None;
    let mut rigid_states = None;
    if opts.compare_rigid {
        let rigid = model.rigid_counterpart();
        // Same joint coordinates; motors and modes dropped.
        let (mut rq, mut rv) = (DVector::zeros(rigid.dof()), DVector::zeros(rigid.dof()));
        for (i, name) in rigid.coordinates.names.iter().enumerate() {
            if let Some(j) = model.coordinates.index(name) {
                rq[i] = q0[j];
                rv[i] = v0[j];
            }
        }
        let rdir = dir.join(crate::output::RIGID_DIR);
        let mut ropts = JobOptions {
            stop: opts.stop,
            ..Default::default()
        };
        let (summary, _) = run_model(&rigid, &source, s, &rq, &rv, &rdir, inputs, &mut ropts)?;
        files.push(rdir.join(crate::output::STATES_CSV));
        files.push(rdir.join(crate::output::SUMMARY_JSON));
        if s.collision.is_some() {
            files.push(rdir.join("collisions.csv"));
        }
        rigid_states = Some(rdir.join(crate::output::STATES_CSV));
        rigid_summary = Some(summary);
    }
    if s.output.plots {
        let states = dir.join(crate::output::STATES_CSV);
        files.extend(super::plots::write(
            &model,
            &states,
            rigid_states.as_deref(),
            &dir,
        )?);
    }
    Ok(JobResult {
        summary,
        dir,
        files,
        rigid: rigid_summary,
    })
}
