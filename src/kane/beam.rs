//! The configuration-dependent inertia of one flexible link: its first moment, deformed inertia
//! tensor, modal partial velocities and modal mass at the current modal coordinates `e`,
//! for the linear (paper, eq. 6), the second-order (foreshortening) or the exact (inextensible)
//! beam kinematics.
//!
//! With `r(x) = o + x a` the undeformed neutral-axis point (body frame), `d_k` the bending
//! direction of mode `k` and `H(x) = ∫₀ˣ φ′ φ′ᵀ dσ` (per direction), a beam point moves by
//!
//! ```text
//! δ(x, e) = Σ_k φ_k(x) d_k e_k − ½ a eᵀ H(x) e          (the last term only for second order)
//! ψ_k(x, e) = ∂δ/∂e_k = φ_k d_k − a (H(x) e)_k          (modal partial velocity of the point)
//! δ̈ = Σ_k ψ_k ë_k − a ėᵀ H(x) ė
//! ```
//!
//! Everything below is exact for that displacement field (no term dropped), so the mass matrix
//! is the Hessian of the kinetic energy and the Kane inertia forces of [`super::rnea`] derive from
//! the same kinetic energy: energy is conserved, and the geometric stiffness (gravity, centrifugal
//! and the accelerations' axial load, and the load of the bodies the link carries) comes out of the
//! kinematics. The integrals over the beam are precomputed in [`BeamModes`]:
//! `G = ∫ρH`, `G₁ = ∫ρxH`, `T_{j,kl} = ∫ρ φ_j H_kl`, `Q_{jl,km} = ∫ρ H_jl H_km`; with them
//! (`u₂ = eᵀHe`, `A_jk = ∫ρ φ_j (He)_k`, `τ_j = ∫ρ φ_j u₂`, `c_k = ∫ρ (He)_k u₂`):
//!
//! ```text
//! S(e)   = m c + Σ E_k e_k − ½ a eᵀGe                                (first moment ∫ρ_p dm)
//! Ẽ_k    = ∂S/∂e_k = E_k − a (Ge)_k                                  (∫ψ_k dm)
//! h_k    = ∫ρ_p×ψ_k = axial(P_k) + y_k×d_k − (o×a)(Ge)_k − Σ_j e_j A_jk d_j×a − ½ τ_k a×d_k
//! W_k    = ∫ψ_k ρ_pᵀ = P_kᵀ + d_k y_kᵀ − ½ τ_k d_k aᵀ − a[(Ge)_k oᵀ + (G₁e)_k aᵀ]
//!          − a Σ_j e_j A_jk d_jᵀ + ½ c_k a aᵀ
//! r_jk   = ∫ψ_j·ψ_k = m_jk d_j·d_k + ∫ρ (He)_j (He)_k
//! I*(e)  = I_o + (2 tr P + tr D) 1 − P − Pᵀ − D,   P = ∫ρ r δᵀ,  D = ∫ρ δ δᵀ
//! ```
//!
//! Cost per evaluation: `O(n_b⁴)` for the quartic terms with `n_b` modes per bending direction,
//! `O(n²)` otherwise; no allocation.
//!
//! The exact kinematics (the default, [`crate::model::BeamKinematics::Exact`]) replaces
//! `−½ eᵀH(x)e` by `u(x) = ∫₀ˣ (√(1 − |w′|²) − 1) dσ` and `−a (He)_k` by `a U_k(x)`,
//! `U_k = ∂u/∂e_k`. Those are evaluated at the nodes `x_i` of the beam's
//! [`crate::model::AxialRule`] ([`NodeSums`], in `beam/exact.rs`), and every sum above that involves them becomes a
//! sum over the nodes with the beam's mass lumped there, `m_i = ρ w_i` (the linear parts keep
//! the build-time integrals): `O(nodes × n²)` per evaluation, and the kinetic energy of the
//! lumped terms is a sum of squares, so `r` and the mass matrix are Gram matrices.

// The tensor contractions below index several arrays with the same mode indices (e, blocks, the
// flat tensors): index loops state them as the formulas do.
#![allow(clippy::needless_range_loop)]

mod exact;

use nalgebra::{DMatrix, Matrix3, Vector3};

use super::so3;
use crate::model::modal::{axpy, packed_mat_vec};
use crate::model::BeamModes;
use exact::NodeSums;

