//! Collision geometry: shape descriptions (nalgebra only), geometry read from URDF
//! `<collision>` elements, and the segmentation of a flexible link's geometry along its beam.
//!
//! # Flexible links
//! A flexible link's collision shapes are cut by planes normal to its neutral axis into
//! [`super::CollisionOptions::flex_segments`] slabs of equal length over the beam `[0, L]` (plus one
//! piece for any part before the root, which does not move, and one for any part beyond the tip,
//! which moves rigidly with the tip section). Each slab piece is the convex hull of the part of
//! the shape inside the slab (exact for a convex shape; for a non-convex mesh, the hull of each
//! slab's part). A piece is carried rigidly by the cross-section at its mid-station `x_s`: its
//! pose in the body frame is translated by the neutral-axis displacement `δ(x_s)` and turned by
//! the proper rotation `exp(φ(x_s))` of the section (the modal sums of
//! [`crate::model::BeamModes`]). Spheres are not cut; they follow the section at their centre.
//!
//! Limits: within one slab of length `h` the bent axis departs from the piece's rigid motion by
//! about `κ h² / 8` (κ the curvature), so neighbouring pieces open small gaps or overlaps at
//! their shared faces; the cross-section does not deform (Euler–Bernoulli), there is no torsion
//! and no axial foreshortening (the linear modal model has none). Cylinders and capsules are cut
//! as circumscribed 24-gon prisms (at most 0.86 % of the radius outside the true surface).

use std::path::PathBuf;
use std::sync::Arc;

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};

use super::error::CollisionError;
use super::mesh::{load_mesh, TriangleMesh};
use super::parry_boundary::convex_hull;
use super::{CollisionOptions, MeshMode};
use crate::model::{BeamModes, GeometryModel, GeometryRole, Model, Shape};

/// A shape in its own frame \[m\]. Cylinders and capsules run along their local z axis (as URDF).
#[derive(Clone, Debug, PartialEq)]
pub enum ShapeSpec {
    /// Box with half side lengths.
    Box {
        /// Half extents along x, y, z \[m\].
        half_extents: Vector3<f64>,
    },
    /// Sphere at the origin.
    Sphere {
        /// Radius \[m\].
        radius: f64,
    },
    /// Cylinder along z, centred at the origin.
    Cylinder {
        /// Radius \[m\].
        radius: f64,
        /// Half length \[m\].
        half_length: f64,
    },
    /// Capsule along z, centred at the origin (segment of length `2 half_length`, radius).
    Capsule {
        /// Radius \[m\].
        radius: f64,
        /// Half length of the inner segment \[m\].
        half_length: f64,
    },
    /// The solid `{p : n · p ≤ 0}`: its surface passes through the origin, `normal` points out.
    HalfSpace {
        /// Outward normal (normalized when built).
        normal: Vector3<f64>,
    },
    /// Convex hull of points.
    ConvexHull {
        /// Points \[m\].
        points: Vec<Vector3<f64>>,
    },
    /// Triangle mesh (surface; non-convex allowed).
    TriMesh {
        /// Vertices \[m\].
        vertices: Vec<Vector3<f64>>,
        /// Triangles (indices into `vertices`).
        triangles: Vec<[u32; 3]>,
    },
}

/// How a shape of a link is placed in its body frame.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Placement {
    /// Fixed pose of the shape in the body frame.
    Rigid(Isometry3<f64>),
    /// Carried by the cross-section at one station of a flexible beam: pose in the body frame =
    /// `[reference + Σ disp_k e_k, exp(Σ rot_k e_k)] · pose_rel`.
    Flex {
        /// Undeformed neutral-axis point at the station (body frame) \[m\].
        reference: Vector3<f64>,
        /// Shape pose relative to the undeformed section frame (body axes, origin `reference`).
        pose_rel: Isometry3<f64>,
        /// Displacement at the station per unit modal coordinate, one per mode [m/m].
        disp: Vec<Vector3<f64>>,
        /// Rotation vector at the station per unit modal coordinate, one per mode [rad/m].
        rot: Vec<Vector3<f64>>,
        /// First modal coordinate of the body in q.
        coord_start: usize,
    },
}

impl Placement {
    /// Pose in the body frame for the state `q` (only modal coordinates are read).
    #[inline]
    pub fn pose_body(&self, q: &[f64]) -> Isometry3<f64> {
        match self {
            Placement::Rigid(p) => *p,
            Placement::Flex {
                reference,
                pose_rel,
                disp,
                rot,
                coord_start,
            } => {
                let mut d = *reference;
                let mut r = Vector3::zeros();
                for (k, (dk, rk)) in disp.iter().zip(rot).enumerate() {
                    let e = q[coord_start + k];
                    d += dk * e;
                    r += rk * e;
                }
                Isometry3::from_parts(Translation3::from(d), UnitQuaternion::from_scaled_axis(r))
                    * pose_rel
            }
        }
    }
}

