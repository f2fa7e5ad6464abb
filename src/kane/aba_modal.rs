//! The articulated-body elimination of one body's own joint and modes in `O(m²)` instead of
//! `O(m³)`, for a body with many modes (`m`) on the linear kinematics: its modal mass
//! `R = ∫ψ_j·ψ_k dm` is then constant, so it is factored once (`R = L Lᵀ`) and every call works in
//! the coordinates `ẽ = Lᵀ e` (internal to the elimination), where the modal block of the
//! articulated inertia is `I + B̃ᵀ C B̃`: the identity plus the rank-6 image of the child's
//! articulated inertia `C` through the (transformed) partials `B̃` of the child frame with respect
//! to the body's modes. The child's partials are `B = T B₀` with `B₀ = [d_k; r_k]` the constant
//! attachment partials (translation, rotation) and `T` the 6 × 6 map to the child frame (its
//! rotation, the joint slide and the left Jacobian of the attachment rotation, as in
//! [`super::aba`]'s `Φ`), so `B̃ᵀ = (B₀ L⁻ᵀ)ᵀ Tᵀ = Q₀ R₀ Tᵀ` with the constant orthonormal
//! `Q₀` (m × r, r ≤ 6 the rank of the attachment partials) and `R₀` (r × 6) computed once. Then
//!
//! ```text
//! (I + B̃ᵀ C B̃)⁻¹ v = v + Q₀ (K⁻¹ p − p),   p = Q₀ᵀ v,   K = I + (R₀Tᵀ) C (R₀Tᵀ)ᵀ  (r × r),
//! ```
//!
//! a projection plus a small Cholesky solve, with a normwise backward error at the rounding
//! level (measured up to 4e-16 on the paper robot with 4–32 modes per direction, where the dense
//! Cholesky of M gives up to 5e-17; `tests/aba.rs`). The Woodbury form
//! `I − B̃ᵀ C (I + G C)⁻¹ B̃` is not usable: it cancels where the child's inertia dominates,
//! which on the paper robot cost three digits (backward error 1.3e-15). The joint row is eliminated by
//! bordering (a Schur complement on the joint coordinate after the modes). The body's own coupling rows
//! `[Ẽ_k; h_k]` are `E_k` and `axial(P_k) + y_k × d_k` (`super::beam`), whose only
//! configuration-dependent part `y_k × d_k = σ_k a` lies along the beam axis `a` (the modes of one
//! bending direction share it, and the two directions are perpendicular to each other and to
//! `a`). Per call: three triangular solves with `L` (`L⁻¹σ`, `L⁻¹f_modes` and, outward,
//! `ë = L⁻ᵀ z̃`) and `O(36 m)` products: linear in the number of modes but for those solves.
//!
//! Used by [`super::forward_dynamics_aba`] for a body with at least
//! [`MODAL_BLOCK_MIN_MODES`] modes, linear kinematics, at most one child, and none of its own
//! coordinates prescribed in the call; any other body takes the dense elimination.

use nalgebra::{DMatrix, DVector, Matrix6, Vector3, Vector6};

use super::data::Data;
use super::so3;
use crate::model::{BeamKinematics, Model};

/// Modes (both bending directions together) from which a linear-kinematics body is eliminated
/// through its constant modal mass. Measured on the paper robot from its files (best of 15,
/// `forward_dynamics_aba`): 4 modes per direction 4.46 µs against 4.77 µs by the dense block,
/// 3 per direction 3.91 µs against 3.71 µs, 64 per direction 64 µs against 435 µs.
pub const MODAL_BLOCK_MIN_MODES: usize = 8;

/// A pivot of the elimination that is not positive: the joint's Schur complement (`joint`) or
/// the modal block's core `K`.
#[derive(Clone, Copy, Debug)]
pub(super) struct NotPositive {
    pub joint: bool,
    pub pivot: f64,
}

