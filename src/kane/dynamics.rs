//! Forward and inverse dynamics, mass matrix, bias and generalized forces: `M(x)·ẍ = f(x, ẋ, τ, t)`
//! over the whole coordinate vector (the paper's eqs. 36–39, generalized).
//!
//! Sign convention: `f = τ − c(x, ẋ) − k(x, ẋ)`, where `τ` is the applied generalized force
//! vector, `c` the velocity-product, gravity and geometric-stiffness terms ([`Data::bias`]) and
//! `k` the elastic and dissipative forces (joint springs and their parallel dampers, URDF joint
//! damping, modal stiffness and modal damping).
//!
//! Applied torques (`tau`, length [`Model::dof`]): for a flexible joint the motor torque enters
//! on its motor coordinate in link-side units (motor torque × gear ratio, eq. 37); for a rigid
//! joint on its joint coordinate. Entries on other coordinates are generalized forces applied
//! directly (e.g. zero).

use nalgebra::DVector;
use thiserror::Error;

use flexkane_integrators::linalg::{cholesky_leading_in_place, cholesky_solve_leading};

use super::beam::FlexState;
use super::composite;
use super::data::Data;
use super::rnea::{self, Pass};
use crate::model::Model;

/// A dynamics evaluation that cannot be completed.
#[derive(Debug, Error, Clone, PartialEq)]
#[non_exhaustive]
pub enum DynamicsError {
    /// The mass matrix is not positive definite (e.g. massless bodies with free joints).
    #[error(
        "mass matrix not positive definite at coordinate {index} (\"{name}\"): pivot {pivot:e}"
    )]
    NotPositiveDefinite {
        /// Coordinate index where the factorization failed.
        index: usize,
        /// Its name.
        name: String,
        /// The offending pivot.
        pivot: f64,
    },
    /// The [`Data`] was built for another model (its bodies, coordinates or modes differ).
    #[error(
        "the Data was built for another model (it has {data_bodies} bodies and {data_dof} \
         coordinates, model \"{model}\" has {model_bodies} and {model_dof}, or their modes \
         differ): build it with Data::new(&model)"
    )]
    DataMismatch {
        /// The model's name.
        model: String,
        /// Bodies and coordinates of the model.
        model_bodies: usize,
        /// Coordinates of the model.
        model_dof: usize,
        /// Bodies the Data was built for.
        data_bodies: usize,
        /// Coordinates the Data was built for.
        data_dof: usize,
    },
    /// A flexible link with the exact kinematics is bent to or past a right angle to its axis
    /// (`|w′| ≥ 1` at some node), where an inextensible beam is no longer a graph over its axis
    /// and the kinematics ends: the state is outside the model (a step too large, or a load
    /// that folds the link).
    #[error(
        "link \"{link}\" is bent to a right angle to its axis or beyond (slope |w′| = {slope:.3} at \
         x = {x:.3} m): the exact beam kinematics ends at |w′| = 1"
    )]
    SlopeBeyondRightAngle {
        /// The link.
        link: String,
        /// The largest `|w′|` over the beam's nodes \[-\] (NaN past the limit).
        slope: f64,
        /// Arc length of that node \[m\].
        x: f64,
    },
    /// An input vector has the wrong length.
    #[error("{what} has length {got}, the model has {expected} coordinates")]
    Dimension {
        /// Which input.
        what: &'static str,
        /// Length given.
        got: usize,
        /// Length expected.
        expected: usize,
    },
}

/// The position pass of the entry points that return a `Result` ([`rnea::positions`]), then the
/// check that every flexible link with the exact kinematics is within its slope limit
/// ([`DynamicsError::SlopeBeyondRightAngle`] otherwise).
pub(crate) fn positions(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
) -> Result<(), DynamicsError> {
    rnea::positions(model, data, q);
    for (b, fs) in model.bodies.iter().zip(&data.flex) {
        if let (Some(modes), Some(fs)) = (b.modes.as_ref().filter(|m| m.is_exact()), fs) {
            let (s2, i) = fs.steepest();
            if !(s2 < 1.0) {
                return Err(DynamicsError::SlopeBeyondRightAngle {
                    link: b.name.clone(),
                    slope: s2.sqrt(),
                    x: modes.axial.x[i],
                });
            }
        }
    }
    Ok(())
}

