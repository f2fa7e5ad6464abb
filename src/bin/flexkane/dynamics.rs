//! `flexkane dynamics` and `flexkane modes`: inspect the equations of motion at a state.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::{Args, ValueEnum};
use flexkane::kane::{self, Data, Motors};
use flexkane::model::Model;
use flexkane::sim::actuated_coordinate;
use flexkane::state::NamedState;
use nalgebra::{DVector, Vector3};
use serde_json::{json, Value};

use crate::common::out;
use crate::common::{report_load_error, RobotArgs, EXIT_INVALID};

/// Arguments of `flexkane dynamics`.
#[derive(Debug, Args)]
pub struct DynamicsArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// State file: {"q": {name: value}, "v": {name: value}}; names left out are 0.
    #[arg(long, value_name = "S.json")]
    pub state: PathBuf,
    /// Torques: {joint: torque}; on the motor coordinate of a flexible joint in link-side units
    /// (motor torque × gear ratio, eq. 37), on the joint coordinate of a rigid one [N·m or N].
    #[arg(long, value_name = "T.json")]
    pub tau: Option<PathBuf>,
    /// Accelerations {coordinate: value}: also print the inverse-dynamics `tau` that produces them.
    #[arg(long, value_name = "A.json")]
    pub accel: Option<PathBuf>,
    /// Gravity [m/s²] in the world frame, overriding the robot's (default 0,0,-9.81).
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3)]
    pub gravity: Option<Vector3<f64>>,
}

/// Motors locked or free, for `flexkane modes`.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum MotorsArg {
    /// Motor coordinates (and rigid joints) held, as with a stiff servo or a brake.
    Locked,
    /// Nothing held: rigid-body modes at 0 Hz.
    Free,
}

/// Arguments of `flexkane modes`.
#[derive(Debug, Args)]
pub struct ModesArgs {
    #[command(flatten)]
    pub robot: RobotArgs,
    /// Configuration (at rest) to linearize about: {"q": {name: value}}; default all zero.
    #[arg(long, value_name = "S.json")]
    pub state: Option<PathBuf>,
    /// Hold the motors (default) or let them turn.
    #[arg(long, value_enum, default_value = "locked")]
    pub motors: MotorsArg,
    /// Gravity [m/s²], overriding the robot's.
    #[arg(long, value_name = "X,Y,Z", value_parser = parse_vec3)]
    pub gravity: Option<Vector3<f64>>,
    /// Print JSON: {"coordinates", "frequencies_hz", "modes": [{"frequency_hz", "shape": {name: value}}]}.
    #[arg(long)]
    pub json: bool,
}

/// Parse `X,Y,Z`.
pub fn parse_vec3(s: &str) -> Result<Vector3<f64>, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "expected three comma-separated numbers X,Y,Z, got \"{s}\""
        ));
    }
    let mut v = [0.0; 3];
    for (i, p) in parts.iter().enumerate() {
        v[i] = p
            .parse::<f64>()
            .map_err(|_| format!("\"{p}\" is not a number"))?;
        if !v[i].is_finite() {
            return Err(format!("\"{p}\" is not finite"));
        }
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

fn invalid(msg: impl std::fmt::Display) -> ExitCode {
    eprintln!("{msg}");
    ExitCode::from(EXIT_INVALID)
}

fn read_map(path: &Path) -> Result<BTreeMap<String, f64>, String> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| {
        format!(
            "{}:{}:{}: error: {e}; expected an object {{name: number}}",
            path.display(),
            e.line(),
            e.column()
        )
    })
}

fn load_state(model: &Model, path: Option<&Path>) -> Result<(DVector<f64>, DVector<f64>), String> {
    match path {
        None => Ok((DVector::zeros(model.dof()), DVector::zeros(model.dof()))),
        Some(p) => NamedState::from_json_file(p)
            .and_then(|s| s.to_vectors(model, &p.display().to_string()))
            .map_err(|e| e.to_string()),
    }
}

fn rows(m: &nalgebra::DMatrix<f64>) -> Vec<Vec<f64>> {
    (0..m.nrows())
        .map(|i| m.row(i).iter().copied().collect())
        .collect()
}

