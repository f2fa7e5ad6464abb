//! Forward dynamics in `O(N)`: a flexible articulated-body algorithm used as an `M⁻¹` operator.
//!
//! [`forward_dynamics_aba`] returns the same accelerations as [`super::forward_dynamics`] without
//! forming the mass matrix: the right-hand side `f = τ − c − k` comes from the same recursive pass
//! ([`super::generalized_forces`]), and `ẍ = M⁻¹·f` from Featherstone's articulated-body
//! algorithm run at zero velocity (R. Featherstone, *Rigid Body Dynamics Algorithms*, Springer
//! 2008, ch. 7), extended to the modal coordinates of flexible links as in the spatial-operator
//! formulation of Jain and Rodriguez (A. Jain, G. Rodriguez, "Recursive flexible multibody system
//! dynamics using spatial operators", *J. Guidance, Control, and Dynamics* 15(6), 1992; A. Jain,
//! *Robot and Multibody Dynamics: Analysis and Algorithms*, Springer 2011).
//!
//! Structure used. The composite path builds `M = Σ_i J̃_iᵀ M_i J̃_i + rotors`, where
//! `y_i = J̃_i ẋ = (v_i, ω_i, ė_i)` are body `i`'s own speeds (origin velocity and angular
//! velocity in the body frame, and its own modal rates) and `M_i` its `(6 + m_i)²` generalized
//! mass (see `composite.rs`). Those speeds obey the tree recursion
//!
//! ```text
//! y_i = X_i y_p + H_i z_i,    X_i = ┌ Φ_i ┐   (6 + m_i) × (6 + m_p),   H_i = ┌ s_i  0 ┐
//!                                   └  0  ┘                                   └  0   1 ┘
//! ```
//!
//! with `z_i = (θ̇_i, ė_i)` the body's local coordinates (joint rate if any, own modes) and `Φ_i`
//! the `6 × (6 + m_p)` map of the parent's speeds onto the child frame's, including the partials
//! of the joint origin with respect to the parent's modes (second-order foreshortening and twist
//! included: the same `att`, `att_w` as the Jacobians of the composite path). `ẍ = M⁻¹ f`
//! minimizes `½ ẍᵀMẍ − fᵀẍ`, i.e. `Σ_i ½ ÿ_iᵀ M_i ÿ_i + ½ I_r θ̈² − fᵀẍ` under that recursion;
//! eliminating the leaves first gives the inward pass
//!
//! ```text
//! P_i = M_i + Σ_c Φ_cᵀ Pa_c Φ_c,        b_i = Σ_c Φ_cᵀ ba_c
//! D_i = H_iᵀ P_i H_i + rotor,            u_i = f_{z_i} − H_iᵀ b_i
//! Pa_i = [P_i − P_i H_i D_i⁻¹ H_iᵀ P_i]₆ₓ₆,   ba_i = [b_i + P_i H_i D_i⁻¹ u_i]₆
//! ```
//!
//! (only the 6 × 6 block is passed on: `X_i` has no modal rows), and the outward pass from the
//! fixed root (`ÿ_0 = 0`): `a_i = Φ_i ÿ_p`, `z̈_i = D_i⁻¹ (u_i − [P_i H_i]₆ᵀ a_i)`,
//! `ÿ_i = (a_i, 0) + H_i z̈_i`. `D_i` is `(1 + m_i)²`, factored by a small dense Cholesky, so the
//! cost is `O(Σ_i (6 + m_i)³)`: linear in the number of bodies.
//!
//! A body with many modes on the linear kinematics ([`super::MODAL_BLOCK_MIN_MODES`] or more,
//! at most one child) is eliminated instead through its constant modal mass
//! ([`super::aba_modal`]): `O(m_i²)` per body (three triangular solves with a factor computed
//! once) rather than the `(1 + m_i)³` factorization of its `D_i`.
//!
//! A flexible joint's motor coordinate is decoupled in `M` (only its reflected rotor inertia on
//! the diagonal): `ẍ_motor = f_motor / I`. A rigid drive's reflected rotor inertia adds to its
//! joint entry of `D_i`.
//!
//! Prescribed coordinates ([`forward_dynamics_aba_prescribed`]): a prescribed local coordinate
//! is not eliminated; its known acceleration shifts the body's speed by `c_i = H_p z̈_p`, which
//! enters as the bias `b_i + P_i c_i`; the drive force it needs is
//! `H_pᵀ(P_i ÿ_i + b_i) + rotor·z̈_p − f_p` (the residual of its row of `M·ẍ = f`).
//!
//! No heap allocation per call: every work array lives in [`AbaData`], built once per model.