/// Configuration-dependent modal sums of one flexible body, written by the position pass.
#[derive(Clone, Debug)]
pub(crate) struct FlexState {
    /// `y_k = Σ_j m_jk e_j d_j` [kg·m].
    pub y: Vec<Vector3<f64>>,
    /// First moment `S(e)` [kg·m], body frame.
    pub s: Vector3<f64>,
    /// Inertia tensor of the deformed body about its origin [kg·m²].
    pub istar: Matrix3<f64>,
    /// `Ẽ_k = ∫ψ_k dm` [kg].
    pub et: Vec<Vector3<f64>>,
    /// `h_k = ∫ρ_p × ψ_k dm` [kg·m].
    pub hk: Vec<Vector3<f64>>,
    /// `W_k = ∫ψ_k ρ_pᵀ dm` [kg·m].
    pub w: Vec<Matrix3<f64>>,
    /// `tr W_k` [kg·m].
    pub trw: Vec<f64>,
    /// Modal mass `r_jk(e) = ∫ψ_j·ψ_k dm` \[kg\].
    pub r: DMatrix<f64>,
    /// `A_jk = ∫ρ φ_j (He)_k` \[kg\] (second order).
    pub a: DMatrix<f64>,
    /// The constant parts: `m_jk d_j·d_k`, `axial(P_k)` (the configuration-independent part of
    /// `h_k`), `P_kᵀ`, `tr P_k`.
    r0: DMatrix<f64>,
    pub(crate) hk0: Vec<Vector3<f64>>,
    w0: Vec<Matrix3<f64>>,
    trw0: Vec<f64>,
    /// Scratch: `He`-type vectors of length n.
    ge: Vec<f64>,
    g1e: Vec<f64>,
    tau: Vec<f64>,
    c: Vec<f64>,
    /// `quart[k] = ∫ρ (He)_k ėᵀHė` \[kg·m/s²\] of the last [`FlexState::velocity_terms`].
    pub quart: Vec<f64>,
    /// Packed pair products `e_j e_k` (position pass) and `ė_j ė_k` (velocity pass).
    eps: Vec<f64>,
    eps_dot: Vec<f64>,
    tau_dot: Vec<f64>,
    /// `e_j d_j` [m] of the last [`FlexState::update`].
    edir: Vec<Vector3<f64>>,
    /// [`FlexState::coriolis_extra`] of every mode, from the last
    /// [`FlexState::velocity_terms`] \[kg·m/s\].
    cor: Vec<Vector3<f64>>,
    /// Scratch: `A ė` \[kg/s\].
    aed: Vec<f64>,
    /// `B_jk = ∫ρ (He)_j (He)_k` \[kg\] of the last [`FlexState::update`], for the pairs
    /// [`crate::model::QuarticForms::cross_pairs`], and the scratch of its sums.
    cross: Vec<f64>,
    cross_part: Vec<f64>,
    /// The exact kinematics' sums at the nodes of the beam's [`crate::model::AxialRule`]
    /// (empty otherwise).
    nodes: NodeSums,
}

impl FlexState {
    /// Workspace for the beam `modes`, with its configuration-independent parts.
    pub fn new(modes: &BeamModes) -> Self {
        let n = modes.len();
        FlexState {
            y: vec![Vector3::zeros(); n],
            s: Vector3::zeros(),
            istar: Matrix3::zeros(),
            et: vec![Vector3::zeros(); n],
            hk: vec![Vector3::zeros(); n],
            w: vec![Matrix3::zeros(); n],
            trw: vec![0.0; n],
            r: DMatrix::from_fn(n, n, |j, k| {
                modes.mass[(j, k)] * modes.directions[j].dot(&modes.directions[k])
            }),
            a: DMatrix::zeros(n, n),
            r0: DMatrix::from_fn(n, n, |j, k| {
                modes.mass[(j, k)] * modes.directions[j].dot(&modes.directions[k])
            }),
            hk0: modes.p_tensor.iter().map(so3::axial).collect(),
            w0: modes.p_tensor.iter().map(|p| p.transpose()).collect(),
            trw0: modes.p_tensor.iter().map(|p| p.trace()).collect(),
            ge: vec![0.0; n],
            g1e: vec![0.0; n],
            tau: vec![0.0; n],
            c: vec![0.0; n],
            quart: vec![0.0; n],
            eps: vec![0.0; modes.quartic.len()],
            eps_dot: vec![0.0; modes.quartic.len()],
            tau_dot: vec![0.0; if modes.quartic.is_empty() { 0 } else { n }],
            edir: vec![Vector3::zeros(); n],
            cor: vec![Vector3::zeros(); n],
            aed: vec![0.0; n],
            cross: vec![0.0; modes.quartic.cross_pairs.len()],
            cross_part: vec![0.0; modes.quartic.cross_scratch_len()],
            nodes: NodeSums::new(modes),
        }
    }

