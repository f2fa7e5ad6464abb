//! The recursive core: the position pass (eqs. 1–4), and one velocity/acceleration pass outward
//! (eqs. 10–19) followed by Kane's projection inward (eqs. 26–34).
//!
//! Kane's equations state `Σ_bodies ∫ v_pj · a_p dm = (active generalized forces)_j` for every
//! generalized speed `j`. The partial velocities of every point of a subtree with respect to the
//! speeds of the joints and modes *above* the subtree are those of a rigid motion of the
//! subtree's root frame, so the projection can be done recursively: each body sums its own
//! inertia force and torque (eqs. 31–32) with those of its children, and the generalized inertia
//! force of a joint speed or a parent mode is the dot product of the accumulated wrench with the
//! partial angular and linear velocity of the child frame (eqs. 12 and 15). The modal inertia
//! forces of a body's own modes are eq. 33. With `ẍ` set to zero this gives the velocity and
//! gravity terms; with `ẋ = 0`, no gravity and `ẍ = e_j` the `j`-th column of the mass matrix.
//!
//! Generalizations beyond the paper: trees (a body may carry several children, each at its own
//! point of the parent's beam); prismatic joints; joints offset from the neutral axis (the joint
//! origin moves with the cross-section at its projection); the elastic rotation at an
//! attachment taken as the proper rotation `exp(φ)` with its exact angular velocity `J_l(φ)·φ̇`;
//! and the deformed inertia terms the paper drops (its `*I ≈ I`), which keeps the mass matrix the
//! exact Hessian of the kinetic energy so that energy is conserved.

use nalgebra::{DVector, Matrix3, Vector3};

use super::beam;
use super::data::Data;
use super::so3;
use crate::model::{BeamModes, JointKind, Model};

/// Position pass: relative and world placements of every body for coordinates `q`, and the
/// configuration-dependent modal sums of every flexible body ([`super::beam`]). Nothing is
/// recomputed when the last pass was at the same `q`, bit for bit (`Data::positions_valid`):
/// only this pass writes what it computes, the later passes read it.
pub(crate) fn positions(model: &Model, data: &mut Data, q: &DVector<f64>) {
    if data.positions_valid && same_bits(&data.q, q) {
        return;
    }
    data.q.copy_from(q);
    positions_at_q(model, data);
    data.positions_valid = true;
}

/// Whether `a` and `b` hold the same numbers bit for bit (so a NaN matches itself, and 0.0 does
/// not match −0.0).
fn same_bits(a: &DVector<f64>, b: &DVector<f64>) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b.iter())
            .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// [`positions`] at `data.q`, always.
