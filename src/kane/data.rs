//! [`Data`]: every work array and result of the dynamics algorithms, built once from a
//! [`Model`] and reused (no heap allocation per evaluation).

use nalgebra::{DMatrix, DVector, Isometry3, Matrix3, Translation3, UnitQuaternion, Vector3};

use super::beam::FlexState;
use crate::model::{AxialRow, Model};

/// Per-body quantities of the last kinematics pass. Frames: "parent" is the parent body frame,
/// "body" this body's frame.
#[derive(Clone, Debug, Default)]
pub struct BodyKinematics {
    /// Rotation of the body frame in the parent frame (`R_{i}^{i-1}` of eq. 4).
    pub rot: Matrix3<f64>,
    /// Position of the body origin in the parent frame \[m\] (`p_i^{i-1}` of eq. 4, including the
    /// parent's elastic displacement at the attachment point).
    pub pos: Vector3<f64>,
    /// Rotation of the deformed joint-origin frame in the parent frame (`exp(φ_a)·R_origin`).
    pub(crate) origin_rot: Matrix3<f64>,
    /// Left Jacobian of the attachment's elastic rotation.
    pub(crate) jl: Matrix3<f64>,
    /// The coefficients of `J̇_l·φ̇` at `phi_a` (`so3::exp_and_left_jacobian`).
    pub(crate) jl_coefficients: [f64; 3],
    /// Elastic rotation vector at the attachment \[rad\], parent frame.
    pub(crate) phi_a: Vector3<f64>,
    /// Axis of the attachment's twist, `exp(φ_a)·a`, parent frame (zero without twist).
    pub(crate) twist_axis: Vector3<f64>,
    /// Prismatic offset `C·s·θ` in the parent frame \[m\].
    pub(crate) slide: Vector3<f64>,
    /// Rotation of the body frame in the world frame.
    pub rot_world: Matrix3<f64>,
    /// Position of the body origin in the world frame \[m\].
    pub pos_world: Vector3<f64>,
    /// Angular velocity [rad/s], body frame.
    pub omega: Vector3<f64>,
    /// Velocity of the body origin [m/s], body frame.
    pub vel: Vector3<f64>,
    /// Angular acceleration [rad/s²], body frame.
    pub alpha: Vector3<f64>,
    /// Acceleration of the body origin minus gravity [m/s²], body frame (eq. 16, `a⁰ = −g`).
    pub acc: Vector3<f64>,
    /// Inertia force of the subtree rooted here \[N\], body frame (Kane's `F*`, positive as m·a).
    pub force: Vector3<f64>,
    /// Inertia torque of the subtree about the body origin [N·m], body frame.
    pub torque: Vector3<f64>,
}

