//! Torque inputs: what drives the robot between its joints and motors.
//!
//! An input writes the applied generalized-force vector `τ` (length [`Model::dof`]): for a
//! flexible joint the motor torque on its motor coordinate in link-side units (motor torque ×
//! gear ratio, eq. 37), for a rigid joint the joint torque on its joint coordinate.

use nalgebra::DVector;

use crate::model::Model;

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
    pub fn new(times: Vec<f64>, columns: Vec<(usize, Vec<f64>)>) -> Result<Self, String> {
        if times.is_empty() {
            return Err("the torque series has no rows".into());
        }
        if let Some(w) = times.windows(2).position(|w| !(w[1] > w[0])) {
            return Err(format!(
                "times must be strictly increasing (row {} → {})",
                w + 1,
                w + 2
            ));
        }
        if let Some((c, _)) = columns.iter().find(|(_, v)| v.len() != times.len()) {
            return Err(format!(
                "column for coordinate {c} has a different length than the time column"
            ));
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
