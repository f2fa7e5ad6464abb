//! [`gravity`]: the generalized gravity forces g(q), for gravity compensation in a user's
//! controller (Pinocchio's `computeGeneralizedGravity`).

use nalgebra::DVector;

use crate::kane::{self, Data, DynamicsError};
use crate::model::Model;

/// The generalized gravity forces g(q) at rest \[N·m for rotations, N for translations and
/// modal coordinates\], in the model's coordinate order (`model.coordinates.names`), on the
/// inertia side: the generalized forces a robot at rest at `q` needs against gravity are
/// `g(q)` plus its elastic forces (`kane::inverse_dynamics` with v = a = 0 gives both). With
/// geometric stiffening on, it includes the stiffness of the axial gravity load. Written into
/// `data.bias`; no heap allocation.
///
/// Errors: `q` of the wrong length ([`DynamicsError::Dimension`]) or `data` made for another
/// model ([`DynamicsError::DataMismatch`]).
pub fn gravity<'a>(
    model: &Model,
    data: &'a mut Data,
    q: &DVector<f64>,
) -> Result<&'a DVector<f64>, DynamicsError> {
    kane::dynamics::check_data(model, data)?;
    kane::dynamics::check(model, "q", q)?;
    // Zero speeds, borrowed from the workspace (the bias pass does not use `accel`).
    let mut v = std::mem::take(&mut data.accel);
    v.fill(0.0);
    let r = kane::bias_forces(model, data, q, &v).map(|_| ());
    data.accel = v;
    r?;
    Ok(&data.bias)
}