fn positions_at_q(model: &Model, data: &mut Data) {
    let q = &data.q;
    for i in 1..model.bodies.len() {
        let body = &model.bodies[i];
        let parent = body.parent.unwrap_or(0);
        let joint = body.joint.as_ref().expect("non-root body has a joint");
        let theta = body.joint_coord.map_or(0.0, |c| q[c]);
        let (ps, pn) = model.bodies[parent].mode_coords;
        let mut d_a = Vector3::zeros();
        let mut phi_a = Vector3::zeros();
        for (k, (dk, rk)) in body.attachment.iter().enumerate().take(pn) {
            let e = q[ps + k];
            d_a += dk * e;
            phi_a += rk * e;
        }
        // On a second-order parent the cross-section turns by the tangent angle asin(|w′|) (an
        // inextensible beam's |w′| is the sine of its slope) to third order, not by |w′|.
        if let Some(pm) = second_order(model, parent) {
            let (f, g, h) = beam::tangent_angle(phi_a.norm(), pm.is_exact());
            for (k, (_, rk)) in body.attachment.iter().enumerate().take(pn) {
                data.att_rot[i][k] = rk * f + phi_a * (g * phi_a.dot(rk));
            }
            data.att_curv[i] = (phi_a, g, h);
            phi_a *= f;
        }
        // Foreshortening of the attachment point on a second-order parent: −½ a eᵀH(x_a)e, and
        // the attachment's partial velocities d_k − a (H(x_a) e)_k.
        match (second_order(model, parent), data.geo_attach[i].as_ref()) {
            (Some(pm), _) if pm.is_exact() => {
                // The exact axial field u(x_a) and its partials U_k, from the parent's nodes.
                let (Some(fs), Some(row)) = (data.flex[parent].as_ref(), &data.axial_attach[i])
                else {
                    unreachable!("an exact parent has its sums and the attachment its row")
                };
                let part = &mut data.axial_partials[..pn];
                let u = fs.axial_at(row, part);
                for ((att, (dk, _)), uk) in data.att[i].iter_mut().zip(&body.attachment).zip(&*part)
                {
                    *att = dk + pm.axis * *uk;
                }
                d_a += pm.axis * u;
            }
            (Some(pm), Some(h)) => {
                let mut u2 = 0.0;
                for k in 0..pn {
                    let mut he = 0.0;
                    for l in pm.blocks[k].clone() {
                        he += h[(k, l)] * q[ps + l];
                    }
                    data.att[i][k] = body.attachment[k].0 - pm.axis * he;
                    u2 += he * q[ps + k];
                }
                d_a -= pm.axis * (0.5 * u2);
            }
            _ => {
                for (k, (dk, _)) in body.attachment.iter().enumerate().take(pn) {
                    data.att[i][k] = *dk;
                }
            }
        }
        let r_origin = joint.origin.rotation.to_rotation_matrix().into_inner();
        let (e_rot, jl, jl_coefficients) = if pn > 0 {
            so3::exp_and_left_jacobian(&phi_a)
        } else {
            (Matrix3::identity(), Matrix3::identity(), [0.0; 3])
        };
        // On a second-order parent bending in both directions the cross-section also turns
        // about the beam axis by the twist β = ½ eᵀK(x_a)e of a beam without torsional strain
        // (`BeamModes::twist_to`): the frame is exp(φ_a)·exp(β a).
        let mut twist_rot = Matrix3::identity();
        let mut ta = Vector3::zeros();
        if let (Some(pm), Some(kt)) = (second_order(model, parent), data.twist_attach[i].as_ref()) {
            let mut b2 = 0.0;
            for k in 0..pn {
                let mut x = 0.0;
                for l in 0..pn {
                    x += kt[(k, l)] * q[ps + l];
                }
                data.att_twist[i][k] = x;
                b2 += x * q[ps + k];
            }
            ta = e_rot * pm.axis;
            twist_rot = rotation_about(&pm.axis, 0.5 * b2);
        }
        for k in 0..pn {
            data.att_w[i][k] = jl * data.att_rot[i][k] + ta * data.att_twist[i][k];
        }
        let origin_rot = e_rot * twist_rot * r_origin;
        let s = joint.axis.into_inner();
        let base = joint.origin.translation.vector + d_a;
        let (rot, slide) = match joint.kind {
            JointKind::Prismatic => (origin_rot, origin_rot * s * theta),
            JointKind::Fixed => (origin_rot, Vector3::zeros()),
            JointKind::Revolute | JointKind::Continuous => {
                (origin_rot * rotation_about(&s, theta), Vector3::zeros())
            }
        };
        let (prot, ppos) = (data.bodies[parent].rot_world, data.bodies[parent].pos_world);
        let b = &mut data.bodies[i];
        b.rot = rot;
        b.pos = base + slide;
        b.origin_rot = origin_rot;
        b.jl = jl;
        b.jl_coefficients = jl_coefficients;
        b.phi_a = phi_a;
        b.twist_axis = ta;
        b.slide = slide;
        b.rot_world = prot * rot;
        b.pos_world = ppos + prot * b.pos;
        let (ms, mn) = body.mode_coords;
        if let (Some(modes), Some(fs)) = (body.modes.as_ref(), data.flex[i].as_mut()) {
            fs.update(modes, &data.rigid[i], &q.as_slice()[ms..ms + mn]);
        }
    }
}

/// The modal data of body `i` when it uses second-order kinematics.
#[inline]
pub(crate) fn second_order(model: &Model, i: usize) -> Option<&BeamModes> {
    let b = &model.bodies[i];
    b.modes
        .as_ref()
        .filter(|m| b.mode_coords.1 > 0 && m.is_second_order())
}

/// Rotation by `angle` about the unit axis `s`.
#[inline]
fn rotation_about(s: &Vector3<f64>, angle: f64) -> Matrix3<f64> {
    let (sn, cs) = angle.sin_cos();
    let k = so3::skew(s);
    Matrix3::identity() + k * sn + k * k * (1.0 - cs)
}

/// Options of one recursive pass.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Pass {
    /// Include gravity (`a⁰ = −g`).
    pub gravity: bool,
    /// Include the geometric stiffness of the axial inertial load on flexible links.
    pub geometric: bool,
}

