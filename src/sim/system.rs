//! The robot as a [`SecondOrderSystem`] for the integrators crate: `M(q)·v̇ = f(t, q, v)`.
//!
//! Held coordinates (locked motors, prescribed motions) are expressed inside the same form: the
//! row and column of a held coordinate in `M` are replaced by the identity, its entry of `f` by
//! the prescribed acceleration, and the free rows see `f_f − M_fp·a_p`. Every method, explicit,
//! implicit or structural, then integrates the held coordinate exactly along its acceleration.
//!
//! Tangents given analytically (the linear parts that make the system stiff): `K` = joint springs
//! and modal bending stiffness, `C` = spring-parallel joint dampers, URDF joint damping and modal
//! damping. They are constant; the configuration-dependent rest of `−∂f/∂q` (gravity, velocity
//! terms) is left out, which Newton iterations tolerate (simplified Newton).
//!
//! A system borrows its model for the time of a run (`RobotSystem::new(&model)`), or shares it
//! (`RobotSystem::new(Arc::new(model))`, a `RobotSystem<'static>`) when it has to outlive the
//! caller's borrow; both are a [`ModelRef`]. Systems and their inputs are `Send`.

use std::ops::Deref;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use flexkane_integrators::{SecondOrderSystem, SystemError};
use nalgebra::{DMatrix, DVector};

use super::inputs::{TorqueInput, ZeroTorque};
use crate::kane::{self, Data, DynamicsError};
use crate::model::{CoordKind, Model};

/// A prescribed motion of one coordinate: position [rad or m], speed and acceleration at `t`.
pub type Motion = Box<dyn Fn(f64) -> (f64, f64, f64) + Send + Sync>;

/// How a coordinate is held.
pub enum Hold {
    /// Fixed at its initial value (a locked motor: zero speed and acceleration).
    Locked,
    /// Driven along a prescribed motion (a kinematic drive).
    Prescribed(Motion),
}

/// A torque input shared between the system and the sample sink (evaluated at sample times for
/// the outputs, between integrator calls; never locked twice at once). Lock it with [`lock`].
pub type SharedInput<'m> = Arc<Mutex<Box<dyn TorqueInput + 'm>>>;

/// Locks a mutex of the simulation (a [`SharedInput`], a control loop). A panic in an earlier
/// holder does not make it unusable: the data are plain buffers, rewritten at every evaluation.
pub fn lock<T: ?Sized>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// The model a [`RobotSystem`] or a [`Simulator`](super::Simulator) runs: borrowed
/// (`&'m Model`, the usual case) or shared (`Arc<Model>`: a system or simulator that owns what
/// it runs, `'static`, e.g. one kept across calls inside a Python object). Dereferences to the
/// [`Model`]; cloning it copies the reference or the `Arc`, never the model.
#[derive(Clone, Debug)]
pub enum ModelRef<'m> {
    /// Borrowed for `'m`.
    Borrowed(&'m Model),
    /// Shared ownership.
    Shared(Arc<Model>),
}

impl Deref for ModelRef<'_> {
    type Target = Model;
    fn deref(&self) -> &Model {
        match self {
            ModelRef::Borrowed(m) => m,
            ModelRef::Shared(m) => m,
        }
    }
}

impl<'m> From<&'m Model> for ModelRef<'m> {
    fn from(m: &'m Model) -> Self {
        ModelRef::Borrowed(m)
    }
}

impl From<Arc<Model>> for ModelRef<'static> {
    fn from(m: Arc<Model>) -> Self {
        ModelRef::Shared(m)
    }
}

/// The robot model plus its workspace, inputs and held coordinates.
pub struct RobotSystem<'m> {
    model: ModelRef<'m>,
    data: Data,
    tau: DVector<f64>,
    input: SharedInput<'m>,
    held: Vec<(usize, Hold)>,
    held_accel: Vec<(usize, f64)>,
    /// The held coordinates' indices (work array of [`SecondOrderSystem::factor_mass`]).
    held_index: Vec<usize>,
    /// Work vector of [`SecondOrderSystem::mass_times`].
    masked: DVector<f64>,
    stiffness: DMatrix<f64>,
    damping: DMatrix<f64>,
    /// The articulated-body workspace when the accelerations take that path.
    aba: Option<kane::AbaData>,
}

