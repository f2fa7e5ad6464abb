//! Controllers and what they measure.
//!
//! A [`Controller`] sees the time, the reference (its sample at the tick and the reference
//! itself, for look-ahead) and a [`Measurement`] of the kind chosen for the study
//! ([`Sensing`]), and writes the desired generalized force of every joint [N·m or N, link side,
//! on the joint's actuated coordinate].
//!
//! Built in:
//! - [`MotorPd`]: PD on the motor angles with gravity compensation at the reference; for
//!   flexible joints the motor set-point includes the static spring deflection
//!   `q_m,d = θ_d + k⁻¹·g(θ_d)` (Tomei 1991), so there is no steady-state link error.
//! - [`ComputedTorque`]: inverse dynamics of the rigid model (rotor armature included):
//!   `τ = M(p)(θ̈_d + K_d ė + K_p e) + c(p, ṗ)` with `p` the sensed joint angles.
//! - [`FlexibleFeedforward`]: feedforward from the elastic-joint model plus motor PD. The
//!   reference's link accelerations give the link-side torque `τ_l = M_l(θ_d)θ̈_d + c_l(θ_d, θ̇_d)`
//!   (rigid links, rotors removed); the spring maps it to the motor reference
//!   `q_m,d = θ_d + k⁻¹τ_l` (rates and accelerations by differentiating `τ_l` along the
//!   reference, central differences, h = 1 ms); the motor torque is
//!   `τ = J q̈_m,d + d q̇_m,d + τ_l + K_p(q_m,d − q_m) + K_d(q̇_m,d − q̇_m)` (J = I_r·N², d the
//!   motor-side viscous friction). This is exact for rigid links and undamped springs (Spong's
//!   model, De Luca 1998); link bending is not compensated (shape the reference for it:
//!   [`super::shaping`]).

use nalgebra::DVector;
use serde::{Deserialize, Serialize};

use super::reference::{RefSample, Reference};
use super::{check_len, rigid_model, ControlError, JointMap};
use crate::kane::{self, Data};
use crate::model::Model;

/// What the controller is given at each tick.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum Sensing {
    /// Motor angles and rates, link side (what motor encoders give; for a rigid joint its joint
    /// angle).
    #[default]
    Motor,
    /// Link-side joint angles and rates (link-side encoders).
    Link,
    /// Motor angles and rates plus the elastic tip deflection of every flexible link (e.g.
    /// strain gauges or an accelerometer-based estimate).
    MotorAndTip,
    /// The full state (every coordinate and rate, and everything above).
    Full,
}

impl Sensing {
    /// True when motor angles are given.
    pub fn has_motor(self) -> bool {
        !matches!(self, Sensing::Link)
    }
    /// True when link-side angles are given.
    pub fn has_link(self) -> bool {
        matches!(self, Sensing::Link | Sensing::Full)
    }
    /// True when tip deflections are given.
    pub fn has_tip(self) -> bool {
        matches!(self, Sensing::MotorAndTip | Sensing::Full)
    }
}

/// A measurement. Per-joint vectors in [`JointMap`] order; what the [`Sensing`] does not
/// provide is NaN.
#[derive(Clone, Debug)]
pub struct Measurement {
    /// What is measured.
    pub sensing: Sensing,
    /// Time \[s\].
    pub t: f64,
    /// Motor angles, link side \[rad\] (motor coordinate of a flexible joint, joint coordinate of
    /// a rigid one).
    pub motor_q: DVector<f64>,
    /// Motor rates, link side [rad/s].
    pub motor_v: DVector<f64>,
    /// Link-side joint angles θ \[rad\].
    pub link_q: DVector<f64>,
    /// Link-side joint rates [rad/s].
    pub link_v: DVector<f64>,
    /// Tip deflection of each flexible link in its beam frame \[m\]: (y, z) pairs, link by link.
    pub tip: DVector<f64>,
    /// Full coordinates (Full only).
    pub q: DVector<f64>,
    /// Full rates (Full only).
    pub v: DVector<f64>,
}

