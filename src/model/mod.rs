//! The immutable robot [`Model`]: a tree of bodies joined by rigid or flexible joints, some bodies
//! carrying a flexible beam, plus the named coordinate layout every output of flexkane uses.
//!
//! A `Model` is made once by [`ModelBuilder`] (programmatically, or by the URDF loader in
//! [`crate::io`]) and never changes afterwards; everything that changes per evaluation lives in
//! [`crate::kane::Data`].
//!
//! # Frames
//! - Every body has a *body frame*: the URDF frame of its link (after fixed joints have been merged
//!   into it). The root body (index 0) is fixed to the world; its frame is the world frame.
//! - A joint's *origin* is the pose of the child body frame in the parent body frame at zero joint
//!   coordinate and zero deformation of the parent (the paper's `dH_{i-1}` and `Hb_i` folded into one
//!   constant, eq. 1). The joint motion (`HH_i(θ_i)`) is a rotation about, or a translation along,
//!   the joint axis expressed in the child body frame.
//! - A flexible body carries a [`Beam`]: its neutral axis starts at `Beam::origin` and runs along the
//!   beam frame's x axis; the beam frame is the body frame turned by `Beam::rotation` (the paper's
//!   `(X_b Y_b Z_b)_i`). Bending directions y and z are the beam frame's y and z axes.
//!
//! # Coordinates
//! See [`CoordinateLayout`]: motor coordinates first, then joint coordinates in tree order, then
//! modal coordinates body by body (the paper's eqs. 7–9).

pub mod axial;
mod builder;
mod coordinates;
pub mod geometry;
pub mod modal;
mod scale;

pub use axial::{AxialRow, AxialRule};
pub use builder::{line_mass_inertia, BodySpec, ModelBuilder};
pub use coordinates::{CoordKind, CoordinateLayout};
pub use geometry::{GeometryModel, GeometryObject, GeometryRole, Shape};
pub use modal::{
    AxisPoint, BeamKinematics, BeamModes, CrossBlock, ModeFunction, ModeShape, QuarticForms,
    TipLoad,
};
pub use scale::{RIGID_STATE_SCALE, STANDARD_GRAVITY};

use nalgebra::{Isometry3, Matrix3, Unit, Vector3};
use serde::Serialize;

/// Kind of motion a joint allows.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum JointKind {
    /// Rotation about the axis, with position limits \[rad\].
    Revolute,
    /// Rotation about the axis without position limits \[rad\].
    Continuous,
    /// Translation along the axis \[m\].
    Prismatic,
    /// No motion and no coordinate. Fixed joints on rigid parents are merged by the loader; a
    /// fixed child of a *flexible* link stays a body of its own so that it rides on the deflected
    /// beam (a payload or tool at a flexible link's tip).
    Fixed,
}

impl JointKind {
    /// True for revolute and continuous joints.
    pub fn is_rotational(self) -> bool {
        matches!(self, JointKind::Revolute | JointKind::Continuous)
    }
}

/// URDF `<limit>` values. Units: \[rad\] or \[m\] for positions, [rad/s] or [m/s] for velocity,
/// [N·m] or \[N\] for effort. Missing values are `None`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct JointLimits {
    /// Lower position limit.
    pub lower: Option<f64>,
    /// Upper position limit.
    pub upper: Option<f64>,
    /// Maximum actuator effort (absolute value), link side.
    pub effort: Option<f64>,
    /// Maximum joint speed (absolute value).
    pub velocity: Option<f64>,
}

/// The drive of a joint: gearbox, rotor and (for a flexible joint) the torsional spring of the
/// paper's §1.1 between motor and link.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Drive {
    /// Gear ratio `N` [-]: rotor angle = N · motor coordinate. Negative values reverse the direction.
    /// Default 1.
    pub gear_ratio: f64,
    /// Rotor inertia `I_r` about the rotor axis [kg·m²]. Default 0.
    pub rotor_inertia: f64,
    /// Joint stiffness `k` [N·m/rad] (or [N/m] for a prismatic joint). `None`: the joint is rigid.
    pub stiffness: Option<f64>,
    /// Damping parallel to the spring [N·m·s/rad]. Only meaningful with a stiffness. Default 0.
    pub spring_damping: f64,
}

impl Default for Drive {
    fn default() -> Self {
        Drive {
            gear_ratio: 1.0,
            rotor_inertia: 0.0,
            stiffness: None,
            spring_damping: 0.0,
        }
    }
}

