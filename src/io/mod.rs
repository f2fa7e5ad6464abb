//! Loading robots: URDF (with inline `<flexibility>`), the flexibility YAML overlay, mesh paths,
//! diagnostics, and the DH parameters of serial chains.
//!
//! # Supported
//! - joints `revolute`, `continuous`, `prismatic`, `fixed` (fixed joints are merged into their
//!   parent body: inertias combined about the common centre of mass, origins with rpy composed);
//!   trees with branches; full inertia tensors; `<limit>`, `<dynamics damping friction>`,
//!   `<mimic>` (read; the mimicking joint keeps its own coordinate, with a warning); URDF 1.1
//!   `quat_xyzw` origins;
//!   `<transmission>` `<mechanicalReduction>` (gear ratio where the flexibility data gives none;
//!   negative values reverse the direction);
//! - flexibility data inline (`<flexibility .../>` in `<joint>`, `<link>` and `<robot>`) and in a
//!   YAML overlay that overrides inline values key by key (schema: `docs/flexibility-schema.md`);
//! - mesh URIs `package://`, `file://` and relative paths (see [`resolve_mesh_path`]).
//!
//! # Limitations
//! - `floating`, `planar` and `spherical` joints are reported as "not supported yet";
//! - a transmission with several joints (differential) is ignored with a warning;
//! - the root link and links merged through fixed joints cannot be flexible.
//!
//! Every problem is a [`Diagnostic`] naming file, line, column and element; a file that cannot be
//! loaded gives a [`LoadError`] holding all of its problems at once.

pub mod dh;
mod diagnostic;
mod flex;
mod geometry;
pub use geometry::geometry_model;
mod load;
mod mesh;
mod urdf;

use std::path::{Path, PathBuf};

use nalgebra::Vector3;

pub use diagnostic::{Diagnostic, LoadError, Severity};
/// The keys a flexibility overlay accepts per joint and per link (also what a sweep may set).
pub use flex::{JOINT_KEYS as FLEX_JOINT_KEYS, LINK_KEYS as FLEX_LINK_KEYS};
pub use mesh::resolve_mesh_path;

use crate::model::Model;

/// Options of [`load_robot`].
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Flexibility YAML overlay; its values override the inline `<flexibility>` ones key by key.
    pub flexibility: Option<PathBuf>,
    /// Directories searched for `package://` URIs (before the entries of `ROS_PACKAGE_PATH`).
    pub package_paths: Vec<PathBuf>,
    /// When true, a mesh that cannot be found is an error (collision needs meshes); otherwise a
    /// warning (the dynamics does not need them).
    pub require_meshes: bool,
}

/// A loaded robot: the model and what it was made from.
#[derive(Clone, Debug)]
pub struct LoadedRobot {
    /// The immutable model.
    pub model: Model,
    /// The links' collision and visual geometry (read once from the URDF).
    pub geometry: crate::model::GeometryModel,
    /// Warnings (mimic joints, missing meshes, ignored transmissions, …).
    pub warnings: Vec<Diagnostic>,
    /// The URDF file.
    pub source: PathBuf,
    /// The flexibility YAML file, if one was given.
    pub flexibility_source: Option<PathBuf>,
    /// Gravity [m/s²] from the flexibility data (YAML `gravity`, or the URDF's robot-level
    /// `<flexibility gravity>`), already applied to `model.gravity`.
    pub gravity_override: Option<Vector3<f64>>,
}

impl LoadedRobot {
    /// The folder of the URDF file (for relative mesh paths).
    pub fn urdf_dir(&self) -> &Path {
        self.source.parent().unwrap_or(Path::new("."))
    }
}

impl crate::model::Model {
    /// Load a model from a URDF file and an optional flexibility YAML overlay, with the
    /// defaults of [`load_robot`] (no extra package paths, missing meshes are warnings). The
    /// diagnostics of a failed load are in the error (every problem, with file, line and
    /// element); warnings of a successful one are dropped — use [`load_robot`] to see them.
    ///
    /// ```
    /// let model = flexkane::model::Model::from_urdf(
    ///     concat!(env!("CARGO_MANIFEST_DIR"), "/robots/paper/paper.urdf"),
    ///     Some(concat!(env!("CARGO_MANIFEST_DIR"), "/robots/paper/paper_flex.yaml")),
    /// )
    /// .unwrap();
    /// assert_eq!(model.dof(), 14);
    /// ```
    pub fn from_urdf(
        urdf: impl AsRef<Path>,
        flexibility: Option<impl AsRef<Path>>,
    ) -> Result<crate::model::Model, LoadError> {
        let opts = LoadOptions {
            flexibility: flexibility.map(|p| p.as_ref().to_path_buf()),
            ..LoadOptions::default()
        };
        load_robot(urdf.as_ref(), &opts).map(|r| r.model)
    }
}

/// Load a URDF file, its inline flexibility data and the optional YAML overlay into a [`Model`].
///
/// Package paths are `opts.package_paths` followed by the entries of `ROS_PACKAGE_PATH`.
pub fn load_robot(urdf: &Path, opts: &LoadOptions) -> Result<LoadedRobot, LoadError> {
    let text = std::fs::read_to_string(urdf).map_err(|e| LoadError {
        diagnostics: vec![io_error(urdf, &e)],
    })?;
    let yaml = match &opts.flexibility {
        Some(p) => Some((
            p.clone(),
            std::fs::read_to_string(p).map_err(|e| LoadError {
                diagnostics: vec![io_error(p, &e)],
            })?,
        )),
        None => None,
    };
    let mut paths = opts.package_paths.clone();
    if let Some(env) = std::env::var_os("ROS_PACKAGE_PATH") {
        paths.extend(std::env::split_paths(&env).filter(|p| !p.as_os_str().is_empty()));
    }
    load::load_from_str(
        &text,
        urdf,
        yaml.as_ref().map(|(p, t)| (p.as_path(), t.as_str())),
        &paths,
        opts.require_meshes,
    )
}

/// Load from strings (tests, fuzzing): `urdf_file` and the YAML path are used for diagnostics and
/// relative mesh paths only. `ROS_PACKAGE_PATH` is not read.
pub fn load_robot_from_str(
    urdf_text: &str,
    urdf_file: &Path,
    flexibility: Option<(&Path, &str)>,
    opts: &LoadOptions,
) -> Result<LoadedRobot, LoadError> {
    load::load_from_str(
        urdf_text,
        urdf_file,
        flexibility,
        &opts.package_paths,
        opts.require_meshes,
    )
}

fn io_error(file: &Path, e: &std::io::Error) -> Diagnostic {
    Diagnostic {
        file: file.to_path_buf(),
        line: None,
        column: None,
        element: String::new(),
        message: format!("cannot read the file: {e}"),
        severity: Severity::Error,
    }
}
