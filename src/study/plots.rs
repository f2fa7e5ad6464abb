//! The plots sink of a study: `output::plot` when the crate is built with the `plots` feature;
//! without it a scenario that asks for plots is rejected before its run starts (not silently
//! left without them).

use std::path::{Path, PathBuf};

use super::error::{JobError, SpecError};
use crate::model::Model;
use crate::sim::Scenario;

/// Whether this build writes plots (the `plots` cargo feature).
pub const AVAILABLE: bool = cfg!(feature = "plots");

/// Reject a scenario with `output.plots: true` in a build without plots.
pub fn check(s: &Scenario) -> Result<(), JobError> {
    if s.output.plots && !AVAILABLE {
        return Err(SpecError::Invalid {
            key: "output.plots",
            message: "this build of flexkane has no plots (cargo feature `plots`); set it to false"
                .into(),
        }
        .into());
    }
    Ok(())
}

/// Plot `states` (and `rigid` overlaid) into `dir`; returns the files written.
#[cfg(feature = "plots")]
pub fn write(
    model: &Model,
    states: &Path,
    rigid: Option<&Path>,
    dir: &Path,
) -> Result<Vec<PathBuf>, JobError> {
    let opts = crate::output::plot::PlotOptions::for_model(model);
    Ok(crate::output::plot::plot_states(states, rigid, dir, &opts)?)
}

/// Without the `plots` feature: nothing is written ([`check`] rejected scenarios that ask).
#[cfg(not(feature = "plots"))]
pub fn write(
    _model: &Model,
    _states: &Path,
    _rigid: Option<&Path>,
    _dir: &Path,
) -> Result<Vec<PathBuf>, JobError> {
    Ok(Vec::new())
}