/// One shape of a collision object, with its placement.
#[derive(Clone, Debug)]
pub(crate) struct Piece {
    pub spec: ShapeSpec,
    pub placement: Placement,
}

/// The collision geometry of one URDF link.
#[derive(Clone, Debug)]
pub(crate) struct LinkGeometry {
    pub name: Arc<str>,
    pub body: usize,
    pub pieces: Vec<Piece>,
}

fn check_positive(owner: &str, what: &str, v: f64) -> Result<(), CollisionError> {
    if v > 0.0 && v.is_finite() {
        Ok(())
    } else {
        Err(CollisionError::InvalidGeometry {
            owner: owner.to_string(),
            message: format!("{what} must be positive and finite, got {v}"),
        })
    }
}

/// Box, sphere, cylinder or capsule from validated dimensions.
pub(crate) fn primitive(owner: &str, g: &Shape) -> Result<Option<ShapeSpec>, CollisionError> {
    Ok(Some(match g {
        Shape::Box { size } => {
            for (i, s) in size.iter().enumerate() {
                check_positive(owner, &format!("box size[{i}]"), *s)?;
            }
            ShapeSpec::Box {
                half_extents: size * 0.5,
            }
        }
        Shape::Sphere { radius } => {
            check_positive(owner, "sphere radius", *radius)?;
            ShapeSpec::Sphere { radius: *radius }
        }
        Shape::Cylinder { radius, length } => {
            check_positive(owner, "cylinder radius", *radius)?;
            check_positive(owner, "cylinder length", *length)?;
            ShapeSpec::Cylinder {
                radius: *radius,
                half_length: 0.5 * length,
            }
        }
        Shape::Capsule { radius, length } => {
            check_positive(owner, "capsule radius", *radius)?;
            check_positive(owner, "capsule length", *length)?;
            ShapeSpec::Capsule {
                radius: *radius,
                half_length: 0.5 * length,
            }
        }
        Shape::Mesh { .. } => return Ok(None),
    }))
}

/// A mesh made into a shape: the shape and the pose of the shape in the mesh frame.
pub(crate) enum MeshOutcome {
    Shape(ShapeSpec, Isometry3<f64>),
    Skipped,
}

/// Load (or, with `no_meshes`, replace by its bounding box) a mesh.
pub(crate) fn mesh_shape(
    owner: &str,
    path: PathBuf,
    scale: Vector3<f64>,
    convex: bool,
    no_meshes: bool,
    warnings: &mut Vec<String>,
) -> Result<MeshOutcome, CollisionError> {
    for (i, s) in scale.iter().enumerate() {
        if !(s.is_finite() && *s != 0.0) {
            return Err(CollisionError::InvalidGeometry {
                owner: owner.to_string(),
                message: format!("mesh scale[{i}] must be non-zero and finite, got {s}"),
            });
        }
    }
    let loaded = if path.is_file() {
        load_mesh(&path)
            .map(|m| m.scaled(&scale))
            .map_err(|reason| CollisionError::MeshUnreadable {
                owner: owner.to_string(),
                file: path.clone(),
                reason,
            })
    } else {
        Err(CollisionError::MeshMissing {
            owner: owner.to_string(),
            file: path.clone(),
        })
    };
    if no_meshes {
        return Ok(
            match loaded.as_ref().ok().and_then(TriangleMesh::bounding_box) {
                Some((lo, hi)) => {
                    warnings.push(format!(
                        "{owner}: mesh {} replaced by its bounding box (--no-meshes)",
                        path.display()
                    ));
                    let half = ((hi - lo) * 0.5).map(|h| h.max(1e-6));
                    MeshOutcome::Shape(
                        ShapeSpec::Box { half_extents: half },
                        Isometry3::translation(
                            0.5 * (lo.x + hi.x),
                            0.5 * (lo.y + hi.y),
                            0.5 * (lo.z + hi.z),
                        ),
                    )
                }
                None => {
                    let why = match &loaded {
                        Err(e) => e.to_string(),
                        Ok(_) => "empty mesh".into(),
                    };
                    warnings.push(format!("{why}; shape skipped (--no-meshes)"));
                    MeshOutcome::Skipped
                }
            },
        );
    }
    let mesh = loaded?;
    let spec = if convex {
        ShapeSpec::ConvexHull {
            points: mesh.vertices,
        }
    } else {
        ShapeSpec::TriMesh {
            vertices: mesh.vertices,
            triangles: mesh.triangles,
        }
    };
    Ok(MeshOutcome::Shape(spec, Isometry3::identity()))
}