    /// Update every sum for modal coordinates `e` of a body with rigid part
    /// `(m, m·c, I_o)` (the whole URDF inertial, beam included).
    pub fn update(
        &mut self,
        modes: &BeamModes,
        rigid: &(f64, Vector3<f64>, Matrix3<f64>),
        e: &[f64],
    ) {
        let (_, mc, io) = *rigid;
        // Linear parts (the paper's eq. 6 kinematics).
        let (s, pe, dm) = self.linear_sums(modes, mc, e);
        if !modes.is_second_order() {
            // r = r0 is constant (set by `new`).
            self.linear_partials(modes);
            self.s = s;
            self.istar = deformed_inertia(io, pe, dm);
            return;
        }
        if modes.is_exact() {
            // The curvature correction reads e⊗e.
            modes.quartic.products(e, &mut self.eps);
            let (su, pu, du) = self.exact_sums(modes, e);
            self.s = s + modes.axis * su;
            self.istar = deformed_inertia(io, pe + pu, dm + du);
            return;
        }
        // Second-order (foreshortening) parts (`quartic_sums` writes all of `r`).
        let (gamma0, gamma1) = self.quadratic_sums(modes, e);
        self.cubic_sums(modes, e);
        let q4sum = self.quartic_sums(modes, e);
        let t3v = self.second_order_partials(modes);
        let (ax, o) = (modes.axis, modes.origin);
        let p_tot = pe - (o * gamma0 + ax * gamma1) * ax.transpose() * 0.5;
        let d_tot = dm - (t3v * ax.transpose() + ax * t3v.transpose()) * 0.5
            + ax * ax.transpose() * (0.25 * q4sum);
        self.s = s - ax * (0.5 * gamma0);
        self.istar = deformed_inertia(io, p_tot, d_tot);
    }

    /// The linear-kinematics sums: fills `y_k = Σ_j m_jk e_j d_j` \[kg·m\] and returns the first
    /// moment `m c + Σ_k E_k e_k` \[kg·m\], `P = Σ_k P_k e_k` and `D = Σ_k y_k (d_k e_k)ᵀ`
    /// \[kg·m²\] (body frame).
    #[inline]
    fn linear_sums(
        &mut self,
        modes: &BeamModes,
        mc: Vector3<f64>,
        e: &[f64],
    ) -> (Vector3<f64>, Matrix3<f64>, Matrix3<f64>) {
        let n = modes.len();
        let mass = modes.mass.as_slice();
        for ((ed, d), &ej) in self.edir.iter_mut().zip(&modes.directions).zip(e) {
            *ed = d * ej;
        }
        let mut s = mc;
        let mut pe = Matrix3::zeros();
        let mut dm = Matrix3::zeros();
        for (k, col) in mass.chunks_exact(n).enumerate() {
            // y_k = Σ_j m_jk (e_j d_j): m_jk vanishes across blocks only when the shapes
            // differ, so the sum runs over every j.
            let mut y = Vector3::zeros();
            for (&m, ed) in col.iter().zip(&self.edir) {
                y += ed * m;
            }
            self.y[k] = y;
            s += modes.first_moment[k] * e[k];
            pe += modes.p_tensor[k] * e[k];
            dm += y * self.edir[k].transpose();
        }
        (s, pe, dm)
    }

    /// The modal partials `Ẽ_k`, `h_k`, `W_k`, `tr W_k` of the linear kinematics (after
    /// [`FlexState::linear_sums`]).
    #[inline]
    fn linear_partials(&mut self, modes: &BeamModes) {
        let dirs = &modes.directions;
        for k in 0..modes.len() {
            let (dk, y) = (dirs[k], self.y[k]);
            self.et[k] = modes.first_moment[k];
            self.hk[k] = self.hk0[k] + y.cross(&dk);
            self.w[k] = self.w0[k] + dk * y.transpose();
            self.trw[k] = self.trw0[k] + y.dot(&dk);
        }
    }