use nalgebra::{DMatrix, DVector, Matrix6, Vector3, Vector6};

use flexkane_integrators::linalg::{cholesky_leading_in_place, cholesky_solve_leading};

use super::aba_modal::{symmetrize, ModalBlock};
use super::data::Data;
use super::dynamics::DynamicsError;
use crate::model::{JointKind, Model};

/// Work arrays of the articulated-body algorithm for one model ([`forward_dynamics_aba`]).
/// Build once with [`AbaData::new`] and reuse.
#[derive(Clone, Debug)]
pub struct AbaData {
    dof: usize,
    bodies: Vec<AbaBody>,
    /// Motor coordinates of flexible joints and their reflected rotor inertias.
    motors: Vec<(usize, f64)>,
    /// Per coordinate: prescribed in the current call.
    prescribed: Vec<bool>,
}

#[derive(Clone, Debug)]
struct AbaBody {
    parent: usize,
    /// Own modes and the parent's modes.
    nm: usize,
    np: usize,
    /// Joint coordinate, motion subspace `s` (linear, angular; body frame), rotor inertia on it.
    joint: Option<(usize, Vector6<f64>, f64)>,
    /// Global index of each local coordinate (joint first, then own modes).
    coords: Vec<usize>,
    /// Local indices free / prescribed in this call.
    free: Vec<usize>,
    pres: Vec<usize>,
    /// Articulated inertia `(6 + nm)²` and bias of the body's own speeds.
    p: DMatrix<f64>,
    b: DVector<f64>,
    /// Bias shifted by the prescribed accelerations: `b + P c`.
    bs: DVector<f64>,
    /// Speed shift of the prescribed local accelerations `c = H_p z̈_p`.
    c: DVector<f64>,
    /// `D` over the free local coordinates (leading block), then its Cholesky factor.
    d: DMatrix<f64>,
    /// Top 6 rows of `P H_f`, one 6-vector per free local coordinate.
    pht: Vec<Vector6<f64>>,
    /// Rows of `D⁻¹ [P H_f]₆ᵀ`, one per free local coordinate.
    x: Vec<Vector6<f64>>,
    /// `u` then `D⁻¹ u` (leading nf entries).
    y: DVector<f64>,
    /// Scratch column `P H_j` (6 + nm).
    col: DVector<f64>,
    /// Columns of the parent-speed map `Φ` (6 × (6 + np)) and of `Pa Φ`.
    phi: Vec<Vector6<f64>>,
    t: Vec<Vector6<f64>>,
    /// Articulated inertia and bias passed to the parent.
    pa: Matrix6<f64>,
    ba: Vector6<f64>,
    /// Accelerations `ÿ` of the body's own speeds (6 + nm).
    acc: DVector<f64>,
    /// The structured elimination of a many-mode linear-kinematics body
    /// ([`super::aba_modal`]), and whether this call uses it (none of its coordinates
    /// prescribed).
    modal: Option<Box<ModalBlock>>,
    structured: bool,
}