/// Constant data and work arrays of the structured elimination of one body.
#[derive(Clone, Debug)]
pub(super) struct ModalBlock {
    /// Cholesky factor `L` of the constant modal mass `R = L Lᵀ` (m × m, lower).
    l: DMatrix<f64>,
    /// Beam axis `a` (body frame).
    axis: Vector3<f64>,
    /// Rows of `L⁻¹ [E | axial(P)]` (m × 6).
    own0: Vec<Vector6<f64>>,
    /// `a` in the six-vector layout (angular part).
    axis6: Vector6<f64>,
    /// The one child carried on the beam, if any; the rows of `Q₀` (m of them, zero-padded to
    /// six columns) and `R₀` (zero-padded to 6 × 6).
    child: Option<usize>,
    q0: Vec<Vector6<f64>>,
    r0: Matrix6<f64>,
    /// The child's articulated inertia `C`, bias, and `C Φ₆` (its parent-frame columns), set by
    /// the inward propagation of the call.
    pub(super) c: Matrix6<f64>,
    pub(super) cb: Vector6<f64>,
    pub(super) cphi6: Matrix6<f64>,
    /// Work: `Ỹ_m` rows, `S⁻¹Ỹ_m` then `X̃_m` rows (m each).
    ym: Vec<Vector6<f64>>,
    xm: Vec<Vector6<f64>>,
    /// Work: `σ` then `L⁻¹σ`; `w = S⁻¹ g̃`; `ũ_m` then its solution; the outward `z̃_m`.
    sig: DVector<f64>,
    w: DVector<f64>,
    um: DVector<f64>,
    zm: DVector<f64>,
    /// The Cholesky factor of `K` (identity where `R₀` has zero rows).
    k: Matrix6<f64>,
    /// `R₀ Tᵀ` of the call.
    rt: Matrix6<f64>,
    /// Joint row: the motion subspace `s` (if the joint is eliminated here), `y_j = P₆₆ s`, the
    /// pivot `σ_D`, `x_j` (the joint's row of `D̃⁻¹ Ỹ`) and the joint's `D̃⁻¹ũ` entry.
    joint: Option<Vector6<f64>>,
    yj: Vector6<f64>,
    sigma: f64,
    xj: Vector6<f64>,
    xju: f64,
}

impl ModalBlock {
    /// The structured data of body `i`, or `None` when it does not qualify (fewer than
    /// [`MODAL_BLOCK_MIN_MODES`] modes, second-order kinematics, several children, directions
    /// not the two perpendicular bending directions, or a modal mass that is not positive
    /// definite).
    pub(super) fn new(model: &Model, i: usize) -> Option<ModalBlock> {
        let body = &model.bodies[i];
        let modes = body.modes.as_ref()?;
        let n = body.mode_coords.1;
        if n < MODAL_BLOCK_MIN_MODES || modes.kinematics != BeamKinematics::Linear {
            return None;
        }
        if modes.len() != n || body.children.len() > 1 {
            return None;
        }
        let a = modes.axis;
        // Every mode bends across the axis; the modes of a block share one direction, the
        // blocks are perpendicular: then y_k × d_k is along a.
        for j in 0..n {
            let (dj, bj) = (modes.directions[j], &modes.blocks[j]);
            if dj.dot(&a).abs() > 1e-12 {
                return None;
            }
            for k in 0..n {
                let dk = modes.directions[k];
                let same = modes.blocks[k] == *bj;
                if (same && (dj - dk).norm() > 0.0) || (!same && dj.dot(&dk).abs() > 1e-12) {
                    return None;
                }
            }
        }
        let r = DMatrix::from_fn(n, n, |j, k| {
            modes.mass[(j, k)] * modes.directions[j].dot(&modes.directions[k])
        });
        let l = r.cholesky()?.l();
        let solve = |v: DVector<f64>| {
            let mut v = v;
            l.solve_lower_triangular_mut(&mut v);
            v
        };
        let hk0: Vec<Vector3<f64>> = modes.p_tensor.iter().map(so3::axial).collect();
        let mut own0 = vec![Vector6::zeros(); n];
        for c in 0..6 {
            let col = solve(DVector::from_fn(n, |k, _| {
                if c < 3 {
                    modes.first_moment[k][c]
                } else {
                    hk0[k][c - 3]
                }
            }));
            for k in 0..n {
                own0[k][c] = col[k];
            }
        }
        let child = body.children.first().copied();
        let mut bt0 = vec![Vector6::zeros(); n];
        if let Some(c) = child {
            let att = &model.bodies[c].attachment;
            for row in 0..6 {
                let col = solve(DVector::from_fn(n, |k, _| match att.get(k) {
                    Some((d, _)) if row < 3 => d[row],
                    Some((_, rk)) => rk[row - 3],
                    None => 0.0,
                }));
                for k in 0..n {
                    bt0[k][row] = col[k];
                }
            }
        }
        // B₀L⁻ᵀ's rows as m-vectors are bt0[·][row]: its Gram matrix K₀ = V Λ Vᵀ gives the
        // thin factorization (B₀L⁻ᵀ)ᵀ = Q₀ R₀, Q₀ = (B₀L⁻ᵀ)ᵀ V Λ^(-1/2), R₀ = Λ^(1/2) Vᵀ, over
        // the eigenvalues above round-off.
        let k0 = bt0
            .iter()
            .fold(Matrix6::zeros(), |acc, b| acc + b * b.transpose());
        let eig = k0.symmetric_eigen();
        let top = eig.eigenvalues.amax();
        let mut q0 = vec![Vector6::zeros(); n];
        let mut r0 = Matrix6::zeros();
        for c in 0..6 {
            let lam = eig.eigenvalues[c];
            if !(lam > 1e-13 * top) {
                continue;
            }
            let v = eig.eigenvectors.column(c).into_owned();
            let sq = lam.sqrt();
            for (q, b) in q0.iter_mut().zip(&bt0) {
                q[c] = b.dot(&v) / sq;
            }
            r0.set_row(c, &(v.transpose() * sq));
        }
        Some(ModalBlock {
            l,
            axis: a,
            own0,
            axis6: Vector6::new(0.0, 0.0, 0.0, a.x, a.y, a.z),
            child,
            q0,
            r0,
            c: Matrix6::zeros(),
            cb: Vector6::zeros(),
            cphi6: Matrix6::zeros(),
            ym: vec![Vector6::zeros(); n],
            xm: vec![Vector6::zeros(); n],
            sig: DVector::zeros(n),
            w: DVector::zeros(n),
            um: DVector::zeros(n),
            zm: DVector::zeros(n),
            k: Matrix6::identity(),
            rt: Matrix6::zeros(),
            joint: None,
            yj: Vector6::zeros(),
            sigma: 1.0,
            xj: Vector6::zeros(),
            xju: 0.0,
        })
    }