impl<'m> RobotSystem<'m> {
    /// A system with zero torque and nothing held, on a borrowed (`&model`) or shared
    /// (`Arc<Model>`) model.
    pub fn new(model: impl Into<ModelRef<'m>>) -> Self {
        let model = model.into();
        let n = model.dof();
        let (stiffness, damping) = linear_tangents(&model);
        let path = kane::ForwardPath::for_model(&model);
        RobotSystem {
            data: Data::new(&model),
            model,
            tau: DVector::zeros(n),
            input: Arc::new(Mutex::new(Box::new(ZeroTorque))),
            held: Vec::new(),
            held_accel: Vec::with_capacity(n),
            held_index: Vec::with_capacity(n),
            masked: DVector::zeros(n),
            stiffness,
            damping,
            aba: None,
        }
        .with_forward_path(path)
    }

    /// Compute the accelerations by `path` ([`kane::ForwardPath`]); [`RobotSystem::new`] picks
    /// the faster one for the model by the measured crossover ([`kane::ABA_CROSSOVER_DOF`]).
    /// Both give the same accelerations to round-off (`tests/aba.rs`).
    pub fn with_forward_path(mut self, path: kane::ForwardPath) -> Self {
        self.aba = match path {
            kane::ForwardPath::Composite => None,
            kane::ForwardPath::ArticulatedBody => Some(kane::AbaData::new(&self.model)),
        };
        self
    }

    /// The forward-dynamics path the accelerations take.
    pub fn forward_path(&self) -> kane::ForwardPath {
        if self.aba.is_some() {
            kane::ForwardPath::ArticulatedBody
        } else {
            kane::ForwardPath::Composite
        }
    }

    /// Set the torque input.
    pub fn with_input(mut self, input: Box<dyn TorqueInput + 'm>) -> Self {
        self.input = Arc::new(Mutex::new(input));
        self
    }

    /// Replace the torque input in place: the handles given out by [`RobotSystem::input`] see
    /// the new one. (An integrator running on the system has to be told that its right-hand side
    /// stepped: `Driver::input_changed`, which [`Simulator::set_input`](super::Simulator::set_input)
    /// does.)
    pub fn set_input(&mut self, input: Box<dyn TorqueInput + 'm>) {
        *lock(&self.input) = input;
    }

    /// The torque input, shared (for evaluating it at output samples).
    pub fn input(&self) -> SharedInput<'m> {
        Arc::clone(&self.input)
    }

    /// Hold a coordinate (by index).
    pub fn hold(&mut self, coordinate: usize, how: Hold) {
        self.held.retain(|(c, _)| *c != coordinate);
        self.held.push((coordinate, how));
    }

    /// Lock every motor: the motor coordinates of flexible joints and the joint coordinates of
    /// rigid joints (the robot held by its brakes).
    pub fn lock_motors(&mut self) {
        let model = self.model.clone();
        for (i, k) in model.coordinates.kinds.iter().enumerate() {
            let held = match *k {
                CoordKind::Motor { .. } => true,
                CoordKind::Joint { body } => model.bodies[body].motor_coord.is_none(),
                CoordKind::Mode { .. } => false,
            };
            if held {
                self.hold(i, Hold::Locked);
            }
        }
    }

    /// The model.
    pub fn model(&self) -> &Model {
        &self.model
    }

    /// The model as the system holds it (a copy of the reference or of the `Arc`), for code that
    /// keeps it while the system is borrowed mutably.
    pub fn model_ref(&self) -> ModelRef<'m> {
        self.model.clone()
    }

    /// The dynamics workspace (last evaluation's results).
    pub fn data(&self) -> &Data {
        &self.data
    }

    /// The applied generalized forces of the last evaluation.
    pub fn last_tau(&self) -> &DVector<f64> {
        &self.tau
    }

    /// Evaluate the input at (t, q, v) into the internal τ buffer and return it.
    pub fn torques(&mut self, t: f64, q: &DVector<f64>, v: &DVector<f64>) -> &DVector<f64> {
        lock(&self.input).torques(t, q, v, &mut self.tau);
        &self.tau
    }

    /// Held coordinates with their positions and speeds at `t` (for setting initial states).
    pub fn held_state(&self, t: f64) -> Vec<(usize, Option<(f64, f64)>)> {
        self.held
            .iter()
            .map(|(c, h)| match h {
                Hold::Locked => (*c, None),
                Hold::Prescribed(m) => {
                    let (p, s, _) = m(t);
                    (*c, Some((p, s)))
                }
            })
            .collect()
    }

    fn update_held(&mut self, t: f64) {
        self.held_accel.clear();
        for (c, h) in &self.held {
            let a = match h {
                Hold::Locked => 0.0,
                Hold::Prescribed(m) => m(t).2,
            };
            self.held_accel.push((*c, a));
        }
    }

    fn finite(&self, what: &'static str, x: &DVector<f64>) -> Result<(), SystemError> {
        match x.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(i) => Err(SystemError::NonFiniteCoordinate {
                quantity: what,
                coordinate: i,
                name: self.model.coordinates.names[i].clone(),
            }),
        }
    }
}