impl AbaData {
    /// Allocate the work arrays for `model`.
    pub fn new(model: &Model) -> AbaData {
        let mut motors = Vec::new();
        let bodies = model
            .bodies
            .iter()
            .enumerate()
            .map(|(i, body)| {
                let parent = body.parent.unwrap_or(0);
                let (ms, nm) = if i == 0 { (0, 0) } else { body.mode_coords };
                let np = if i == 0 {
                    0
                } else {
                    model.bodies[parent].mode_coords.1
                };
                let joint = body.joint.as_ref().and_then(|j| {
                    let ir = j.drive.reflected_inertia();
                    if let Some(mc) = body.motor_coord {
                        motors.push((mc, ir));
                    }
                    let jc = body.joint_coord?;
                    let a = j.axis.into_inner();
                    let s = match j.kind {
                        JointKind::Prismatic => Vector6::new(a.x, a.y, a.z, 0.0, 0.0, 0.0),
                        JointKind::Fixed => return None,
                        JointKind::Revolute | JointKind::Continuous => {
                            Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z)
                        }
                    };
                    let rotor = if body.motor_coord.is_none() { ir } else { 0.0 };
                    Some((jc, s, rotor))
                });
                let coords: Vec<usize> = joint
                    .iter()
                    .map(|(jc, _, _)| *jc)
                    .chain(ms..ms + nm)
                    .collect();
                let nz = coords.len();
                let n6 = 6 + nm;
                AbaBody {
                    parent,
                    nm,
                    np,
                    joint,
                    free: Vec::with_capacity(nz),
                    pres: Vec::with_capacity(nz),
                    coords,
                    p: DMatrix::zeros(n6, n6),
                    b: DVector::zeros(n6),
                    bs: DVector::zeros(n6),
                    c: DVector::zeros(n6),
                    d: DMatrix::zeros(nz.max(1), nz.max(1)),
                    pht: vec![Vector6::zeros(); nz],
                    x: vec![Vector6::zeros(); nz],
                    y: DVector::zeros(nz.max(1)),
                    col: DVector::zeros(n6),
                    phi: vec![Vector6::zeros(); 6 + np],
                    t: vec![Vector6::zeros(); 6 + np],
                    pa: Matrix6::zeros(),
                    ba: Vector6::zeros(),
                    acc: DVector::zeros(n6),
                    modal: if i == 0 {
                        None
                    } else {
                        ModalBlock::new(model, i).map(Box::new)
                    },
                    structured: false,
                }
            })
            .collect();
        AbaData {
            dof: model.dof(),
            bodies,
            motors,
            prescribed: vec![false; model.dof()],
        }
    }
}

impl AbaData {
    /// Bodies (indices into `Model::bodies`) eliminated through their constant modal mass when
    /// none of their coordinates is prescribed ([`super::MODAL_BLOCK_MIN_MODES`] modes or more,
    /// linear kinematics, at most one child): their cost per call is `O(m²)` in their `m` modes
    /// (three triangular solves), not `O(m³)`.
    pub fn modal_block_bodies(&self) -> Vec<usize> {
        (0..self.bodies.len())
            .filter(|&i| self.bodies[i].modal.is_some())
            .collect()
    }
}

/// Which forward-dynamics algorithm a simulation uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub enum ForwardPath {
    /// Composite mass matrix and Cholesky ([`super::forward_dynamics`]): O(n³), the fastest for
    /// small models.
    Composite,
    /// The articulated-body recursion ([`forward_dynamics_aba`]): O(N) in the bodies.
    ArticulatedBody,
}

/// Coordinates from which [`ForwardPath::for_model`] picks the articulated-body path. Measured
/// (`benches/dynamics.rs`): a chain of 6 flexible links on flexible joints (36 coordinates) is
/// where the two cross (14.9 µs composite, 13.2 µs ABA); the paper robot from its files with 16
/// modes per direction (70 coordinates) runs 35 µs against 12 µs (its links through
/// [`super::MODAL_BLOCK_MIN_MODES`]), with 6 (30) 6.5 µs against 5.8 µs; the UR5 with flexible links (20)
/// and the paper robot (14–18) are faster by the composite path.
pub const ABA_CROSSOVER_DOF: usize = 32;

impl ForwardPath {
    /// The faster path for `model` by the measured crossover ([`ABA_CROSSOVER_DOF`]).
    pub fn for_model(model: &Model) -> ForwardPath {
        if model.dof() >= ABA_CROSSOVER_DOF {
            ForwardPath::ArticulatedBody
        } else {
            ForwardPath::Composite
        }
    }
}

/// Forward dynamics by the flexible articulated-body algorithm: the accelerations of
/// [`super::forward_dynamics`] (to rounding) in `O(N)` for `N` bodies, into `data.accel`
/// (`data.force` and `data.bias` are filled too; `data.mass` and `data.chol` are not touched).
/// No heap allocation.
pub fn forward_dynamics_aba<'a>(
    model: &Model,
    data: &'a mut Data,
    aba: &mut AbaData,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    forward_dynamics_aba_prescribed(model, data, aba, q, v, tau, &[])
}

