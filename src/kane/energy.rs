//! Energies and elastic tip deflections.

use nalgebra::{DVector, Vector3};
use serde::Serialize;

use super::data::Data;
use super::dynamics::DynamicsError;
use crate::model::Model;

/// Mechanical energy of a state \[J\]. Potential energies are zero at zero deformation and, for
/// gravity, at the world origin.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize)]
pub struct Energy {
    /// Kinetic energy `½ ẋᵀ M ẋ` (links, beams and rotors).
    pub kinetic: f64,
    /// Gravitational potential `−Σ m g·r_c` over all bodies, deformation included.
    pub gravity: f64,
    /// Bending strain energy of the flexible links: `½ eᵀ K e`, plus with the exact or
    /// second-order kinematics the quartic correction of the exact curvature.
    pub bending: f64,
    /// Strain energy of the joint springs `½ k (θ − q)²`.
    pub joint_springs: f64,
    /// Sum of the above.
    pub total: f64,
}

/// Energies of the state (q, v). With the exact (the default) or second-order beam kinematics the geometric
/// stiffness is part of the kinematics and `total` is an invariant of an undamped, unforced
/// motion. With `kinematics: linear` and the `geometric_stiffening` add-on, that add-on has no
/// potential and `total` is not an invariant; with it off, it is.
///
/// # Errors
/// [`DynamicsError::DataMismatch`] for a `data` of another model, [`DynamicsError::Dimension`]
/// for a `q` or `v` of the wrong length.
pub fn energy(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<Energy, DynamicsError> {
    super::dynamics::check_all(model, data, &[("q", q), ("v", v)])?;
    super::dynamics::positions(model, data, q)?;
    super::dynamics::inertia_pass(model, data, v);
    let mut kinetic = 0.5 * data.pass.dot(v);
    let mut gravity = 0.0;
    let mut bending = 0.0;
    let mut springs = 0.0;
    for (i, b) in model.bodies.iter().enumerate() {
        // First moment of the deformed body (foreshortening included), from the position pass.
        let first_moment = data.flex[i]
            .as_ref()
            .map_or(b.inertia.com * b.inertia.mass, |f| f.s);
        let (ms, mn) = b.mode_coords;
        if let Some(modes) = b.modes.as_ref().filter(|_| mn > 0) {
            for k in 0..mn {
                for j in 0..mn {
                    bending += 0.5 * q[ms + k] * modes.stiffness[(k, j)] * q[ms + j];
                }
            }
            // V₄ of the curvature correction; its force is discarded here.
            let mut sink = [0.0; 128];
            if mn <= sink.len() {
                bending += modes.curvature_correction(&q.as_slice()[ms..ms + mn], &mut sink[..mn]);
            }
        }
        let kb = &data.bodies[i];
        let world = kb.pos_world * b.inertia.mass + kb.rot_world * first_moment;
        gravity -= model.gravity.dot(&world);
        if let Some(j) = &b.joint {
            let ir = j.drive.reflected_inertia();
            if let Some(c) = b.motor_coord.or(b.joint_coord) {
                kinetic += 0.5 * ir * v[c] * v[c];
            }
            if let (Some(mc), Some(k), Some(jc)) = (b.motor_coord, j.drive.stiffness, b.joint_coord)
            {
                springs += 0.5 * k * (q[jc] - q[mc]).powi(2);
            }
        }
    }
    Ok(Energy {
        kinetic,
        gravity,
        bending,
        joint_springs: springs,
        total: kinetic + gravity + bending + springs,
    })
}

/// Elastic deflection of a flexible link's tip (x = L) relative to its undeformed neutral axis.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TipDeflection {
    /// Body index.
    pub body: usize,
    /// Displacement in the beam frame \[m\]: components along the beam's y and z, and along its
    /// axis x the foreshortening of the exact or second-order kinematics (0 with linear
    /// kinematics).
    pub displacement_beam: Vector3<f64>,
    /// Displacement in the body frame \[m\].
    pub displacement_body: Vector3<f64>,
    /// Small rotation vector of the tip cross-section in the body frame \[rad\].
    pub rotation_body: Vector3<f64>,
}

/// Tip deflection of every flexible link for coordinates `q` (no workspace needed), in the
/// order of [`Model::flexible_bodies`].
///
/// # Errors
/// [`DynamicsError::Dimension`] when `q` is not of length [`Model::dof`].
pub fn tip_deflections<'a>(
    model: &'a Model,
    q: &'a DVector<f64>,
) -> Result<impl Iterator<Item = TipDeflection> + 'a, DynamicsError> {
    super::dynamics::check(model, "q", q)?;
    Ok(tip_deflections_of(model, q))
}

/// [`tip_deflections`] for a `q` known to be of the model's length (the simulation's own
/// states).
pub(crate) fn tip_deflections_of<'a>(
    model: &'a Model,
    q: &'a DVector<f64>,
) -> impl Iterator<Item = TipDeflection> + 'a {
    let qs = q.as_slice();
    model.flexible_bodies().filter_map(move |(i, b)| {
        let modes = b.modes.as_ref()?;
        let (ms, mn) = b.mode_coords;
        let e = &qs[ms..ms + mn];
        let d = modes.displacement(modes.length, e);
        let beam = b.beam.as_ref()?;
        Some(TipDeflection {
            body: i,
            displacement_beam: beam.rotation.transpose() * d,
            displacement_body: d,
            rotation_body: modes.rotation(modes.length, e),
        })
    })
}

/// Tip deflection of the flexible link `link` (a URDF link name) for coordinates `q`; `None`
/// when the model has no such link or it is not flexible.
///
/// # Errors
/// [`DynamicsError::Dimension`] when `q` is not of length [`Model::dof`].
pub fn tip_deflection(
    model: &Model,
    q: &DVector<f64>,
    link: &str,
) -> Result<Option<TipDeflection>, DynamicsError> {
    super::dynamics::check(model, "q", q)?;
    Ok(tip_deflection_of(model, q, link))
}

/// [`tip_deflection`] for a `q` known to be of the model's length.
pub(crate) fn tip_deflection_of(
    model: &Model,
    q: &DVector<f64>,
    link: &str,
) -> Option<TipDeflection> {
    let body = model.body_of_link(link)?;
    tip_deflections_of(model, q).find(|t| t.body == body)
}