impl Drive {
    /// True when the joint has a torsional spring, i.e. a separate motor coordinate.
    pub fn is_flexible(&self) -> bool {
        self.stiffness.is_some()
    }

    /// Rotor inertia reflected to the link side, `I_r · N²` [kg·m²] (eq. 35).
    pub fn reflected_inertia(&self) -> f64 {
        self.rotor_inertia * self.gear_ratio * self.gear_ratio
    }
}

/// A `<mimic>` relation read from the URDF. flexkane keeps the mimicking joint's own coordinate
/// (as Pinocchio does); the relation is informational.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Mimic {
    /// Name of the joint being mimicked.
    pub joint: String,
    /// `q = multiplier · q_joint + offset`.
    pub multiplier: f64,
    /// Offset \[rad\] or \[m\].
    pub offset: f64,
}

/// A moving joint between a parent body and its child body.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Joint {
    /// URDF joint name.
    pub name: String,
    /// Revolute, continuous or prismatic.
    pub kind: JointKind,
    /// Pose of the child body frame in the parent body frame at zero coordinate (undeformed parent).
    #[serde(skip)]
    pub origin: Isometry3<f64>,
    /// Unit axis in the child body frame.
    #[serde(skip)]
    pub axis: Unit<Vector3<f64>>,
    /// `<limit>` values.
    pub limits: JointLimits,
    /// URDF `<dynamics damping>`: viscous friction [N·m·s/rad]. Applied to the motor coordinate of
    /// a flexible joint (friction sits in the drive), to the joint coordinate of a rigid one.
    pub damping: f64,
    /// URDF `<dynamics friction>` [N·m] (read, not used by the dynamics yet).
    pub friction: f64,
    /// Gearbox, rotor and spring.
    pub drive: Drive,
    /// `<mimic>` relation, if any.
    pub mimic: Option<Mimic>,
}

/// Rigid-body inertia of a body in its body frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RigidInertia {
    /// Mass \[kg\].
    pub mass: f64,
    /// Centre of mass in the body frame \[m\].
    pub com: Vector3<f64>,
    /// Inertia tensor about the centre of mass, axes of the body frame [kg·m²].
    pub inertia_com: Matrix3<f64>,
}

impl RigidInertia {
    /// A massless frame.
    pub fn zero() -> Self {
        RigidInertia {
            mass: 0.0,
            com: Vector3::zeros(),
            inertia_com: Matrix3::zeros(),
        }
    }

    /// Inertia tensor about the body-frame origin [kg·m²] (parallel-axis theorem).
    pub fn inertia_origin(&self) -> Matrix3<f64> {
        let c = self.com;
        self.inertia_com + self.mass * (Matrix3::identity() * c.dot(&c) - c * c.transpose())
    }

    /// This inertia expressed in another frame: `pose` is the pose of this inertia's frame in the
    /// target frame.
    pub fn transformed(&self, pose: &Isometry3<f64>) -> Self {
        let r = pose.rotation.to_rotation_matrix();
        RigidInertia {
            mass: self.mass,
            com: pose
                .transform_point(&nalgebra::Point3::from(self.com))
                .coords,
            inertia_com: r.matrix() * self.inertia_com * r.matrix().transpose(),
        }
    }

    /// Sum of two inertias given in the same frame (combined about the combined centre of mass).
    pub fn combined(&self, other: &Self) -> Self {
        let m = self.mass + other.mass;
        if m <= 0.0 {
            return RigidInertia {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia_com: self.inertia_com + other.inertia_com,
            };
        }
        let com = (self.mass * self.com + other.mass * other.com) / m;
        let shift = |i: &RigidInertia| {
            let d = i.com - com;
            i.inertia_com + i.mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose())
        };
        RigidInertia {
            mass: m,
            com,
            inertia_com: shift(self) + shift(other),
        }
    }
}

