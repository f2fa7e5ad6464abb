//! `flexkane simulate`, `flexkane plot` and `flexkane integrators`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Args;
use flexkane::sim::{Scenario, ScenarioError};
use flexkane::study::api::{apply_run_overrides, Overrides};
use flexkane::study::job::{run_scenario, JobError, JobOptions};
use flexkane_integrators::Method;
use nalgebra::Vector3;
use serde_json::{json, Map, Value};

use crate::common::out;
use crate::common::{report_load_error, EXIT_INVALID};
use crate::dynamics::parse_vec3;

pub use crate::common::EXIT_RUN_FAILED;

/// Arguments of `flexkane simulate`.
#[derive(Debug, Args)]
pub struct SimulateArgs {
    /// A scenario file (.yaml) or a robot (.urdf, simulated with the default scenario: released
    /// from rest under gravity, 5 s, Radau5).
    #[arg(value_name = "SCENARIO.yaml|ROBOT.urdf")]
    pub input: PathBuf,
    /// Flexibility overlay (with a URDF input; overrides the scenario's with a scenario).
    #[arg(long = "flex", value_name = "FLEX.yaml")]
    pub flex: Option<PathBuf>,
    /// Directory searched for package:// URIs (repeatable).
    #[arg(long = "package-path", value_name = "DIR")]
    pub package_path: Vec<PathBuf>,
    /// The run overrides (shared with `track`).
    #[command(flatten)]
    pub run: RunOverrides,
    /// Also run the rigid counterpart (flexibility removed) and overlay it on the plots.
    #[arg(long)]
    pub compare_rigid: bool,
}

/// The run overrides every command that runs a scenario takes (simulate, track), recorded in
/// its summary (`inputs.overrides`).
#[derive(Debug, Args)]
pub struct RunOverrides {
    /// Simulated duration [s].
    #[arg(long = "t-end", value_name = "T")]
    pub t_end: Option<f64>,
    /// Integrator (see `flexkane integrators`).
    #[arg(long, value_name = "NAME", value_parser = str::parse::<Method>)]
    pub integrator: Option<Method>,
    /// Relative tolerance.
    #[arg(long)]
    pub rtol: Option<f64>,
    /// Absolute tolerance, one value for every state component [m, rad, per s].
    #[arg(long, conflicts_with = "atol_scaled")]
    pub atol: Option<f64>,
    /// Absolute tolerance as a fraction of each state component's characteristic magnitude
    /// (a link's deflection under its weight and what it carries; the default is 1e-3).
    #[arg(long = "atol-scaled", value_name = "F")]
    pub atol_scaled: Option<f64>,
    /// Fixed step [s] (fixed-step methods; makes adaptive ones run at a constant step).
    #[arg(long, value_name = "H")]
    pub step: Option<f64>,
    /// Output sample interval [s].
    #[arg(long, value_name = "D")]
    pub dt: Option<f64>,
    /// Initial coordinate NAME=VALUE [rad, m] (repeatable).
    #[arg(long = "set", value_name = "NAME=VALUE", value_parser = parse_assignment)]
    pub set: Vec<(String, f64)>,
    /// Constant torque JOINT=VALUE [N·m] (repeatable; motor side × gear ratio for flexible joints).
    #[arg(long = "tau", value_name = "JOINT=VALUE", value_parser = parse_assignment)]
    pub tau: Vec<(String, f64)>,
    /// Hold the motors (brakes): motor coordinates of flexible joints and rigid joints fixed.
    #[arg(long)]
    pub motors_locked: bool,
    /// Gravity [m/s²].
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3)]
    pub gravity: Option<Vector3<f64>>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Do not write plots.
    #[arg(long)]
    pub no_plots: bool,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

impl RunOverrides {
    /// Apply the overrides to `s`, recording each in `o` (the library's
    /// [`apply_run_overrides`], plus `plots: false` for `--no-plots`).
    pub fn apply(&self, s: &mut Scenario, o: &mut Map<String, Value>) {
        let overrides = Overrides {
            t_end: self.t_end,
            integrator: self.integrator,
            rtol: self.rtol,
            atol: self.atol,
            atol_scaled: self.atol_scaled,
            step: self.step,
            dt: self.dt,
            set: self.set.clone(),
            tau: self.tau.clone(),
            motors_locked: self.motors_locked,
            gravity: self.gravity.map(|g| [g.x, g.y, g.z]),
            out: self.out.clone(),
            no_plots: self.no_plots,
            ..Overrides::default()
        };
        apply_run_overrides(s, &overrides, o);
        if self.no_plots {
            o.insert("plots".into(), json!(false));
        }
    }
}

/// Parse NAME=VALUE.
pub fn parse_assignment(s: &str) -> Result<(String, f64), String> {
    let (n, v) = s
        .split_once('=')
        .ok_or_else(|| format!("expected NAME=VALUE, got \"{s}\""))?;
    let v: f64 = v
        .trim()
        .parse()
        .map_err(|_| format!("\"{v}\" is not a number"))?;
    if !v.is_finite() {
        return Err(format!("\"{s}\": value must be finite"));
    }
    Ok((n.trim().to_string(), v))
}

/// A scenario, the file it came from, and the CLI overrides applied to it.
pub type Overridden = (Scenario, Option<PathBuf>, Map<String, Value>);

