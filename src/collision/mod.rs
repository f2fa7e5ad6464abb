//! Link collision checking with parry: self-collision and collision with a static environment,
//! flexible links taken in their deformed shape.
//!
//! # Use
//! ```ignore
//! let env = CollisionEnv::from_file("env.yaml".as_ref())?;
//! let robot = load_robot(urdf_path, &LoadOptions::default())?;   // model + its GeometryModel
//! let mut world = CollisionWorld::new(&robot.model, &robot.geometry, &env, &resolver, CollisionOptions::default())?;
//! let report = world.check(&body_poses_world, &q);   // world poses of every body frame + state
//! for c in &report.colliding { println!("{} / {}: {:.4} m deep", c.link_a, c.link_b, c.depth); }
//! ```
//!
//! # What is checked
//! - Geometry: every URDF `<collision>` (box, cylinder, sphere, capsule, mesh with scale) at its
//!   origin, on the body the link was merged into. Robot meshes are taken as their **convex
//!   hull** by default ([`MeshMode::ConvexHull`]): link meshes are close to convex, the hull
//!   gives meaningful penetration depths (GJK/EPA) and is fast, and it is conservative (never
//!   misses a contact the mesh has). [`MeshMode::TriMesh`] keeps the triangles for strongly
//!   non-convex links (penetration depths are then only local). Obstacle meshes are triangle
//!   meshes unless marked `convex`.
//! - Flexible links collide with their deformed shape (see [`geometry`] for the segmentation
//!   and its limits).
//! - Pairs: every pair of links on different bodies, except parent–child bodies
//!   ([`CollisionOptions::exclude_adjacent`]) and allowed pairs (YAML or SRDF); every link
//!   against every obstacle, except allowed pairs. Obstacles are not checked against each other.
//!
//! # Broad phase
//! Each check places every shape, takes its world box grown by half the margin and runs a
//! sweep-and-prune along world x (the order is kept between checks and re-sorted by insertion,
//! nearly linear for small motions); only box-overlapping shape pairs of checked object pairs go
//! to parry's narrow phase. Nothing is allocated per check (parry's EPA, used for intersecting
//! convex shapes, allocates its own scratch).
//!
//! Speed (criterion, `cargo bench --bench collision`, 2 shared cores): the 6-DoF test arm with
//! seven mesh links (32-gon hulls) and a box tool, among a floor, 30 primitives and a mesh
//! obstacle (40 shapes, 275 checked pairs), along a path where half the configurations touch
//! something: about 22 µs per configuration with the default 5 cm margin, 30 µs with the forearm
//! flexible (8 slabs), about 1 ms with exact distances for every pair.
//!
//! # Distances
//! For each checked pair the report holds the signed distance (negative: penetration) when it
//! is below [`CollisionOptions::margin`], `None` beyond; with
//! [`CollisionOptions::exact_distances`] every pair's distance is computed, however far.

pub mod env;
pub mod error;
#[cfg(feature = "collision")]
pub mod geometry;
pub mod mesh;
#[cfg(feature = "collision")]
mod parry_boundary;
pub mod tracker;
#[cfg(feature = "collision")]
mod world;

use std::sync::Arc;

use nalgebra::Vector3;
use serde::{Serialize, Serializer};

pub use env::{parse_srdf_disabled, CollisionEnv, Obstacle, ObstacleShape, PoseSpec};
pub use error::CollisionError;
#[cfg(feature = "collision")]
pub use geometry::ShapeSpec;
pub use mesh::{load_mesh, TriangleMesh};
pub use tracker::{ClearanceTracker, PairSummary};
#[cfg(feature = "collision")]
pub use world::CollisionWorld;

/// How robot link meshes become collision shapes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum MeshMode {
    /// The mesh's convex hull (default; see the module docs for why).
    #[default]
    ConvexHull,
    /// The mesh's triangles.
    TriMesh,
}