/// One outward/inward pass for speeds `v` and accelerations `a` (after [`positions`]).
/// Writes the generalized inertia forces (positive as `M·a + c`, excluding rotors and all
/// elastic and applied forces) into `data.pass`.
pub(crate) fn pass(model: &Model, data: &mut Data, v: &DVector<f64>, a: &DVector<f64>, opt: Pass) {
    outward(model, data, v, a, opt);
    inward(model, data, v, a, opt);
}

/// Outward: velocities and accelerations of every body frame (eqs. 10–16, generalized).
fn outward(model: &Model, data: &mut Data, v: &DVector<f64>, a: &DVector<f64>, opt: Pass) {
    let nb = model.bodies.len();
    {
        let root = &mut data.bodies[0];
        root.omega = Vector3::zeros();
        root.vel = Vector3::zeros();
        root.alpha = Vector3::zeros();
        root.acc = if opt.gravity {
            -model.gravity
        } else {
            Vector3::zeros()
        };
    }
    // Outward: velocities and accelerations (eqs. 10–16, generalized).
    for i in 1..nb {
        let body = &model.bodies[i];
        let parent = body.parent.unwrap_or(0);
        let joint = body.joint.as_ref().expect("non-root body has a joint");
        let (td, tdd) = body.joint_coord.map_or((0.0, 0.0), |c| (v[c], a[c]));
        let (ps, pn) = model.bodies[parent].mode_coords;
        let mut dd = Vector3::zeros();
        let mut ddd = Vector3::zeros();
        let mut phid = Vector3::zeros();
        let mut phidd = Vector3::zeros();
        let mut rho_d = Vector3::zeros();
        for (k, (_, rk)) in body.attachment.iter().enumerate().take(pn) {
            let (ev, ea) = (v[ps + k], a[ps + k]);
            let dk = data.att[i][k];
            let pk = data.att_rot[i][k];
            dd += dk * ev;
            ddd += dk * ea;
            phid += pk * ev;
            phidd += pk * ea;
            rho_d += rk * ev;
        }
        if second_order(model, parent).is_some() {
            // φ̈ at ë = 0 of the exact tangent angle.
            let (pl, g, h) = data.att_curv[i];
            let pr = pl.dot(&rho_d);
            phidd += rho_d * (2.0 * g * pr) + pl * (g * rho_d.norm_squared() + h * pr * pr);
        }
        if let (Some(pm), Some(fs), Some(row)) = (
            second_order(model, parent).filter(|m| m.is_exact()),
            data.flex[parent].as_ref(),
            data.axial_attach[i].as_ref(),
        ) {
            // The exact axial field's acceleration at ë = 0 at the attachment (the parent's
            // node velocities were made at its own turn of this loop).
            ddd += pm.axis * fs.axial_acceleration_at(row);
        } else if let (Some(pm), Some(h)) =
            (second_order(model, parent), data.geo_attach[i].as_ref())
        {
            // −a ėᵀH(x_a)ė: the attachment's foreshortening acceleration.
            let mut q2 = 0.0;
            for k in 0..pn {
                for l in pm.blocks[k].clone() {
                    q2 += v[ps + k] * h[(k, l)] * v[ps + l];
                }
            }
            ddd -= pm.axis * q2;
        }
        let (wp, vp, alp, acp) = {
            let p = &data.bodies[parent];
            (p.omega, p.vel, p.alpha, p.acc)
        };
        let b = &mut data.bodies[i];
        let (w_a, wd_a) = if pn > 0 {
            let w_e = b.jl * phid;
            let mut w_a = w_e;
            let mut wd_a = b.jl * phidd
                + so3::left_jacobian_dot_times_with(&b.phi_a, &phid, b.jl_coefficients);
            if let Some(kt) = data.twist_attach[i].as_ref() {
                // exp(β a) after exp(φ_a): ω += ta β̇, α += ta β̈ + ω_E × ta β̇.
                let (mut bd, mut bdd) = (0.0, 0.0);
                for k in 0..pn {
                    let (ev, ea) = (v[ps + k], a[ps + k]);
                    bd += data.att_twist[i][k] * ev;
                    bdd += data.att_twist[i][k] * ea;
                    for l in 0..pn {
                        bdd += ev * kt[(k, l)] * v[ps + l];
                    }
                }
                let ta = b.twist_axis;
                w_a += ta * bd;
                wd_a += ta * bdd + w_e.cross(&ta) * bd;
            }
            (w_a, wd_a)
        } else {
            (Vector3::zeros(), Vector3::zeros())
        };
        let s = joint.axis.into_inner();
        let rt = b.rot.transpose();
        let p = b.pos;
        let (mut pd, mut pdd) = (dd, ddd);
        if joint.kind == JointKind::Prismatic {
            let cs = b.origin_rot * s;
            let u = b.slide;
            pd += w_a.cross(&u) + cs * td;
            pdd +=
                wd_a.cross(&u) + w_a.cross(&w_a.cross(&u)) + w_a.cross(&cs) * (2.0 * td) + cs * tdd;
        }
        let big_omega = rt * (wp + w_a);
        b.vel = rt * (vp + wp.cross(&p) + pd);
        b.acc = rt * (acp + alp.cross(&p) + wp.cross(&wp.cross(&p)) + wp.cross(&pd) * 2.0 + pdd);
        b.alpha = rt * (alp + wd_a + wp.cross(&w_a));
        b.omega = big_omega;
        if joint.kind.is_rotational() {
            b.omega += s * td;
            b.alpha += big_omega.cross(&(s * td)) + s * tdd;
        }
        // The exact kinematics' node velocities of this body, for its children's attachments
        // (later in this loop) and its own inertia forces (inward).
        if let (Some(modes), Some(fs)) = (
            body.modes.as_ref().filter(|m| m.is_exact()),
            data.flex[i].as_mut(),
        ) {
            let (ms, mn) = body.mode_coords;
            fs.node_velocities(modes, &v.as_slice()[ms..ms + mn]);
        }
    }
}