/// The checks of every entry point that returns a `Result`: `data` fits `model` and each input
/// vector has the model's length.
pub(crate) fn check_all(
    model: &Model,
    data: &Data,
    inputs: &[(&'static str, &DVector<f64>)],
) -> Result<(), DynamicsError> {
    check_data(model, data)?;
    for &(what, x) in inputs {
        check(model, what, x)?;
    }
    Ok(())
}

/// [`DynamicsError::DataMismatch`] unless `data` was built for a model like `model`
/// ([`Data::fits`]).
pub(crate) fn check_data(model: &Model, data: &Data) -> Result<(), DynamicsError> {
    if data.fits(model) {
        return Ok(());
    }
    Err(DynamicsError::DataMismatch {
        model: model.name.clone(),
        model_bodies: model.bodies.len(),
        model_dof: model.dof(),
        data_bodies: data.bodies.len(),
        data_dof: data.mass.nrows(),
    })
}

pub(crate) fn check(
    model: &Model,
    what: &'static str,
    x: &DVector<f64>,
) -> Result<(), DynamicsError> {
    if x.len() == model.dof() {
        Ok(())
    } else {
        Err(DynamicsError::Dimension {
            what,
            got: x.len(),
            expected: model.dof(),
        })
    }
}

/// Compute the world pose of every body frame for coordinates `q` (read them with
/// [`Data::pose_world`] or `data.bodies[i].{rot_world,pos_world}`).
///
/// # Errors
/// [`DynamicsError::DataMismatch`] for a `data` of another model, [`DynamicsError::Dimension`]
/// for a `q` of the wrong length.
pub fn forward_kinematics(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
) -> Result<(), DynamicsError> {
    check_all(model, data, &[("q", q)])?;
    positions(model, data, q)?;
    Ok(())
}

/// Mass matrix `M(q)` into `data.mass` (symmetric positive definite for a well-posed model).
/// Cost: one recursive pass per coordinate.
///
/// # Errors
/// As [`forward_kinematics`].
pub fn mass_matrix<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> Result<&'a nalgebra::DMatrix<f64>, DynamicsError> {
    check_all(model, data, &[("q", q)])?;
    positions(model, data, q)?;
    fill_mass_matrix(model, data);
    Ok(&data.mass)
}

fn fill_mass_matrix(model: &Model, data: &mut Data) {
    composite::jacobians(model, data);
    composite::assemble(model, data);
    add_rotor_inertia(model, data);
}

/// The mass matrix computed a second, independent way: column `j` is the recursive pass with
/// `v = 0`, no gravity and `ẍ = e_j` (one pass per coordinate; slower). Used to test the
/// composite algorithm of [`mass_matrix`].
///
/// # Errors
/// As [`forward_kinematics`].
pub fn mass_matrix_by_columns<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> Result<&'a nalgebra::DMatrix<f64>, DynamicsError> {
    check_all(model, data, &[("q", q)])?;
    positions(model, data, q)?;
    let n = model.dof();
    let mut unit = std::mem::take(&mut data.unit);
    for j in 0..n {
        unit[j] = 1.0;
        inertia_pass(model, data, &unit);
        unit[j] = 0.0;
        data.mass.set_column(j, &data.pass);
    }
    data.unit = unit;
    add_rotor_inertia(model, data);
    Ok(&data.mass)
}