/// [`super::forward_dynamics_prescribed`] by the articulated-body algorithm: `prescribed` lists
/// `(coordinate index, acceleration)` (joint, motor or modal coordinates); `data.accel` gets all
/// accelerations and `data.drive` the generalized force each prescribed coordinate needs on top
/// of `tau` (0 on free coordinates). No heap allocation.
pub fn forward_dynamics_aba_prescribed<'a>(
    model: &Model,
    data: &'a mut Data,
    aba: &mut AbaData,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
    prescribed: &[(usize, f64)],
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_inputs(
        model,
        aba,
        &[("q", q), ("v", v), ("tau", tau)],
        prescribed.iter().map(|(c, _)| *c),
        "prescribed coordinate index",
    )?;
    // Right-hand side f = τ − c − k (positions, one recursive pass, elastic forces).
    super::dynamics::rhs(model, data, q, v, tau);
    aba.prescribed.fill(false);
    data.accel.fill(0.0);
    for &(c, a) in prescribed {
        aba.prescribed[c] = true;
        data.accel[c] = a;
    }
    inward(model, data, aba, Passes::Both)?;
    outward(model, data, aba);
    Ok(&data.accel)
}

/// Factor `M(q)` by the recursion for [`aba_mass_solve`]: the positions at `q` and the inward
/// pass of the articulated inertias, with the `held` coordinates' rows and columns of `M`
/// replaced by the identity's (as `sim::RobotSystem` presents a held coordinate to an
/// integrator). No heap allocation.
///
/// # Errors
/// [`DynamicsError::Dimension`] for a `q`, `AbaData` or held index that does not fit the model,
/// [`DynamicsError::NotPositiveDefinite`] for a pivot that is not positive.
pub fn aba_mass_factor(
    model: &Model,
    data: &mut Data,
    aba: &mut AbaData,
    q: &DVector<f64>,
    held: &[usize],
) -> Result<(), DynamicsError> {
    check_inputs(
        model,
        aba,
        &[("q", q)],
        held.iter().copied(),
        "held coordinate index",
    )?;
    super::dynamics::positions(model, data, q)?;
    aba.prescribed.fill(false);
    for &c in held {
        aba.prescribed[c] = true;
    }
    inward(model, data, aba, Passes::Factor)
}

/// `x ← M̂⁻¹ x` for the factor of the last [`aba_mass_factor`] (`M̂`: `M(q)` with the held
/// coordinates' rows and columns replaced by the identity's): one bias pass inward and one
/// outward, `O(N)` in the bodies, without forming `M`. Overwrites `data.force`, `data.accel` and
/// `data.drive`. No heap allocation.
///
/// # Errors
/// [`DynamicsError::Dimension`] for an `x` of the wrong length,
/// [`DynamicsError::NotPositiveDefinite`] for a motor without rotor inertia.
pub fn aba_mass_solve(
    model: &Model,
    data: &mut Data,
    aba: &mut AbaData,
    x: &mut [f64],
) -> Result<(), DynamicsError> {
    if x.len() != aba.dof {
        return Err(DynamicsError::Dimension {
            what: "x",
            got: x.len(),
            expected: aba.dof,
        });
    }
    data.force.as_mut_slice().copy_from_slice(x);
    data.accel.fill(0.0);
    inward(model, data, aba, Passes::Bias)?;
    outward(model, data, aba);
    for (c, xc) in x.iter_mut().enumerate() {
        if !aba.prescribed[c] {
            *xc = data.accel[c];
        }
    }
    Ok(())
}

/// Which parts of the inward pass to run: the articulated inertias (independent of the
/// forces), the biases for `data.force` (after the inertias of the same `q`), or both fused
/// body by body (one sweep, as a forward-dynamics call does).
#[derive(Clone, Copy, PartialEq, Eq)]
enum Passes {
    Factor,
    Bias,
    Both,
}

