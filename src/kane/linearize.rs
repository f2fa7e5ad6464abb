//! Linearized vibration modes about a configuration at rest: `K·v = ω²·M·v`.
//!
//! `M` is the mass matrix at `q`; `K = ∂(c + k)/∂q` at `v = 0` is the tangent stiffness: joint
//! springs, bending stiffness, and the configuration-dependent stiffness of gravity (and, when
//! enabled, the geometric stiffness of gravity's axial load), by central differences of the exact
//! generalized forces. Away from a static equilibrium the gravity part is not symmetric; its
//! symmetric part is used (exact at an equilibrium).

use nalgebra::{DMatrix, DVector};
use serde::Serialize;

use super::data::Data;
use super::dynamics::{self, DynamicsError};
use crate::model::{CoordKind, Model};

/// Which coordinates are held fixed for the modal analysis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Motors {
    /// Motors held (a stiff servo or a brake): the motor coordinates of flexible joints and the
    /// joint coordinates of rigid joints are fixed.
    #[default]
    Locked,
    /// Motors free: nothing is held; rigid-body modes appear at 0 Hz.
    Free,
}

/// Mass and tangent stiffness of the free coordinates.
#[derive(Clone, Debug)]
pub struct Linearization {
    /// Indices (into the full coordinate vector) of the coordinates kept.
    pub coordinates: Vec<usize>,
    /// Reduced mass matrix.
    pub mass: DMatrix<f64>,
    /// Reduced tangent stiffness (symmetric part).
    pub stiffness: DMatrix<f64>,
}

/// One natural mode.
#[derive(Clone, Debug, Serialize)]
pub struct NaturalMode {
    /// Frequency \[Hz\]; negative for an unstable direction (`ω² < 0`, reported as −√|ω²|/2π).
    pub frequency_hz: f64,
    /// Shape over all coordinates (held ones are 0), scaled to a largest entry of +1.
    pub shape: Vec<f64>,
}

/// Indices of the coordinates that stay free for `motors`.
pub fn free_coordinates(model: &Model, motors: Motors) -> Vec<usize> {
    (0..model.dof())
        .filter(|&i| match (motors, model.coordinates.kinds[i]) {
            (Motors::Free, _) => true,
            (Motors::Locked, CoordKind::Motor { .. }) => false,
            (Motors::Locked, CoordKind::Joint { body }) => model.bodies[body].motor_coord.is_some(),
            (Motors::Locked, CoordKind::Mode { .. }) => true,
        })
        .collect()
}

/// Mass matrix and tangent stiffness at `q` (at rest) restricted to `coordinates`.
pub fn linearize(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    coordinates: &[usize],
) -> Result<Linearization, DynamicsError> {
    let n = model.dof();
    let zero = DVector::zeros(n);
    let m_full = dynamics::mass_matrix(model, data, q)?.clone();
    let mut k_full = DMatrix::zeros(n, n);
    let mut qp = q.clone();
    for &j in coordinates {
        let h = 1e-6 * (1.0 + q[j].abs());
        qp[j] = q[j] + h;
        let fp = dynamics::generalized_forces(model, data, &qp, &zero, &zero)?.clone();
        qp[j] = q[j] - h;
        let fm = dynamics::generalized_forces(model, data, &qp, &zero, &zero)?.clone();
        qp[j] = q[j];
        // f = τ − c − k, so K = −∂f/∂q.
        k_full.set_column(j, &((fm - fp) / (2.0 * h)));
    }
    let r = coordinates.len();
    let mass = DMatrix::from_fn(r, r, |a, b| m_full[(coordinates[a], coordinates[b])]);
    let kr = DMatrix::from_fn(r, r, |a, b| k_full[(coordinates[a], coordinates[b])]);
    let stiffness = (&kr + kr.transpose()) * 0.5;
    Ok(Linearization {
        coordinates: coordinates.to_vec(),
        mass,
        stiffness,
    })
}

/// Natural modes at `q` (at rest), ascending in frequency.
pub fn natural_modes(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    motors: Motors,
) -> Result<Vec<NaturalMode>, DynamicsError> {
    let coords = free_coordinates(model, motors);
    let lin = linearize(model, data, q, &coords)?;
    modes_of(model, &lin)
}

/// Solve the generalized symmetric eigenproblem of a [`Linearization`].
pub fn modes_of(model: &Model, lin: &Linearization) -> Result<Vec<NaturalMode>, DynamicsError> {
    let r = lin.coordinates.len();
    if r == 0 {
        return Ok(Vec::new());
    }
    let chol = lin
        .mass
        .clone()
        .cholesky()
        .ok_or_else(|| DynamicsError::NotPositiveDefinite {
            index: lin.coordinates[0],
            name: model.coordinates.names[lin.coordinates[0]].clone(),
            pivot: f64::NAN,
        })?;
    let l = chol.l();
    let linv = l
        .clone()
        .try_inverse()
        .expect("Cholesky factor is invertible");
    let a = &linv * &lin.stiffness * linv.transpose();
    let a = (&a + a.transpose()) * 0.5;
    let eig = a.symmetric_eigen();
    let mut order: Vec<usize> = (0..r).collect();
    order.sort_by(|&x, &y| eig.eigenvalues[x].total_cmp(&eig.eigenvalues[y]));
    let lt_inv = linv.transpose();
    Ok(order
        .into_iter()
        .map(|i| {
            let lam = eig.eigenvalues[i];
            let y = eig.eigenvectors.column(i);
            let v = &lt_inv * y;
            let mut shape = vec![0.0; model.dof()];
            for (k, &c) in lin.coordinates.iter().enumerate() {
                shape[c] = v[k];
            }
            let big = shape
                .iter()
                .copied()
                .fold(0.0_f64, |m, x| if x.abs() > m.abs() { x } else { m });
            if big != 0.0 {
                shape.iter_mut().for_each(|x| *x /= big);
            }
            let f = lam.abs().sqrt() / (2.0 * std::f64::consts::PI);
            NaturalMode {
                frequency_hz: if lam < 0.0 { -f } else { f },
                shape,
            }
        })
        .collect())
}