/// Run `flexkane dynamics`.
pub fn run_dynamics(args: &DynamicsArgs) -> ExitCode {
    let robot = match args.robot.load() {
        Ok(r) => r,
        Err(e) => return report_load_error(&e),
    };
    let mut model = robot.model;
    if let Some(g) = args.gravity {
        model.gravity = g;
    }
    let (q, v) = match load_state(&model, Some(&args.state)) {
        Ok(s) => s,
        Err(e) => return invalid(e),
    };
    let mut tau = DVector::zeros(model.dof());
    if let Some(p) = &args.tau {
        let map = match read_map(p) {
            Ok(m) => m,
            Err(e) => return invalid(e),
        };
        for (joint, value) in map {
            match actuated_coordinate(&model, &joint) {
                Some(c) => tau[c] += value,
                None => {
                    let joints: Vec<&str> = model.joints().map(|(_, j)| j.name.as_str()).collect();
                    return invalid(format!(
                        "{}: error: joint \"{joint}\": no moving joint of that name; joints are: {}",
                        p.display(),
                        joints.join(", ")
                    ));
                }
            }
        }
    }
    let mut data = Data::new(&model);
    let accel = match kane::forward_dynamics(&model, &mut data, &q, &v, &tau) {
        Ok(a) => a.clone(),
        Err(e) => return invalid(format!("error: {e}")),
    };
    let energy = match kane::energy(&model, &mut data, &q, &v) {
        Ok(e) => e,
        Err(e) => return invalid(format!("error: {e}")),
    };
    let mut out = json!({
        "coordinates": model.coordinates.names,
        "mass_matrix": rows(&data.mass),
        "force": data.force.as_slice(),
        "accel": accel.as_slice(),
        "energy": energy,
        "gravity": model.gravity.as_slice(),
    });
    if let Some(p) = &args.accel {
        let map = match read_map(p) {
            Ok(m) => m,
            Err(e) => return invalid(e),
        };
        let named = NamedState {
            q: map,
            v: BTreeMap::new(),
        };
        let a = match named.to_vectors(&model, &p.display().to_string()) {
            Ok((a, _)) => a,
            Err(e) => return invalid(e.to_string().replace("q.", "")),
        };
        match kane::inverse_dynamics(&model, &mut data, &q, &v, &a) {
            Ok(t) => out["tau"] = Value::from(t.as_slice().to_vec()),
            Err(e) => return invalid(format!("error: {e}")),
        }
    }
    out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    ExitCode::SUCCESS
}

/// Run `flexkane modes`.
pub fn run_modes(args: &ModesArgs) -> ExitCode {
    let robot = match args.robot.load() {
        Ok(r) => r,
        Err(e) => return report_load_error(&e),
    };
    let mut model = robot.model;
    if let Some(g) = args.gravity {
        model.gravity = g;
    }
    let (q, _) = match load_state(&model, args.state.as_deref()) {
        Ok(s) => s,
        Err(e) => return invalid(e),
    };
    let motors = match args.motors {
        MotorsArg::Locked => Motors::Locked,
        MotorsArg::Free => Motors::Free,
    };
    let mut data = Data::new(&model);
    let modes = match kane::natural_modes(&model, &mut data, &q, motors) {
        Ok(m) => m,
        Err(e) => return invalid(format!("error: {e}")),
    };
    let names = &model.coordinates.names;
    if args.json {
        let list: Vec<Value> = modes
            .iter()
            .map(|m| {
                let shape: serde_json::Map<String, Value> = names
                    .iter()
                    .zip(&m.shape)
                    .map(|(n, x)| (n.clone(), Value::from(*x)))
                    .collect();
                json!({ "frequency_hz": m.frequency_hz, "shape": shape })
            })
            .collect();
        let freqs: Vec<f64> = modes.iter().map(|m| m.frequency_hz).collect();
        let out = json!({ "coordinates": names, "motors": format!("{motors:?}").to_lowercase(), "frequencies_hz": freqs, "modes": list });
        out!("{}", serde_json::to_string_pretty(&out).unwrap_or_default());
    } else {
        out!(
            "natural modes of \"{}\" (motors {:?}; {} free coordinates)",
            model.name,
            motors,
            modes.len()
        );
        out!(
            "{:>4} {:>14}  dominant coordinates (shape, largest = 1)",
            "#",
            "frequency [Hz]"
        );
        for (i, m) in modes.iter().enumerate() {
            let mut idx: Vec<usize> = (0..names.len())
                .filter(|&k| m.shape[k].abs() > 0.05)
                .collect();
            idx.sort_by(|&a, &b| m.shape[b].abs().total_cmp(&m.shape[a].abs()));
            let dom: Vec<String> = idx
                .iter()
                .take(4)
                .map(|&k| format!("{} {:+.3}", names[k], m.shape[k]))
                .collect();
            out!("{:>4} {:>14.6}  {}", i + 1, m.frequency_hz, dom.join(", "));
        }
    }
    ExitCode::SUCCESS
}