    /// Second order: fills `Ge` and `G₁e` (G, G₁ symmetric, block-diagonal by bending
    /// direction) and returns `(eᵀGe, eᵀG₁e)`.
    #[inline]
    fn quadratic_sums(&mut self, modes: &BeamModes, e: &[f64]) -> (f64, f64) {
        let n = modes.len();
        let (g0, g1) = (modes.fs_mass.as_slice(), modes.fs_moment.as_slice());
        let mut gamma0 = 0.0;
        let mut gamma1 = 0.0;
        for b in &modes.quartic.blocks {
            let eb = &e[b.clone()];
            for k in b.clone() {
                // G, G₁ symmetric and block-diagonal: the block's part of column k.
                let c0 = &g0[k * n + b.start..k * n + b.end];
                let c1 = &g1[k * n + b.start..k * n + b.end];
                let (mut a0, mut a1) = (0.0, 0.0);
                for ((x0, x1), el) in c0.iter().zip(c1).zip(eb) {
                    a0 += x0 * el;
                    a1 += x1 * el;
                }
                self.ge[k] = a0;
                self.g1e[k] = a1;
                gamma0 += a0 * e[k];
                gamma1 += a1 * e[k];
            }
        }
        (gamma0, gamma1)
    }

    /// Second order: fills `A_jk = Σ_l T_{j,kl} e_l` and `τ_j = Σ_k A_jk e_k`.
    #[inline]
    fn cubic_sums(&mut self, modes: &BeamModes, e: &[f64]) {
        let n = modes.len();
        let a = self.a.as_mut_slice();
        // T_{j,kl} vanishes for l outside k's block: column k of A is Σ_{l∈b(k)} e_l T_{·,kl}.
        // Running sums from 0, the first term assigned (no memset call for a few entries).
        let mut t = modes.quartic.cubic_cols.as_slice();
        for (k, col) in a.chunks_exact_mut(n).enumerate() {
            for (i, &el) in e[modes.blocks[k].clone()].iter().enumerate() {
                let (tl, rest) = t.split_at(n);
                t = rest;
                axpy(col, el, tl, i == 0);
            }
            axpy(&mut self.tau, e[k], col, k == 0);
        }
    }

    /// Second order, the quartic parts (packed, [`crate::model::QuarticForms`]): with ε = e⊗e
    /// packed, D = Q̂ε gives D_jl = Σ_km Q_{jl,km} e_k e_m = ∫ρ H_jl u₂ and c_j = Σ_l D_jl e_l =
    /// ∫ρ (He)_j u₂ (filled in `c`); B_jk = Σ_lm Q_{jl,km} e_l e_m = ∫ρ (He)_j (He)_k
    /// (symmetric, [`crate::model::QuarticForms::cross_products`]) gives `r = r0 + B` (every
    /// entry written). Returns `Σ_j c_j e_j = ∫ρ u₂²`.
    #[inline]
    fn quartic_sums(&mut self, modes: &BeamModes, e: &[f64]) -> f64 {
        let n = modes.len();
        let qf = &modes.quartic;
        qf.products(e, &mut self.eps);
        qf.quartic_times(&self.eps, e, &mut self.c);
        let q4sum: f64 = self.c.iter().zip(e).map(|(c, e)| c * e).sum();
        qf.cross_products(e, &mut self.cross_part, &mut self.cross);
        // `cross_pairs` holds every (j, k ≥ j) once: all of r is written.
        let (r, r0) = (self.r.as_mut_slice(), self.r0.as_slice());
        for (&(j, k), &b) in qf.cross_pairs.iter().zip(&self.cross) {
            set_modal_mass(r, r0, n, (j, k), b);
        }
        q4sum
    }

    /// Second order: the modal partials of the first moment (after the quadratic, cubic and
    /// quartic sums). With u_k = y_k − ½τ_k a and
    /// z_k = −o (Ge)_k − a (G₁e)_k − Σ_j e_j A_jk d_j + ½ c_k a,
    /// h_k = axial(P_k) + u_k×d_k − (o×a)(Ge)_k − (Σ_j e_j A_jk d_j)×a,
    /// W_k = P_kᵀ + d_k u_kᵀ + a z_kᵀ, tr W_k = tr P_k + d_k·u_k + a·z_k.
    /// Returns `Σ_j τ_j e_j d_j` (body frame) for the deformed inertia.
    #[inline]
    fn second_order_partials(&mut self, modes: &BeamModes) -> Vector3<f64> {
        let n = modes.len();
        let ax = modes.axis;
        let o = modes.origin;
        let dirs = &modes.directions;
        let mut t3v = Vector3::zeros();
        for (ed, &tj) in self.edir.iter().zip(&self.tau) {
            t3v += ed * tj;
        }
        let oxa = o.cross(&ax);
        let a = self.a.as_slice();
        for k in 0..n {
            let dk = dirs[k];
            let acol = &a[k * n..(k + 1) * n];
            let mut sum_ad = Vector3::zeros();
            for (ed, &ajk) in self.edir.iter().zip(acol) {
                sum_ad += ed * ajk;
            }
            let u = self.y[k] - ax * (0.5 * self.tau[k]);
            let z = -(o * self.ge[k]) - ax * (self.g1e[k] - 0.5 * self.c[k]) - sum_ad;
            self.et[k] = modes.first_moment[k] - ax * self.ge[k];
            self.hk[k] = self.hk0[k] + u.cross(&dk) - oxa * self.ge[k] - sum_ad.cross(&ax);
            self.w[k] = self.w0[k] + dk * u.transpose() + ax * z.transpose();
            self.trw[k] = self.trw0[k] + dk.dot(&u) + ax.dot(&z);
        }
        t3v
    }