    /// Clear what the inward propagation of a call sets (a leaf has no child contribution).
    pub(super) fn reset_child(&mut self) {
        self.c = Matrix6::zeros();
        self.cb = Vector6::zeros();
        self.cphi6 = Matrix6::zeros();
    }

    /// `K⁻¹ x` by the factor in `k`.
    fn k_solve(&self, x: &mut Vector6<f64>) {
        self.k.solve_lower_triangular_mut(x);
        self.k.tr_solve_lower_triangular_mut(x);
    }

    /// `ũ_m ← S⁻¹ ũ_m` for `S = I + B̃ᵀ C B̃`: `ũ_m + Q₀ (K⁻¹p − p)`, `p = Q₀ᵀ ũ_m`.
    fn solve_um(&mut self) {
        if self.child.is_none() {
            return;
        }
        let p = self
            .q0
            .iter()
            .zip(self.um.iter())
            .fold(Vector6::zeros(), |acc, (q, x)| acc + q * *x);
        let mut y = p;
        self.k_solve(&mut y);
        let d = y - p;
        for (x, q) in self.um.iter_mut().zip(&self.q0) {
            *x += q.dot(&d);
        }
    }

    /// The inertia part of the elimination of the body's joint (`joint`: motion subspace and
    /// rotor inertia, if it has a free joint coordinate) and modes: the articulated inertia
    /// passed to the parent, from the body's `p66` (its own 6 × 6 generalized mass plus the
    /// child's `Φ₆ᵀ C Φ₆`). Independent of the forces: [`ModalBlock::bias`] then eliminates any
    /// number of right-hand sides against it.
    pub(super) fn factor(
        &mut self,
        data: &Data,
        i: usize,
        p66: &Matrix6<f64>,
        joint: Option<(&Vector6<f64>, f64)>,
    ) -> Result<Matrix6<f64>, NotPositive> {
        let n = self.ym.len();
        let fs = data.flex[i].as_ref().expect("flexible body has its sums");
        // Ỹ_m own rows: L⁻¹[E | axial(P)] + (L⁻¹σ) a, σ_k = (h_k − axial(P_k))·a.
        for k in 0..n {
            self.sig[k] = (fs.hk[k] - fs.hk0[k]).dot(&self.axis);
        }
        self.l.solve_lower_triangular_mut(&mut self.sig);
        for k in 0..n {
            self.ym[k] = self.own0[k] + self.axis6 * self.sig[k];
        }
        if let Some(c) = self.child {
            // B̃ = T B̃₀, T = [[Rᵀ, −Rᵀ[slide]× J_l], [0, Rᵀ J_l]] (the child's Φ on its
            // attachment partials).
            let kb = &data.bodies[c];
            let rt = kb.rot.transpose();
            let rtj = rt * kb.jl;
            let top = -(rt * so3::skew(&kb.slide) * kb.jl);
            let mut t = Matrix6::zeros();
            t.fixed_view_mut::<3, 3>(0, 0).copy_from(&rt);
            t.fixed_view_mut::<3, 3>(0, 3).copy_from(&top);
            t.fixed_view_mut::<3, 3>(3, 3).copy_from(&rtj);
            // B̃ᵀ = Q₀ Rt, Rt = R₀ Tᵀ: the child part of Ỹ_m is Q₀ (Rt C Φ₆).
            self.rt = self.r0 * t.transpose();
            let yc = self.rt * self.cphi6;
            for k in 0..n {
                self.ym[k] += yc.tr_mul(&self.q0[k]);
            }
            let kk = Matrix6::identity() + self.rt * self.c * self.rt.transpose();
            let kk = 0.5 * (kk + kk.transpose());
            self.k = kk
                .cholesky()
                .ok_or(NotPositive {
                    joint: false,
                    pivot: f64::NAN,
                })?
                .unpack();
            // S⁻¹Ỹ_m (six columns): Ỹ_m + Q₀ (K⁻¹P − P), P = Q₀ᵀ Ỹ_m.
            let p = self
                .q0
                .iter()
                .zip(&self.ym)
                .fold(Matrix6::zeros(), |acc, (q, y)| acc + q * y.transpose());
            let mut y = p;
            self.k.solve_lower_triangular_mut(&mut y);
            self.k.tr_solve_lower_triangular_mut(&mut y);
            let d = y - p;
            for k in 0..n {
                self.xm[k] = self.ym[k] + d.tr_mul(&self.q0[k]);
            }
        } else {
            self.xm.copy_from_slice(&self.ym);
        }
        let mut pa = *p66;
        self.joint = joint.map(|(s, _)| *s);
        if let Some((s, rotor)) = joint {
            let yj = p66 * s;
            // g̃ = Ỹ_m s, w = S⁻¹g̃ = (S⁻¹Ỹ_m) s, σ_D = sᵀP₆₆s + rotor − g̃·w.
            let mut sigma = s.dot(&yj) + rotor;
            let mut xj = yj;
            for k in 0..n {
                let wk = self.xm[k].dot(s);
                self.w[k] = wk;
                sigma -= self.ym[k].dot(s) * wk;
                xj -= self.ym[k] * wk;
            }
            if !(sigma > 0.0) || !sigma.is_finite() {
                return Err(NotPositive {
                    joint: true,
                    pivot: sigma,
                });
            }
            xj /= sigma;
            // X̃_m = S⁻¹Ỹ_m − w x_jᵀ.
            pa -= yj * xj.transpose();
            for k in 0..n {
                self.xm[k] -= xj * self.w[k];
            }
            self.xj = xj;
            self.yj = yj;
            self.sigma = sigma;
        } else {
            self.xj = Vector6::zeros();
        }
        for k in 0..n {
            pa -= self.ym[k] * self.xm[k].transpose();
        }
        symmetrize(&mut pa);
        Ok(pa)
    }

