//! The axial field of an inextensible beam, exactly: the run-time rule of
//! [`super::BeamKinematics::Exact`].
//!
//! A beam that neither stretches nor shears keeps the arc length of its neutral axis: with
//! `w(s)` the transverse deflection (perpendicular to the axis `a`), the tangent is
//! `w′ + √(1 − |w′|²) a` and the point at arc length `x` moves along the axis by
//!
//! ```text
//! u(x) = ∫₀ˣ f(|w′|²) dσ,   f(σ²) = √(1 − σ²) − 1 = −½|w′|² − ⅛|w′|⁴ − …
//! ```
//!
//! (the second-order kinematics keeps the first term). `u` is not a polynomial in the modal
//! coordinates, so instead of tensors of shape integrals it is evaluated at the nodes of a
//! composite Gauss–Legendre rule: `f` at every node, and the integral to each node as the whole
//! panels before it plus the integral of the panel's interpolating polynomial up to the node
//! ([`AxialRule::within`]). The beam's own mass is lumped at the same nodes for the terms that
//! involve `u` ([`crate::kane`]'s beam sums), so the kinetic energy of those terms is a sum of
//! squares and the mass matrix stays a Gram matrix. With panels of at most 4/β_max
//! (`modal::axial_panels`) and 4 nodes per panel, the rule's `u` is the continuum's to 6e-4
//! of the tip value inside a panel (near the root, where `u` itself is small) and 1e-5 at the
//! panel ends (test `exact_rule_matches_a_fine_quadrature_of_the_exact_integrand`, tips
//! deflected 15 % and 8 % of the length). At 15 % that is 7e-6 of the length: three orders
//! below what the basis leaves. 8 nodes per panel (until 2026-12-17) gave 1e-6 and 1e-10, and
//! every validation case of `tests/reference_chain.rs` the same errors to 0.01 points of % of
//! the peaks, at twice the cost of the node sums.

use nalgebra::Vector3;

use super::modal::{gauss_legendre, ModeFunction};

/// Nodes per panel of the run-time rule (a multiple of 2: the node sums run in two lanes).
pub const AXIAL_POINTS_PER_PANEL: usize = 4;

/// The run-time rule of the exact axial field of one beam.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxialRule {
    /// Number of equal panels over `[0, L]`.
    pub panels: usize,
    /// Nodes per panel ([`AXIAL_POINTS_PER_PANEL`]).
    pub per_panel: usize,
    /// Panel length \[m\].
    pub panel_length: f64,
    /// Arc length of each node \[m\] (panel after panel).
    pub x: Vec<f64>,
    /// Quadrature weight of each node \[m\] (`Σ weight·g ≈ ∫₀ᴸ g dx`).
    pub weight: Vec<f64>,
    /// `within[j][i] = ∫ ℓ_j dx` from the start of a panel to its node `i` \[m\], `ℓ_j` the
    /// Lagrange polynomial of node `j` of that panel (by columns `j`; the same for every panel).
    pub within: Vec<[f64; AXIAL_POINTS_PER_PANEL]>,
    /// The weights of `∫₀ᴸ` (the whole beam: [`AxialRule::weight`] as a row), for the tip.
    pub tip: AxialRow,
    /// `φ_k(x_i)` [m per unit e_k] at `k·N + i` (mode after mode, `N` nodes).
    pub values: Vec<f64>,
    /// `φ_k′(x_i)` [rad per unit e_k] at `k·N + i`.
    pub slopes: Vec<f64>,
    /// Number of modes `n`.
    pub modes: usize,
}

/// The integral `∫₀ˣ g dσ` at one arc length `x` as weights on the first nodes of an
/// [`AxialRule`]: the quadrature weights of the whole panels before the panel that holds `x`,
/// then `∫ ℓ_j dσ` from that panel's start to `x` for its nodes `j` \[m\]
/// (`∫₀ˣ g ≈ Σ_i weights[i] g(x_i)`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct AxialRow {
    /// One weight per node, up to the end of the panel that holds `x` \[m\].
    pub weights: Vec<f64>,
    /// True for the row of the whole beam (`x = L`, the quadrature weights): the sweep over
    /// the panels that forms the node values ends with its integrals.
    pub at_end: bool,
}

