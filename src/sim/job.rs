//! A whole scenario run as the `simulate` command does it: load the robot, set the initial
//! state and the inputs, run, stream `states.csv`, write `summary.json` and the plots, and
//! optionally the rigid counterpart beside it (`rigid/states.csv`, overlaid on the plots). With a
//! `collision:` block, the robot is checked at every output sample (`collisions.csv`,
//! `extra.collisions` in the summary; see [`super::collisions`]).

use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;

use flexkane_integrators::Flow;
use nalgebra::{DVector, Vector3};

use super::collisions::CollisionMonitor;
use super::inputs::{actuated_coordinate, ConstantTorque, TorqueInput, TorqueSeries};
use super::run::{run_sampled, RunReport};
use super::scenario::{MotorMode, Scenario};
use super::system::RobotSystem;
use crate::io::{load_robot, LoadOptions};
use crate::model::Model;
use crate::output::csv::StatesWriter;
use crate::output::plot::{plot_states, PlotOptions};
use crate::output::summary::{Inputs as SummaryInputs, IntegratorInfo, IntegratorStats, Summary};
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

/// Read a torque CSV: a `t` column \[s\], then one column per joint name.
pub fn read_torque_series(path: &Path, model: &Model) -> Result<TorqueSeries, String> {
    let mut rdr = csv::Reader::from_path(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    let header: Vec<String> = rdr
        .headers()
        .map_err(|e| format!("{}:1: {e}", path.display()))?
        .iter()
        .map(str::to_string)
        .collect();
    if header.first().map(String::as_str) != Some("t") {
        return Err(format!(
            "{}:1: error: first column must be `t` [s], got {:?}",
            path.display(),
            header.first()
        ));
    }
    let mut coords = Vec::new();
    for name in &header[1..] {
        let c = actuated_coordinate(model, name).ok_or_else(|| {
            let joints: Vec<&str> = model.joints().map(|(_, j)| j.name.as_str()).collect();
            format!(
                "{}:1: error: column \"{name}\": no moving joint of that name; joints are: {}",
                path.display(),
                joints.join(", ")
            )
        })?;
        coords.push(c);
    }
    let mut times = Vec::new();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); coords.len()];
    for (row, rec) in rdr.records().enumerate() {
        let rec = rec.map_err(|e| format!("{}:{}: {e}", path.display(), row + 2))?;
        let mut vals = rec.iter().map(|s| s.trim().parse::<f64>());
        let parse_err = |col: usize| {
            format!(
                "{}:{}: error: column {} is not a number",
                path.display(),
                row + 2,
                col + 1
            )
        };
        times.push(
            vals.next()
                .ok_or_else(|| parse_err(0))?
                .map_err(|_| parse_err(0))?,
        );
        for (k, col) in cols.iter_mut().enumerate() {
            col.push(
                vals.next()
                    .ok_or_else(|| parse_err(k + 1))?
                    .map_err(|_| parse_err(k + 1))?,
            );
        }
    }
    TorqueSeries::new(times, coords.into_iter().zip(cols).collect())
        .map_err(|e| format!("{}: error: {e}", path.display()))
}

/// The constant torque vector of a scenario.
fn constant_torques(s: &Scenario, model: &Model) -> Result<DVector<f64>, String> {
    let mut tau = DVector::zeros(model.dof());
    for (joint, value) in &s.inputs.torques {
        let c = actuated_coordinate(model, joint).ok_or_else(|| {
            let joints: Vec<&str> = model.joints().map(|(_, j)| j.name.as_str()).collect();
            format!(
                "error: inputs.torques.{joint}: no moving joint of that name; joints are: {}",
                joints.join(", ")
            )
        })?;
        tau[c] += value;
    }
    Ok(tau)
}

/// Constant torques plus an optional series.
struct Combined {
    constant: DVector<f64>,
    series: Option<TorqueSeries>,
}

impl TorqueInput for Combined {
    fn torques(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>, tau: &mut DVector<f64>) {
        match &mut self.series {
            Some(s) => {
                s.torques(t, q, v, tau);
                *tau += &self.constant;
            }
            None => tau.copy_from(&self.constant),
        }
    }
}