impl Measurement {
    /// An empty measurement for `model`.
    pub fn new(model: &Model, sensing: Sensing) -> Self {
        let nj = model.n_joints();
        let nt = 2 * model.flexible_bodies().count();
        let n = model.dof();
        let nan = |k| DVector::from_element(k, f64::NAN);
        Measurement {
            sensing,
            t: f64::NAN,
            motor_q: nan(nj),
            motor_v: nan(nj),
            link_q: nan(nj),
            link_v: nan(nj),
            tip: nan(nt),
            q: nan(n),
            v: nan(n),
        }
    }

    /// Fill from the state (q, v) of `model`. No heap allocation.
    pub fn update(
        &mut self,
        model: &Model,
        map: &JointMap,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
    ) {
        self.t = t;
        let s = self.sensing;
        for i in 0..map.len() {
            if s.has_motor() {
                self.motor_q[i] = q[map.actuated[i]];
                self.motor_v[i] = v[map.actuated[i]];
            }
            if s.has_link() {
                self.link_q[i] = q[map.joint[i]];
                self.link_v[i] = v[map.joint[i]];
            }
        }
        if s.has_tip() {
            for (k, d) in kane::tip_deflections_of(model, q).enumerate() {
                self.tip[2 * k] = d.displacement_beam.y;
                self.tip[2 * k + 1] = d.displacement_beam.z;
            }
        }
        if s == Sensing::Full {
            self.q.copy_from(q);
            self.v.copy_from(v);
        }
    }

    /// The best joint-angle estimate: link-side angles when sensed, else motor angles.
    pub fn joint_angles(&self) -> (&DVector<f64>, &DVector<f64>) {
        if self.sensing.has_link() {
            (&self.link_q, &self.link_v)
        } else {
            (&self.motor_q, &self.motor_v)
        }
    }

    /// Motor angles when sensed, else link-side angles.
    pub fn motor_angles(&self) -> (&DVector<f64>, &DVector<f64>) {
        if self.sensing.has_motor() {
            (&self.motor_q, &self.motor_v)
        } else {
            (&self.link_q, &self.link_v)
        }
    }
}

/// Whether a controller's output is joint generalized forces (to be allocated) or actuator
/// efforts (only saturated).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Output {
    /// Desired generalized force per joint (allocated by the QP).
    JointForces,
    /// Effort per actuator, applied through `B` after saturation to the limits.
    ActuatorEfforts,
}

/// A feedback controller. `Send`, so that a simulator running it can move to another thread.
pub trait Controller: Send {
    /// Short name (for outputs and errors).
    fn name(&self) -> &str;
    /// Check that `sensing` gives what the controller needs.
    fn check_sensing(&self, _sensing: Sensing) -> Result<(), ControlError> {
        Ok(())
    }
    /// What [`Controller::compute`] writes.
    fn output(&self) -> Output {
        Output::JointForces
    }
    /// Desired generalized forces per joint (or actuator efforts) at time `t` \[s\] into `out`.
    /// `sample` is `reference` sampled at `t`.
    fn compute(
        &mut self,
        t: f64,
        reference: &dyn Reference,
        sample: &RefSample,
        measurement: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError>;
}

/// PD gains per joint.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Gains {
    /// Proportional gains.
    pub kp: DVector<f64>,
    /// Derivative gains.
    pub kd: DVector<f64>,
}

impl Gains {
    /// The same gains on `n` joints.
    pub fn uniform(n: usize, kp: f64, kd: f64) -> Self {
        Gains {
            kp: DVector::from_element(n, kp),
            kd: DVector::from_element(n, kd),
        }
    }

    /// Gains for the acceleration loop of computed torque: `K_p = ω²`, `K_d = 2ζω` [1/s², 1/s].
    pub fn bandwidth(n: usize, omega: f64, zeta: f64) -> Self {
        Self::uniform(n, omega * omega, 2.0 * zeta * omega)
    }

    fn check(&self, n: usize) -> Result<(), ControlError> {
        check_len("kp", self.kp.len(), n)?;
        check_len("kd", self.kd.len(), n)
    }
}