/// `(f, c)` of an inextensible beam's slope `σ² = |w′|²`: the axial strain-free integrand
/// `f = √(1 − σ²) − 1` \[-\] (written `−σ²/(1 + √(1 − σ²))`, without cancellation) and
/// `c = 1/√(1 − σ²)`, so that `∂f/∂w′ = −c w′` and
/// `∂²f/∂w′² [v, v] = −c |v|² − c³ (w′·v)²`. NaN for `σ² ≥ 1` (a slope at or past a right angle
/// to the axis, where the beam is no longer a graph over it).
#[inline]
pub fn strain_free(s2: f64) -> (f64, f64) {
    let r = (1.0 - s2).sqrt();
    if r > 0.0 {
        (-s2 / (1.0 + r), 1.0 / r)
    } else {
        (f64::NAN, f64::NAN)
    }
}

/// `∫_{−1}^{τ} ℓ_j(t) dt` on the reference panel `[−1, 1]` with nodes `nodes` (exact: the
/// Lagrange polynomials have degree `p − 1`, integrated by a `p`-point Gauss rule).
fn lagrange_integrals(nodes: &[f64], tau: f64) -> Vec<f64> {
    let p = nodes.len();
    let (gx, gw) = gauss_legendre(p);
    let half = 0.5 * (tau + 1.0);
    let mut out = vec![0.0; p];
    for (s, w) in gx.iter().zip(&gw) {
        let t = -1.0 + half * (s + 1.0);
        for (j, o) in out.iter_mut().enumerate() {
            let mut l = 1.0;
            for (m, &tm) in nodes.iter().enumerate() {
                if m != j {
                    l *= (t - tm) / (nodes[j] - tm);
                }
            }
            *o += half * w * l;
        }
    }
    out
}