/// Elastic data of a flexible link: an Euler–Bernoulli beam (paper §1.2) described by assumed
/// modes in its two bending directions.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Beam {
    /// Length `L` \[m\] of the neutral axis.
    pub length: f64,
    /// Start of the neutral axis in the body frame \[m\].
    #[serde(skip)]
    pub origin: Vector3<f64>,
    /// Rotation from the beam frame to the body frame: its first column is the neutral axis, the
    /// second and third the bending directions y and z (body-frame components).
    #[serde(skip)]
    pub rotation: nalgebra::Rotation3<f64>,
    /// Flexural rigidity `EI` for bending in y (deflection along beam y) [N·m²].
    pub flexural_rigidity_y: f64,
    /// Flexural rigidity `EI` for bending in z [N·m²].
    pub flexural_rigidity_z: f64,
    /// Mass per unit length `ρA` of the beam [kg/m].
    pub mass_per_length: f64,
    /// Number of assumed modes for deflection along y.
    pub modes_y: usize,
    /// Number of assumed modes for deflection along z.
    pub modes_z: usize,
    /// Shape functions used.
    pub mode_shape: ModeShape,
    /// Tip mass \[kg\] the `clamped-mass` shapes are built for; `None`: the mass of all the
    /// bodies outboard of the link (lumped at its tip).
    pub tip_mass: Option<f64>,
    /// Tip rotary inertia \[kg·m²\] the `clamped-mass` shapes are built for, about each bending
    /// rotation axis through the tip; `None`: that of the outboard bodies about the tip (per
    /// bending direction), averaged over the angles of the revolute joints between them and the
    /// tip, without the inertia about the axis of a joint with a rigid drive (which passes no
    /// moment about its axis).
    pub tip_inertia: Option<f64>,
    /// Modal damping ratio ζ [-] applied to every mode (at each mode's own frequency, clamped-free
    /// or clamped-mass). Default 0.
    pub damping_ratio: f64,
    /// Whether the motion-induced geometric stiffness of the axial inertial load is added as a
    /// separate term. Used with `kinematics: linear` only: the exact and second-order kinematics
    /// have the geometric stiffness built in.
    pub geometric_stiffening: bool,
    /// Beam kinematics: exact (the default), second-order (foreshortening to second order) or
    /// the paper's linear one.
    pub kinematics: BeamKinematics,
}

impl Beam {
    /// Total number of modal coordinates.
    pub fn n_modes(&self) -> usize {
        self.modes_y + self.modes_z
    }
}

/// One moving (or root) body of the tree, after fixed joints have been merged.
#[derive(Clone, Debug)]
pub struct Body {
    /// Name of the URDF link whose frame is the body frame.
    pub name: String,
    /// Index of the parent body, `None` for the root (index 0).
    pub parent: Option<usize>,
    /// The joint from the parent; `None` for the root.
    pub joint: Option<Joint>,
    /// Rigid-body inertia (all merged links) in the body frame.
    pub inertia: RigidInertia,
    /// Elastic data, for a flexible link.
    pub beam: Option<Beam>,
    /// Precomputed modal integrals of the beam, expressed in the body frame (same index as `beam`).
    pub modes: Option<BeamModes>,
    /// URDF links merged into this body through fixed joints, with their pose in the body frame
    /// (the body's own link is first, with the identity).
    pub links: Vec<(String, Isometry3<f64>)>,
    /// Indices of the child bodies.
    pub children: Vec<usize>,
    /// Where this body's joint sits on the parent's beam, when the parent is flexible: for each
    /// parent mode, the elastic displacement [m per unit modal coordinate] and rotation vector
    /// [rad per unit modal coordinate] of the joint origin, in the parent body frame.
    pub attachment: Vec<(Vector3<f64>, Vector3<f64>)>,
    /// Position of the joint origin along the parent's neutral axis \[m\] (clamped to [0, L]); 0
    /// when the parent is rigid.
    pub attachment_x: f64,
    /// Index of the joint coordinate (`None` for the root and for a fixed joint).
    pub joint_coord: Option<usize>,
    /// Index of the motor coordinate of a flexible joint.
    pub motor_coord: Option<usize>,
    /// First modal coordinate index and count (count 0 for a rigid link).
    pub mode_coords: (usize, usize),
}

/// A robot model: the tree of bodies and the coordinate layout. Immutable once built.
#[derive(Clone, Debug)]
pub struct Model {
    /// Robot name (URDF `<robot name>`).
    pub name: String,
    /// Bodies in topological order: every parent comes before its children; body 0 is the root.
    pub bodies: Vec<Body>,
    /// Names and kinds of the generalized coordinates.
    pub coordinates: CoordinateLayout,
    /// Gravitational acceleration in the world (root) frame [m/s²]. Default (0, 0, −9.81).
    pub gravity: Vector3<f64>,
}

impl Model {
    /// Number of generalized coordinates (= number of generalized speeds), `2N + Σ n_i` in the
    /// paper's case.
    pub fn dof(&self) -> usize {
        self.coordinates.len()
    }

