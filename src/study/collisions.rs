//! Collision checking during a simulation: the scenario's `collision:` block, and the monitor
//! that checks the robot at every output sample, writes contact events to `collisions.csv` and
//! sums the run up for `summary.json`.
//!
//! ```yaml
//! collision:
//!   env: env.yaml              # obstacles and allowed pairs (crate::collision::env format)
//!   srdf: ur5.srdf             # optional: its <disable_collisions> pairs are allowed
//!   obstacles: []              # optional: more obstacles, same format as env.yaml's
//!   allowed_pairs: [[a, b]]    # optional: more pairs never checked
//!   margin: 0.05               # \[m\] distances reported below this (default 0.05)
//!   exact: false               # every pair's distance however far (default false)
//!   no_meshes: false           # meshes replaced by their bounding boxes (default false)
//!   flex_segments: 8           # slabs per flexible link (default 8)
//!   stop_on_collision: false   # end the run at the first contact (default false)
//!   every_step: false          # also check at the end of every accepted integrator step
//! ```
//! Paths are relative to the scenario file. Checking happens at each output sample (the grid
//! `k · output.dt`, the initial state and the final time), with the same state that goes to
//! `states.csv`; a contact shorter than `output.dt` between two samples can be missed: lower
//! `output.dt` to check more often.
//!
//! # `collisions.csv`
//! One row per pair in contact (distance ≤ 0) per sample, deepest first:
//! `t` \[s\], `link_a`, `link_b` (a link or an obstacle), `kind` (`self` or `environment`),
//! `depth` \[m\] (≥ 0), `point_a_x … point_a_z` (deepest point of `a` inside `b`, world frame
//! \[m\]), `point_b_x … point_b_z` (of `b` inside `a`), `normal_x … normal_z` (unit, world frame,
//! from `a` towards `b`). The file is flushed after every sample that wrote rows, so a run that
//! stops keeps them.
//!
//! # Summary
//! `summary.json` gets `extra.collisions`: `samples` checked, `margin` \[m\], `exact_distances`,
//! `contact_rows`, `first_contact` (`{t, link_a, link_b}` or null), `min_distance` \[m\] over all
//! pairs and samples (null if no pair came within the margin), and `pairs`: for every checked
//! pair `{a, b, kind, min_distance, min_distance_time, first_contact_time}` (`min_distance` null:
//! the pair never came within the margin).

#[cfg(feature = "collision")]
use std::fs::File;
#[cfg(feature = "collision")]
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use flexkane_integrators::Flow;
use nalgebra::{DVector, Isometry3};

use super::error::JobError;
#[cfg(feature = "collision")]
use crate::collision::tracker::ClearanceTracker;
use crate::collision::tracker::CollisionSummary;
#[cfg(feature = "collision")]
use crate::collision::tracker::FirstContact;
#[cfg(feature = "collision")]
use crate::collision::CollisionWorld;
use crate::io::resolve_mesh_path;
use crate::kane::{self, Data};
use crate::model::{GeometryModel, Model};
#[cfg(feature = "collision")]
use crate::output::OutputError;
pub use crate::sim::spec::CollisionConfig;
use crate::sim::status::StopReason;

/// The mesh resolver of a robot: `package://` URIs through `package_paths` (then
/// `ROS_PACKAGE_PATH`), relative paths against the URDF's folder.
pub fn mesh_resolver<'a>(
    urdf_dir: &'a Path,
    package_paths: &'a [PathBuf],
) -> impl Fn(&str) -> Result<PathBuf, String> + 'a {
    move |uri| resolve_mesh_path(uri, urdf_dir, package_paths)
}

/// World poses of every body frame at `q` (deflection of flexible parents included) into `out`
/// (`model.bodies.len()` entries). Runs [`kane::forward_kinematics`] on `data`.
///
/// # Errors
/// As [`kane::forward_kinematics`] (a `data` of another model, a `q` of the wrong length).
pub fn body_poses_world(
    model: &Model,
    data: &mut Data,
    q: &DVector<f64>,
    out: &mut [Isometry3<f64>],
) -> Result<(), kane::DynamicsError> {
    kane::forward_kinematics(model, data, q)?;
    for (i, p) in out.iter_mut().enumerate() {
        *p = data.pose_world(i);
    }
    Ok(())
}

/// Checks a robot at the samples of a run; see the module docs for the outputs.
#[cfg(feature = "collision")]
pub struct CollisionMonitor<'m> {
    model: &'m Model,
    world: CollisionWorld,
    data: Data,
    poses: Vec<Isometry3<f64>>,
    tracker: ClearanceTracker,
    out: BufWriter<File>,
    path: PathBuf,
    rows: usize,
    stop_on_collision: bool,
    stop: Option<StopReason>,
}

#[cfg(feature = "collision")]
const CSV_HEADER: &str = "t,link_a,link_b,kind,depth,point_a_x,point_a_y,point_a_z,\
point_b_x,point_b_y,point_b_z,normal_x,normal_y,normal_z";

