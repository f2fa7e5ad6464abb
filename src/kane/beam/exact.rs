//! The exact (inextensible) kinematics of one beam ([`crate::model::BeamKinematics::Exact`]) at
//! the nodes of its [`crate::model::AxialRule`]: the axial field `u`, its partials `U_k`, the
//! node sums of [`FlexState::update`] and the velocity terms of the inertia forces.
//!
//! With `w(x) = Σ φ_k d_k e_k`, `u(x) = ∫₀ˣ f(|w′|²)` ([`crate::model::axial`]) and
//! `U_k = ∂u/∂e_k`, a node is at `ρ = o + x a + w + u a` and moves with `ψ_k = φ_k d_k + U_k a`;
//! the beam's mass is lumped at the nodes, `m_i = ρ w_i`, for every term that involves `u`.
//!
//! Everything runs panel by panel on fixed-size arrays of the rule's
//! [`AXIAL_POINTS_PER_PANEL`] nodes ([`Pan`]): the integral to each node is the panel's prefix
//! plus its 4 × 4 integration matrix times the panel's samples, and every sum over the beam is a
//! sum of per-panel dot products. One sweep over the panels forms the fields, integrates them and
//! accumulates all the sums (`O(nodes × n²)` for `n` modes, no allocation).

// The sums index several per-mode and per-block arrays with the same indices, as the formulas do.
#![allow(clippy::needless_range_loop)]

use std::ops::Range;

use nalgebra::{Matrix3, Vector3};

use super::{set_modal_mass, FlexState};
use crate::model::axial::{self, AXIAL_POINTS_PER_PANEL as P};
use crate::model::{AxialRow, BeamModes};

/// The values of one quantity at the nodes of one panel.
type Pan = [f64; P];

const ZERO: Pan = [0.0; P];

/// Direction blocks: the modes bending along y, and along z.
const NB: usize = 2;

// The per-panel sums run in two lanes (one SIMD register).
const _: () = assert!(P % 2 == 0);

/// `Σ_i a_i b_i` over one panel, in two interleaved partial sums.
#[inline(always)]
fn pdot(a: &Pan, b: &Pan) -> f64 {
    let mut s = [0.0; 2];
    for c in (0..P).step_by(2) {
        s[0] += a[c] * b[c];
        s[1] += a[c + 1] * b[c + 1];
    }
    s[0] + s[1]
}

/// `Σ_i a_i` over one panel, in two interleaved partial sums.
#[inline(always)]
fn psum(a: &Pan) -> f64 {
    let mut s = [0.0; 2];
    for c in (0..P).step_by(2) {
        s[0] += a[c];
        s[1] += a[c + 1];
    }
    s[0] + s[1]
}

/// `a ∘ b`, node by node.
#[inline(always)]
fn pmul(a: &Pan, b: &Pan) -> Pan {
    std::array::from_fn(|i| a[i] * b[i])
}

/// `∫₀^{x_i} g` at the panel's nodes: `pre` (the integral over the panels before) plus the
/// panel's integration matrix (`within`, by columns) times its samples `g`.
#[inline(always)]
fn integrate(within: &[Pan; P], pre: f64, g: &Pan) -> Pan {
    let mut out = [pre; P];
    for j in 0..P {
        for i in 0..P {
            out[i] += within[j][i] * g[j];
        }
    }
    out
}

/// The constant part of [`NodeSums`]: the beam's rule, lumped masses and shapes at the nodes,
/// panel by panel (per-mode arrays at `p·n + k`).
#[derive(Clone, Debug, Default)]
struct PanelRule {
    /// Number of panels.
    np: usize,
    /// The panel's integration matrix ([`crate::model::AxialRule::within`]) \[m\].
    within: [Pan; P],
    /// Quadrature weights \[m\], arc lengths `x_i` \[m\] and lumped masses `m_i = ρ w_i` \[kg\].
    wt: Vec<Pan>,
    x: Vec<Pan>,
    m: Vec<Pan>,
    /// `φ_k(x_i)` [m] and `φ_k′(x_i)` \[-\] per mode.
    values: Vec<Pan>,
    slopes: Vec<Pan>,
    /// The two direction blocks (y and z; a beam bending one way has an empty one), the block
    /// of each mode, and each block's direction `d_b` (zero for an empty block).
    blocks: [Range<usize>; NB],
    block_of: Vec<usize>,
    bdir: [Vector3<f64>; NB],
}