/// `M(q)·x` without forming `M`: one recursive pass at zero speed, without gravity, with
/// `ẍ = x`, plus the rotors' reflected inertia (`O(N)`, about the cost of a bias pass). The
/// product is returned (and left in `data`'s pass buffer). No heap allocation.
///
/// # Errors
/// As [`forward_kinematics`], and [`DynamicsError::Dimension`] for an `x` of the wrong length.
pub fn mass_times<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    x: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_all(model, data, &[("q", q), ("x", x)])?;
    positions(model, data, q)?;
    inertia_pass(model, data, x);
    for (c, ir) in rotors(model) {
        data.pass[c] += ir * x[c];
    }
    Ok(&data.pass)
}

/// The coordinates that carry a rotor's reflected inertia (the motor coordinate of a flexible
/// joint, the joint coordinate of a rigid drive) and that inertia [kg·m² or kg].
fn rotors(model: &Model) -> impl Iterator<Item = (usize, f64)> + '_ {
    model.bodies[1..].iter().filter_map(|b| {
        let drive = &b.joint.as_ref().expect("non-root body has a joint").drive;
        let ir = drive.reflected_inertia();
        if ir == 0.0 {
            return None;
        }
        Some((b.motor_coord.or(b.joint_coord)?, ir))
    })
}

fn add_rotor_inertia(model: &Model, data: &mut Data) {
    for (c, ir) in rotors(model) {
        data.mass[(c, c)] += ir;
    }
}

/// Velocity-product, gravity and geometric-stiffness generalized forces `c(q, v)` into
/// `data.bias` (so that the inertia side of the equations is `M·ẍ + c`).
///
/// # Errors
/// [`DynamicsError::DataMismatch`] for a `data` of another model, [`DynamicsError::Dimension`]
/// for a `q` or `v` of the wrong length.
pub fn bias_forces<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_all(model, data, &[("q", q), ("v", v)])?;
    positions(model, data, q)?;
    compute_bias(model, data, v);
    Ok(&data.bias)
}

/// The links' part of `M(q)·x` into `data.pass` (rotors not included): the recursive pass at
/// zero speed, without gravity, with `ẍ = x`, for the positions of the last `rnea::positions`.
pub(crate) fn inertia_pass(model: &Model, data: &mut Data, x: &DVector<f64>) {
    let zero = std::mem::take(&mut data.zero);
    rnea::pass(
        model,
        data,
        &zero,
        x,
        Pass {
            gravity: false,
            geometric: false,
        },
    );
    data.zero = zero;
}

fn compute_bias(model: &Model, data: &mut Data, v: &DVector<f64>) {
    let zero = std::mem::take(&mut data.zero);
    rnea::pass(
        model,
        data,
        v,
        &zero,
        Pass {
            gravity: true,
            geometric: true,
        },
    );
    data.zero = zero;
    data.bias.copy_from(&data.pass);
}