#[cfg(feature = "collision")]
impl<'m> CollisionMonitor<'m> {
    /// Build the collision world of `model` (its links' `geometry`, the URDF in `urdf_dir`) for
    /// `config`, and create `csv_path` with its header. Warnings (meshes replaced by boxes with
    /// `no_meshes`) go to the summary entry, not to the terminal.
    ///
    /// Errors: [`JobError::Collision`] for geometry or environment errors (a missing mesh names the
    /// file and the link), [`JobError::Output`] when the CSV cannot be created.
    pub fn new(
        model: &'m Model,
        geometry: &GeometryModel,
        urdf_dir: &Path,
        package_paths: &[PathBuf],
        config: &CollisionConfig,
        csv_path: &Path,
    ) -> Result<Self, JobError> {
        let env = config.environment()?;
        let resolve = mesh_resolver(urdf_dir, package_paths);
        let world = CollisionWorld::new(model, geometry, &env, &resolve, config.options())?;
        let output = |source| OutputError::Io {
            path: csv_path.to_path_buf(),
            source,
        };
        let file = File::create(csv_path).map_err(output)?;
        let mut out = BufWriter::new(file);
        writeln!(out, "{CSV_HEADER}").map_err(output)?;
        out.flush().map_err(output)?;
        let tracker = ClearanceTracker::new(world.report());
        Ok(CollisionMonitor {
            model,
            world,
            data: Data::new(model),
            poses: vec![Isometry3::identity(); model.bodies.len()],
            tracker,
            out,
            path: csv_path.to_path_buf(),
            rows: 0,
            stop_on_collision: config.stop_on_collision,
            stop: None,
        })
    }

    /// Check the configuration `q` at time `t` \[s\]: record the clearances, write the contacts to
    /// the CSV. Returns [`Flow::Stop`] when a contact is found and `stop_on_collision` is set
    /// ([`CollisionMonitor::stop_reason`] then says which pair).
    pub fn sample(&mut self, t: f64, q: &DVector<f64>) -> Result<Flow, JobError> {
        body_poses_world(self.model, &mut self.data, q, &mut self.poses)?;
        let report = self.world.check(&self.poses, q);
        self.tracker.record(t, report);
        if report.colliding.is_empty() {
            return Ok(Flow::Continue);
        }
        let path = &self.path;
        let output = |source| OutputError::Io {
            path: path.clone(),
            source,
        };
        for c in &report.colliding {
            let kind = match c.kind {
                crate::collision::PairKind::SelfCollision => "self",
                crate::collision::PairKind::Environment => "environment",
            };
            let (a, b, n) = (&c.point_a, &c.point_b, &c.normal);
            writeln!(
                self.out,
                "{t},{},{},{kind},{},{},{},{},{},{},{},{},{},{}",
                c.link_a, c.link_b, c.depth, a.x, a.y, a.z, b.x, b.y, b.z, n.x, n.y, n.z
            )
            .map_err(output)?;
            self.rows += 1;
        }
        self.out.flush().map_err(output)?;
        if self.stop_on_collision {
            let c = &report.colliding[0];
            self.stop = Some(StopReason::Collision {
                link_a: c.link_a.to_string(),
                link_b: c.link_b.to_string(),
                depth: c.depth,
            });
            return Ok(Flow::Stop);
        }
        Ok(Flow::Continue)
    }

    /// Why the monitor stopped the run (the deepest pair at the first sample in contact), if it
    /// did.
    pub fn stop_reason(&self) -> Option<&StopReason> {
        self.stop.as_ref()
    }

    /// Contact rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The clearances accumulated so far.
    pub fn tracker(&self) -> &ClearanceTracker {
        &self.tracker
    }

    /// The collision world (its checked pairs, warnings, options).
    pub fn world(&self) -> &CollisionWorld {
        &self.world
    }

    /// Flush the CSV and return the summary entry (`extra.collisions`, see the module docs).
    pub fn finish(mut self) -> Result<CollisionSummary, JobError> {
        self.out.flush().map_err(|source| OutputError::Io {
            path: self.path.clone(),
            source,
        })?;
        let t = &self.tracker;
        let first_contact = t.first_contact.map(|(k, time)| FirstContact {
            t: time,
            link_a: t.pairs[k].a.to_string(),
            link_b: t.pairs[k].b.to_string(),
        });
        let options = self.world.options();
        Ok(CollisionSummary {
            checked_at: "output_samples".into(),
            contact_rows: self.rows,
            exact_distances: options.exact_distances,
            first_contact,
            margin: options.margin,
            min_distance: t.closest().and_then(|p| p.min_distance),
            pairs: t.pairs.clone(),
            samples: t.samples,
            warnings: self.world.warnings().to_vec(),
        })
    }
}

/// Without the `collision` feature there is no monitor: [`CollisionMonitor::new`] refuses the
/// `collision:` block (a type with no values, so nothing else can be called).
#[cfg(not(feature = "collision"))]
pub enum CollisionMonitor<'m> {
    #[doc(hidden)]
    _Never(
        std::convert::Infallible,
        std::marker::PhantomData<&'m Model>,
    ),
}

#[cfg(not(feature = "collision"))]
impl<'m> CollisionMonitor<'m> {
    /// Refuses: this build has no collision checks.
    pub fn new(
        _model: &'m Model,
        _geometry: &GeometryModel,
        _urdf_dir: &Path,
        _package_paths: &[PathBuf],
        _config: &CollisionConfig,
        _csv_path: &Path,
    ) -> Result<Self, JobError> {
        Err(super::SpecError::Invalid {
            key: "collision",
            message: "this build of flexkane has no collision checks (cargo feature `collision`)"
                .into(),
        }
        .into())
    }

    /// Never called (no monitor exists).
    pub fn sample(&mut self, _t: f64, _q: &DVector<f64>) -> Result<Flow, JobError> {
        match *self {
            Self::_Never(never, _) => match never {},
        }
    }

    /// Never called (no monitor exists).
    pub fn stop_reason(&self) -> Option<&StopReason> {
        match *self {
            Self::_Never(never, _) => match never {},
        }
    }

    /// Never called (no monitor exists).
    pub fn finish(self) -> Result<CollisionSummary, JobError> {
        match self {
            Self::_Never(never, _) => match never {},
        }
    }
}