/// Per-node values and scratch of the exact kinematics of one beam, panel by panel. Per-mode
/// arrays hold mode `k`'s values on panel `p` at `p·n + k`, per-block ones both blocks' at
/// `p` (an array of both blocks; a block is the modes of one bending direction), so that a
/// panel's values of every mode are contiguous.
#[derive(Clone, Debug, Default)]
pub(super) struct NodeSums {
    /// The beam's panels, masses and shapes at the nodes (constant).
    rule: PanelRule,
    /// `w·d_b` [m] and `w′·d_b` \[-\] per panel and block, of the last update.
    wb: Vec<[Pan; NB]>,
    sb: Vec<[Pan; NB]>,
    /// `c = 1/√(1 − |w′|²)`, `f(|w′|²)` and `x_i + u_i` \[m\] of the last update.
    c: Vec<Pan>,
    f: Vec<Pan>,
    xu: Vec<Pan>,
    /// `∂f/∂e_k` [1/m], `U_k = ∂u/∂e_k` \[-\] and `m_i U_ik` \[kg\] per mode.
    grad: Vec<Pan>,
    big_u: Vec<Pan>,
    mu_k: Vec<Pan>,
    /// `∂²f[ẇ′, ẇ′]` [1/s²] of the last [`FlexState::node_velocities`], and its scratch of
    /// one panel's `ẇ·d_b` per block [m/s].
    d2: Vec<Pan>,
    wdb: [Pan; NB],
    /// Scratch of the sweeps: integration prefixes per mode, and the sums per mode
    /// (`ε_k`, `α_k`, `Σ m U_k (x + u)`), per mode and block, per pair of modes
    /// (at `j + k·n`, `j ≤ k`) and per block.
    pre: Vec<f64>,
    s_eps: Vec<f64>,
    s_al: Vec<f64>,
    s_zx: Vec<f64>,
    s_zb: Vec<[f64; NB]>,
    s_r: Vec<f64>,
    s_b: [f64; NB],
    /// The speeds of the last [`FlexState::node_velocities`] and whether any is non-zero.
    ed: Vec<f64>,
    moving: bool,
    /// `u(L)` \[m\] of the last update (`U_k(L)` is `pre`'s), and `ü(L)` at `ë = 0` \[m/s²\] of
    /// the last [`FlexState::node_velocities`].
    u_end: f64,
    nu_end: f64,
    /// [`FlexState::velocity_terms`]' return of the last [`FlexState::node_velocities`].
    gdd: f64,
    tv: Vector3<f64>,
    /// The largest `|w′|²` over the nodes (NaN if any is) and its node, of the last update.
    steepest: (f64, usize),
}

/// The panels of rows of `N`-node arrays of an [`crate::model::AxialRule`] (`rows` rows of
/// `np` panels, row after row), panel-major: row `k`'s panel `p` at `p·rows + k`.
fn panels(x: &[f64], rows: usize, np: usize) -> Vec<Pan> {
    let by_row: Vec<Pan> = x
        .chunks_exact(P)
        .map(|c| c.try_into().expect("chunks of P"))
        .collect();
    (0..np * rows)
        .map(|i| by_row[(i % rows) * np + i / rows])
        .collect()
}

/// Zero every entry (a loop: a memset call costs more for a few entries).
#[inline(always)]
fn zero(x: &mut [f64]) {
    for v in x {
        *v = 0.0;
    }
}

