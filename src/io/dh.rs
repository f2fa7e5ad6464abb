//! Denavit–Hartenberg parameters of a serial chain, computed from the joint axes of the
//! undeformed URDF geometry at zero joint coordinates.
//!
//! Each joint axis is a line in the root frame; consecutive axes are linked by their common
//! normal (for parallel axes, the normal through the previous frame origin; for intersecting
//! axes, the normal along `z_i × z_{i+1}`). Both conventions are given:
//!
//! - **standard** (Denavit–Hartenberg 1955, as in Spong): frame `i` sits on the axis of joint
//!   `i+1`; `T = base · Π_i Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i) · tool`;
//! - **modified** (Craig): frame `i` sits on the axis of joint `i`;
//!   `T = base · Π_i Rx(α_{i-1}) Tx(a_{i-1}) Rz(θ_i) Tz(d_i) · tool`.
//!
//! The joint coordinate adds to `θ_i` (revolute, continuous) or `d_i` (prismatic); the table holds
//! the constant offsets at zero joint coordinate. DH frame 0 lies on the first axis at the foot of
//! the root origin (x as close to the root's x as possible), DH frame n on the last axis at the
//! foot of the last link's origin, so `d_1` and `d_n` carry the offsets along the end axes as in
//! published tables. Where the URDF frames are not DH frames (four parameters cannot express an
//! arbitrary placement), the constant transforms `base` (root → DH frame 0) and `tool` (DH frame
//! n → last link) hold the rest; for the UR5 both are the identity. "Last link" is the body of
//! the last moving joint (fixed children merged into it). Fixed bodies along the chain (a payload
//! on a flexible link) are passed through.
//! Geometry with no DH description (a branch: grippers, two arms) gives a plain reason instead.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use serde::Serialize;

use crate::model::{Joint, JointKind, Model};

/// One row of a DH table. Units: \[m\] and \[rad\].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DhRow {
    /// The URDF joint.
    pub joint: String,
    /// Its kind (the joint coordinate adds to `theta` for rotational joints, to `d` for
    /// prismatic ones).
    pub kind: JointKind,
    /// Link length `a` \[m\] (`a_{i-1}` in the modified convention).
    pub a: f64,
    /// Link twist `α` \[rad\] (`α_{i-1}` in the modified convention).
    pub alpha: f64,
    /// Link offset `d` \[m\] at zero joint coordinate.
    pub d: f64,
    /// Joint angle `θ` \[rad\] at zero joint coordinate.
    pub theta: f64,
}

/// DH tables of a serial chain in both conventions, with the constant transforms that place
/// them in the URDF frames.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct DhTable {
    /// Standard DH rows, one per moving joint from the root.
    pub standard: Vec<DhRow>,
    /// Modified DH rows.
    pub modified: Vec<DhRow>,
    /// Pose of the standard DH frame 0 in the root frame.
    #[serde(skip)]
    pub base_standard: Isometry3<f64>,
    /// Pose of the last link frame (body of the last moving joint) in the standard DH frame n.
    #[serde(skip)]
    pub tool_standard: Isometry3<f64>,
    /// Pose of the modified DH frame 0 in the root frame.
    #[serde(skip)]
    pub base_modified: Isometry3<f64>,
    /// Pose of the last link frame in the modified DH frame n.
    #[serde(skip)]
    pub tool_modified: Isometry3<f64>,
}

impl DhTable {
    /// Pose of the last link frame in the root frame for joint coordinates `q` (standard rows).
    pub fn forward_standard(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = self.base_standard;
        for (r, &qi) in self.standard.iter().zip(q) {
            let (th, d) = variable(r, qi);
            t = t * rz(th) * tz(d) * tx(r.a) * rx(r.alpha);
        }
        t * self.tool_standard
    }