/// Every link's `<collision>` elements (from the loader's [`GeometryModel`]) as body-frame
/// pieces (flexible links segmented), in the order of the URDF's links.
pub(crate) fn links_from_geometry(
    model: &Model,
    geometry: &GeometryModel,
    resolve: &dyn Fn(&str) -> Result<PathBuf, String>,
    options: &CollisionOptions,
    warnings: &mut Vec<String>,
) -> Result<Vec<LinkGeometry>, CollisionError> {
    let mut out = Vec::new();
    for link in &geometry.links {
        let mut elements = geometry.of_link(link, GeometryRole::Collision).peekable();
        if elements.peek().is_none() {
            continue;
        }
        let owner = format!("link \"{link}\"");
        let body = model
            .body_of_link(link)
            .ok_or_else(|| CollisionError::InvalidGeometry {
                owner: owner.clone(),
                message: "the link is not part of the model".into(),
            })?;
        let b = &model.bodies[body];
        let link_pose = b
            .links
            .iter()
            .find(|(n, _)| n == link)
            .map(|(_, p)| *p)
            .unwrap_or_default();
        let mut pieces = Vec::new();
        for c in elements {
            let origin = link_pose * c.origin;
            let (spec, pose) = match primitive(&owner, &c.shape)? {
                Some(s) => (s, origin),
                None => {
                    let Shape::Mesh { uri, scale } = &c.shape else {
                        continue;
                    };
                    let path = resolve(uri).map_err(|reason| CollisionError::MeshUnresolved {
                        owner: owner.clone(),
                        uri: uri.clone(),
                        reason,
                    })?;
                    let scale = scale.unwrap_or(Vector3::repeat(1.0));
                    let convex = options.robot_meshes == MeshMode::ConvexHull;
                    match mesh_shape(&owner, path, scale, convex, options.no_meshes, warnings)? {
                        MeshOutcome::Shape(s, p) => (s, origin * p),
                        MeshOutcome::Skipped => continue,
                    }
                }
            };
            match (&b.modes, b.mode_coords) {
                (Some(modes), (start, n)) if n > 0 => split_flexible(
                    &owner,
                    &spec,
                    &pose,
                    modes,
                    start,
                    options.flex_segments,
                    &mut pieces,
                )?,
                _ => pieces.push(Piece {
                    spec,
                    placement: Placement::Rigid(pose),
                }),
            }
        }
        if !pieces.is_empty() {
            out.push(LinkGeometry {
                name: Arc::from(link.as_str()),
                body,
                pieces,
            });
        }
    }
    Ok(out)
}

/// Points (in the shape frame) whose convex hull is the shape or a circumscribing polyhedron.
fn hull_points(spec: &ShapeSpec) -> Vec<Vector3<f64>> {
    const SIDES: usize = 24;
    let ring = |r: f64, z: f64, out: &mut Vec<Vector3<f64>>| {
        let rc = r / (std::f64::consts::PI / SIDES as f64).cos();
        for k in 0..SIDES {
            let a = 2.0 * std::f64::consts::PI * k as f64 / SIDES as f64;
            out.push(Vector3::new(rc * a.cos(), rc * a.sin(), z));
        }
    };
    let mut p = Vec::new();
    match spec {
        ShapeSpec::Box { half_extents: h } => {
            for i in 0..8 {
                let s = |b: usize| if i & b == 0 { -1.0 } else { 1.0 };
                p.push(Vector3::new(s(1) * h.x, s(2) * h.y, s(4) * h.z));
            }
        }
        ShapeSpec::Cylinder {
            radius,
            half_length,
        } => {
            ring(*radius, -half_length, &mut p);
            ring(*radius, *half_length, &mut p);
        }
        ShapeSpec::Capsule {
            radius,
            half_length,
        } => {
            // Rings on circumscribed latitudes of both hemispheres, plus the poles.
            const LAT: usize = 6;
            for i in 0..=LAT {
                let t = std::f64::consts::FRAC_PI_2 * i as f64 / LAT as f64;
                let grow = 1.0 / (std::f64::consts::FRAC_PI_4 / LAT as f64).cos();
                let (r, z) = (radius * grow * t.cos(), radius * grow * t.sin());
                if r > 1e-12 * radius {
                    ring(r, half_length + z, &mut p);
                    ring(r, -half_length - z, &mut p);
                }
            }
            p.push(Vector3::new(0.0, 0.0, half_length + radius * 1.0001));
            p.push(Vector3::new(0.0, 0.0, -half_length - radius * 1.0001));
        }
        ShapeSpec::ConvexHull { points } => p.clone_from(points),
        ShapeSpec::TriMesh { vertices, .. } => p.clone_from(vertices),
        ShapeSpec::Sphere { .. } | ShapeSpec::HalfSpace { .. } => {}
    }
    p
}

