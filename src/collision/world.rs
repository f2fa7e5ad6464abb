//! [`CollisionWorld`]: the collision geometry of a robot (its links, flexible ones cut into
//! slabs along the beam) and its environment, with the scratch memory to check configurations
//! without allocating: the broad phase, the pair filter and the narrow phase through the parry
//! boundary ([`super::parry_boundary`]). Built with the `collision` cargo feature.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use nalgebra::{DVector, Isometry3, Vector3};

use super::geometry::{self, LinkGeometry, MeshOutcome, Piece, Placement, ShapeSpec};
use super::parry_boundary::PosedShapes;
use super::{
    CollisionEnv, CollisionError, CollisionOptions, CollisionReport, Contact, ObstacleShape,
    PairDistance, PairKind,
};
use crate::model::{GeometryModel, Model, Shape};

/// A shape of the world: which object owns it and how it is placed.
#[derive(Clone, Debug)]
struct ShapeSlot {
    object: u32,
    /// Body whose frame the placement is in; `None` for a world-fixed obstacle.
    body: Option<usize>,
    placement: Placement,
}

const NO_PAIR: u32 = u32::MAX;

/// Collision geometry of a robot and its environment with the scratch memory to check
/// configurations. Made once per robot and environment; [`CollisionWorld::check`] is
/// allocation-free.
pub struct CollisionWorld {
    options: CollisionOptions,
    n_bodies: usize,
    dof: usize,
    /// Object names: links with geometry (URDF order), then obstacles.
    names: Vec<Arc<str>>,
    n_links: usize,
    slots: Vec<ShapeSlot>,
    /// Shapes of each object: `ranges[o] = (first, end)` into `slots`.
    ranges: Vec<(usize, usize)>,
    shapes: PosedShapes,
    /// `pair_of[a * n_objects + b]`: index of the checked pair, or `NO_PAIR`.
    pair_of: Vec<u32>,
    /// Object indices (a < b) of each checked pair.
    pair_objects: Vec<(u32, u32)>,
    /// Sweep order (shape indices sorted by world box min x).
    order: Vec<u32>,
    /// Per pair: the normal of the best proximity (for the report).
    normals: Vec<Vector3<f64>>,
    report: CollisionReport,
    warnings: Vec<String>,
}

fn suggest<'a>(name: &str, known: impl Iterator<Item = &'a str>) -> Option<String> {
    known
        .map(|k| (strsim::jaro_winkler(name, k), k))
        .filter(|(s, _)| *s > 0.8)
        .max_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, k)| k.to_string())
}