    /// Pose of the last link frame in the root frame for joint coordinates `q` (modified rows).
    pub fn forward_modified(&self, q: &[f64]) -> Isometry3<f64> {
        let mut t = self.base_modified;
        for (r, &qi) in self.modified.iter().zip(q) {
            let (th, d) = variable(r, qi);
            t = t * rx(r.alpha) * tx(r.a) * rz(th) * tz(d);
        }
        t * self.tool_modified
    }
}

fn variable(r: &DhRow, q: f64) -> (f64, f64) {
    if r.kind.is_rotational() {
        (r.theta + q, r.d)
    } else {
        (r.theta, r.d + q)
    }
}

fn rz(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), a),
    )
}
fn rx(a: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), a),
    )
}
fn tz(d: f64) -> Isometry3<f64> {
    Isometry3::translation(0.0, 0.0, d)
}
fn tx(d: f64) -> Isometry3<f64> {
    Isometry3::translation(d, 0.0, 0.0)
}

/// A frame given by origin, x and z axes (unit, orthogonal).
#[derive(Clone, Copy)]
struct Frame {
    o: Vector3<f64>,
    x: Vector3<f64>,
    z: Vector3<f64>,
}

impl Frame {
    fn iso(&self) -> Isometry3<f64> {
        let y = self.z.cross(&self.x);
        let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            self.x, y, self.z,
        ]));
        Isometry3::from_parts(
            Translation3::from(self.o),
            UnitQuaternion::from_rotation_matrix(&r),
        )
    }
}

/// Signed angle from `u` to `v` about `k`.
fn angle(u: &Vector3<f64>, v: &Vector3<f64>, k: &Vector3<f64>) -> f64 {
    u.cross(v).dot(k).atan2(u.dot(v))
}

/// A unit vector perpendicular to `z`, as close to `hint` as possible.
fn perpendicular(z: &Vector3<f64>, hint: &Vector3<f64>) -> Vector3<f64> {
    for h in [*hint, Vector3::x(), Vector3::y()] {
        let p = h - z * h.dot(z);
        if p.norm() > 1e-9 {
            return p.normalize();
        }
    }
    Vector3::x()
}

/// The moving joints of a serial chain, from the root, with their axes at zero joint coordinates
/// (root frame).
struct Chain {
    /// Body of each moving joint.
    bodies: Vec<usize>,
    /// A point of each joint axis (the joint frame origin) \[m\].
    p: Vec<Vector3<f64>>,
    /// Each joint axis direction (unit).
    z: Vec<Vector3<f64>>,
    /// Pose of the last link frame (body of the last moving joint).
    last_link: Isometry3<f64>,
}

/// For each body, whether its subtree (below the body itself) holds a moving joint.
fn moving_below(model: &Model) -> Vec<bool> {
    let nb = model.bodies.len();
    let mut moving_below = vec![false; nb];
    for i in (1..nb).rev() {
        let b = &model.bodies[i];
        let moving = b.joint.as_ref().is_some_and(|j| j.kind != JointKind::Fixed);
        if moving || moving_below[i] {
            if let Some(p) = b.parent {
                moving_below[p] = true;
            }
        }
    }
    moving_below
}

/// The chain: from the root, follow the one child whose subtree has a moving joint (fixed
/// bodies, e.g. a payload on a flexible link, are passed through or left aside). An error when
/// some link carries two chains (a tree) or there is no moving joint.
fn serial_chain(model: &Model) -> Result<Chain, String> {
    let moving_below = moving_below(model);
    let is_moving = |i: usize| {
        model.bodies[i]
            .joint
            .as_ref()
            .is_some_and(|j| j.kind != JointKind::Fixed)
    };
    let mut chain = Vec::new();
    let mut x_world = Isometry3::identity();
    let mut p = Vec::new();
    let mut z = Vec::new();
    let mut last_link = Isometry3::identity();
    let mut at = 0;
    loop {
        let b = &model.bodies[at];
        let next: Vec<usize> = b
            .children
            .iter()
            .copied()
            .filter(|&c| is_moving(c) || moving_below[c])
            .collect();
        if next.len() > 1 {
            let names: Vec<String> = next
                .iter()
                .filter_map(|&c| {
                    model.bodies[c]
                        .joint
                        .as_ref()
                        .map(|j| format!("\"{}\"", j.name))
                })
                .collect();
            return Err(format!(
                "link \"{}\" carries {} joint chains ({}): DH parameters describe serial chains, this is a tree",
                b.name,
                next.len(),
                names.join(", ")
            ));
        }
        let Some(&c) = next.first() else { break };
        let j = model.bodies[c]
            .joint
            .as_ref()
            .ok_or("a body has no joint")?;
        x_world *= j.origin;
        if j.kind != JointKind::Fixed {
            chain.push(c);
            p.push(x_world.translation.vector);
            z.push(x_world.rotation * j.axis.into_inner());
            last_link = x_world;
        }
        at = c;
    }
    if chain.is_empty() {
        return Err("the robot has no moving joint".into());
    }
    Ok(Chain {
        bodies: chain,
        p,
        z,
        last_link,
    })
}