/// PD gains in torque units [N·m/rad, N·m·s/rad] from a closed-loop bandwidth `omega` [rad/s]
/// and damping ratio `zeta`: `K_p = J ω²`, `K_d = 2ζ J ω`, with `J` the diagonal of the rigid
/// model's mass matrix (rotor armature included) at joint angles `theta`.
pub fn pd_gains(
    model: &Model,
    theta: &DVector<f64>,
    omega: f64,
    zeta: f64,
) -> Result<Gains, ControlError> {
    let rigid = rigid_model(model, true);
    check_len("theta", theta.len(), rigid.dof())?;
    let mut data = Data::new(&rigid);
    let m = kane::mass_matrix(&rigid, &mut data, theta)?;
    let n = rigid.dof();
    Ok(Gains {
        kp: DVector::from_fn(n, |i, _| m[(i, i)] * omega * omega),
        kd: DVector::from_fn(n, |i, _| 2.0 * zeta * m[(i, i)] * omega),
    })
}

/// Static equilibrium with the link-side joint angles held at `theta`: the motor angles and
/// modal coordinates at which the robot rests (Newton on the joint-spring and bending
/// equations). Returns the full coordinate vector and the holding generalized force per joint
/// [N·m] (what the actuators must apply).
pub fn static_equilibrium(
    model: &Model,
    theta: &DVector<f64>,
) -> Result<(DVector<f64>, DVector<f64>), ControlError> {
    let map = JointMap::new(model);
    check_len("theta", theta.len(), map.len())?;
    let n = model.dof();
    let mut q = DVector::zeros(n);
    for i in 0..map.len() {
        q[map.joint[i]] = theta[i];
        if let Some(m) = map.motor[i] {
            q[m] = theta[i];
        }
    }
    // Unknowns: motor coordinates and modes. Equations: link-side rows of flexible joints and
    // mode rows (no applied force there).
    let unknowns: Vec<usize> = (0..n)
        .filter(|&c| {
            map.motor.contains(&Some(c))
                || matches!(
                    model.coordinates.kinds[c],
                    crate::model::CoordKind::Mode { .. }
                )
        })
        .collect();
    let rows: Vec<usize> = (0..n)
        .filter(|&c| {
            map.joint
                .iter()
                .zip(&map.motor)
                .any(|(&j, m)| j == c && m.is_some())
                || matches!(
                    model.coordinates.kinds[c],
                    crate::model::CoordKind::Mode { .. }
                )
        })
        .collect();
    let mut data = Data::new(model);
    let zero = DVector::zeros(n);
    let r = rows.len();
    for _ in 0..30 {
        let f = kane::generalized_forces(model, &mut data, &q, &zero, &zero)?.clone();
        let fr = DVector::from_iterator(r, rows.iter().map(|&c| f[c]));
        if fr.amax() < 1e-9 * (1.0 + f.amax()) {
            break;
        }
        let mut jac = nalgebra::DMatrix::zeros(r, unknowns.len());
        for (b, &u) in unknowns.iter().enumerate() {
            let h = 1e-7 * (1.0 + q[u].abs());
            let qu = q[u];
            q[u] = qu + h;
            let fp = kane::generalized_forces(model, &mut data, &q, &zero, &zero)?.clone();
            q[u] = qu - h;
            let fm = kane::generalized_forces(model, &mut data, &q, &zero, &zero)?.clone();
            q[u] = qu;
            for (a, &c) in rows.iter().enumerate() {
                jac[(a, b)] = (fp[c] - fm[c]) / (2.0 * h);
            }
        }
        let dx = jac
            .lu()
            .solve(&(-fr))
            .ok_or(ControlError::SingularEquilibrium)?;
        for (b, &u) in unknowns.iter().enumerate() {
            q[u] += dx[b];
        }
    }
    let f = kane::generalized_forces(model, &mut data, &q, &zero, &zero)?;
    let hold = DVector::from_iterator(map.len(), map.actuated.iter().map(|&c| -f[c]));
    Ok((q, hold))
}

