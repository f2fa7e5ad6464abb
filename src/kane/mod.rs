//! Kane's-method dynamics of flexible-link, flexible-joint trees: free functions over a reusable
//! [`Data`] workspace, in the style of Pinocchio (`forward_dynamics(model, data, q, v, tau)`).
//!
//! State: `q` (coordinates, [`crate::model::CoordinateLayout`] order) and `v = q̇` (the paper's
//! generalized speeds, eqs. 7–9), both of length [`crate::Model::dof`].

mod aba;
mod aba_modal;
mod beam;
mod composite;
mod data;
pub(crate) mod dynamics;
mod energy;
mod linearize;
mod rnea;
pub mod so3;

pub use aba::{
    aba_mass_factor, aba_mass_solve, forward_dynamics_aba, forward_dynamics_aba_prescribed,
    AbaData, ForwardPath, ABA_CROSSOVER_DOF,
};
pub use aba_modal::MODAL_BLOCK_MIN_MODES;
pub use data::{BodyKinematics, Data};
pub use dynamics::{
    bias_forces, forward_dynamics, forward_dynamics_prescribed, forward_kinematics,
    generalized_forces, inverse_dynamics, mass_matrix, mass_matrix_by_columns, mass_times,
    DynamicsError,
};
pub use energy::{energy, tip_deflection, tip_deflections, Energy, TipDeflection};
pub(crate) use energy::{tip_deflection_of, tip_deflections_of};
pub use linearize::{
    free_coordinates, linearize, modes_of, natural_modes, Linearization, Motors, NaturalMode,
};