    /// Velocity-level terms of the second-order kinematics for modal speeds `ed` (after
    /// [`FlexState::update`] at the same `e`): returns `(ėᵀGė, (o×a) ėᵀGė + Σ_j e_j (ėᵀT_jė) d_j×a)`
    /// and fills `quart`. Zero for linear kinematics.
    pub fn velocity_terms(
        &mut self,
        modes: &BeamModes,
        e: &[f64],
        ed: &[f64],
    ) -> (f64, Vector3<f64>) {
        let n = modes.len();
        if !modes.is_second_order() {
            return (0.0, Vector3::zeros());
        }
        if ed.iter().all(|x| *x == 0.0) {
            self.quart.fill(0.0);
            self.cor.fill(Vector3::zeros());
            return (0.0, Vector3::zeros());
        }
        if modes.is_exact() {
            return self.exact_velocity(ed);
        }
        self.coriolis_sums(modes, ed);
        let ax = modes.axis;
        let g0 = modes.fs_mass.as_slice();
        let blocks = &modes.blocks;
        let mut gdd = 0.0;
        for k in 0..n {
            let b = blocks[k].clone();
            // G symmetric: column k.
            let x: f64 = g0[k * n + b.start..k * n + b.end]
                .iter()
                .zip(&ed[b])
                .map(|(g, el)| g * el)
                .sum();
            gdd += ed[k] * x;
        }
        // With ε̇ = ė⊗ė packed ([`crate::model::QuarticForms`]): ėᵀT_jė = (T̂ε̇)_j, and
        // quart_k = Σ_{p∈b(k)} e_p Σ_mn Q_{kp,mn} ė_m ė_n = Σ_p e_p (Q̂ε̇)_(kp).
        let qf = &modes.quartic;
        qf.products(ed, &mut self.eps_dot);
        packed_mat_vec(&qf.cubic, &self.eps_dot, &mut self.tau_dot);
        let mut v = modes.origin.cross(&ax) * gdd;
        for j in 0..n {
            v += modes.directions[j].cross(&ax) * (e[j] * self.tau_dot[j]);
        }
        qf.quartic_times(&self.eps_dot, e, &mut self.quart);
        (gdd, v)
    }

    /// The packed products `e_j e_k` ([`crate::model::QuarticForms::products`]) of the last
    /// [`FlexState::update`] (empty for linear kinematics) [m²].
    pub fn products(&self) -> &[f64] {
        &self.eps
    }

    /// Second-order part of `∫ρ δ̇ × ψ_k dm` for the modal speeds `ė` of the last
    /// [`FlexState::velocity_terms`]: `−Σ_j ė_j [A_jk d_j×a + A_kj a×d_k]` \[kg·m/s\] (zero for
    /// linear kinematics).
    pub fn coriolis_extra(&self, k: usize) -> Vector3<f64> {
        self.cor[k]
    }

    /// Fills `cor` for modal speeds `ed`: with `a1_k = Σ_j A_jk ė_j d_j` and `a2 = A ė`,
    /// `cor_k = −(a1_k × a + a2_k a × d_k)`.
    fn coriolis_sums(&mut self, modes: &BeamModes, ed: &[f64]) {
        let ax = modes.axis;
        let n = ed.len();
        let a = self.a.as_slice();
        let a2 = &mut self.aed;
        // Running sums from 0, the first term assigned (no memset call).
        for (j, (col, &edj)) in a.chunks_exact(n).zip(ed).enumerate() {
            axpy(a2, edj, col, j == 0);
        }
        for (k, col) in a.chunks_exact(n).enumerate() {
            let mut a1 = Vector3::zeros();
            for ((&edj, &ajk), d) in ed.iter().zip(col).zip(&modes.directions) {
                a1 += d * (ajk * edj);
            }
            self.cor[k] = -(a1.cross(&ax) + ax.cross(&modes.directions[k]) * a2[k]);
        }
    }
}