/// Settings of a [`CollisionWorld`].
#[derive(Clone, Debug, PartialEq)]
pub struct CollisionOptions {
    /// Distances are reported for pairs closer than this \[m\]. Default 0.05 m: a clearance worth
    /// knowing about for an arm, small enough that the broad phase prunes most pairs.
    pub margin: f64,
    /// Compute the distance of every checked pair however far (no broad-phase pruning). Default
    /// false.
    pub exact_distances: bool,
    /// Replace each mesh by its bounding box (when the file is readable; otherwise skip the
    /// shape), with a warning. Default false.
    pub no_meshes: bool,
    /// Skip pairs of links on parent and child bodies (they touch at their joint). Default true.
    pub exclude_adjacent: bool,
    /// Slabs per flexible link along its beam. Default 8 (see [`geometry`] for the error).
    pub flex_segments: usize,
    /// Robot meshes as convex hulls (default) or triangle meshes.
    pub robot_meshes: MeshMode,
}

impl Default for CollisionOptions {
    fn default() -> Self {
        CollisionOptions {
            margin: 0.05,
            exact_distances: false,
            no_meshes: false,
            exclude_adjacent: true,
            flex_segments: 8,
            robot_meshes: MeshMode::ConvexHull,
        }
    }
}

/// Whether a pair is link–link or link–obstacle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum PairKind {
    /// Two links of the robot.
    #[serde(rename = "self")]
    SelfCollision,
    /// A link and an obstacle.
    Environment,
}

fn ser_name<S: Serializer>(n: &Arc<str>, s: S) -> Result<S::Ok, S::Error> {
    s.serialize_str(n)
}

fn de_name<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Arc<str>, D::Error> {
    <String as serde::Deserialize>::deserialize(d).map(Arc::from)
}

/// The proximity of one checked pair at the last configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct PairDistance {
    /// First link.
    #[serde(serialize_with = "ser_name")]
    pub a: Arc<str>,
    /// Second link or obstacle.
    #[serde(serialize_with = "ser_name")]
    pub b: Arc<str>,
    /// Link–link or link–obstacle.
    pub kind: PairKind,
    /// Signed distance \[m\] (negative: penetration depth), `None` when farther than the margin
    /// (and exact distances were not asked for).
    pub distance: Option<f64>,
    /// Witness point on `a`, world frame \[m\] (closest point, or deepest point when penetrating).
    pub point_a: Option<Vector3<f64>>,
    /// Witness point on `b`, world frame \[m\].
    pub point_b: Option<Vector3<f64>>,
}

/// A pair in contact or penetrating at the last configuration.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Contact {
    /// First link.
    #[serde(serialize_with = "ser_name")]
    pub link_a: Arc<str>,
    /// Second link or obstacle.
    #[serde(serialize_with = "ser_name")]
    pub link_b: Arc<str>,
    /// Link–link or link–obstacle.
    pub kind: PairKind,
    /// Penetration depth \[m\] (≥ 0).
    pub depth: f64,
    /// Deepest point of `a` inside `b`, world frame \[m\].
    pub point_a: Vector3<f64>,
    /// Deepest point of `b` inside `a`, world frame \[m\].
    pub point_b: Vector3<f64>,
    /// Contact normal from `a` towards `b` (world frame, unit).
    pub normal: Vector3<f64>,
}

/// Result of [`CollisionWorld::check`].
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct CollisionReport {
    /// Pairs in contact (distance ≤ 0), deepest first.
    pub colliding: Vec<Contact>,
    /// Every checked pair, in a fixed order (links in URDF order, then obstacles).
    pub pairs: Vec<PairDistance>,
    /// Index into `pairs` of the pair with the smallest distance, if any distance was found.
    pub closest: Option<usize>,
    /// The margin used \[m\].
    pub margin: f64,
    /// Whether every pair's distance was computed.
    pub exact_distances: bool,
}

impl CollisionReport {
    /// True when some pair is in contact.
    pub fn in_collision(&self) -> bool {
        !self.colliding.is_empty()
    }

    /// The smallest signed distance over the checked pairs \[m\], `None` when every pair is beyond
    /// the margin.
    pub fn min_distance(&self) -> Option<f64> {
        self.closest.and_then(|i| self.pairs[i].distance)
    }

    /// The entry for a pair, in either order.
    pub fn pair(&self, a: &str, b: &str) -> Option<&PairDistance> {
        self.pairs
            .iter()
            .find(|p| (&*p.a == a && &*p.b == b) || (&*p.a == b && &*p.b == a))
    }
}