/// Motor-side PD with gravity compensation (see the module docs).
pub struct MotorPd {
    gains: Gains,
    rigid: Model,
    data: Data,
    map: JointMap,
    stiffness: Vec<Option<f64>>,
    zero: DVector<f64>,
    /// Add the static spring deflection to the motor set-point. Default true.
    pub spring_compensation: bool,
}

impl MotorPd {
    /// For the plant `model` with gains [N·m/rad, N·m·s/rad].
    pub fn new(model: &Model, gains: Gains) -> Result<Self, ControlError> {
        let map = JointMap::new(model);
        gains.check(map.len())?;
        let rigid = rigid_model(model, true);
        let data = Data::new(&rigid);
        let n = rigid.dof();
        Ok(MotorPd {
            gains,
            data,
            map: JointMap::new(&rigid),
            stiffness: map.stiffness,
            rigid,
            zero: DVector::zeros(n),
            spring_compensation: true,
        })
    }
}

impl Controller for MotorPd {
    fn name(&self) -> &str {
        "motor_pd"
    }
    fn compute(
        &mut self,
        _t: f64,
        _r: &dyn Reference,
        s: &RefSample,
        m: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        let g = kane::inverse_dynamics(&self.rigid, &mut self.data, &s.q, &self.zero, &self.zero)?;
        let (p, pv) = m.motor_angles();
        for i in 0..self.map.len() {
            let gi = g[self.map.joint[i]];
            let mut qd = s.q[i];
            if self.spring_compensation {
                if let Some(k) = self.stiffness[i] {
                    qd += gi / k;
                }
            }
            out[i] = self.gains.kp[i] * (qd - p[i]) + self.gains.kd[i] * (s.v[i] - pv[i]) + gi;
        }
        Ok(())
    }
}

/// Computed torque on the rigid model (see the module docs).
pub struct ComputedTorque {
    gains: Gains,
    rigid: Model,
    data: Data,
    map: JointMap,
    a_cmd: DVector<f64>,
    p: DVector<f64>,
    pv: DVector<f64>,
}

impl ComputedTorque {
    /// For the plant `model` (its rigid counterpart with rotor armature is the controller's
    /// model), gains of the acceleration loop [1/s², 1/s] (e.g. [`Gains::bandwidth`]).
    pub fn new(model: &Model, gains: Gains) -> Result<Self, ControlError> {
        let rigid = rigid_model(model, true);
        let map = JointMap::new(&rigid);
        gains.check(map.len())?;
        let n = rigid.dof();
        Ok(ComputedTorque {
            gains,
            data: Data::new(&rigid),
            rigid,
            map,
            a_cmd: DVector::zeros(n),
            p: DVector::zeros(n),
            pv: DVector::zeros(n),
        })
    }
}

impl Controller for ComputedTorque {
    fn name(&self) -> &str {
        "computed_torque"
    }
    fn compute(
        &mut self,
        _t: f64,
        _r: &dyn Reference,
        s: &RefSample,
        m: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        let (p, pv) = m.joint_angles();
        for i in 0..self.map.len() {
            let c = self.map.joint[i];
            self.p[c] = p[i];
            self.pv[c] = pv[i];
            self.a_cmd[c] =
                s.a[i] + self.gains.kd[i] * (s.v[i] - pv[i]) + self.gains.kp[i] * (s.q[i] - p[i]);
        }
        let tau =
            kane::inverse_dynamics(&self.rigid, &mut self.data, &self.p, &self.pv, &self.a_cmd)?;
        for i in 0..self.map.len() {
            out[i] = tau[self.map.joint[i]];
        }
        Ok(())
    }
}

/// Elastic-joint feedforward plus motor PD (see the module docs).
pub struct FlexibleFeedforward {
    gains: Gains,
    link: Model,
    data: Data,
    map: JointMap,
    stiffness: Vec<Option<f64>>,
    rotor: Vec<f64>,
    friction: Vec<f64>,
    /// Differentiation step along the reference \[s\]. Default 1e-3.
    pub step: f64,
    s: RefSample,
    motor: RefSample,
    ff: DVector<f64>,
    tau: [DVector<f64>; 3],
}