/// DH frame 0 on axis 1 at the foot of the root origin, x as close to the root x as possible,
/// and frame n on axis n at the foot of the last link origin, x as close to its x as possible
/// (root frame). So d_1 and d_n carry the offsets along the first and last axes, as in the
/// textbook tables.
fn end_frames(chain: &Chain) -> (Frame, Frame) {
    let (p, z) = (&chain.p, &chain.z);
    let n = p.len();
    let base = Frame {
        o: p[0] + z[0] * (-p[0]).dot(&z[0]),
        x: perpendicular(&z[0], &Vector3::x()),
        z: z[0],
    };
    let pl = chain.last_link.translation.vector;
    let end = Frame {
        o: p[n - 1] + z[n - 1] * (pl - p[n - 1]).dot(&z[n - 1]),
        x: perpendicular(&z[n - 1], &(chain.last_link.rotation * Vector3::x())),
        z: z[n - 1],
    };
    (base, end)
}

/// The common normals of consecutive joint axes (root frame \[m\]): for `i` in `0..n-1`, its
/// foot `f[i]` on axis `i`, its foot `g[i+1]` on axis `i+1` and its direction `x[i]` (unit);
/// `g[0]` is the origin of the base frame.
struct Normals {
    f: Vec<Vector3<f64>>,
    g: Vec<Vector3<f64>>,
    x: Vec<Vector3<f64>>,
}

/// The common normals of the chain's consecutive axes: the closest points for skew or
/// intersecting axes (direction `z_i × z_{i+1}` where they meet), the normal through the
/// previous frame origin for parallel ones (direction kept from the previous normal where the
/// axes coincide).
fn common_normals(chain: &Chain, base: &Frame) -> Normals {
    let (p, z) = (&chain.p, &chain.z);
    let n = p.len();
    let eps = 1e-12 * (1.0 + p.iter().map(|v| v.norm()).fold(0.0, f64::max));
    let mut f = vec![Vector3::zeros(); n];
    let mut g = vec![Vector3::zeros(); n];
    let mut xn = vec![Vector3::zeros(); n];
    g[0] = base.o;
    let mut prev_x = base.x;
    for i in 0..n.saturating_sub(1) {
        let (pi, zi, pj, zj) = (p[i], z[i], p[i + 1], z[i + 1]);
        let c = zi.cross(&zj);
        let (fi, gj) = if c.norm() > 1e-9 {
            // Closest points of two skew or intersecting lines.
            let w = pi - pj;
            let (b, d, e) = (zi.dot(&zj), zi.dot(&w), zj.dot(&w));
            let den = 1.0 - b * b;
            let s = (b * e - d) / den;
            let t = (e - b * d) / den;
            (pi + zi * s, pj + zj * t)
        } else {
            // Parallel: the normal through the previous frame origin on axis i.
            let fi = pi + zi * (g[i] - pi).dot(&zi);
            (fi, pj + zj * (fi - pj).dot(&zj))
        };
        let dvec = gj - fi;
        let x = if dvec.norm() > eps {
            dvec.normalize()
        } else if c.norm() > 1e-9 {
            c.normalize()
        } else {
            perpendicular(&zi, &prev_x)
        };
        f[i] = fi;
        g[i + 1] = gj;
        xn[i] = x;
        prev_x = x;
    }
    Normals { f, g, x: xn }
}