impl CollisionWorld {
    /// Build the collision world.
    ///
    /// - `model`: the robot (bodies after fixed-joint merging; flexible bodies carry modes).
    /// - `geometry`: the links' `<collision>` elements, as the loader read them with the model.
    /// - `env`: obstacles and allowed pairs.
    /// - `resolve`: maps a URDF mesh URI (`package://…`, relative, `file://…`) to a path.
    ///
    /// Errors: a missing or unreadable mesh (naming file and link), invalid dimensions, an allowed
    /// pair naming something unknown, a duplicate obstacle name, options out of range.
    pub fn new(
        model: &Model,
        geometry: &GeometryModel,
        env: &CollisionEnv,
        resolve: &dyn Fn(&str) -> Result<PathBuf, String>,
        options: CollisionOptions,
    ) -> Result<Self, CollisionError> {
        check_options(&options)?;
        let mut warnings = Vec::new();
        let links =
            geometry::links_from_geometry(model, geometry, resolve, &options, &mut warnings)?;
        let mut names: Vec<Arc<str>> = links.iter().map(|l| l.name.clone()).collect();
        let n_links = links.len();
        let mut object_pieces: Vec<(Option<usize>, Vec<Piece>)> = links
            .into_iter()
            .map(|LinkGeometry { body, pieces, .. }| (Some(body), pieces))
            .collect();
        let obstacles = Obstacles {
            env,
            geometry,
            resolve,
            options: &options,
        };
        obstacles.add(&mut names, &mut object_pieces, &mut warnings)?;
        let (shapes, slots, ranges) = place_shapes(object_pieces, &names, n_links)?;

        // Pairs.
        let link_body: Vec<usize> = slots
            .iter()
            .filter_map(|s| s.body.map(|b| (s.object, b)))
            .fold(vec![0; n_links], |mut v, (o, b)| {
                v[o as usize] = b;
                v
            });
        let allowed = allowed_matrix(env, geometry, &names)?;
        let objects = Objects {
            names: &names,
            n_links,
            ranges: &ranges,
            link_body: &link_body,
        };
        let (pair_of, pair_objects, pairs) = objects.checked_pairs(model, &options, &allowed);
        // Every shape pair of a checked pair must have a parry query.
        for &(a, b) in &pair_objects {
            for i in ranges[a as usize].0..ranges[a as usize].1 {
                for j in ranges[b as usize].0..ranges[b as usize].1 {
                    if shapes.proximity(i, j, 0.0).is_err() {
                        return Err(CollisionError::UnsupportedPair {
                            a: names[a as usize].to_string(),
                            b: names[b as usize].to_string(),
                        });
                    }
                }
            }
        }
        let n_pairs = pairs.len();
        let order = (0..slots.len() as u32).collect();
        Ok(CollisionWorld {
            report: CollisionReport {
                colliding: Vec::with_capacity(n_pairs),
                pairs,
                closest: None,
                margin: options.margin,
                exact_distances: options.exact_distances,
            },
            options,
            n_bodies: model.bodies.len(),
            dof: model.dof(),
            names,
            n_links,
            slots,
            ranges,
            shapes,
            pair_of,
            pair_objects,
            order,
            normals: vec![Vector3::zeros(); n_pairs],
            warnings,
        })
    }

    /// Warnings from building (meshes replaced by boxes or skipped with `no_meshes`).
    pub fn warnings(&self) -> &[String] {
        &self.warnings
    }

    /// The checked pairs as (first, second) names, in report order.
    pub fn checked_pairs(&self) -> impl Iterator<Item = (&str, &str)> {
        self.pair_objects
            .iter()
            .map(|&(a, b)| (&*self.names[a as usize], &*self.names[b as usize]))
    }

    /// Number of collision shapes (after flexible segmentation), robot and obstacles.
    pub fn n_shapes(&self) -> usize {
        self.slots.len()
    }

    /// Names of the links that have collision geometry (URDF order).
    pub fn link_names(&self) -> impl Iterator<Item = &str> {
        self.names[..self.n_links].iter().map(|n| &**n)
    }

    /// The options in use.
    pub fn options(&self) -> &CollisionOptions {
        &self.options
    }

    /// Check one configuration.
    ///
    /// - `body_poses_world[i]`: world pose of body `i`'s frame (`model.bodies.len()` entries; the
    ///   kinematics of the parent's deflection included, as `kane` computes them).
    /// - `q`: the generalized coordinates (`model.dof()` entries); only the modal coordinates of
    ///   flexible links are read, to deform their shapes.
    ///
    /// # Panics
    /// When the slice sizes do not match the model (a programming error; use
    /// [`CollisionWorld::try_check`] to get an error instead).
    pub fn check(
        &mut self,
        body_poses_world: &[Isometry3<f64>],
        q: &DVector<f64>,
    ) -> &CollisionReport {
        if let Err(e) = self.validate(body_poses_world, q) {
            panic!("{e}");
        }
        self.run(body_poses_world, q.as_slice());
        &self.report
    }

    /// [`CollisionWorld::check`] with an error instead of a panic on mismatched sizes.
    pub fn try_check(
        &mut self,
        body_poses_world: &[Isometry3<f64>],
        q: &DVector<f64>,
    ) -> Result<&CollisionReport, CollisionError> {
        self.validate(body_poses_world, q)?;
        self.run(body_poses_world, q.as_slice());
        Ok(&self.report)
    }