/// The torque input of a scenario's `inputs:` block: constant torques plus an optional series.
pub fn scenario_torques<'m>(
    s: &Scenario,
    model: &Model,
) -> Result<Box<dyn TorqueInput + 'm>, JobError> {
    let series = match &s.inputs.series {
        Some(p) => Some(read_torque_series(p, model).map_err(JobError::Input)?),
        None => None,
    };
    let constant = constant_torques(s, model).map_err(JobError::Input)?;
    Ok(if series.is_none() && constant.iter().all(|x| *x == 0.0) {
        Box::new(ConstantTorque(constant))
    } else {
        Box::new(Combined { constant, series })
    })
}

/// What collision checking needs besides the model: the URDF it came from and where its meshes
/// are.
struct RobotSource<'a> {
    urdf: &'a urdf_rs::Robot,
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
) -> Result<(Summary, RunReport), JobError> {
    std::fs::create_dir_all(dir)
        .map_err(|e| JobError::Output(format!("{}: cannot create: {e}", dir.display())))?;
    let input = scenario_torques(s, model)?;
    let mut system = RobotSystem::new(model).with_input(input);
    let mut v0 = v0.clone();
    if s.inputs.motors == MotorMode::Locked {
        system.lock_motors();
        // Held coordinates do not move.
        for (c, _) in system.held_state(0.0) {
            v0[c] = 0.0;
        }
    }
    let v0 = &v0;
    let states = dir.join(crate::output::STATES_CSV);
    let mut writer =
        StatesWriter::create(model, &states).map_err(|e| JobError::Output(e.to_string()))?;
    let mut monitor = match &s.collision {
        Some(c) => Some(CollisionMonitor::new(
            model,
            source.urdf,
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
    let report = run_sampled(
        &mut system,
        &s.integrator,
        q0,
        v0,
        t_end,
        s.output.dt,
        every_step,
        opts.stop,
        &mut |sample| {
            if sample.on_grid {
                if let Err(e) = writer.write_row(
                    sample.t,
                    sample.q.as_slice(),
                    sample.v.as_slice(),
                    sample.tau.as_slice(),
                    sample.energy,
                ) {
                    write_error = Some(e.to_string());
                    return Flow::Stop;
                }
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
        },
    )?;
    if let Some(e) = write_error {
        return Err(JobError::Output(e));
    }
    if let Some(e) = collision_error {
        return Err(e);
    }
    let max_tip = writer.max_tip().to_vec();
    let drift = writer.energy_drift();
    writer
        .finish()
        .map_err(|e| JobError::Output(e.to_string()))?;
    let mut summary = Summary::new(inputs, model);
    summary.integrator = IntegratorStats {
        accepted_steps: report.stats.accepted_steps,
        rejected_steps: report.stats.rejected_steps,
        f_evals: report.stats.f_evals,
        jacobian_evals: report.stats.jacobian_evals,
        factorizations: report.stats.factorizations,
        newton_iterations: report.stats.newton_iterations,
    };
    summary.wall_time = report.wall_time;
    summary.final_time = report.t_final;
    summary.stop = report.stop.clone();
    if let Some(m) = monitor {
        if let Some(reason) = m.stop_reason() {
            summary.stop = reason.clone();
        }
        summary.extra.insert("collisions".into(), m.finish()?);
    }
    summary.max_tip = max_tip;
    // Energy drift is meaningful only when energy is an invariant.
    summary.energy_drift = if is_undamped(model, s) { drift } else { None };
    summary
        .write(dir.join(crate::output::SUMMARY_JSON))
        .map_err(|e| JobError::Output(e.to_string()))?;
    Ok((summary, report))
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
    s.check_blocks(&blocks_path, super::scenario::Runner::Simulate)?;
    let load = LoadOptions {
        flexibility: s.flexibility.clone(),
        package_paths: s.package_paths.clone(),
        require_meshes: false,
    };
    let robot = load_robot(&s.robot, &load)?;
    let urdf_dir = s.robot.parent().unwrap_or(Path::new(".")).to_path_buf();
    let crate::io::LoadedRobot {
        mut model, urdf, ..
    } = robot;
    let source = RobotSource {
        urdf: &urdf,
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
        let popts = PlotOptions::for_model(&model);
        let written = plot_states(
            &dir.join(crate::output::STATES_CSV),
            rigid_states.as_deref(),
            &dir,
            &popts,
        )
        .map_err(|e| JobError::Output(e.to_string()))?;
        files.extend(written);
    }
    Ok(JobResult {
        summary,
        dir,
        files,
        rigid: rigid_summary,
    })
}