/// The URDF joint of the chain's `i`-th moving joint.
fn chain_joint<'m>(model: &'m Model, chain: &Chain, i: usize) -> Result<&'m Joint, String> {
    model.bodies[chain.bodies[i]]
        .joint
        .as_ref()
        .ok_or_else(|| "a body has no joint".to_string())
}

/// Modified (Craig) rows: frame 0 = base; frame i (1-based) on axis i at f_i with x along
/// normal i; frame n = end.
fn modified_rows(
    model: &Model,
    chain: &Chain,
    normals: &Normals,
    base: Frame,
    end: Frame,
) -> Result<Vec<DhRow>, String> {
    let n = chain.bodies.len();
    let mut mframes: Vec<Frame> = (0..n.saturating_sub(1))
        .map(|i| Frame {
            o: normals.f[i],
            x: normals.x[i],
            z: chain.z[i],
        })
        .collect();
    mframes.push(end);
    let mut modified = Vec::with_capacity(n);
    let mut prev = base;
    for (i, fr) in mframes.iter().enumerate() {
        let dv = fr.o - prev.o;
        let j = chain_joint(model, chain, i)?;
        modified.push(DhRow {
            joint: j.name.clone(),
            kind: j.kind,
            alpha: angle(&prev.z, &fr.z, &prev.x),
            a: dv.dot(&prev.x),
            theta: angle(&prev.x, &fr.x, &fr.z),
            d: dv.dot(&fr.z),
        });
        prev = *fr;
    }
    Ok(modified)
}

/// Standard rows: frame 0 = base; frame i (1..n-1) on axis i+1 at g_{i+1} with x along normal
/// i; frame n = end (z along axis n).
fn standard_rows(
    model: &Model,
    chain: &Chain,
    normals: &Normals,
    base: Frame,
    end: Frame,
) -> Result<Vec<DhRow>, String> {
    let n = chain.bodies.len();
    let mut sframes = vec![base];
    for i in 1..n {
        sframes.push(Frame {
            o: normals.g[i],
            x: normals.x[i - 1],
            z: chain.z[i],
        });
    }
    sframes.push(end);
    let mut standard = Vec::with_capacity(n);
    for i in 1..=n {
        let (a0, a1) = (sframes[i - 1], sframes[i]);
        let dv = a1.o - a0.o;
        let j = chain_joint(model, chain, i - 1)?;
        standard.push(DhRow {
            joint: j.name.clone(),
            kind: j.kind,
            theta: angle(&a0.x, &a1.x, &a0.z),
            d: dv.dot(&a0.z),
            a: dv.dot(&a1.x),
            alpha: angle(&a0.z, &a1.z, &a1.x),
        });
    }
    Ok(standard)
}

/// The DH parameters of a serial chain, or why the model has none.
pub fn dh_parameters(model: &Model) -> Result<DhTable, String> {
    let chain = serial_chain(model)?;
    let n = chain.bodies.len();
    let (base, end) = end_frames(&chain);
    let normals = common_normals(&chain, &base);
    let modified = modified_rows(model, &chain, &normals, base, end)?;
    let standard = standard_rows(model, &chain, &normals, base, end)?;
    let mut t = DhTable {
        standard,
        modified,
        base_standard: base.iso(),
        tool_standard: Isometry3::identity(),
        base_modified: base.iso(),
        tool_modified: Isometry3::identity(),
    };
    let zeros = vec![0.0; n];
    t.tool_standard = t.forward_standard(&zeros).inverse() * chain.last_link;
    t.tool_modified = t.forward_modified(&zeros).inverse() * chain.last_link;
    Ok(t)
}