impl NodeSums {
    pub(super) fn new(modes: &BeamModes) -> Self {
        let rule = &modes.axial;
        if rule.is_empty() {
            return Self::default();
        }
        let (np, n) = (rule.panels, modes.len());
        let distinct = &modes.quartic.blocks;
        assert!(distinct.len() <= NB, "at most two bending directions");
        let blocks: [Range<usize>; NB] =
            std::array::from_fn(|b| distinct.get(b).cloned().unwrap_or(n..n));
        let mut block_of = vec![0; n];
        for (bi, b) in blocks.iter().enumerate() {
            for k in b.clone() {
                block_of[k] = bi;
            }
        }
        let v = |k: usize| vec![ZERO; k];
        let wt = panels(&rule.weight, 1, np);
        NodeSums {
            rule: PanelRule {
                np,
                within: std::array::from_fn(|j| rule.within[j]),
                m: wt
                    .iter()
                    .map(|w| w.map(|w| modes.mass_per_length * w))
                    .collect(),
                wt,
                x: panels(&rule.x, 1, np),
                values: panels(&rule.values, n, np),
                slopes: panels(&rule.slopes, n, np),
                bdir: std::array::from_fn(|b| {
                    modes
                        .directions
                        .get(blocks[b].start)
                        .copied()
                        .filter(|_| !blocks[b].is_empty())
                        .unwrap_or_else(Vector3::zeros)
                }),
                blocks,
                block_of,
            },
            wb: vec![[ZERO; NB]; np],
            sb: vec![[ZERO; NB]; np],
            c: v(np),
            f: v(np),
            xu: v(np),
            grad: v(n * np),
            big_u: v(n * np),
            mu_k: v(n * np),
            d2: v(np),
            wdb: [ZERO; NB],
            pre: vec![0.0; n],
            s_eps: vec![0.0; n],
            s_al: vec![0.0; n],
            s_zx: vec![0.0; n],
            s_zb: vec![[0.0; NB]; n],
            s_r: vec![0.0; n * n],
            s_b: [0.0; NB],
            ed: vec![0.0; n],
            moving: false,
            u_end: 0.0,
            nu_end: 0.0,
            gdd: 0.0,
            tv: Vector3::zeros(),
            steepest: (0.0, 0),
        }
    }
}

/// `Σ_b d_b s_b` for per-block sums `s` (one per block) and block directions `bdir`.
#[inline(always)]
fn block_vector(bdir: &[Vector3<f64>; NB], s: &[f64; NB]) -> Vector3<f64> {
    bdir[0] * s[0] + bdir[1] * s[1]
}

/// `w·d_b` and `w′·d_b` on one panel for the block `b` of modal coordinates (or speeds) `e`,
/// from the panel's mode values `vals` and slopes `slps`.
#[inline(always)]
fn block_fields(b: &Range<usize>, vals: &[Pan], slps: &[Pan], e: &[f64]) -> (Pan, Pan) {
    let (mut wv, mut sv) = (ZERO, ZERO);
    for ((vk, sk), ek) in vals[b.clone()]
        .iter()
        .zip(&slps[b.clone()])
        .zip(&e[b.clone()])
    {
        for i in 0..P {
            wv[i] += ek * vk[i];
            sv[i] += ek * sk[i];
        }
    }
    (wv, sv)
}

