//! The one place where parry (and its glam math types) is used. Everything outside this module
//! speaks nalgebra: shapes are described by [`ShapeSpec`], poses are `Isometry3<f64>`, results
//! come back as `Vector3<f64>`.

use nalgebra::{Isometry3, Vector3};
use parry3d_f64::bounding_volume::Aabb;
use parry3d_f64::math::{Pose, Rotation, Vector};
use parry3d_f64::query;
use parry3d_f64::shape::{
    Ball, Capsule, ConvexPolyhedron, Cuboid, Cylinder, HalfSpace, SharedShape, TriMesh,
};

use super::geometry::ShapeSpec;
use super::mesh::TriangleMesh;

fn vec_in(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x, v.y, v.z)
}

fn vec_out(v: Vector) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

fn pose_in(iso: &Isometry3<f64>) -> Pose {
    let q = iso.rotation.quaternion();
    Pose::from_parts(
        vec_in(&iso.translation.vector),
        Rotation::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// An axis-aligned box in the world frame \[m\]; `min = −∞, max = +∞` for an unbounded shape.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct WorldBox {
    /// Lower corner.
    pub min: [f64; 3],
    /// Upper corner.
    pub max: [f64; 3],
}

impl WorldBox {
    const UNBOUNDED: WorldBox = WorldBox {
        min: [f64::NEG_INFINITY; 3],
        max: [f64::INFINITY; 3],
    };

    /// True when the boxes overlap in y and z (x is handled by the sweep).
    #[inline]
    pub fn overlaps_yz(&self, o: &WorldBox) -> bool {
        self.min[1] <= o.max[1]
            && o.min[1] <= self.max[1]
            && self.min[2] <= o.max[2]
            && o.min[2] <= self.max[2]
    }
}

/// Closest points (or deepest penetration) of two posed shapes, world frame.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Proximity {
    /// Signed distance [m]: positive apart, negative = −penetration depth.
    pub distance: f64,
    /// Witness point on the first shape \[m\].
    pub point_a: Vector3<f64>,
    /// Witness point on the second shape \[m\].
    pub point_b: Vector3<f64>,
    /// Unit normal from the first shape towards the second.
    pub normal: Vector3<f64>,
}

impl Proximity {
    /// The same result seen from the other shape.
    fn flipped(self) -> Proximity {
        Proximity {
            distance: self.distance,
            point_a: self.point_b,
            point_b: self.point_a,
            normal: -self.normal,
        }
    }
}

/// One parry shape with the fixed offset that maps flexkane's conventions onto parry's
/// (parry cylinders run along y, URDF cylinders along z).
#[derive(Clone)]
struct Collider {
    shape: SharedShape,
    inner: Pose,
    local_aabb: Aabb,
    unbounded: bool,
    exact_aabb: bool,
}

/// The convex hull of a point set (vertices and outward triangles). `None` when the points are
/// degenerate (fewer than 4 or all coplanar).
pub(crate) fn convex_hull(points: &[Vector3<f64>]) -> Option<TriangleMesh> {
    if points.len() < 4 {
        return None;
    }
    let pts: Vec<Vector> = points.iter().map(vec_in).collect();
    // parry's hull is documented not to panic through `try_`; guard anyway, user meshes are
    // arbitrary.
    let hull = std::panic::catch_unwind(|| parry3d_f64::transformation::try_convex_hull(&pts))
        .ok()?
        .ok()?;
    if hull.1.len() < 4 {
        return None;
    }
    Some(TriangleMesh {
        vertices: hull.0.into_iter().map(vec_out).collect(),
        triangles: hull.1,
    })
}