/// Cut a shape posed at `pose` (body frame) on a flexible body into beam-carried pieces.
fn split_flexible(
    owner: &str,
    spec: &ShapeSpec,
    pose: &Isometry3<f64>,
    modes: &BeamModes,
    coord_start: usize,
    segments: usize,
    pieces: &mut Vec<Piece>,
) -> Result<(), CollisionError> {
    let station = |x: f64| -> Placement {
        let x = x.clamp(0.0, modes.length);
        let reference = modes.origin + modes.axis * x;
        let mut disp = Vec::with_capacity(modes.len());
        let mut rot = Vec::with_capacity(modes.len());
        for k in 0..modes.len() {
            let (v, s, _) = modes.shapes[k].eval(x);
            disp.push(modes.directions[k] * v);
            rot.push(modes.axis.cross(&modes.directions[k]) * s);
        }
        Placement::Flex {
            reference,
            pose_rel: Isometry3::identity(),
            disp,
            rot,
            coord_start,
        }
    };
    let along = |p: &Vector3<f64>| (p - modes.origin).dot(&modes.axis);
    if let ShapeSpec::Sphere { .. } = spec {
        let mut placement = station(along(&pose.translation.vector));
        if let Placement::Flex {
            reference,
            pose_rel,
            ..
        } = &mut placement
        {
            *pose_rel = Isometry3::translation(-reference.x, -reference.y, -reference.z) * pose;
        }
        pieces.push(Piece {
            spec: spec.clone(),
            placement,
        });
        return Ok(());
    }
    // Hull of the shape in the body frame, then slabs.
    let pts: Vec<Vector3<f64>> = hull_points(spec)
        .iter()
        .map(|p| pose.transform_point(&(*p).into()).coords)
        .collect();
    let TriangleMesh {
        vertices: verts,
        triangles: tris,
    } = convex_hull(&pts).ok_or_else(|| CollisionError::InvalidGeometry {
        owner: owner.to_string(),
        message: "collision shape on a flexible link is degenerate (flat or empty)".into(),
    })?;
    let s: Vec<f64> = verts.iter().map(along).collect();
    let (lo, hi) = s
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let l = modes.length;
    let mut cuts: Vec<(f64, f64, f64)> = Vec::new(); // (from, to, station)
    if lo < 0.0 {
        cuts.push((lo, hi.min(0.0), 0.0));
    }
    let (a, b) = (lo.max(0.0), hi.min(l));
    if b > a {
        let h = l / segments.max(1) as f64;
        let first = (a / h).floor() as usize;
        let last = ((b / h).ceil() as usize).max(first + 1);
        for i in first..last {
            let (x0, x1) = ((i as f64 * h).max(a), ((i + 1) as f64 * h).min(b));
            if x1 > x0 {
                cuts.push((x0, x1, 0.5 * (i as f64 * h + ((i + 1) as f64 * h).min(l))));
            }
        }
    }
    if hi > l {
        cuts.push((lo.max(l), hi, l));
    }
    let tol = 1e-12 * (hi - lo).max(1.0);
    for (x0, x1, xs) in cuts {
        let mut slab: Vec<Vector3<f64>> = verts
            .iter()
            .zip(&s)
            .filter(|(_, &si)| si >= x0 - tol && si <= x1 + tol)
            .map(|(v, _)| *v)
            .collect();
        for t in &tris {
            for (i, j) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                let (i, j) = (i as usize, j as usize);
                for plane in [x0, x1] {
                    let (si, sj) = (s[i] - plane, s[j] - plane);
                    if si * sj < 0.0 {
                        let u = si / (si - sj);
                        slab.push(verts[i] + (verts[j] - verts[i]) * u);
                    }
                }
            }
        }
        let placement = station(xs);
        if let Placement::Flex { reference, .. } = &placement {
            for p in &mut slab {
                *p -= reference;
            }
        }
        if convex_hull(&slab).is_none() {
            continue; // a sliver thinner than the tolerance
        }
        pieces.push(Piece {
            spec: ShapeSpec::ConvexHull { points: slab },
            placement,
        });
    }
    Ok(())
}