/// Add the elastic and dissipative generalized forces `k(q, v)` (positive on the inertia side)
/// to `out`. `flex` is `Data::flex` after `rnea::positions` at this `q` (its products `e⊗e`
/// serve the curvature correction).
fn add_elastic(
    model: &Model,
    flex: &[Option<FlexState>],
    q: &DVector<f64>,
    v: &DVector<f64>,
    out: &mut DVector<f64>,
) {
    for (b, fs) in model.bodies[1..].iter().zip(&flex[1..]) {
        let joint = b.joint.as_ref().expect("non-root body has a joint");
        let d = &joint.drive;
        match (b.motor_coord, d.stiffness, b.joint_coord) {
            (Some(mc), Some(k), Some(jc)) => {
                // Spring between motor and link (eqs. 24–25) with its parallel damper.
                let eps = q[jc] - q[mc];
                let eps_dot = v[jc] - v[mc];
                let spring = k * eps + d.spring_damping * eps_dot;
                out[jc] += spring;
                out[mc] -= spring;
                out[mc] += joint.damping * v[mc];
            }
            (_, _, Some(jc)) => out[jc] += joint.damping * v[jc],
            _ => {}
        }
        let (ms, mn) = b.mode_coords;
        if let Some(modes) = b.modes.as_ref().filter(|_| mn > 0) {
            // K is symmetric and zero between directions (column k over k's block, contiguous);
            // the modal damping is diagonal (`BeamModes::damping`).
            let (e, ed) = (&q.as_slice()[ms..ms + mn], &v.as_slice()[ms..ms + mn]);
            let kmat = modes.stiffness.as_slice();
            for k in 0..mn {
                let b = modes.blocks[k].clone();
                let col = &kmat[k * mn + b.start..k * mn + b.end];
                let s: f64 = col.iter().zip(&e[b]).map(|(kk, x)| kk * x).sum();
                out[ms + k] += s + modes.damping[(k, k)] * ed[k];
            }
            // The exact curvature's quartic correction (second-order kinematics only), with the
            // products e⊗e of the position pass.
            let out = &mut out.as_mut_slice()[ms..ms + mn];
            match fs {
                Some(fs) => modes.curvature_correction_with(fs.products(), e, out),
                None => modes.curvature_correction(e, out),
            };
        }
    }
}

/// Right-hand side `f = τ − c − k` into `data.force` (also fills `data.bias`).
///
/// # Errors
/// [`DynamicsError::DataMismatch`] for a `data` of another model, [`DynamicsError::Dimension`]
/// for a `q`, `v` or `tau` of the wrong length.
pub fn generalized_forces<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_all(model, data, &[("q", q), ("v", v), ("tau", tau)])?;
    rhs(model, data, q, v, tau);
    Ok(&data.force)
}

/// [`generalized_forces`] for inputs already checked.
pub(crate) fn rhs(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) {
    rnea::positions(model, data, q);
    compute_force(model, data, q, v, tau);
}

fn compute_force(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) {
    compute_bias(model, data, v);
    data.pass.copy_from(&data.bias);
    add_elastic(model, &data.flex, q, v, &mut data.pass);
    data.force.copy_from(tau);
    data.force -= &data.pass;
}

/// Forward dynamics: solve `M(q)·ẍ = f(q, v, τ)` by Cholesky; the accelerations go to
/// `data.accel` (and `data.mass`, `data.chol`, `data.force`, `data.bias` are filled).
/// No heap allocation. Cost: `dof + 1` recursive passes plus an `O(dof³/6)` factorization.
pub fn forward_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_all(model, data, &[("q", q), ("v", v), ("tau", tau)])?;
    positions(model, data, q)?;
    fill_mass_matrix(model, data);
    compute_force(model, data, q, v, tau);
    let n = model.dof();
    data.chol.copy_from(&data.mass);
    cholesky_leading_in_place(&mut data.chol, n).map_err(|(index, pivot)| {
        DynamicsError::NotPositiveDefinite {
            index,
            name: model.coordinates.names[index].clone(),
            pivot,
        }
    })?;
    data.accel.copy_from(&data.force);
    cholesky_solve_leading(&data.chol, data.accel.as_mut_slice());
    Ok(&data.accel)
}

