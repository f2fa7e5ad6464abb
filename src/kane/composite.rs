//! Mass matrix as `M = Σ_i J̃_iᵀ · M_i(e_i) · J̃_i + rotors`, Kane's `Σ ∫ v_pj · v_pk dm` grouped
//! body by body.
//!
//! `J̃_i` maps the generalized speeds onto body `i`'s own speeds `(v_i, ω_i, ė_i)` (origin
//! velocity and angular velocity in the body frame: the partial velocities of eqs. 12 and 15, over
//! the coordinates that move the body: its ancestors' joints and modes and its own joint), and
//! `M_i` is the body's generalized mass matrix from its kinetic energy
//! `T_i = ½∫|v + ω×r* + δ̇|² dm`:
//!
//! ```text
//!        ┌ m·I     −[S]×   E_k   ┐      S = m·c + Σ E_k e_k        (first moment)
//! M_i =  │ [S]×    I*(e)   H_k(e)│      I*(e), H_k(e) = ∫ r*×ψ_k   (deformed, eq. 32)
//!        └ E_kᵀ    H_kᵀ    r_jk  ┘      r_jk = ∫ ψ_j·ψ_k dm        (eq. 33)
//! ```
//!
//! Cost per body: `O(6·k² + 6·k·n_i)` for `k` supporting coordinates and `n_i` own modes, instead
//! of one full recursive pass per coordinate.

use nalgebra::Vector3;

use super::data::Data;
use super::so3::skew;
use crate::model::{JointKind, Model};

/// Partial velocities of every body (after the position pass). Rows 0–2: linear velocity of the
/// body origin, rows 3–5: angular velocity, both in the body frame.
pub(crate) fn jacobians(model: &Model, data: &mut Data) {
    for i in 1..model.bodies.len() {
        let body = &model.bodies[i];
        let parent = body.parent.unwrap_or(0);
        let (rot, pos, slide) = {
            let b = &data.bodies[i];
            (b.rot, b.pos, b.slide)
        };
        let rt = rot.transpose();
        let (pj, cj) = if parent < i {
            let (a, b) = data.jac.split_at_mut(i);
            (&a[parent], &mut b[0])
        } else {
            unreachable!("bodies are in topological order")
        };
        for &j in &data.support[parent] {
            let vp = Vector3::new(pj[(0, j)], pj[(1, j)], pj[(2, j)]);
            let wp = Vector3::new(pj[(3, j)], pj[(4, j)], pj[(5, j)]);
            let w = rt * wp;
            let v = rt * (vp + wp.cross(&pos));
            set(cj, j, &v, &w);
        }
        let (ps, pn) = model.bodies[parent].mode_coords;
        for k in 0..body.attachment.len().min(pn) {
            let wr = data.att_w[i][k];
            let dk = data.att[i][k];
            set(cj, ps + k, &(rt * (dk + wr.cross(&slide))), &(rt * wr));
        }
        if let Some(jc) = body.joint_coord {
            let joint = body.joint.as_ref().expect("non-root body has a joint");
            let s = joint.axis.into_inner();
            match joint.kind {
                JointKind::Prismatic => set(cj, jc, &s, &Vector3::zeros()),
                JointKind::Fixed => {}
                JointKind::Revolute | JointKind::Continuous => set(cj, jc, &Vector3::zeros(), &s),
            }
        }
    }
}

#[inline]
fn set(m: &mut nalgebra::DMatrix<f64>, j: usize, v: &Vector3<f64>, w: &Vector3<f64>) {
    m[(0, j)] = v.x;
    m[(1, j)] = v.y;
    m[(2, j)] = v.z;
    m[(3, j)] = w.x;
    m[(4, j)] = w.y;
    m[(5, j)] = w.z;
}

/// Assemble `data.mass` from the Jacobians (rotor inertias not included).
pub(crate) fn assemble(model: &Model, data: &mut Data) {
    data.mass.as_mut_slice().fill(0.0);
    for i in 1..model.bodies.len() {
        let body = &model.bodies[i];
        let (m, mc, io) = data.rigid[i];
        let (ms, mn) = body.mode_coords;
        // Body generalized mass, 6×6 rigid part (deformed): from the position pass.
        let fs = data.flex[i].as_ref().filter(|_| mn > 0);
        let (s, istar) = fs.map_or((mc, io), |f| (f.s, f.istar));
        let sx = skew(&s);
        let nn = data.mass.nrows();
        let mass = data.mass.as_mut_slice();
        let jac = data.jac[i].as_slice();
        let col = |j: usize| -> (Vector3<f64>, Vector3<f64>) {
            let c = &jac[6 * j..6 * j + 6];
            (
                Vector3::new(c[0], c[1], c[2]),
                Vector3::new(c[3], c[4], c[5]),
            )
        };
        let sup = &data.support[i];
        for (a, &ja) in sup.iter().enumerate() {
            let (va, wa) = col(ja);
            // Momentum of unit speed ja: linear p = m·v − S×ω, angular h = S×v + I*·ω.
            let p = va * m - sx * wa;
            let h = sx * va + istar * wa;
            for &jb in &sup[..a] {
                let (vb, wb) = col(jb);
                let x = vb.dot(&p) + wb.dot(&h);
                mass[ja + jb * nn] += x;
                mass[jb + ja * nn] += x;
            }
            mass[ja + ja * nn] += va.dot(&p) + wa.dot(&h);
            if let Some(f) = fs {
                for k in 0..mn {
                    // ∫ψ_k dm · v + ∫ρ_p×ψ_k dm · ω.
                    let x = va.dot(&f.et[k]) + wa.dot(&f.hk[k]);
                    mass[ja + (ms + k) * nn] += x;
                    mass[ms + k + ja * nn] += x;
                }
            }
        }
        if let Some(f) = fs {
            for k in 0..mn {
                for j in 0..mn {
                    mass[ms + j + (ms + k) * nn] += f.r[(j, k)];
                }
            }
        }
    }
}