/// Constant stiffness and damping matrices of the linear elastic parts.
/// A dynamics failure as the integrators see it (the mass matrix's pivot kept typed).
fn system_error(e: DynamicsError) -> SystemError {
    match e {
        DynamicsError::NotPositiveDefinite { index, name, pivot } => {
            SystemError::NotPositiveDefinite { index, name, pivot }
        }
        other => SystemError::InvalidState(other.to_string()),
    }
}

fn linear_tangents(model: &Model) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = model.dof();
    let mut k = DMatrix::zeros(n, n);
    let mut c = DMatrix::zeros(n, n);
    for b in &model.bodies[1..] {
        let Some(j) = &b.joint else { continue };
        match (b.motor_coord, b.joint_coord, j.drive.stiffness) {
            (Some(m), Some(jc), Some(kk)) => {
                for (a, bb, s) in [(jc, jc, 1.0), (m, m, 1.0), (jc, m, -1.0), (m, jc, -1.0)] {
                    k[(a, bb)] += s * kk;
                    c[(a, bb)] += s * j.drive.spring_damping;
                }
                c[(m, m)] += j.damping;
            }
            (_, Some(jc), _) => c[(jc, jc)] += j.damping,
            _ => {}
        }
        let (ms, mn) = b.mode_coords;
        if let Some(modes) = b.modes.as_ref().filter(|_| mn > 0) {
            for r in 0..mn {
                for s in 0..mn {
                    k[(ms + r, ms + s)] += modes.stiffness[(r, s)];
                    c[(ms + r, ms + s)] += modes.damping[(r, s)];
                }
            }
        }
    }
    (k, c)
}