/// Workspace of the dynamics algorithms for one model. Build with [`Data::new`]; every
/// algorithm in [`crate::kane`] writes its result here and returns a reference to it.
///
/// It also keeps the last position pass (body frames and the beams' configuration-dependent
/// sums, a third of an inverse-dynamics call on the paper robot): an algorithm called at the
/// same coordinates `q` as the one before, bit for bit, skips it, with results identical to a
/// fresh `Data`'s. A benchmark of one call at a fixed state calls
/// [`Data::invalidate_positions`] before each call to time the whole of it.
#[derive(Clone, Debug)]
pub struct Data {
    /// Per-body kinematics and subtree wrenches (index = body index).
    pub bodies: Vec<BodyKinematics>,
    /// Mass matrix `M(x)` [SI, mixed], written by [`crate::kane::mass_matrix`] and
    /// [`crate::kane::forward_dynamics`].
    pub mass: DMatrix<f64>,
    /// Cholesky factor (lower) of the mass matrix, written by [`crate::kane::forward_dynamics`].
    pub chol: DMatrix<f64>,
    /// Right-hand side `f(x, ẋ, τ, t)` of `M·ẍ = f`.
    pub force: DVector<f64>,
    /// Generalized accelerations `ẍ` from [`crate::kane::forward_dynamics`].
    pub accel: DVector<f64>,
    /// Velocity-dependent and gravity generalized inertia forces (`M·ẍ + bias` = inertia side).
    pub bias: DVector<f64>,
    /// Result of [`crate::kane::inverse_dynamics`]: the generalized forces producing `ẍ`.
    pub tau: DVector<f64>,
    /// Drive forces of [`crate::kane::forward_dynamics_prescribed`]: the generalized force each
    /// prescribed coordinate needs to follow its motion (0 on free coordinates).
    pub drive: DVector<f64>,
    /// Scratch for the prescribed-motion solve.
    pub(crate) rhs: DVector<f64>,
    pub(crate) free: Vec<usize>,
    pub(crate) prescribed: Vec<bool>,
    /// Partial velocities of each body (6 × dof; rows: linear, angular; body frame).
    pub(crate) jac: Vec<DMatrix<f64>>,
    /// Per body: the coordinates that move its frame (ancestors' joints and modes, own joint).
    pub(crate) support: Vec<Vec<usize>>,
    /// Coordinates of the last position pass.
    pub(crate) q: DVector<f64>,
    /// Whether the position-pass results held here (body frames, attachment partials, the
    /// beams' modal sums) are those of `q`: [`crate::kane::rnea`]'s position pass then returns
    /// at once for the same coordinates, bit for bit (an inverse-dynamics pass after a mass
    /// matrix at the same configuration, or the force after the mass matrix in one iteration of
    /// a structural method, pays for one position pass).
    pub(crate) positions_valid: bool,
    /// Scratch: output of one recursive pass.
    pub(crate) pass: DVector<f64>,
    /// Scratch vectors (zeros / unit vectors).
    pub(crate) zero: DVector<f64>,
    pub(crate) unit: DVector<f64>,
    /// Per body: mass \[kg\], first moment m·c [kg·m], inertia about the origin [kg·m²].
    pub(crate) rigid: Vec<(f64, Vector3<f64>, Matrix3<f64>)>,
    /// Per body with a flexible parent: `H(x_a) = ∫_0^{x_a} φ_j' φ_k' dx` of the parent's modes.
    pub(crate) geo_attach: Vec<Option<DMatrix<f64>>>,
    /// Per body on a parent with the exact kinematics: the weights of `∫₀^{x_a}` on the
    /// parent's [`crate::model::AxialRule`].
    pub(crate) axial_attach: Vec<Option<AxialRow>>,
    /// Scratch: the exact attachment's `∂u(x_a)/∂e_k` (the most modes of any body).
    pub(crate) axial_partials: Vec<f64>,
    /// Per flexible body: its configuration-dependent modal sums (position pass).
    pub(crate) flex: Vec<Option<FlexState>>,
    /// Per body: partial velocity of its joint origin with respect to each parent mode, parent
    /// frame (the `attachment` displacement, with the foreshortening's `−a (H(x_a) e)_k` for a
    /// second-order parent).
    pub(crate) att: Vec<Vec<Vector3<f64>>>,
    /// Per body: partial of the attachment's elastic rotation vector with respect to each parent
    /// mode (`∂φ_a/∂e_k`, parent frame): the linear `r_k`, or for a second-order parent that of the
    /// tangent angle `φ_a = (1 + |φ_lin|²/6) φ_lin` (asin to third order).
    pub(crate) att_rot: Vec<Vec<Vector3<f64>>>,
    /// Per body: `(φ_lin, g, h)` of the attachment rotation's second derivatives (see
    /// [`super::beam::tangent_angle`]).
    pub(crate) att_curv: Vec<(Vector3<f64>, f64, f64)>,
    /// Per body on a second-order parent that bends in both directions: the twist tensor
    /// `K(x_a)` of [`crate::model::BeamModes::twist_to`] at the attachment.
    pub(crate) twist_attach: Vec<Option<DMatrix<f64>>>,
    /// Per body: `∂β/∂e_k = (K e)_k` of the attachment's twist [rad] (zero without twist).
    pub(crate) att_twist: Vec<Vec<f64>>,
    /// Per body: partial angular velocity of the joint-origin frame with respect to each parent
    /// mode [rad/s per unit ė_k], parent frame: `J_l(φ_a)·∂φ_a/∂e_k + exp(φ_a)·a (K e)_k`.
    pub(crate) att_w: Vec<Vec<Vector3<f64>>>,
}