/// Build the scenario from the input and the overrides (recorded for the summary).
pub fn scenario_with_overrides(args: &SimulateArgs) -> Result<Overridden, ScenarioError> {
    let is_urdf = args.input.extension().and_then(|e| e.to_str()) == Some("urdf");
    let (mut s, path) = if is_urdf {
        let mut s = Scenario::for_robot(&args.input, args.flex.as_deref());
        s.output.dir = PathBuf::from("out").join(args.input.file_stem().unwrap_or_default());
        (s, None)
    } else {
        (Scenario::from_file(&args.input)?, Some(args.input.clone()))
    };
    let mut o = Map::new();
    if let (Some(f), false) = (&args.flex, is_urdf) {
        s.flexibility = Some(f.clone());
        o.insert("flexibility".into(), json!(f));
    }
    s.package_paths.extend(args.package_path.iter().cloned());
    args.run.apply(&mut s, &mut o);
    let shown = path
        .clone()
        .unwrap_or_else(|| PathBuf::from("command line"));
    s.check_blocks(&shown, flexkane::sim::scenario::Runner::Simulate)?;
    s.validate(&shown)?;
    Ok((s, path, o))
}

/// Run `flexkane simulate`.
pub fn run(args: &SimulateArgs) -> ExitCode {
    let (scenario, path, overrides) = match scenario_with_overrides(args) {
        Ok(x) => x,
        Err(e) => {
            eprintln!("{e}");
            return ExitCode::from(EXIT_INVALID);
        }
    };
    let stop = crate::common::stop_on_ctrl_c();
    let bar = crate::common::Progress::new(args.run.quiet);
    let mut progress = |t: f64, t_end: f64| bar.update(t, t_end);
    let opts = JobOptions {
        scenario_path: path,
        compare_rigid: args.compare_rigid,
        stop: Some(&stop),
        progress: Some(&mut progress),
        overrides,
    };
    let result = run_scenario(&scenario, opts);
    bar.finish();
    match result {
        Ok(r) => {
            let s = &r.summary;
            out!(
                "{}: {} s simulated in {:.3} s wall ({} steps, {} f evaluations{}); stop: {}",
                r.dir.display(),
                s.final_time,
                s.wall_time,
                s.integrator.accepted_steps,
                s.integrator.f_evals,
                match s.integrator.residual_evals {
                    0 => String::new(),
                    n => format!(", {n} residuals"),
                },
                s.stop
            );
            if let Some(d) = &s.energy_drift {
                match d.max_rel_drift {
                    Some(rel) => out!(
                        "energy drift: max |ΔE| = {:.3e} J (relative {rel:.3e})",
                        d.max_abs_drift
                    ),
                    None => out!(
                        "energy drift: max |ΔE| = {:.3e} J (no relative value: E(0) = 0)",
                        d.max_abs_drift
                    ),
                }
            }
            for t in &s.max_tip {
                out!(
                    "max |tip| {}: {:.6} m (y {:.6}, z {:.6})",
                    t.link,
                    t.max_norm,
                    t.max_abs_y,
                    t.max_abs_z
                );
            }
            if let Some(rs) = &r.rigid {
                out!(
                    "rigid counterpart: {} s in {:.3} s wall; stop: {}",
                    rs.final_time,
                    rs.wall_time,
                    rs.stop
                );
            }
            for f in &r.files {
                out!("wrote {}", f.display());
            }
            if scenario.output.plots {
                crate::replay::hook(&r.dir, &scenario.package_paths);
            }
            let code = crate::common::stop_exit_code(&s.stop).or_else(|| {
                r.rigid
                    .as_ref()
                    .and_then(|x| crate::common::stop_exit_code(&x.stop))
            });
            match code {
                None => ExitCode::SUCCESS,
                Some(code) => {
                    eprintln!(
                        "the run stopped early at t = {} s: {} (rows so far are kept)",
                        s.final_time, s.stop
                    );
                    ExitCode::from(code)
                }
            }
        }
        Err(JobError::Load(e)) => report_load_error(&e),
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_INVALID)
        }
    }
}

/// Arguments of `flexkane plot`.
#[derive(Debug, Args)]
pub struct PlotArgs {
    /// A states.csv written by `flexkane simulate`.
    #[arg(value_name = "states.csv")]
    pub csv: PathBuf,
    /// Columns to plot against t (comma separated); default: the paper-style figures.
    #[arg(long, value_delimiter = ',')]
    pub columns: Vec<String>,
    /// A second CSV overlaid dashed (e.g. rigid/states.csv).
    #[arg(long, value_name = "states.csv")]
    pub compare: Option<PathBuf>,
    /// Output file stem (with --columns) or directory [default: beside the CSV].
    #[arg(long, value_name = "PATH")]
    pub out: Option<PathBuf>,
}

/// Run `flexkane plot`.
pub fn run_plot(args: &PlotArgs) -> ExitCode {
    let dir = args.csv.parent().unwrap_or(Path::new(".")).to_path_buf();
    let result = if args.columns.is_empty() {
        let out = args.out.clone().unwrap_or(dir);
        let opts = flexkane::output::plot::PlotOptions::default();
        flexkane::output::plot::plot_states(&args.csv, args.compare.as_deref(), &out, &opts)
    } else {
        let stem = args.out.clone().unwrap_or_else(|| dir.join("columns"));
        flexkane::output::plot::plot_columns(&args.csv, &args.columns, &stem)
    };
    match result {
        Ok(files) => {
            for f in files {
                out!("wrote {}", f.display());
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("{e}");
            ExitCode::from(EXIT_INVALID)
        }
    }
}

/// Run `flexkane integrators`.
pub fn run_integrators() -> ExitCode {
    {
        use std::io::Write as _;
        let _ = write!(
            std::io::stdout(),
            "{}",
            flexkane_integrators::methods::table()
        );
    }
    ExitCode::SUCCESS
}