/// The inward pass from the leaves, for the coordinates `aba.prescribed` (their accelerations in
/// `data.accel`): body masses and parent maps, then per body the elimination of its free local
/// coordinates — the articulated inertia `Pa` (factor) and the bias `ba` for the forces
/// `data.force` (bias) — passed to its parent; and the decoupled motors.
fn inward(
    model: &Model,
    data: &mut Data,
    aba: &mut AbaData,
    passes: Passes,
) -> Result<(), DynamicsError> {
    let (factor, bias) = (passes != Passes::Bias, passes != Passes::Factor);
    let nb = model.bodies.len();
    if factor {
        for i in 1..nb {
            let ab = &mut aba.bodies[i];
            ab.structured = match ab.modal.as_mut() {
                Some(mb) if !ab.coords.iter().any(|&g| aba.prescribed[g]) => {
                    mb.reset_child();
                    true
                }
                _ => false,
            };
            init_body(model, data, ab, i);
        }
    }
    if bias {
        data.drive.fill(0.0);
        for &(mc, ir) in &aba.motors {
            if aba.prescribed[mc] {
                data.drive[mc] = ir * data.accel[mc] - data.force[mc];
            } else if !(ir > 0.0) || !ir.is_finite() {
                return Err(not_pd(model, mc, ir));
            } else {
                data.accel[mc] = data.force[mc] / ir;
            }
        }
        for ab in &mut aba.bodies[1..] {
            ab.b.fill(0.0);
        }
    }
    for i in (1..nb).rev() {
        let ab = &mut aba.bodies[i];
        if factor {
            if ab.structured {
                factor_structured(model, data, ab, i)?;
            } else {
                factor_body(model, &aba.prescribed, ab)?;
            }
        }
        if bias {
            if ab.structured {
                bias_structured(model, data, ab, i);
            } else {
                bias_body(data, ab);
            }
        }
        let parent = ab.parent;
        if parent > 0 {
            let (head, tail) = aba.bodies.split_at_mut(i);
            if factor {
                propagate_inertia(&mut tail[0], &mut head[parent]);
            }
            if bias {
                propagate_bias(&tail[0], &mut head[parent]);
            }
        }
    }
    Ok(())
}

/// The outward pass of the accelerations from the fixed root (after the inward biases).
fn outward(model: &Model, data: &mut Data, aba: &mut AbaData) {
    for i in 1..model.bodies.len() {
        let parent = aba.bodies[i].parent;
        let (head, tail) = aba.bodies.split_at_mut(i);
        let body = &mut tail[0];
        let mut a6 = Vector6::zeros();
        if parent > 0 {
            let pacc = &head[parent].acc;
            for (k, col) in body.phi.iter().enumerate() {
                a6 += col * pacc[k];
            }
        }
        if body.structured {
            accelerate_structured(model, data, body, i, &a6);
        } else {
            accelerate(data, body, &a6);
        }
    }
}