impl Data {
    /// Allocate the workspace for `model`.
    pub fn new(model: &Model) -> Data {
        let n = model.dof();
        let rigid = model
            .bodies
            .iter()
            .map(|b| {
                (
                    b.inertia.mass,
                    b.inertia.com * b.inertia.mass,
                    b.inertia.inertia_origin(),
                )
            })
            .collect();
        // The modes of each body's flexible parent, and where on it the body attaches.
        let on_parent = |b: &crate::model::Body| {
            let modes = model.bodies[b.parent?].modes.as_ref()?;
            Some((modes, b.attachment_x))
        };
        let geo_attach = model
            .bodies
            .iter()
            .map(|b| on_parent(b).map(|(modes, x)| modes.geo_unit_to(x)))
            .collect();
        let axial_attach = model
            .bodies
            .iter()
            .map(|b| {
                let (modes, x) = on_parent(b)?;
                modes.is_exact().then(|| modes.axial.row(x))
            })
            .collect();
        let most_modes = model
            .bodies
            .iter()
            .map(|b| b.mode_coords.1)
            .max()
            .unwrap_or(0);
        let flex = model
            .bodies
            .iter()
            .map(|b| {
                b.modes
                    .as_ref()
                    .filter(|_| b.mode_coords.1 > 0)
                    .map(FlexState::new)
            })
            .collect();
        let att = model
            .bodies
            .iter()
            .map(|b| b.attachment.iter().map(|(d, _)| *d).collect())
            .collect();
        let att_rot: Vec<Vec<Vector3<f64>>> = model
            .bodies
            .iter()
            .map(|b| b.attachment.iter().map(|(_, r)| *r).collect())
            .collect();
        let twist_attach = model
            .bodies
            .iter()
            .map(|b| {
                let parent = b.parent?;
                let modes = model.bodies[parent].modes.as_ref()?;
                let k = modes.twist_to(b.attachment_x);
                k.iter().any(|x| *x != 0.0).then_some(k)
            })
            .collect();
        let att_twist = model
            .bodies
            .iter()
            .map(|b| vec![0.0; b.attachment.len()])
            .collect();
        Data {
            att_w: att_rot.clone(),
            twist_attach,
            att_twist,
            flex,
            att,
            att_rot,
            att_curv: vec![(Vector3::zeros(), 0.0, 0.0); model.bodies.len()],
            bodies: vec![
                BodyKinematics {
                    rot: Matrix3::identity(),
                    origin_rot: Matrix3::identity(),
                    jl: Matrix3::identity(),
                    rot_world: Matrix3::identity(),
                    ..Default::default()
                };
                model.bodies.len()
            ],
            mass: DMatrix::zeros(n, n),
            chol: DMatrix::zeros(n, n),
            force: DVector::zeros(n),
            accel: DVector::zeros(n),
            bias: DVector::zeros(n),
            tau: DVector::zeros(n),
            pass: DVector::zeros(n),
            q: DVector::zeros(n),
            positions_valid: false,
            jac: vec![DMatrix::zeros(6, n); model.bodies.len()],
            support: supports(model),
            drive: DVector::zeros(n),
            rhs: DVector::zeros(n),
            free: Vec::with_capacity(n),
            prescribed: vec![false; n],
            zero: DVector::zeros(n),
            unit: DVector::zeros(n),
            rigid,
            geo_attach,
            axial_attach,
            axial_partials: vec![0.0; most_modes],
        }
    }

    /// Forgets the kept position pass: the next algorithm recomputes it even at the same `q`
    /// (for timing one whole call at a fixed state; results do not depend on it).
    pub fn invalidate_positions(&mut self) {
        self.positions_valid = false;
    }

    /// True when this workspace was built for a model with `model`'s structure (bodies,
    /// coordinates, modes per body): every algorithm of [`crate::kane`] that takes a `Data`
    /// checks it and returns [`crate::kane::DynamicsError::DataMismatch`] otherwise.
    pub fn fits(&self, model: &Model) -> bool {
        self.bodies.len() == model.bodies.len()
            && self.mass.nrows() == model.dof()
            && self.flex.iter().zip(&model.bodies).all(|(f, b)| {
                f.as_ref().map_or(0, |f| f.et.len())
                    == b.modes.as_ref().map_or(0, |_| b.mode_coords.1)
            })
    }

    /// World pose of body `i`'s frame after the last kinematics pass.
    pub fn pose_world(&self, i: usize) -> Isometry3<f64> {
        let b = &self.bodies[i];
        let rot = nalgebra::Rotation3::from_matrix_unchecked(b.rot_world);
        Isometry3::from_parts(
            Translation3::from(b.pos_world),
            UnitQuaternion::from_rotation_matrix(&rot),
        )
    }
}

/// For each body, the coordinates that move its frame, ascending.
fn supports(model: &Model) -> Vec<Vec<usize>> {
    let mut out: Vec<Vec<usize>> = vec![Vec::new(); model.bodies.len()];
    for i in 1..model.bodies.len() {
        let b = &model.bodies[i];
        let p = b.parent.unwrap_or(0);
        let mut s = out[p].clone();
        let (ps, pn) = model.bodies[p].mode_coords;
        s.extend(ps..ps + pn);
        s.extend(b.joint_coord);
        s.sort_unstable();
        out[i] = s;
    }
    out
}