impl FlexibleFeedforward {
    /// For the plant `model` with motor PD gains [N·m/rad, N·m·s/rad].
    pub fn new(model: &Model, gains: Gains) -> Result<Self, ControlError> {
        let plant = JointMap::new(model);
        gains.check(plant.len())?;
        let link = rigid_model(model, false);
        let map = JointMap::new(&link);
        let mut rotor = Vec::new();
        let mut friction = Vec::new();
        for (_, j) in model.joints() {
            rotor.push(j.drive.reflected_inertia());
            friction.push(j.damping);
        }
        let nj = plant.len();
        Ok(FlexibleFeedforward {
            gains,
            data: Data::new(&link),
            link,
            map,
            stiffness: plant.stiffness,
            rotor,
            friction,
            step: 1e-3,
            s: RefSample::zeros(nj),
            motor: RefSample::zeros(nj),
            ff: DVector::zeros(nj),
            tau: [DVector::zeros(nj), DVector::zeros(nj), DVector::zeros(nj)],
        })
    }

    /// Compute the motor reference and the feedforward torque at `t`; read them with
    /// [`FlexibleFeedforward::motor_reference`] and [`FlexibleFeedforward::feedforward`].
    pub fn update_reference(
        &mut self,
        t: f64,
        reference: &dyn Reference,
    ) -> Result<(), ControlError> {
        let h = self.step;
        let nj = self.map.len();
        for (k, dt) in [-h, 0.0, h].into_iter().enumerate() {
            reference.sample(t + dt, &mut self.s);
            // The link model is rigid: one coordinate per joint.
            let tau = kane::inverse_dynamics(
                &self.link,
                &mut self.data,
                &self.s.q,
                &self.s.v,
                &self.s.a,
            )?;
            for i in 0..nj {
                self.tau[k][i] = tau[self.map.joint[i]];
            }
            if k == 1 {
                self.motor.q.copy_from(&self.s.q);
                self.motor.v.copy_from(&self.s.v);
                self.motor.a.copy_from(&self.s.a);
            }
        }
        for i in 0..nj {
            let (tm, t0, tp) = (self.tau[0][i], self.tau[1][i], self.tau[2][i]);
            if let Some(k) = self.stiffness[i] {
                self.motor.q[i] += t0 / k;
                self.motor.v[i] += (tp - tm) / (2.0 * h * k);
                self.motor.a[i] += (tp - 2.0 * t0 + tm) / (h * h * k);
            }
            self.ff[i] = self.rotor[i] * self.motor.a[i] + self.friction[i] * self.motor.v[i] + t0;
        }
        Ok(())
    }

    /// The motor reference of the last [`FlexibleFeedforward::update_reference`] [rad, rad/s,
    /// rad/s²] (link side).
    pub fn motor_reference(&self) -> &RefSample {
        &self.motor
    }

    /// The feedforward torque of the last update [N·m].
    pub fn feedforward(&self) -> &DVector<f64> {
        &self.ff
    }
}

impl Controller for FlexibleFeedforward {
    fn name(&self) -> &str {
        "flexible_feedforward"
    }
    fn check_sensing(&self, sensing: Sensing) -> Result<(), ControlError> {
        if sensing.has_motor() {
            Ok(())
        } else {
            Err(ControlError::Sensing {
                controller: self.name().into(),
                needs: "motor angles".into(),
                sensing,
            })
        }
    }
    fn compute(
        &mut self,
        t: f64,
        r: &dyn Reference,
        _s: &RefSample,
        m: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        self.update_reference(t, r)?;
        for i in 0..self.map.len() {
            out[i] = self.ff[i]
                + self.gains.kp[i] * (self.motor.q[i] - m.motor_q[i])
                + self.gains.kd[i] * (self.motor.v[i] - m.motor_v[i]);
        }
        Ok(())
    }
}