    /// The report of the last check.
    pub fn report(&self) -> &CollisionReport {
        &self.report
    }

    fn validate(&self, poses: &[Isometry3<f64>], q: &DVector<f64>) -> Result<(), CollisionError> {
        if poses.len() != self.n_bodies {
            return Err(CollisionError::InputSize {
                message: format!(
                    "{} body poses given, the model has {} bodies",
                    poses.len(),
                    self.n_bodies
                ),
            });
        }
        if q.len() != self.dof {
            return Err(CollisionError::InputSize {
                message: format!(
                    "q has {} entries, the model has {} coordinates",
                    q.len(),
                    self.dof
                ),
            });
        }
        if let Some(i) = q.iter().position(|v| !v.is_finite()) {
            return Err(CollisionError::InputSize {
                message: format!("q[{i}] is not finite ({})", q[i]),
            });
        }
        let finite = |p: &Isometry3<f64>| {
            p.translation
                .vector
                .iter()
                .chain(p.rotation.coords.iter())
                .all(|v| v.is_finite())
        };
        if let Some(i) = poses.iter().position(|p| !finite(p)) {
            return Err(CollisionError::InputSize {
                message: format!("body pose {i} is not finite"),
            });
        }
        Ok(())
    }

    fn run(&mut self, poses: &[Isometry3<f64>], q: &[f64]) {
        let exact = self.options.exact_distances;
        let margin = self.options.margin;
        let inflate = 0.5 * margin;
        for (i, slot) in self.slots.iter().enumerate() {
            let pose = match slot.body {
                Some(b) => poses[b] * slot.placement.pose_body(q),
                None => slot.placement.pose_body(q),
            };
            self.shapes.set_pose(i, &pose, inflate);
        }
        for (p, n) in self.report.pairs.iter_mut().zip(&mut self.normals) {
            p.distance = None;
            p.point_a = None;
            p.point_b = None;
            *n = Vector3::zeros();
        }
        if exact {
            for p in 0..self.pair_objects.len() {
                let (a, b) = self.pair_objects[p];
                for i in self.ranges[a as usize].0..self.ranges[a as usize].1 {
                    for j in self.ranges[b as usize].0..self.ranges[b as usize].1 {
                        self.narrow(i, j, p, f64::INFINITY);
                    }
                }
            }
        } else {
            // Insertion sort on box min x: nearly linear when the order barely changes.
            let (order, shapes) = (&mut self.order, &self.shapes);
            for k in 1..order.len() {
                let mut m = k;
                let v = order[k];
                let key = shapes.world_box(v as usize).min[0];
                while m > 0 && shapes.world_box(order[m - 1] as usize).min[0] > key {
                    order[m] = order[m - 1];
                    m -= 1;
                }
                order[m] = v;
            }
            let n_obj = self.names.len();
            for ii in 0..self.order.len() {
                let i = self.order[ii] as usize;
                let bi = *self.shapes.world_box(i);
                let oi = self.slots[i].object as usize;
                for jj in (ii + 1)..self.order.len() {
                    let j = self.order[jj] as usize;
                    let bj = self.shapes.world_box(j);
                    if bj.min[0] > bi.max[0] {
                        break;
                    }
                    let p = self.pair_of[oi * n_obj + self.slots[j].object as usize];
                    if p != NO_PAIR && bi.overlaps_yz(bj) {
                        self.narrow(i, j, p as usize, margin);
                    }
                }
            }
        }
        // Contacts and the closest pair.
        self.report.colliding.clear();
        self.report.closest = None;
        let mut best = f64::INFINITY;
        for (k, p) in self.report.pairs.iter().enumerate() {
            if let Some(d) = p.distance {
                if d < best {
                    best = d;
                    self.report.closest = Some(k);
                }
                if d <= 0.0 {
                    self.report.colliding.push(Contact {
                        link_a: p.a.clone(),
                        link_b: p.b.clone(),
                        kind: p.kind,
                        depth: -d,
                        point_a: p.point_a.unwrap_or_default(),
                        point_b: p.point_b.unwrap_or_default(),
                        normal: self.normals[k],
                    });
                }
            }
        }
        // Deepest first (sort_unstable_by does not allocate).
        self.report
            .colliding
            .sort_unstable_by(|x, y| y.depth.total_cmp(&x.depth));
    }