impl FlexState {
    /// The exact kinematics' parts of the sums (after [`FlexState::linear_sums`]): the node
    /// values of [`NodeSums`], `u` and `U` at every node, and from them, with `m_i = ρ w_i`,
    /// `z_k = Σ m_i U_ik ρ_i`, `α_k = Σ m_i φ_ik u_i`, `ε_k = Σ m_i U_ik`:
    /// `Ẽ_k = E_k + a ε_k`, `h_k = h_k^lin + α_k a×d_k + z_k×a`,
    /// `W_k = W_k^lin + d_k α_k aᵀ + a z_kᵀ`, `tr W_k = tr W_k^lin + a·z_k` and
    /// `r_jk = r0_jk + Σ m_i U_ij U_ik` (all of `r` written). Returns the first moment's axial
    /// part `Σ m_i u_i` \[kg·m\] and the increments of `P = ∫ρ r δᵀ` and `D = ∫ρ δ δᵀ` \[kg·m²\]
    /// (the linear parts exact, from the build-time integrals; only the terms with `u` on the
    /// nodes).
    pub(super) fn exact_sums(
        &mut self,
        modes: &BeamModes,
        e: &[f64],
    ) -> (f64, Matrix3<f64>, Matrix3<f64>) {
        let n = modes.len();
        let (ax, o) = (modes.axis, modes.origin);
        let NodeSums {
            rule: rl,
            wb,
            sb,
            c,
            f,
            xu,
            grad,
            big_u,
            mu_k,
            pre,
            s_eps,
            s_al,
            s_zx,
            s_zb,
            s_r,
            s_b,
            u_end,
            steepest,
            ..
        } = &mut self.nodes;
        *steepest = (0.0, 0);
        for acc in [
            &mut **pre,
            s_eps,
            s_al,
            s_zx,
            s_zb.as_flattened_mut(),
            s_r,
            s_b,
        ] {
            zero(acc);
        }
        let (mut pre_f, mut su, mut q, mut sx) = (0.0, 0.0, 0.0, 0.0);
        for p in 0..rl.np {
            let (vals, slps) = (&rl.values[p * n..][..n], &rl.slopes[p * n..][..n]);
            let (wbp, sbp) = (&mut wb[p], &mut sb[p]);
            // w·d_b and w′·d_b, block by block, and |w′|².
            let mut s2 = ZERO;
            for ((b, wo), so) in rl.blocks.iter().zip(wbp.iter_mut()).zip(sbp.iter_mut()) {
                let (wv, sv) = block_fields(b, vals, slps, e);
                for i in 0..P {
                    s2[i] += sv[i] * sv[i];
                }
                *wo = wv;
                *so = sv;
            }
            // f, c and the steepest node (NaN sticks).
            let (mut fp, mut cp) = (ZERO, ZERO);
            for i in 0..P {
                (fp[i], cp[i]) = axial::strain_free(s2[i]);
                if !(s2[i] <= steepest.0) && !steepest.0.is_nan() {
                    *steepest = (s2[i], p * P + i);
                }
            }
            // u, x + u and its sums.
            let (wp, xp, mp) = (&rl.wt[p], &rl.x[p], &rl.m[p]);
            let u = integrate(&rl.within, pre_f, &fp);
            pre_f += pdot(wp, &fp);
            let xup: Pan = std::array::from_fn(|i| xp[i] + u[i]);
            let mu = pmul(mp, &u);
            su += psum(&mu);
            q += pdot(&mu, &u);
            sx += pdot(&mu, xp);
            for (sv, w) in s_b.iter_mut().zip(wbp.iter()) {
                *sv += pdot(&mu, w);
            }
            // ∂f/∂e_k = −c (w′·d_k) φ_k′, U_k and m U_k.
            let (gp, up, mup) = (
                &mut grad[p * n..][..n],
                &mut big_u[p * n..][..n],
                &mut mu_k[p * n..][..n],
            );
            let per_mode = gp.iter_mut().zip(up.iter_mut()).zip(mup.iter_mut());
            for (((g, uk), muk), ((sk, pr), &bi)) in
                per_mode.zip(slps.iter().zip(pre.iter_mut()).zip(rl.block_of.iter()))
            {
                let sbb = &sbp[bi];
                *g = std::array::from_fn(|i| -cp[i] * sbb[i] * sk[i]);
                *uk = integrate(&rl.within, *pr, g);
                *pr += pdot(wp, g);
                *muk = pmul(mp, uk);
            }
            // The sums over this panel's nodes.
            let (up, mup) = (&*up, &*mup);
            let sums = s_eps.iter_mut().zip(s_al.iter_mut()).zip(s_zx.iter_mut());
            let cols = s_zb.iter_mut().zip(s_r.chunks_exact_mut(n));
            for (k, (((eps, al), zx), (zb, rcol))) in sums.zip(cols).enumerate() {
                let (muk, uk) = (&mup[k], &up[k]);
                *eps += psum(muk);
                *al += pdot(&mu, &vals[k]);
                *zx += pdot(muk, &xup);
                for (z, w) in zb.iter_mut().zip(wbp.iter()) {
                    *z += pdot(muk, w);
                }
                for (r, muj) in rcol[..=k].iter_mut().zip(mup) {
                    *r += pdot(muj, uk);
                }
            }
            f[p] = fp;
            c[p] = cp;
            xu[p] = xup;
        }
        *u_end = pre_f;
        let (r, r0) = (self.r.as_mut_slice(), self.r0.as_slice());
        for k in 0..n {
            for j in 0..=k {
                set_modal_mass(r, r0, n, (j, k), s_r[j + k * n]);
            }
        }
        for k in 0..n {
            let (eps, al) = (s_eps[k], s_al[k]);
            let z = o * eps + ax * s_zx[k] + block_vector(&rl.bdir, &s_zb[k]);
            let (dk, y) = (modes.directions[k], self.y[k]);
            self.et[k] = modes.first_moment[k] + ax * eps;
            self.hk[k] = self.hk0[k] + y.cross(&dk) + ax.cross(&dk) * al + z.cross(&ax);
            self.w[k] = self.w0[k] + dk * (y + ax * al).transpose() + ax * z.transpose();
            self.trw[k] = self.trw0[k] + y.dot(&dk) + ax.dot(&z);
        }
        let v1 = block_vector(&rl.bdir, s_b);
        let pu = (o * su + ax * sx) * ax.transpose();
        let du = v1 * ax.transpose() + ax * v1.transpose() + ax * ax.transpose() * q;
        (su, pu, du)
    }