fn make_collider(spec: &ShapeSpec) -> Result<Collider, String> {
    let ident = Pose::IDENTITY;
    let (shape, inner, exact_aabb) = match spec {
        ShapeSpec::Box { half_extents } => (
            SharedShape::new(Cuboid::new(vec_in(half_extents))),
            ident,
            true,
        ),
        ShapeSpec::Sphere { radius } => (SharedShape::new(Ball::new(*radius)), ident, true),
        ShapeSpec::Cylinder {
            radius,
            half_length,
        } => (
            SharedShape::new(Cylinder::new(*half_length, *radius)),
            // parry's cylinder axis is y; a quarter turn about x takes y onto z.
            Pose::from_rotation(Rotation::from_axis_angle(
                Vector::X,
                std::f64::consts::FRAC_PI_2,
            )),
            true,
        ),
        ShapeSpec::Capsule {
            radius,
            half_length,
        } => (
            SharedShape::new(Capsule::new_z(*half_length, *radius)),
            ident,
            true,
        ),
        ShapeSpec::HalfSpace { normal } => {
            let n = normal.normalize();
            (SharedShape::new(HalfSpace::new(vec_in(&n))), ident, true)
        }
        ShapeSpec::ConvexHull { points } => {
            let hull = convex_hull(points)
                .ok_or("degenerate convex hull (fewer than 4 non-coplanar points)")?;
            let v: Vec<Vector> = hull.vertices.iter().map(vec_in).collect();
            let t = hull.triangles;
            let poly = std::panic::catch_unwind(|| ConvexPolyhedron::from_convex_mesh(v, &t))
                .ok()
                .flatten()
                .ok_or("degenerate convex hull")?;
            (SharedShape::new(poly), ident, false)
        }
        ShapeSpec::TriMesh {
            vertices,
            triangles,
        } => {
            let v: Vec<Vector> = vertices.iter().map(vec_in).collect();
            let mesh = TriMesh::new(v, triangles.clone())
                .map_err(|e| format!("invalid triangle mesh: {e:?}"))?;
            (SharedShape::new(mesh), ident, false)
        }
    };
    let unbounded = matches!(spec, ShapeSpec::HalfSpace { .. });
    let local_aabb = shape.compute_local_aabb();
    Ok(Collider {
        shape,
        inner,
        local_aabb,
        unbounded,
        exact_aabb,
    })
}

/// The posed shapes of a collision world: shapes, their current world poses and world boxes.
/// Setting poses and querying does not allocate (parry's penetration solver for intersecting
/// convex shapes may).
#[derive(Clone, Default)]
pub(crate) struct PosedShapes {
    colliders: Vec<Collider>,
    poses: Vec<Pose>,
    boxes: Vec<WorldBox>,
}

impl PosedShapes {
    /// Add a shape (at the identity pose); returns its index.
    pub fn push(&mut self, spec: &ShapeSpec) -> Result<usize, String> {
        let c = make_collider(spec)?;
        self.colliders.push(c);
        self.poses.push(Pose::IDENTITY);
        self.boxes.push(WorldBox::UNBOUNDED);
        self.set_pose(self.colliders.len() - 1, &Isometry3::identity(), 0.0);
        Ok(self.colliders.len() - 1)
    }

    /// Place shape `i` at `pose_world` and update its world box, grown by `inflate` \[m\] on every
    /// side.
    #[inline]
    pub fn set_pose(&mut self, i: usize, pose_world: &Isometry3<f64>, inflate: f64) {
        let c = &self.colliders[i];
        let pose = pose_in(pose_world) * c.inner;
        self.poses[i] = pose;
        self.boxes[i] = if c.unbounded {
            WorldBox::UNBOUNDED
        } else {
            let aabb = if c.exact_aabb {
                c.shape.compute_aabb(&pose)
            } else {
                c.local_aabb.transform_by(&pose)
            };
            let (lo, hi) = (aabb.mins, aabb.maxs);
            WorldBox {
                min: [lo.x - inflate, lo.y - inflate, lo.z - inflate],
                max: [hi.x + inflate, hi.y + inflate, hi.z + inflate],
            }
        };
    }

    /// World box of shape `i` as last set.
    #[inline]
    pub fn world_box(&self, i: usize) -> &WorldBox {
        &self.boxes[i]
    }