/// The lengths of `vectors`, `aba`'s model and the coordinate `indices` (`index_what`) against
/// `model`.
fn check_inputs(
    model: &Model,
    aba: &AbaData,
    vectors: &[(&'static str, &DVector<f64>)],
    mut indices: impl Iterator<Item = usize>,
    index_what: &'static str,
) -> Result<(), DynamicsError> {
    let n = model.dof();
    for &(what, x) in vectors {
        if x.len() != n {
            return Err(DynamicsError::Dimension {
                what,
                got: x.len(),
                expected: n,
            });
        }
    }
    if aba.dof != n || aba.bodies.len() != model.bodies.len() {
        return Err(DynamicsError::Dimension {
            what: "AbaData (built for another model)",
            got: aba.dof,
            expected: n,
        });
    }
    if let Some(bad) = indices.find(|c| *c >= n) {
        return Err(DynamicsError::Dimension {
            what: index_what,
            got: bad,
            expected: n,
        });
    }
    Ok(())
}

fn not_pd(model: &Model, index: usize, pivot: f64) -> DynamicsError {
    DynamicsError::NotPositiveDefinite {
        index,
        name: model.coordinates.names[index].clone(),
        pivot,
    }
}

/// `P = M_i` (the body's generalized mass, as `composite::assemble` uses it) and the
/// parent-speed map `Φ` (as `composite::jacobians`).
fn init_body(model: &Model, data: &Data, ab: &mut AbaBody, i: usize) {
    let nm = ab.nm;
    let (m, mc, io) = data.rigid[i];
    let fs = data.flex[i].as_ref().filter(|_| nm > 0);
    let (s, istar) = fs.map_or((mc, io), |f| (f.s, f.istar));
    let p = &mut ab.p;
    if ab.structured {
        // Only the 6 × 6 block and the coupling columns are read (`super::aba_modal`).
        p.view_mut((0, 0), (6, 6)).fill(0.0);
    } else {
        p.fill(0.0);
    }
    for r in 0..3 {
        p[(r, r)] = m;
        for c in 0..3 {
            p[(3 + r, 3 + c)] = istar[(r, c)];
        }
    }
    // Linear momentum m v − S×ω, angular S×v + I*ω.
    let sx = super::so3::skew(&s);
    for r in 0..3 {
        for c in 0..3 {
            p[(r, 3 + c)] = -sx[(r, c)];
            p[(3 + r, c)] = sx[(r, c)];
        }
    }
    if let Some(f) = fs {
        for k in 0..nm {
            for r in 0..3 {
                p[(r, 6 + k)] = f.et[k][r];
                p[(6 + k, r)] = f.et[k][r];
                p[(3 + r, 6 + k)] = f.hk[k][r];
                p[(6 + k, 3 + r)] = f.hk[k][r];
            }
            if !ab.structured {
                for j in 0..nm {
                    p[(6 + j, 6 + k)] = f.r[(j, k)];
                }
            }
        }
    }
    // Φ: v_c = Rᵀ(v_p + ω_p × p) + Σ_k Rᵀ(d_k + w_k × slide) ė_k, ω_c = Rᵀ ω_p + Σ_k Rᵀ w_k ė_k.
    let kb = &data.bodies[i];
    let rt = kb.rot.transpose();
    let rpx = -(rt * super::so3::skew(&kb.pos));
    let phi = &mut ab.phi;
    for c in 0..3 {
        let r = rt.column(c);
        phi[c] = Vector6::new(r[0], r[1], r[2], 0.0, 0.0, 0.0);
        let a = rpx.column(c);
        phi[3 + c] = Vector6::new(a[0], a[1], a[2], r[0], r[1], r[2]);
    }
    let na = model.bodies[i].attachment.len().min(ab.np);
    for k in 0..ab.np {
        phi[6 + k] = if k < na {
            let wr = data.att_w[i][k];
            let v: Vector3<f64> = rt * (data.att[i][k] + wr.cross(&kb.slide));
            let w: Vector3<f64> = rt * wr;
            Vector6::new(v.x, v.y, v.z, w.x, w.y, w.z)
        } else {
            Vector6::zeros()
        };
    }
}

/// `P H_j` for local coordinate `j` into `ab.col`.
fn p_h(ab: &mut AbaBody, j: usize) {
    let n6 = 6 + ab.nm;
    match (j, ab.joint) {
        (0, Some((_, s, _))) => {
            for r in 0..n6 {
                let mut x = 0.0;
                for k in 0..6 {
                    x += ab.p[(r, k)] * s[k];
                }
                ab.col[r] = x;
            }
        }
        _ => {
            let k = 6 + j - usize::from(ab.joint.is_some());
            for r in 0..n6 {
                ab.col[r] = ab.p[(r, k)];
            }
        }
    }
}

/// `H_jᵀ g` for local coordinate `j`.
fn h_t(ab: &AbaBody, j: usize, g: &DVector<f64>) -> f64 {
    match (j, ab.joint) {
        (0, Some((_, s, _))) => (0..6).map(|k| s[k] * g[k]).sum(),
        _ => g[6 + j - usize::from(ab.joint.is_some())],
    }
}

/// Rotor inertia on local coordinate `j`.
fn rotor(ab: &AbaBody, j: usize) -> f64 {
    match (j, ab.joint) {
        (0, Some((_, _, ir))) => ir,
        _ => 0.0,
    }
}

/// The inertia part of eliminating body `ab`'s free local coordinates: `D`, its factor,
/// `X = D⁻¹[PH]₆ᵀ` and the articulated inertia `Pa` passed to the parent.
fn factor_body(model: &Model, prescribed: &[bool], ab: &mut AbaBody) -> Result<(), DynamicsError> {
    ab.free.clear();
    ab.pres.clear();
    for (j, &g) in ab.coords.iter().enumerate() {
        if prescribed[g] {
            ab.pres.push(j);
        } else {
            ab.free.push(j);
        }
    }
    let nf = ab.free.len();
    for fb in 0..nf {
        let jb = ab.free[fb];
        p_h(ab, jb);
        ab.pht[fb] = Vector6::from_column_slice(&ab.col.as_slice()[..6]);
        for fa in fb..nf {
            let ja = ab.free[fa];
            let x = h_t(ab, ja, &ab.col);
            ab.d[(fa, fb)] = x;
        }
        ab.d[(fb, fb)] += rotor(ab, jb);
    }
    // Upper triangle (the factorization reads the lower one; keep D symmetric for clarity).
    for fb in 0..nf {
        for fa in fb + 1..nf {
            ab.d[(fb, fa)] = ab.d[(fa, fb)];
        }
    }
    let mut pa: Matrix6<f64> = ab.p.fixed_view::<6, 6>(0, 0).into_owned();
    if nf > 0 {
        cholesky_leading_in_place(&mut ab.d, nf)
            .map_err(|(j, pivot)| not_pd(model, ab.coords[ab.free[j]], pivot))?;
        // X = D⁻¹ [P H_f]₆ᵀ: the two triangular solves with 6-vector entries.
        let stride = ab.d.nrows();
        let l = ab.d.as_slice();
        for f in 0..nf {
            let mut x = ab.pht[f];
            for k in 0..f {
                x -= ab.x[k] * l[f + k * stride];
            }
            ab.x[f] = x / l[f + f * stride];
        }
        for f in (0..nf).rev() {
            let mut x = ab.x[f];
            for k in f + 1..nf {
                x -= ab.x[k] * l[k + f * stride];
            }
            ab.x[f] = x / l[f + f * stride];
        }
        for f in 0..nf {
            pa -= ab.pht[f] * ab.x[f].transpose();
        }
        // Symmetric to rounding; make it exact.
        symmetrize(&mut pa);
    }
    ab.pa = pa;
    Ok(())
}

/// The force part after [`factor_body`]: the prescribed shift `b + P c`, `D⁻¹u` and the bias
/// `ba` passed to the parent.
fn bias_body(data: &Data, ab: &mut AbaBody) {
    let n6 = 6 + ab.nm;
    // Prescribed shift c = H_p z̈_p and the shifted bias b + P c.
    ab.bs.copy_from(&ab.b);
    if !ab.pres.is_empty() {
        ab.c.fill(0.0);
        for &j in &ab.pres {
            let a = data.accel[ab.coords[j]];
            match (j, ab.joint) {
                (0, Some((_, s, _))) => {
                    for r in 0..6 {
                        ab.c[r] += s[r] * a;
                    }
                }
                _ => ab.c[6 + j - usize::from(ab.joint.is_some())] += a,
            }
        }
        for r in 0..n6 {
            let mut x = 0.0;
            for k in 0..n6 {
                x += ab.p[(r, k)] * ab.c[k];
            }
            ab.bs[r] += x;
        }
    }
    let nf = ab.free.len();
    for fb in 0..nf {
        let jb = ab.free[fb];
        ab.y[fb] = data.force[ab.coords[jb]] - h_t(ab, jb, &ab.bs);
    }
    let mut ba: Vector6<f64> = ab.bs.fixed_rows::<6>(0).into_owned();
    if nf > 0 {
        cholesky_solve_leading(&ab.d, &mut ab.y.as_mut_slice()[..nf]);
        for f in 0..nf {
            ba += ab.pht[f] * ab.y[f];
        }
    }
    ab.ba = ba;
}

/// `P_p += Φᵀ Pa Φ` (a structured parent: its 6 × 6 block, and the child's `Pa`, `Pa Φ₆` for
/// its modal block, [`super::aba_modal`]).
fn propagate_inertia(child: &mut AbaBody, parent: &mut AbaBody) {
    if parent.structured {
        let mb = parent
            .modal
            .as_mut()
            .expect("structured body has its modal block");
        let mut phi6 = Matrix6::zeros();
        for c in 0..6 {
            phi6.set_column(c, &child.phi[c]);
        }
        let t = child.pa * phi6;
        let add = phi6.transpose() * t;
        for c in 0..6 {
            for r in 0..6 {
                parent.p[(r, c)] += add[(r, c)];
            }
        }
        mb.c = child.pa;
        mb.cphi6 = t;
        return;
    }
    let w = 6 + child.np;
    for c in 0..w {
        child.t[c] = child.pa * child.phi[c];
    }
    let n = parent.p.nrows();
    let p = parent.p.as_mut_slice();
    for c in 0..w {
        let tc = &child.t[c];
        for r in 0..c {
            let x = child.phi[r].dot(tc);
            p[r + c * n] += x;
            p[c + r * n] += x;
        }
        p[c + c * n] += child.phi[c].dot(tc);
    }
}

/// `b_p += Φᵀ ba` (a structured parent: its first six entries, and the child's `ba`).
fn propagate_bias(child: &AbaBody, parent: &mut AbaBody) {
    let w = if parent.structured { 6 } else { 6 + child.np };
    for c in 0..w {
        parent.b[c] += child.phi[c].dot(&child.ba);
    }
    if parent.structured {
        parent
            .modal
            .as_mut()
            .expect("structured body has its modal block")
            .cb = child.ba;
    }
}

/// [`factor_body`] for a structured body ([`super::aba_modal`]): none of its coordinates is
/// prescribed in this call.
fn factor_structured(
    model: &Model,
    data: &Data,
    ab: &mut AbaBody,
    i: usize,
) -> Result<(), DynamicsError> {
    let p66: Matrix6<f64> = ab.p.fixed_view::<6, 6>(0, 0).into_owned();
    let ms = model.bodies[i].mode_coords.0;
    let joint = ab.joint.as_ref().map(|(_, s, rotor)| (s, *rotor));
    let mb = ab
        .modal
        .as_mut()
        .expect("structured body has its modal block");
    ab.pa = mb.factor(data, i, &p66, joint).map_err(|e| {
        let g = match (e.joint, ab.joint) {
            (true, Some((jc, _, _))) => jc,
            _ => ms,
        };
        not_pd(model, g, e.pivot)
    })?;
    Ok(())
}

/// [`bias_body`] for a structured body.
fn bias_structured(model: &Model, data: &Data, ab: &mut AbaBody, i: usize) {
    let b6: Vector6<f64> = ab.b.fixed_rows::<6>(0).into_owned();
    let (ms, nm) = model.bodies[i].mode_coords;
    let f_joint = ab.joint.map_or(0.0, |(jc, _, _)| data.force[jc]);
    let mb = ab
        .modal
        .as_mut()
        .expect("structured body has its modal block");
    ab.ba = mb.bias(&b6, f_joint, &data.force.as_slice()[ms..ms + nm]);
}

/// [`accelerate`] for a structured body.
fn accelerate_structured(
    model: &Model,
    data: &mut Data,
    ab: &mut AbaBody,
    i: usize,
    a6: &Vector6<f64>,
) {
    let (ms, nm) = model.bodies[i].mode_coords;
    let mb = ab
        .modal
        .as_mut()
        .expect("structured body has its modal block");
    let zj = mb.accelerate(a6, &mut data.accel.as_mut_slice()[ms..ms + nm]);
    for r in 0..6 {
        ab.acc[r] = a6[r];
    }
    if let Some((jc, s, _)) = ab.joint {
        data.accel[jc] = zj;
        for r in 0..6 {
            ab.acc[r] += s[r] * zj;
        }
    }
    for k in 0..nm {
        ab.acc[6 + k] = data.accel[ms + k];
    }
}

/// Outward step of one body given `a = Φ ÿ_p`: its free local accelerations, its speed
/// accelerations `ÿ`, and the drive forces of its prescribed coordinates.
fn accelerate(data: &mut Data, ab: &mut AbaBody, a6: &Vector6<f64>) {
    let n6 = 6 + ab.nm;
    ab.acc.fill(0.0);
    for r in 0..6 {
        ab.acc[r] = a6[r];
    }
    if !ab.pres.is_empty() {
        for r in 0..n6 {
            ab.acc[r] += ab.c[r];
        }
    }
    for f in 0..ab.free.len() {
        let z = ab.y[f] - ab.x[f].dot(a6);
        let j = ab.free[f];
        data.accel[ab.coords[j]] = z;
        match (j, ab.joint) {
            (0, Some((_, s, _))) => {
                for r in 0..6 {
                    ab.acc[r] += s[r] * z;
                }
            }
            _ => ab.acc[6 + j - usize::from(ab.joint.is_some())] += z,
        }
    }
    if !ab.pres.is_empty() {
        // Residual of the prescribed rows: H_pᵀ(P ÿ + b) + rotor·z̈_p − f_p.
        for r in 0..n6 {
            let mut x = ab.b[r];
            for k in 0..n6 {
                x += ab.p[(r, k)] * ab.acc[k];
            }
            ab.col[r] = x;
        }
        for pi in 0..ab.pres.len() {
            let j = ab.pres[pi];
            let g = ab.coords[j];
            data.drive[g] = h_t(ab, j, &ab.col) + rotor(ab, j) * data.accel[g] - data.force[g];
        }
    }
}