    /// A coordinate vector (length [`Model::dof`], zero elsewhere) from `(name, value)` pairs,
    /// names as in [`CoordinateLayout::names`] (`joint2`, `joint2.motor`, `link1.y1`, ...);
    /// values in rad, m, or per second for rates. An unknown name is an error that lists the
    /// model's coordinates.
    pub fn coordinate_vector(
        &self,
        values: &[(&str, f64)],
    ) -> Result<nalgebra::DVector<f64>, crate::error::ModelError> {
        let mut x = nalgebra::DVector::zeros(self.dof());
        for &(name, value) in values {
            let i =
                self.coordinates
                    .index(name)
                    .ok_or_else(|| crate::error::ModelError::Invalid {
                        element: format!("coordinate \"{name}\""),
                        message: format!(
                            "not a coordinate of model \"{}\"; expected one of: {}",
                            self.name,
                            self.coordinates.names.join(", ")
                        ),
                    })?;
            x[i] = value;
        }
        Ok(x)
    }

    /// A generalized-force vector (length [`Model::dof`], zero elsewhere) from `(joint, torque)`
    /// pairs: each joint's actuator torque [N·m] (\[N\] for a prismatic joint) on the coordinate
    /// it drives — the motor coordinate of a flexible joint (in link-side units: motor torque ×
    /// gear ratio), the joint coordinate of a rigid one — as a scenario's `inputs.torques`. An
    /// unknown or fixed joint is an error that lists the moving joints.
    pub fn torque_vector(
        &self,
        torques: &[(&str, f64)],
    ) -> Result<nalgebra::DVector<f64>, crate::error::ModelError> {
        let mut tau = nalgebra::DVector::zeros(self.dof());
        for &(joint, value) in torques {
            let b = self
                .body_of_joint(joint)
                .map(|i| &self.bodies[i])
                .filter(|b| b.joint_coord.is_some() || b.motor_coord.is_some())
                .ok_or_else(|| crate::error::ModelError::Invalid {
                    element: format!("joint \"{joint}\""),
                    message: format!(
                        "not a moving joint of model \"{}\"; expected one of: {}",
                        self.name,
                        self.joints()
                            .map(|(_, j)| j.name.as_str())
                            .collect::<Vec<_>>()
                            .join(", ")
                    ),
                })?;
            if let Some(c) = b.motor_coord.or(b.joint_coord) {
                tau[c] += value;
            }
        }
        Ok(tau)
    }

    /// Index of the body whose link (or one of whose merged links) has this name.
    pub fn body_of_link(&self, link: &str) -> Option<usize> {
        self.bodies
            .iter()
            .position(|b| b.links.iter().any(|(n, _)| n == link))
    }

    /// Index of the body driven by the joint with this name.
    pub fn body_of_joint(&self, joint: &str) -> Option<usize> {
        self.bodies
            .iter()
            .position(|b| b.joint.as_ref().is_some_and(|j| j.name == joint))
    }

    /// Iterator over the moving joints in tree order, with their child body index.
    pub fn joints(&self) -> impl Iterator<Item = (usize, &Joint)> {
        self.bodies.iter().enumerate().filter_map(|(i, b)| {
            b.joint
                .as_ref()
                .filter(|j| j.kind != JointKind::Fixed)
                .map(|j| (i, j))
        })
    }

    /// Number of moving joints (fixed ones not counted).
    pub fn n_joints(&self) -> usize {
        self.bodies
            .iter()
            .filter(|b| b.joint_coord.is_some())
            .count()
    }

    /// Bodies that carry a flexible beam.
    pub fn flexible_bodies(&self) -> impl Iterator<Item = (usize, &Body)> {
        self.bodies
            .iter()
            .enumerate()
            .filter(|(_, b)| b.beam.is_some())
    }

    /// The rigid counterpart: same geometry and inertias, every joint rigid (rotor inertia kept as
    /// armature), every link rigid.
    pub fn rigid_counterpart(&self) -> Model {
        let mut b = ModelBuilder::new(&self.name);
        b.gravity(self.gravity);
        b.root_with_links(
            &self.bodies[0].name,
            self.bodies[0].inertia,
            self.bodies[0].links.clone(),
        );
        for body in &self.bodies[1..] {
            let mut joint = body.joint.clone().expect("non-root body has a joint");
            joint.drive.stiffness = None;
            joint.drive.spring_damping = 0.0;
            let mut spec = BodySpec::new(&body.name, body.parent.unwrap_or(0), joint, body.inertia);
            spec.links = body.links.clone();
            b.add_body(spec);
        }
        b.build()
            .expect("the rigid counterpart of a valid model is valid")
    }
}