    /// Closest points of shapes `i` and `j` when closer than `max_distance` \[m\] (`∞` for any
    /// distance), the deepest penetration when they intersect. `Err` when parry has no query for
    /// the pair.
    #[inline]
    pub fn proximity(
        &self,
        i: usize,
        j: usize,
        max_distance: f64,
    ) -> Result<Option<Proximity>, ()> {
        if let (Some(sa), Some(sb)) = (self.core_segment(i), self.core_segment(j)) {
            // Capsules and balls: exact closed form (parry's GJK stops at ~5e-8 relative).
            if let Some(p) = rounded_segments(sa, sb) {
                return Ok((p.distance < max_distance).then_some(p));
            }
        }
        // parry 0.31.1's `contact_support_map_halfspace` passes the relative pose the wrong way
        // round (it forwards `pos12` unchanged to the half-space-first routine, which wants its
        // inverse), so a half-space always goes first and the result is flipped back.
        if self.colliders[j].unbounded && !self.colliders[i].unbounded {
            return Ok(self.proximity(j, i, max_distance)?.map(Proximity::flipped));
        }
        let (a, b) = (&self.colliders[i], &self.colliders[j]);
        let c = query::contact(
            &self.poses[i],
            &*a.shape,
            &self.poses[j],
            &*b.shape,
            max_distance,
        )
        .map_err(|_| ())?;
        Ok(c.map(|c| Proximity {
            distance: c.dist,
            point_a: vec_out(c.point1),
            point_b: vec_out(c.point2),
            normal: vec_out(c.normal1),
        }))
    }

    /// World segment and radius of a capsule (a ball is a segment of zero length), if shape `i`
    /// is one.
    fn core_segment(&self, i: usize) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
        let (c, pose) = (&self.colliders[i], &self.poses[i]);
        if let Some(cap) = c.shape.as_capsule() {
            Some((
                vec_out(pose * cap.segment.a),
                vec_out(pose * cap.segment.b),
                cap.radius,
            ))
        } else if let Some(ball) = c.shape.as_ball() {
            let p = vec_out(pose.translation);
            Some((p, p, ball.radius))
        } else {
            None
        }
    }

    /// Closest points of shapes `i` and `j` at any distance; `None` when they intersect (use
    /// [`PosedShapes::proximity`] then) or parry cannot answer.
    pub fn closest(&self, i: usize, j: usize) -> Option<Proximity> {
        if self.colliders[j].unbounded && !self.colliders[i].unbounded {
            return self.closest(j, i).map(Proximity::flipped);
        }
        let (a, b) = (&self.colliders[i], &self.colliders[j]);
        match query::closest_points(
            &self.poses[i],
            &*a.shape,
            &self.poses[j],
            &*b.shape,
            f64::MAX,
        )
        .ok()?
        {
            query::ClosestPoints::WithinMargin(p1, p2) => {
                let (pa, pb) = (vec_out(p1), vec_out(p2));
                let d = pb - pa;
                let n = d.norm();
                Some(Proximity {
                    distance: n,
                    point_a: pa,
                    point_b: pb,
                    normal: if n > 0.0 { d / n } else { d },
                })
            }
            _ => None,
        }
    }
}

/// Closest points of two segments `p1 q1`, `p2 q2` (Ericson, *Real-Time Collision Detection*,
/// §5.1.9), then offset by the radii. `None` when the segments intersect (no normal: parry's
/// penetration query takes over).
fn rounded_segments(
    (p1, q1, r1): (Vector3<f64>, Vector3<f64>, f64),
    (p2, q2, r2): (Vector3<f64>, Vector3<f64>, f64),
) -> Option<Proximity> {
    let (d1, d2, r) = (q1 - p1, q2 - p2, p1 - p2);
    let (a, e, f) = (d1.dot(&d1), d2.dot(&d2), d2.dot(&r));
    let tiny = 1e-300;
    let (s, t) = if a <= tiny && e <= tiny {
        (0.0, 0.0)
    } else if a <= tiny {
        (0.0, (f / e).clamp(0.0, 1.0))
    } else {
        let c = d1.dot(&r);
        if e <= tiny {
            ((-c / a).clamp(0.0, 1.0), 0.0)
        } else {
            let b = d1.dot(&d2);
            let denom = a * e - b * b;
            let mut s = if denom > 1e-14 * a * e {
                ((b * f - c * e) / denom).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let mut t = (b * s + f) / e;
            if t < 0.0 {
                t = 0.0;
                s = (-c / a).clamp(0.0, 1.0);
            } else if t > 1.0 {
                t = 1.0;
                s = ((b - c) / a).clamp(0.0, 1.0);
            }
            (s, t)
        }
    };
    let (c1, c2) = (p1 + d1 * s, p2 + d2 * t);
    let axis = c2 - c1;
    let len = axis.norm();
    if len <= 1e-12 * (1.0 + r1 + r2) {
        return None;
    }
    let n = axis / len;
    Some(Proximity {
        distance: len - r1 - r2,
        point_a: c1 + n * r1,
        point_b: c2 - n * r2,
        normal: n,
    })
}