/// Inward: inertia wrenches and Kane's projection (eqs. 26–34) into `data.pass`.
fn inward(model: &Model, data: &mut Data, v: &DVector<f64>, a: &DVector<f64>, opt: Pass) {
    let nb = model.bodies.len();
    data.pass.as_mut_slice().fill(0.0);
    for i in (1..nb).rev() {
        let body = &model.bodies[i];
        let (m, mc, io) = data.rigid[i];
        let (omega, acc, alpha) = {
            let b = &data.bodies[i];
            (b.omega, b.acc, b.alpha)
        };
        let mut f = acc * m + alpha.cross(&mc) + omega.cross(&omega.cross(&mc));
        let mut t = mc.cross(&acc) + io * alpha + omega.cross(&(io * omega));
        let (ms, mn) = body.mode_coords;
        if let (Some(modes), Some(fs)) = (
            body.modes.as_ref().filter(|_| mn > 0),
            data.flex[i].as_mut(),
        ) {
            let e = &data.q.as_slice()[ms..ms + mn];
            let ed = &v.as_slice()[ms..ms + mn];
            let edd = &a.as_slice()[ms..ms + mn];
            let pass = &mut data.pass.as_mut_slice()[ms..ms + mn];
            (f, t) = flexible_inertia(modes, fs, m, (e, ed, edd), (omega, acc, alpha), pass);
            if opt.geometric
                && !modes.is_second_order()
                && body.beam.as_ref().is_some_and(|b| b.geometric_stiffening)
            {
                linear_stiffening(model, data, i, (omega, acc, alpha));
            }
        }
        // Children: their subtree wrenches, and their projection on this body's modes.
        for &c in &body.children {
            let cbody = &model.bodies[c];
            let cb = &data.bodies[c];
            let fp = cb.rot * cb.force;
            let tp = cb.rot * cb.torque;
            f += fp;
            t += tp + cb.pos.cross(&fp);
            for k in 0..cbody.attachment.len().min(mn) {
                let wr = data.att_w[c][k];
                let dk = data.att[c][k];
                data.pass[ms + k] += (dk + wr.cross(&cb.slide)).dot(&fp) + wr.dot(&tp);
            }
        }
        let b = &mut data.bodies[i];
        b.force = f;
        b.torque = t;
        if let Some(jc) = body.joint_coord {
            let joint = body.joint.as_ref().expect("non-root body has a joint");
            let s = joint.axis.into_inner();
            data.pass[jc] += if joint.kind.is_rotational() {
                s.dot(&t)
            } else {
                s.dot(&f)
            };
        }
    }
}