    /// Narrow phase of shapes `i`, `j` for pair `p`; keeps the smallest distance of the pair.
    #[inline]
    fn narrow(&mut self, i: usize, j: usize, p: usize, max_distance: f64) {
        // Orient so that the first shape belongs to the pair's first object.
        let (i, j) = if self.slots[i].object == self.pair_objects[p].0 {
            (i, j)
        } else {
            (j, i)
        };
        let found = match self.shapes.proximity(i, j, max_distance) {
            Ok(Some(c)) => Some(c),
            // Beyond the contact query's reach with an unbounded request: fall back to distance.
            Ok(None) if max_distance.is_infinite() => self.shapes.closest(i, j),
            _ => None,
        };
        if let Some(c) = found {
            let pair = &mut self.report.pairs[p];
            if pair.distance.is_none_or(|d| c.distance < d) {
                pair.distance = Some(c.distance);
                pair.point_a = Some(c.point_a);
                pair.point_b = Some(c.point_b);
                self.normals[p] = c.normal;
            }
        }
    }
}

/// The options' ranges: a non-negative finite margin, 1…1000 slabs per flexible link.
fn check_options(options: &CollisionOptions) -> Result<(), CollisionError> {
    if !(options.margin >= 0.0 && options.margin.is_finite()) {
        return Err(CollisionError::InvalidOption {
            option: "margin",
            message: format!(
                "must be non-negative and finite [m], got {}",
                options.margin
            ),
        });
    }
    if options.flex_segments == 0 || options.flex_segments > 1000 {
        return Err(CollisionError::InvalidOption {
            option: "flex_segments",
            message: format!("must be between 1 and 1000, got {}", options.flex_segments),
        });
    }
    Ok(())
}

/// What turning the environment's obstacles into objects needs.
struct Obstacles<'a> {
    env: &'a CollisionEnv,
    geometry: &'a GeometryModel,
    resolve: &'a dyn Fn(&str) -> Result<PathBuf, String>,
    options: &'a CollisionOptions,
}

impl Obstacles<'_> {
    /// Append each obstacle (world-fixed) to `names` and `object_pieces`, after the links:
    /// its name must differ from every link's and every other obstacle's, its pose be finite.
    fn add(
        &self,
        names: &mut Vec<Arc<str>>,
        object_pieces: &mut Vec<(Option<usize>, Vec<Piece>)>,
        warnings: &mut Vec<String>,
    ) -> Result<(), CollisionError> {
        let n_links = names.len();
        for ob in &self.env.obstacles {
            let owner = format!("obstacle \"{}\"", ob.name);
            if self.geometry.has_link(&ob.name) {
                return Err(CollisionError::DuplicateName {
                    name: ob.name.clone(),
                    other: format!("link \"{}\"", ob.name),
                });
            }
            if names[n_links..].iter().any(|n| **n == *ob.name) {
                return Err(CollisionError::DuplicateName {
                    name: ob.name.clone(),
                    other: "another obstacle".into(),
                });
            }
            let pose = ob.pose.isometry();
            if !(ob
                .pose
                .xyz
                .iter()
                .chain(&ob.pose.rpy)
                .all(|v| v.is_finite()))
            {
                return Err(CollisionError::InvalidGeometry {
                    owner,
                    message: "pose values must be finite".into(),
                });
            }
            let (spec, local) = obstacle_shape(
                &owner,
                &ob.shape,
                self.env.base_dir.as_deref(),
                self.resolve,
                self.options,
                warnings,
            )?;
            names.push(Arc::from(ob.name.as_str()));
            let pieces = match spec {
                Some(spec) => vec![Piece {
                    spec,
                    placement: Placement::Rigid(pose * local),
                }],
                None => Vec::new(),
            };
            object_pieces.push((None, pieces));
        }
        Ok(())
    }
}

