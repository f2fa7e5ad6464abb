//! Torque inputs: what drives the robot between its joints and motors.
//!
//! An input writes the applied generalized-force vector `τ` (length [`Model::dof`]): for a
//! flexible joint the motor torque on its motor coordinate in link-side units (motor torque ×
//! gear ratio, eq. 37), for a rigid joint the joint torque on its joint coordinate.

use std::path::{Path, PathBuf};

use nalgebra::DVector;
use thiserror::Error;

use super::scenario::Scenario;
use crate::model::Model;

/// A torque series that cannot be built from its samples.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum SeriesError {
    /// No rows.
    #[error("the torque series has no rows")]
    Empty,
    /// Times not strictly increasing between two rows (1-based data rows).
    #[error("times must be strictly increasing (row {row} → {next})")]
    NotIncreasing {
        /// The earlier row.
        row: usize,
        /// The row whose time is not after it.
        next: usize,
    },
    /// A column with another number of samples than the time column.
    #[error("column for coordinate {coordinate} has a different length than the time column")]
    Length {
        /// The coordinate the column drives.
        coordinate: usize,
    },
}

/// A scenario's `inputs:` block that cannot be turned into torques: every variant names the
/// file (with its line) or the key.
#[derive(Debug, Error)]
#[non_exhaustive]
pub enum InputError {
    /// The series file cannot be opened.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The reader's error.
        source: csv::Error,
    },
    /// A row of the series cannot be read (the header is line 1).
    #[error("{}:{line}: {source}", path.display())]
    Csv {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// The reader's error.
        source: csv::Error,
    },
    /// The first column is not `t`.
    #[error("{}:1: error: first column must be `t` [s], got {found:?}", path.display())]
    TimeColumn {
        /// The file.
        path: PathBuf,
        /// The first column's name.
        found: Option<String>,
    },
    /// A column names no moving joint.
    #[error(
        "{}:1: error: column \"{name}\": no moving joint of that name; joints are: {}",
        path.display(),
        joints.join(", ")
    )]
    UnknownColumn {
        /// The file.
        path: PathBuf,
        /// The column.
        name: String,
        /// The model's joints.
        joints: Vec<String>,
    },
    /// A cell that is missing or not a number.
    #[error("{}:{line}: error: column {column} is not a number", path.display())]
    NotANumber {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
    },
    /// The samples do not make a series.
    #[error("{}: error: {source}", path.display())]
    Series {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        source: SeriesError,
    },
    /// `inputs.torques` names no moving joint.
    #[error(
        "error: inputs.torques.{name}: no moving joint of that name; joints are: {}",
        joints.join(", ")
    )]
    UnknownJoint {
        /// The key.
        name: String,
        /// The model's joints.
        joints: Vec<String>,
    },
}

/// A source of applied generalized forces. `Send`, so that a system and a simulator driven by it
/// can move to another thread.
pub trait TorqueInput: Send {
    /// Write `τ(t, q, v)` into `tau` (already sized to the model's dof; set every entry).
    fn torques(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>, tau: &mut DVector<f64>);
}

/// Index of the coordinate a joint's actuator acts on: the motor coordinate of a flexible joint,
/// the joint coordinate of a rigid one. `None` for an unknown or fixed joint.
pub fn actuated_coordinate(model: &Model, joint: &str) -> Option<usize> {
    let b = &model.bodies[model.body_of_joint(joint)?];
    b.motor_coord.or(b.joint_coord)
}

/// Zero torque everywhere.
#[derive(Clone, Copy, Debug, Default)]
pub struct ZeroTorque;

impl TorqueInput for ZeroTorque {
    fn torques(&mut self, _t: f64, _q: &DVector<f64>, _v: &DVector<f64>, tau: &mut DVector<f64>) {
        tau.fill(0.0);
    }
}

/// Constant generalized forces.
#[derive(Clone, Debug)]
pub struct ConstantTorque(pub DVector<f64>);

impl TorqueInput for ConstantTorque {
    fn torques(&mut self, _t: f64, _q: &DVector<f64>, _v: &DVector<f64>, tau: &mut DVector<f64>) {
        tau.copy_from(&self.0);
    }
}

/// A torque time series, linearly interpolated (held constant outside its time range).
#[derive(Clone, Debug)]
pub struct TorqueSeries {
    /// Sample times \[s\], strictly increasing.
    pub times: Vec<f64>,
    /// For each column: the coordinate index it drives and its samples [N·m] or \[N\].
    pub columns: Vec<(usize, Vec<f64>)>,
    cursor: usize,
}