    /// The largest `|w′|²` over the exact kinematics' nodes at the last [`FlexState::update`]
    /// (NaN if any is) and its node (`(0, 0)` for other kinematics).
    pub(crate) fn steepest(&self) -> (f64, usize) {
        self.nodes.steepest
    }

    /// The exact kinematics' velocity terms for modal speeds `ed` (after [`FlexState::update`]
    /// at the same `e`), in one sweep over the nodes: `ẇ·d_b`, `ẇ′·d_b`, `u̇ = Σ ė_k U_k`, and
    /// `∂²f[ẇ′, ẇ′] = −c|ẇ′|² − c³(w′·ẇ′)²` (kept for [`FlexState::axial_acceleration_at`],
    /// the bodies attached to this beam) integrated to every node, `ν_i = ü(x_i)` at `ë = 0`.
    /// From them [`FlexState::velocity_terms`]' return, `gdd = −Σ m_i ν_i` and
    /// `tv = a × Σ m_i ν_i ρ_i`, `quart_k = Σ m_i U_ik ν_i`, and the Coriolis part
    /// `cor_k = (Σ m_i u̇_i φ_ik) a×d_k + (Σ m_i U_ik ẇ_i)×a`. The outward pass makes it for
    /// every exact body before its children and before [`FlexState::velocity_terms`].
    pub(crate) fn node_velocities(&mut self, modes: &BeamModes, ed: &[f64]) {
        let NodeSums {
            rule: rl,
            wb,
            sb,
            c,
            xu,
            big_u,
            mu_k,
            d2,
            wdb,
            s_eps,
            s_al,
            s_zb,
            s_b,
            ed: last,
            moving,
            nu_end,
            gdd,
            tv,
            ..
        } = &mut self.nodes;
        last.copy_from_slice(ed);
        *moving = ed.iter().any(|x| *x != 0.0);
        if !*moving {
            return;
        }
        let n = modes.len();
        let (ax, o) = (modes.axis, modes.origin);
        // s_eps: quart_k, s_al: Σ m u̇ φ_k, s_zb: Σ m U_k ẇ·d_b, s_b: Σ m ν w·d_b.
        for acc in [&mut **s_eps, s_al, s_zb.as_flattened_mut(), s_b] {
            zero(acc);
        }
        let (mut pre, mut smnu, mut snx) = (0.0, 0.0, 0.0);
        for p in 0..rl.np {
            let (vals, slps) = (&rl.values[p * n..][..n], &rl.slopes[p * n..][..n]);
            let (wbp, sbp) = (&wb[p], &sb[p]);
            let (mut sd2, mut ps) = (ZERO, ZERO);
            for ((b, sbb), wo) in rl.blocks.iter().zip(sbp).zip(wdb.iter_mut()) {
                let (wv, sv) = block_fields(b, vals, slps, ed);
                for i in 0..P {
                    sd2[i] += sv[i] * sv[i];
                    ps[i] += sbb[i] * sv[i];
                }
                *wo = wv;
            }
            let (up, mup) = (&big_u[p * n..][..n], &mu_k[p * n..][..n]);
            let mut ud = ZERO;
            for (uk, edk) in up.iter().zip(ed) {
                for i in 0..P {
                    ud[i] += edk * uk[i];
                }
            }
            let cp = &c[p];
            let d2p: Pan =
                std::array::from_fn(|i| -cp[i] * sd2[i] - cp[i] * cp[i] * cp[i] * ps[i] * ps[i]);
            let nu = integrate(&rl.within, pre, &d2p);
            pre += pdot(&rl.wt[p], &d2p);
            let mnu = pmul(&rl.m[p], &nu);
            let mud = pmul(&rl.m[p], &ud);
            smnu += psum(&mnu);
            snx += pdot(&mnu, &xu[p]);
            for (sv, w) in s_b.iter_mut().zip(wbp) {
                *sv += pdot(&mnu, w);
            }
            let sums = s_eps.iter_mut().zip(s_al.iter_mut()).zip(s_zb.iter_mut());
            for (((qk, al), zb), (muk, vk)) in sums.zip(mup.iter().zip(vals)) {
                *qk += pdot(muk, &nu);
                *al += pdot(&mud, vk);
                for (z, w) in zb.iter_mut().zip(wdb.iter()) {
                    *z += pdot(muk, w);
                }
            }
            d2[p] = d2p;
        }
        for k in 0..n {
            self.quart[k] = s_eps[k];
            let cor_b = block_vector(&rl.bdir, &s_zb[k]);
            self.cor[k] = ax.cross(&modes.directions[k]) * s_al[k] + cor_b.cross(&ax);
        }
        *nu_end = pre;
        let nr = o * smnu + ax * snx + block_vector(&rl.bdir, s_b);
        *gdd = -smnu;
        *tv = ax.cross(&nr);
    }