/// The shapes of every object in one posed set: the slots (owner, body, placement) and each
/// object's range of slots.
#[allow(clippy::type_complexity)]
fn place_shapes(
    object_pieces: Vec<(Option<usize>, Vec<Piece>)>,
    names: &[Arc<str>],
    n_links: usize,
) -> Result<(PosedShapes, Vec<ShapeSlot>, Vec<(usize, usize)>), CollisionError> {
    let mut shapes = PosedShapes::default();
    let mut slots = Vec::new();
    let mut ranges = Vec::new();
    for (o, (body, pieces)) in object_pieces.into_iter().enumerate() {
        let first = slots.len();
        for p in pieces {
            shapes
                .push(&p.spec)
                .map_err(|message| CollisionError::InvalidGeometry {
                    owner: object_label(&names[o], o < n_links),
                    message,
                })?;
            slots.push(ShapeSlot {
                object: o as u32,
                body,
                placement: p.placement,
            });
        }
        ranges.push((first, slots.len()));
    }
    Ok((shapes, slots, ranges))
}

/// The symmetric object-by-object matrix of the pairs the environment allows (its
/// `allowed_pairs` and the SRDF's `<disable_collisions>`); every name must be a link of the
/// robot or an obstacle.
fn allowed_matrix(
    env: &CollisionEnv,
    geometry: &GeometryModel,
    names: &[Arc<str>],
) -> Result<Vec<bool>, CollisionError> {
    let n_obj = names.len();
    let mut allowed = vec![false; n_obj * n_obj];
    let all_names: Vec<&str> = geometry
        .links
        .iter()
        .map(String::as_str)
        .chain(env.obstacles.iter().map(|o| o.name.as_str()))
        .collect();
    let mut allow = |a: &str, b: &str, source: String| -> Result<(), CollisionError> {
        for n in [a, b] {
            if !all_names.contains(&n) {
                return Err(CollisionError::UnknownName {
                    source_name: source,
                    a: a.into(),
                    b: b.into(),
                    name: n.into(),
                    suggestion: suggest(n, all_names.iter().copied()),
                });
            }
        }
        // Links without geometry are valid names but have nothing to check.
        if let (Some(i), Some(j)) = (
            names.iter().position(|x| **x == *a),
            names.iter().position(|x| **x == *b),
        ) {
            allowed[i * n_obj + j] = true;
            allowed[j * n_obj + i] = true;
        }
        Ok(())
    };
    for (k, [a, b]) in env.allowed_pairs.iter().enumerate() {
        allow(a, b, format!("allowed_pairs[{k}]"))?;
    }
    for (a, b, file) in &env.srdf_pairs {
        allow(a, b, format!("{}: <disable_collisions>", file.display()))?;
    }
    Ok(allowed)
}

/// The objects of a world being built: names (links first), their slot ranges and the links'
/// bodies.
struct Objects<'a> {
    names: &'a [Arc<str>],
    n_links: usize,
    ranges: &'a [(usize, usize)],
    link_body: &'a [usize],
}