    /// The force part after [`ModalBlock::factor`]: the bias passed to the parent for the
    /// joint force `f_joint`, the modal forces `f_modes`, the child's bias (`cb`) and `b6` (the
    /// child's `Φ₆ᵀ c_b`).
    pub(super) fn bias(
        &mut self,
        b6: &Vector6<f64>,
        f_joint: f64,
        f_modes: &[f64],
    ) -> Vector6<f64> {
        let n = self.ym.len();
        // ũ_m = L⁻¹ f_m − B̃ᵀ c_b = L⁻¹ f_m − Q₀ (Rt c_b).
        self.um.copy_from_slice(f_modes);
        self.l.solve_lower_triangular_mut(&mut self.um);
        if self.child.is_some() {
            let uc = self.rt * self.cb;
            for k in 0..n {
                self.um[k] -= self.q0[k].dot(&uc);
            }
        }
        let mut ba = *b6;
        match self.joint {
            Some(s) => {
                // The joint's entry of D̃⁻¹ũ, then x_m = S⁻¹ũ_m − w x_j^u.
                let mut xju = f_joint - s.dot(b6);
                for k in 0..n {
                    xju -= self.w[k] * self.um[k];
                }
                xju /= self.sigma;
                self.solve_um();
                for k in 0..n {
                    self.um[k] -= self.w[k] * xju;
                }
                ba += self.yj * xju;
                self.xju = xju;
            }
            None => {
                self.solve_um();
                self.xju = 0.0;
            }
        }
        for k in 0..n {
            ba += self.ym[k] * self.um[k];
        }
        ba
    }

    /// Outward: the joint acceleration (if any) and the modal accelerations `ë = L⁻ᵀ z̃_m` for
    /// the frame acceleration `a6` (into `ddot_modes`); returns the joint's.
    pub(super) fn accelerate(&mut self, a6: &Vector6<f64>, ddot_modes: &mut [f64]) -> f64 {
        let zj = self.xju - self.xj.dot(a6);
        for k in 0..self.zm.len() {
            self.zm[k] = self.um[k] - self.xm[k].dot(a6);
        }
        self.l.tr_solve_lower_triangular_mut(&mut self.zm);
        ddot_modes.copy_from_slice(self.zm.as_slice());
        zj
    }
}

/// `m ← (m + mᵀ)/2`: an articulated inertia symmetric to rounding made exactly symmetric.
pub(super) fn symmetrize(m: &mut Matrix6<f64>) {
    for r in 0..6 {
        for c in 0..r {
            let x = 0.5 * (m[(r, c)] + m[(c, r)]);
            m[(r, c)] = x;
            m[(c, r)] = x;
        }
    }
}