    /// [`FlexState::velocity_terms`] of the exact kinematics: what the last
    /// [`FlexState::node_velocities`] (at the same speeds) formed.
    pub(super) fn exact_velocity(&self, ed: &[f64]) -> (f64, Vector3<f64>) {
        debug_assert_eq!(self.nodes.ed, ed, "node_velocities ran at these speeds");
        (self.nodes.gdd, self.nodes.tv)
    }

    /// The exact kinematics' axial displacement `u(x)` \[m\] at the arc length of `row` on this
    /// beam's rule, from the last [`FlexState::update`], and its partials `∂u/∂e_k` \[-\] into
    /// `partials` (one per mode): where a body attaches to the beam.
    pub(crate) fn axial_at(&self, row: &AxialRow, partials: &mut [f64]) -> f64 {
        let ns = &self.nodes;
        if row.at_end {
            // The update's sweep ended with these integrals.
            partials.copy_from_slice(&ns.pre[..partials.len()]);
            return ns.u_end;
        }
        let n = partials.len();
        zero(partials);
        let mut u = 0.0;
        for (p, w) in row.weights.chunks_exact(P).enumerate() {
            let w: &Pan = w.try_into().expect("chunks of P");
            for (pk, g) in partials.iter_mut().zip(&ns.grad[p * n..][..n]) {
                *pk += pdot(w, g);
            }
            u += pdot(w, &ns.f[p]);
        }
        u
    }

    /// The exact kinematics' axial acceleration at `ë = 0`, `∫₀ˣ ∂²f[ẇ′, ẇ′] dσ` \[m/s²\], at the
    /// arc length of `row`, from the last [`FlexState::node_velocities`].
    pub(crate) fn axial_acceleration_at(&self, row: &AxialRow) -> f64 {
        let ns = &self.nodes;
        if !ns.moving {
            return 0.0;
        }
        if row.at_end {
            return ns.nu_end;
        }
        let mut a = 0.0;
        for (w, d2) in row.weights.chunks_exact(P).zip(&ns.d2) {
            a += pdot(w.try_into().expect("chunks of P"), d2);
        }
        a
    }
}