impl Objects<'_> {
    /// The pairs to check: every link with every later object, except allowed pairs, objects
    /// without shapes, links of one body and (with `exclude_adjacent`) of parent and child
    /// bodies. Returns the pair index of each object pair (`NO_PAIR` when unchecked), each
    /// pair's objects and its report entry.
    #[allow(clippy::type_complexity)]
    fn checked_pairs(
        &self,
        model: &Model,
        options: &CollisionOptions,
        allowed: &[bool],
    ) -> (Vec<u32>, Vec<(u32, u32)>, Vec<PairDistance>) {
        let (names, n_links, ranges) = (self.names, self.n_links, self.ranges);
        let n_obj = names.len();
        let mut pair_of = vec![NO_PAIR; n_obj * n_obj];
        let mut pair_objects = Vec::new();
        let mut pairs = Vec::new();
        for i in 0..n_links {
            for j in (i + 1)..n_obj {
                if allowed[i * n_obj + j]
                    || ranges[i].0 == ranges[i].1
                    || ranges[j].0 == ranges[j].1
                {
                    continue;
                }
                if j < n_links {
                    let (bi, bj) = (self.link_body[i], self.link_body[j]);
                    if bi == bj {
                        continue;
                    }
                    let adjacent =
                        model.bodies[bi].parent == Some(bj) || model.bodies[bj].parent == Some(bi);
                    if options.exclude_adjacent && adjacent {
                        continue;
                    }
                }
                let p = pair_objects.len() as u32;
                pair_of[i * n_obj + j] = p;
                pair_of[j * n_obj + i] = p;
                pair_objects.push((i as u32, j as u32));
                pairs.push(PairDistance {
                    a: names[i].clone(),
                    b: names[j].clone(),
                    kind: if j < n_links {
                        PairKind::SelfCollision
                    } else {
                        PairKind::Environment
                    },
                    distance: None,
                    point_a: None,
                    point_b: None,
                });
            }
        }
        (pair_of, pair_objects, pairs)
    }
}

fn object_label(name: &str, is_link: bool) -> String {
    if is_link {
        format!("link \"{name}\"")
    } else {
        format!("obstacle \"{name}\"")
    }
}

/// Shape of an obstacle in its frame (and the shape's pose in the obstacle frame).
fn obstacle_shape(
    owner: &str,
    shape: &ObstacleShape,
    base_dir: Option<&Path>,
    resolve: &dyn Fn(&str) -> Result<PathBuf, String>,
    options: &CollisionOptions,
    warnings: &mut Vec<String>,
) -> Result<(Option<ShapeSpec>, Isometry3<f64>), CollisionError> {
    let id = Isometry3::identity();
    let primitive = |g: Shape| geometry::primitive(owner, &g).map(|s| (s, id));
    Ok(match shape {
        ObstacleShape::Box(s) => primitive(Shape::Box {
            size: Vector3::from(*s),
        })?,
        ObstacleShape::Sphere(r) => primitive(Shape::Sphere { radius: *r })?,
        ObstacleShape::Cylinder { radius, length } => primitive(Shape::Cylinder {
            radius: *radius,
            length: *length,
        })?,
        ObstacleShape::Capsule { radius, length } => primitive(Shape::Capsule {
            radius: *radius,
            length: *length,
        })?,
        ObstacleShape::HalfSpace { normal } => {
            let n = Vector3::from(*normal);
            if !(n.norm() > 0.0 && n.iter().all(|v| v.is_finite())) {
                return Err(CollisionError::InvalidGeometry {
                    owner: owner.into(),
                    message: format!(
                        "half_space normal must be non-zero and finite, got {normal:?}"
                    ),
                });
            }
            (
                Some(ShapeSpec::HalfSpace {
                    normal: n.normalize(),
                }),
                id,
            )
        }
        ObstacleShape::Mesh {
            file,
            scale,
            convex,
        } => {
            let path = if file.starts_with("package://") || file.starts_with("file://") {
                resolve(file).map_err(|reason| CollisionError::MeshUnresolved {
                    owner: owner.into(),
                    uri: file.clone(),
                    reason,
                })?
            } else {
                match base_dir {
                    Some(d) if Path::new(file).is_relative() => d.join(file),
                    _ => PathBuf::from(file),
                }
            };
            match geometry::mesh_shape(
                owner,
                path,
                Vector3::from(*scale),
                *convex,
                options.no_meshes,
                warnings,
            )? {
                MeshOutcome::Shape(s, p) => (Some(s), p),
                MeshOutcome::Skipped => (None, id),
            }
        }
    })
}