impl SecondOrderSystem for RobotSystem<'_> {
    fn dim(&self) -> usize {
        self.model.dof()
    }

    fn acceleration(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        self.finite("position", q)?;
        self.finite("speed", v)?;
        lock(&self.input).torques(t, q, v, &mut self.tau);
        self.update_held(t);
        let r = if let Some(aba) = self.aba.as_mut() {
            kane::forward_dynamics_aba_prescribed(
                &self.model,
                &mut self.data,
                aba,
                q,
                v,
                &self.tau,
                &self.held_accel,
            )
        } else if self.held.is_empty() {
            kane::forward_dynamics(&self.model, &mut self.data, q, v, &self.tau)
        } else {
            kane::forward_dynamics_prescribed(
                &self.model,
                &mut self.data,
                q,
                v,
                &self.tau,
                &self.held_accel,
            )
        };
        let acc = r.map_err(system_error)?;
        a.copy_from(acc);
        self.finite("acceleration", a)
    }

    fn mass_matrix(
        &mut self,
        _t: f64,
        q: &DVector<f64>,
        m: &mut DMatrix<f64>,
    ) -> Result<(), SystemError> {
        self.finite("position", q)?;
        m.copy_from(kane::mass_matrix(&self.model, &mut self.data, q).map_err(system_error)?);
        for (c, _) in &self.held {
            m.row_mut(*c).fill(0.0);
            m.column_mut(*c).fill(0.0);
            m[(*c, *c)] = 1.0;
        }
        Ok(())
    }

    /// By one recursive pass (`kane::mass_times`), held coordinates presented as in
    /// [`SecondOrderSystem::mass_matrix`] (identity rows and columns).
    fn mass_times(
        &mut self,
        _t: f64,
        q: &DVector<f64>,
        x: &DVector<f64>,
        out: &mut DVector<f64>,
    ) -> Result<bool, SystemError> {
        self.finite("position", q)?;
        if self.held.is_empty() {
            out.copy_from(
                kane::mass_times(&self.model, &mut self.data, q, x).map_err(system_error)?,
            );
            return Ok(true);
        }
        // M̂x: the held entries of x do not act on the free rows; the held rows are x's own.
        self.masked.copy_from(x);
        for (c, _) in &self.held {
            self.masked[*c] = 0.0;
        }
        out.copy_from(
            kane::mass_times(&self.model, &mut self.data, q, &self.masked).map_err(system_error)?,
        );
        for (c, _) in &self.held {
            out[*c] = x[*c];
        }
        Ok(true)
    }

    /// On the articulated-body path (`kane::ForwardPath::ArticulatedBody`): the recursion's
    /// factorization (`kane::aba_mass_factor`), held coordinates presented as in
    /// [`SecondOrderSystem::mass_matrix`]; the composite path forms M instead.
    fn factor_mass(&mut self, _t: f64, q: &DVector<f64>) -> Result<bool, SystemError> {
        if self.aba.is_none() {
            return Ok(false);
        }
        self.finite("position", q)?;
        let aba = self.aba.as_mut().expect("checked above");
        self.held_index.clear();
        self.held_index.extend(self.held.iter().map(|(c, _)| *c));
        kane::aba_mass_factor(&self.model, &mut self.data, aba, q, &self.held_index)
            .map_err(system_error)?;
        Ok(true)
    }

    fn solve_mass(&mut self, x: &mut [f64]) -> Result<(), SystemError> {
        let aba = self
            .aba
            .as_mut()
            .ok_or_else(|| SystemError::InvalidState("solve_mass on the composite path".into()))?;
        kane::aba_mass_solve(&self.model, &mut self.data, aba, x).map_err(system_error)
    }

    fn force(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        self.finite("position", q)?;
        self.finite("speed", v)?;
        lock(&self.input).torques(t, q, v, &mut self.tau);
        f.copy_from(
            kane::generalized_forces(&self.model, &mut self.data, q, v, &self.tau)
                .map_err(system_error)?,
        );
        if !self.held.is_empty() {
            self.update_held(t);
            // f_f −= M_fp a_p; f_p = a_p.
            kane::mass_matrix(&self.model, &mut self.data, q).map_err(system_error)?;
            for &(c, ap) in &self.held_accel {
                if ap != 0.0 {
                    for i in 0..f.len() {
                        f[i] -= self.data.mass[(i, c)] * ap;
                    }
                }
            }
            for &(c, ap) in &self.held_accel {
                f[c] = ap;
            }
        }
        self.finite("generalized force", f)
    }

    /// By one inverse-dynamics pass (`kane::inverse_dynamics`, no M formed or factored):
    /// `τ_id(q, v, â) − τ(t, q, v)`, where `â` is `a` with each held coordinate's own
    /// acceleration (zero when locked) in its entry; a held coordinate's row is `a_c − â_c`, as
    /// in the identity rows of [`SecondOrderSystem::mass_matrix`].
    fn residual(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &DVector<f64>,
        r: &mut DVector<f64>,
    ) -> Result<bool, SystemError> {
        self.finite("position", q)?;
        self.finite("speed", v)?;
        self.finite("acceleration", a)?;
        lock(&self.input).torques(t, q, v, &mut self.tau);
        let accel = if self.held.is_empty() {
            a
        } else {
            self.update_held(t);
            self.masked.copy_from(a);
            for &(c, ac) in &self.held_accel {
                self.masked[c] = ac;
            }
            &self.masked
        };
        let id = kane::inverse_dynamics(&self.model, &mut self.data, q, v, accel)
            .map_err(system_error)?;
        r.copy_from(id);
        *r -= &self.tau;
        if !self.held.is_empty() {
            for &(c, ac) in &self.held_accel {
                r[c] = a[c] - ac;
            }
        }
        self.finite("residual", r)?;
        Ok(true)
    }

    fn tangent_stiffness(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        k: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        k.copy_from(&self.stiffness);
        for (c, _) in &self.held {
            k.row_mut(*c).fill(0.0);
            k.column_mut(*c).fill(0.0);
        }
        Ok(true)
    }

    fn tangent_damping(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        c: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        c.copy_from(&self.damping);
        for (h, _) in &self.held {
            c.row_mut(*h).fill(0.0);
            c.column_mut(*h).fill(0.0);
        }
        Ok(true)
    }

    /// The tangents hold the linear elastic parts only (joint springs and dampers, modal
    /// stiffness and damping), not gravity, velocity or geometric-stiffening terms.
    fn tangents_are_exact(&self) -> bool {
        false
    }
}