/// The inertia force and torque of flexible body (about its origin, body frame) and its own
/// modal inertia forces (eq. 33, added to `pass`, one per mode), from the sums of the position
/// pass (`fs`), the modal coordinates, rates and accelerations `(e, ė, ë)` and the body's
/// `(ω, a, α)` (body frame). Exact for the beam kinematics of [`super::beam`].
#[allow(clippy::type_complexity)]
fn flexible_inertia(
    modes: &BeamModes,
    fs: &mut beam::FlexState,
    m: f64,
    (e, ed, edd): (&[f64], &[f64], &[f64]),
    (omega, acc, alpha): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
    pass: &mut [f64],
) -> (Vector3<f64>, Vector3<f64>) {
    let mn = e.len();
    let (gdd, tv) = fs.velocity_terms(modes, e, ed);
    let mut sd = Vector3::zeros();
    let mut sdd = -modes.axis * gdd;
    let mut hdot_sum = 0.0;
    let mut wdot = Matrix3::zeros();
    let mut hdd = -tv;
    let w2 = omega.norm_squared();
    let accelerated = edd.iter().any(|x| *x != 0.0);
    let mass = modes.mass.as_slice();
    for k in 0..mn {
        let (ekd, ekdd) = (ed[k], edd[k]);
        let et = fs.et[k];
        sd += et * ekd;
        sdd += et * ekdd;
        hdot_sum += fs.trw[k] * ekd;
        wdot += fs.w[k] * ekd;
        hdd += fs.hk[k] * ekdd;
        // Eq. 33, own modal inertia force: ∫ψ_k·a_p dm. Σ_j m_jk ė_j d_j × d_k over the other
        // blocks (the modes of k's block share its direction), block by block.
        let dk = modes.directions[k];
        let col = &mass[k * mn..(k + 1) * mn];
        let mut y1 = Vector3::zeros();
        let mut j = 0;
        while j < mn {
            let b = modes.blocks[j].clone();
            if b != modes.blocks[k] {
                let x: f64 = col[b.clone()]
                    .iter()
                    .zip(&ed[b.clone()])
                    .map(|(m, v)| m * v)
                    .sum();
                y1 += modes.directions[j] * x;
            }
            j = b.end;
        }
        let rr = if accelerated {
            let rcol = &fs.r.as_slice()[k * mn..(k + 1) * mn];
            rcol.iter().zip(edd).map(|(r, a)| r * a).sum()
        } else {
            0.0
        };
        let cor = y1.cross(&dk) + fs.coriolis_extra(k);
        pass[k] += et.dot(&acc) + fs.hk[k].dot(&alpha) + omega.dot(&(fs.w[k] * omega))
            - w2 * fs.trw[k]
            + 2.0 * omega.dot(&cor)
            + rr
            + fs.quart[k];
    }
    let (s, istar) = (fs.s, fs.istar);
    let f =
        acc * m + alpha.cross(&s) + omega.cross(&omega.cross(&s)) + omega.cross(&sd) * 2.0 + sdd;
    let t = s.cross(&acc)
        + istar * alpha
        + omega.cross(&(istar * omega))
        + (omega * hdot_sum - wdot * omega) * 2.0
        + hdd;
    (f, t)
}

/// The first-order geometric stiffness add-on of `kinematics: linear` (`geometric_stiffening`):
/// the axial inertial load of body `i`'s own beam and the tension its children pull with, on
/// its modal forces in `data.pass` (after the children's wrenches are known).
fn linear_stiffening(
    model: &Model,
    data: &mut Data,
    i: usize,
    (omega, acc, alpha): (Vector3<f64>, Vector3<f64>, Vector3<f64>),
) {
    let body = &model.bodies[i];
    let (ms, mn) = body.mode_coords;
    let Some(modes) = body.modes.as_ref() else {
        return;
    };
    let x = modes.axis;
    let o = modes.origin;
    let a0 = acc + alpha.cross(&o) + omega.cross(&omega.cross(&o));
    let w_perp2 = omega.norm_squared() - omega.dot(&x).powi(2);
    let rho = modes.mass_per_length;
    let ca = -rho * a0.dot(&x);
    let cw = rho * w_perp2;
    for k in 0..mn {
        let mut g = 0.0;
        for j in 0..mn {
            let kg = ca * modes.geo_linear[(k, j)] + cw * modes.geo_quadratic[(k, j)];
            g += kg * data_q(data, ms + j);
        }
        data.pass[ms + k] += g;
    }
    // Tension carried to the children's attachment points.
    for &c in &body.children {
        let cb = &data.bodies[c];
        let fp = cb.rot * cb.force;
        let tension = -fp.dot(&x);
        if let Some(g) = &data.geo_attach[c] {
            for k in 0..mn {
                let mut s = 0.0;
                for j in 0..mn {
                    s += g[(k, j)] * data_q(data, ms + j);
                }
                data.pass[ms + k] += tension * s;
            }
        }
    }
}

/// Modal coordinate values are read from the `q` stored by the last [`positions`] call.
#[inline]
fn data_q(data: &Data, index: usize) -> f64 {
    data.q[index]
}