impl AxialRule {
    /// The rule of `panels` equal panels of [`AXIAL_POINTS_PER_PANEL`] Gauss nodes over
    /// `[0, length]` for the shape functions `shapes`.
    pub fn new(shapes: &[ModeFunction], length: f64, panels: usize) -> Self {
        let per_panel = AXIAL_POINTS_PER_PANEL;
        let (gx, gw) = gauss_legendre(per_panel);
        let h = length / panels as f64;
        let n = shapes.len();
        let mut rule = AxialRule {
            panels,
            per_panel,
            panel_length: h,
            modes: n,
            ..Default::default()
        };
        for p in 0..panels {
            for (t, w) in gx.iter().zip(&gw) {
                rule.x.push((p as f64 + 0.5 * (t + 1.0)) * h);
                rule.weight.push(0.5 * h * w);
            }
        }
        for s in shapes {
            for &x in &rule.x {
                let (v, sl, _) = s.eval(x);
                rule.values.push(v);
                rule.slopes.push(sl);
            }
        }
        let rows: Vec<Vec<f64>> = gx.iter().map(|&t| lagrange_integrals(&gx, t)).collect();
        rule.within = (0..per_panel)
            .map(|j| std::array::from_fn(|i| 0.5 * h * rows[i][j]))
            .collect();
        rule.tip = AxialRow {
            weights: rule.weight.clone(),
            at_end: true,
        };
        rule
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True for a beam without the exact kinematics (no nodes).
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The weights of `∫₀ˣ g dσ` for `x` \[m\] (clamped to the beam).
    pub fn row(&self, x: f64) -> AxialRow {
        if self.is_empty() {
            return AxialRow::default();
        }
        let h = self.panel_length;
        // At the end (to rounding of the panel length): the whole beam's weights.
        let length = h * self.panels as f64;
        if x >= length * (1.0 - 1e-12) {
            return self.tip.clone();
        }
        let x = x.max(0.0);
        let panel = ((x / h).floor() as usize).min(self.panels - 1);
        let tau = (2.0 * (x - panel as f64 * h) / h - 1.0).clamp(-1.0, 1.0);
        let (gx, _) = gauss_legendre(self.per_panel);
        let mut weights = self.weight[..panel * self.per_panel].to_vec();
        weights.extend(lagrange_integrals(&gx, tau).iter().map(|w| 0.5 * h * w));
        AxialRow {
            weights,
            at_end: false,
        }
    }

    /// The exact axial displacement `u(x) = ∫₀ˣ (√(1 − |w′|²) − 1) dσ` \[m\] at the arc length
    /// of `row`, for modal coordinates `e` of modes bending along `directions`. No allocation.
    pub fn displacement(&self, row: &AxialRow, directions: &[Vector3<f64>], e: &[f64]) -> f64 {
        let nn = self.len();
        let mut u = 0.0;
        for (i, w) in row.weights.iter().enumerate() {
            let mut s = Vector3::zeros();
            for ((sl, d), ek) in self.slopes[i..].iter().step_by(nn).zip(directions).zip(e) {
                s += d * (sl * ek);
            }
            u += w * strain_free(s.norm_squared()).0;
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::modal::{clamped_free_roots, composite_rule, ClampedFreeMode};

    fn shapes(n: usize, l: f64) -> Vec<ModeFunction> {
        clamped_free_roots(n)
            .into_iter()
            .map(|b| ModeFunction::ClampedFree(ClampedFreeMode::new(b, l)))
            .collect()
    }

    /// `u(x)` of the exact integrand by a fine composite rule on [0, x] (independent of the
    /// run-time rule's panel interpolation).
    fn fine_u(shapes: &[ModeFunction], dirs: &[Vector3<f64>], e: &[f64], x: f64) -> f64 {
        let (xs, ws) = composite_rule(x, 64, 16);
        xs.iter()
            .zip(&ws)
            .map(|(&s, w)| {
                let mut sl = Vector3::zeros();
                for ((f, d), ek) in shapes.iter().zip(dirs).zip(e) {
                    sl += d * (f.eval(s).1 * ek);
                }
                w * strain_free(sl.norm_squared()).0
            })
            .sum()
    }

    #[test]
    fn exact_rule_matches_a_fine_quadrature_of_the_exact_integrand() {
        let l = 1.3;
        let sh = shapes(3, l);
        let mut all = sh.clone();
        all.extend(shapes(3, l));
        let dirs: Vec<Vector3<f64>> = (0..6)
            .map(|k| if k < 3 { Vector3::y() } else { Vector3::z() })
            .collect();
        let beta = all.iter().map(|s| s.beta()).fold(0.0, f64::max);
        let rule = AxialRule::new(&all, l, crate::model::modal::axial_panels(beta, l));
        // Tip deflections of about 15 % of the length in y and 8 % in z.
        let e = [0.2, -0.02, 0.004, 0.1, 0.01, -0.003];
        let scale = fine_u(&all, &dirs, &e, l).abs();
        assert_eq!(rule.panels, 2);
        // Inside a panel the integral of the 4-node interpolant (measured 6.1e-4 of the tip
        // value at 0.137 m, 2.1e-6 at 0.81 m); at the panel ends the Gauss rule (4.0e-7 at
        // L/2, 1.1e-5 at L).
        for (x, tol) in [
            (0.0, 0.0),
            (0.137, 1e-3),
            (0.5 * l, 2e-5),
            (0.81, 1e-5),
            (l, 2e-5),
        ] {
            let u = rule.displacement(&rule.row(x), &dirs, &e);
            let reference = fine_u(&all, &dirs, &e, x.max(1e-300));
            assert!(
                (u - reference).abs() <= tol * scale,
                "x = {x}: {u} vs {reference}"
            );
        }
    }
}