impl TorqueSeries {
    /// Build from times and columns; errors if times are not strictly increasing or a column's
    /// length differs.
    pub fn new(times: Vec<f64>, columns: Vec<(usize, Vec<f64>)>) -> Result<Self, SeriesError> {
        if times.is_empty() {
            return Err(SeriesError::Empty);
        }
        if let Some(w) = times.windows(2).position(|w| !(w[1] > w[0])) {
            return Err(SeriesError::NotIncreasing {
                row: w + 1,
                next: w + 2,
            });
        }
        if let Some((c, _)) = columns.iter().find(|(_, v)| v.len() != times.len()) {
            return Err(SeriesError::Length { coordinate: *c });
        }
        Ok(TorqueSeries {
            times,
            columns,
            cursor: 0,
        })
    }
}

impl TorqueInput for TorqueSeries {
    fn torques(&mut self, t: f64, _q: &DVector<f64>, _v: &DVector<f64>, tau: &mut DVector<f64>) {
        tau.fill(0.0);
        let ts = &self.times;
        // Move the cursor (integrators go back and forth a little): keep ts[c] <= t < ts[c+1].
        while self.cursor + 1 < ts.len() && ts[self.cursor + 1] <= t {
            self.cursor += 1;
        }
        while self.cursor > 0 && ts[self.cursor] > t {
            self.cursor -= 1;
        }
        let c = self.cursor;
        let w = if c + 1 < ts.len() && t > ts[c] {
            ((t - ts[c]) / (ts[c + 1] - ts[c])).min(1.0)
        } else {
            0.0
        };
        for (coord, vals) in &self.columns {
            let v = if c + 1 < ts.len() {
                vals[c] * (1.0 - w) + vals[c + 1] * w
            } else {
                vals[c]
            };
            tau[*coord] += v;
        }
    }
}

/// The names of the model's moving joints (for the messages).
fn joint_names(model: &Model) -> Vec<String> {
    model.joints().map(|(_, j)| j.name.clone()).collect()
}

/// Read a torque CSV: a `t` column \[s\], then one column per joint name (its actuator's
/// generalized force, [N·m] or \[N\]).
pub fn read_torque_series(path: &Path, model: &Model) -> Result<TorqueSeries, InputError> {
    let mut rdr = csv::Reader::from_path(path).map_err(|source| InputError::Read {
        path: path.to_path_buf(),
        source,
    })?;
    let header: Vec<String> = rdr
        .headers()
        .map_err(|source| InputError::Csv {
            path: path.to_path_buf(),
            line: 1,
            source,
        })?
        .iter()
        .map(str::to_string)
        .collect();
    if header.first().map(String::as_str) != Some("t") {
        return Err(InputError::TimeColumn {
            path: path.to_path_buf(),
            found: header.first().cloned(),
        });
    }
    let mut coords = Vec::new();
    for name in &header[1..] {
        let c = actuated_coordinate(model, name).ok_or_else(|| InputError::UnknownColumn {
            path: path.to_path_buf(),
            name: name.clone(),
            joints: joint_names(model),
        })?;
        coords.push(c);
    }
    let mut times = Vec::new();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); coords.len()];
    for (row, rec) in rdr.records().enumerate() {
        let line = row + 2;
        let rec = rec.map_err(|source| InputError::Csv {
            path: path.to_path_buf(),
            line,
            source,
        })?;
        let mut vals = rec.iter().map(|s| s.trim().parse::<f64>());
        let mut cell = |col: usize| match vals.next() {
            Some(Ok(x)) => Ok(x),
            _ => Err(InputError::NotANumber {
                path: path.to_path_buf(),
                line,
                column: col + 1,
            }),
        };
        times.push(cell(0)?);
        for (k, col) in cols.iter_mut().enumerate() {
            col.push(cell(k + 1)?);
        }
    }
    TorqueSeries::new(times, coords.into_iter().zip(cols).collect()).map_err(|source| {
        InputError::Series {
            path: path.to_path_buf(),
            source,
        }
    })
}

/// The constant torque vector of a scenario's `inputs.torques`.
fn constant_torques(s: &Scenario, model: &Model) -> Result<DVector<f64>, InputError> {
    let mut tau = DVector::zeros(model.dof());
    for (joint, value) in &s.inputs.torques {
        let c = actuated_coordinate(model, joint).ok_or_else(|| InputError::UnknownJoint {
            name: joint.clone(),
            joints: joint_names(model),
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
) -> Result<Box<dyn TorqueInput + 'm>, InputError> {
    let series = match &s.inputs.series {
        Some(p) => Some(read_torque_series(p, model)?),
        None => None,
    };
    let constant = constant_torques(s, model)?;
    Ok(if series.is_none() && constant.iter().all(|x| *x == 0.0) {
        Box::new(ConstantTorque(constant))
    } else {
        Box::new(Combined { constant, series })
    })
}