/// Forward dynamics with some coordinates driven along a prescribed motion (a kinematic drive,
/// as in Adams): `prescribed` lists `(coordinate index, acceleration)`; their positions and
/// speeds are those in `q`, `v`. Solves `M_ff·ẍ_f = f_f − M_fp·ẍ_p` for the free coordinates;
/// `data.accel` gets all accelerations and `data.drive` the generalized force each prescribed
/// coordinate needs on top of `tau` (`(M·ẍ)_p − f_p`). No heap allocation.
pub fn forward_dynamics_prescribed<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    tau: &DVector<f64>,
    prescribed: &[(usize, f64)],
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_all(model, data, &[("q", q), ("v", v), ("tau", tau)])?;
    let n = model.dof();
    if let Some(&(bad, _)) = prescribed.iter().find(|(c, _)| *c >= n) {
        return Err(DynamicsError::Dimension {
            what: "prescribed coordinate index",
            got: bad,
            expected: n,
        });
    }
    positions(model, data, q)?;
    fill_mass_matrix(model, data);
    compute_force(model, data, q, v, tau);
    data.prescribed.fill(false);
    data.accel.fill(0.0);
    for &(c, a) in prescribed {
        data.prescribed[c] = true;
        data.accel[c] = a;
    }
    data.free.clear();
    for i in 0..n {
        if !data.prescribed[i] {
            data.free.push(i);
        }
    }
    let r = data.free.len();
    for (ra, &i) in data.free.iter().enumerate() {
        let mut s = data.force[i];
        for &(c, a) in prescribed {
            s -= data.mass[(i, c)] * a;
        }
        data.rhs[ra] = s;
        for (rb, &j) in data.free.iter().enumerate() {
            data.chol[(ra, rb)] = data.mass[(i, j)];
        }
    }
    cholesky_leading_in_place(&mut data.chol, r).map_err(|(index, pivot)| {
        DynamicsError::NotPositiveDefinite {
            index: data.free[index],
            name: model.coordinates.names[data.free[index]].clone(),
            pivot,
        }
    })?;
    cholesky_solve_leading(&data.chol, &mut data.rhs.as_mut_slice()[..r]);
    for (ra, &i) in data.free.iter().enumerate() {
        data.accel[i] = data.rhs[ra];
    }
    data.drive.fill(0.0);
    for &(c, _) in prescribed {
        let mut s = -data.force[c];
        for j in 0..n {
            s += data.mass[(c, j)] * data.accel[j];
        }
        data.drive[c] = s;
    }
    Ok(&data.accel)
}

/// Inverse dynamics: the generalized forces `τ = M·ẍ + c + k` that produce accelerations `a`
/// at state (q, v), into `data.tau`. Entries on actuated coordinates are the torques to apply;
/// entries on unactuated ones (link-side angles of flexible joints, modes) are the residual
/// forces the given `a` would need there (zero for an `a` from [`forward_dynamics`]).
///
/// Cost: one recursive pass with `v` and `a` together (the Newton–Euler recursion is `M·a + c`
/// in one sweep), about half a [`forward_dynamics`] call; two passes when a link uses the
/// first-order stiffening add-on of `kinematics: linear` (that term is defined by the velocity
/// and gravity load alone, so it takes the bias pass of its own). `data.bias` is not written.
/// No heap allocation.
///
/// # Errors
/// As [`generalized_forces`], with `a` in place of `tau`.
pub fn inverse_dynamics<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
    v: &DVector<f64>,
    a: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    check_all(model, data, &[("q", q), ("v", v), ("a", a)])?;
    positions(model, data, q)?;
    if has_linear_stiffening(model) {
        compute_bias(model, data, v);
        inertia_pass(model, data, a);
        data.tau.copy_from(&data.pass);
        data.tau += &data.bias;
    } else {
        rnea::pass(
            model,
            data,
            v,
            a,
            Pass {
                gravity: true,
                geometric: false,
            },
        );
        data.tau.copy_from(&data.pass);
    }
    for (c, ir) in rotors(model) {
        data.tau[c] += ir * a[c];
    }
    let mut tau = std::mem::take(&mut data.tau);
    add_elastic(model, &data.flex, q, v, &mut tau);
    data.tau = tau;
    Ok(&data.tau)
}

/// Whether a flexible link of `model` takes the first-order geometric-stiffness add-on of
/// `kinematics: linear` in its bias pass.
fn has_linear_stiffening(model: &Model) -> bool {
    model.bodies.iter().any(|b| {
        b.modes.as_ref().is_some_and(|m| !m.is_second_order())
            && b.beam.as_ref().is_some_and(|bm| bm.geometric_stiffening)
    })
}