/// `r_jk = r_kj = r0_jk + b` in the column-major `n × n` modal mass `r` (its constant part
/// `r0`): the configuration-dependent part `b` of a pair of modes, symmetric.
#[inline(always)]
fn set_modal_mass(r: &mut [f64], r0: &[f64], n: usize, (j, k): (usize, usize), b: f64) {
    r[j + k * n] = r0[j + k * n] + b;
    r[k + j * n] = r0[k + j * n] + b;
}

/// The inertia tensor about the body origin \[kg·m²\] of the deformed body with rigid inertia
/// `io` about the origin, `p = ∫ρ r δᵀ` and `d = ∫ρ δ δᵀ` (body frame):
/// `I*(e) = I_o + (2 tr P + tr D) 1 − P − Pᵀ − D`.
#[inline(always)]
fn deformed_inertia(io: Matrix3<f64>, p: Matrix3<f64>, d: Matrix3<f64>) -> Matrix3<f64> {
    io + Matrix3::identity() * (2.0 * p.trace() + d.trace()) - p - p.transpose() - d
}

/// The tangent angle of an inextensible beam as a function of its linear slope rotation: the
/// cross-section at a point turns by `φ = f(s) φ_lin`, `s = |φ_lin|` (`φ_lin = a × w′`;
/// `|w′| = sin θ` for the slope angle θ of an inextensible beam). With `exact`, `f = asin(s)/s`
/// (the exact kinematics; NaN for `s > 1`); otherwise the series to third order,
/// `f(s) = 1 + s²/6`, which keeps the second-order kinematics smooth at any slope and exact to
/// its order. Returns `(f, g, h)` with `g = f′/s` and `h = (f″ − f′/s)/s²`, which give the
/// partials `∂φ/∂e_k = f r_k + g (φ_lin·r_k) φ_lin` and the quadratic velocity term
/// `φ̈|_{ë=0} = 2g (φ_lin·ρ̇) ρ̇ + [g |ρ̇|² + h (φ_lin·ρ̇)²] φ_lin` (ρ̇ = φ̇_lin).
pub(crate) fn tangent_angle(s: f64, exact: bool) -> (f64, f64, f64) {
    if !exact {
        return (1.0 + s * s / 6.0, 1.0 / 3.0, 0.0);
    }
    let s2 = s * s;
    if s < 0.2 {
        // The Maclaurin series of asin(s)/s, g and h to s¹⁸ (below 0.2 the closed forms lose
        // digits to cancellation; the series' remainder is below 1e-15 there).
        const F: [f64; 10] = [
            1.0,
            1.0 / 6.0,
            3.0 / 40.0,
            5.0 / 112.0,
            35.0 / 1152.0,
            63.0 / 2816.0,
            231.0 / 13312.0,
            143.0 / 10240.0,
            6435.0 / 557056.0,
            12155.0 / 1245184.0,
        ];
        const G: [f64; 10] = [
            1.0 / 3.0,
            3.0 / 10.0,
            15.0 / 56.0,
            35.0 / 144.0,
            315.0 / 1408.0,
            693.0 / 3328.0,
            1001.0 / 5120.0,
            6435.0 / 34816.0,
            109395.0 / 622592.0,
            230945.0 / 1376256.0,
        ];
        const H: [f64; 10] = [
            3.0 / 5.0,
            15.0 / 14.0,
            35.0 / 24.0,
            315.0 / 176.0,
            3465.0 / 1664.0,
            3003.0 / 1280.0,
            45045.0 / 17408.0,
            109395.0 / 38912.0,
            692835.0 / 229376.0,
            4849845.0 / 1507328.0,
        ];
        let horner = |c: &[f64; 10]| c.iter().rev().fold(0.0, |acc, &x| acc * s2 + x);
        return (horner(&F), horner(&G), horner(&H));
    }
    // With R = √(1 − s²) and N = s/R − asin s: f′ = N/s², f″ = 1/R³ − 2N/s³.
    let r = (1.0 - s2).sqrt();
    let big_n = s / r - s.asin();
    let g = big_n / (s2 * s);
    let h = (1.0 / (r * r * r) - 3.0 * g) / s2;
    (s.asin() / s, g, h)
}
