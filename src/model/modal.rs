//! Assumed modes of a flexible link and the paper's modal integrals (§3.2, eqs. 31–33).
//!
//! Each mode `k` is a shape function `φ_k(x)` on `0 ≤ x ≤ L` times a bending direction `d_k`
//! (the beam frame's y or z axis, expressed in the body frame): the elastic displacement of the
//! neutral-axis point at `x` is `δ(x) = Σ_k φ_k(x) d_k e_k` (eq. 6) and its small rotation
//! `φ(x) = Σ_k φ_k'(x) (a × d_k) e_k` (eq. 5), `a` the neutral axis. The beam is an
//! Euler–Bernoulli line mass `ρA` (no rotary inertia, no shear: §1.2).
//!
//! All integrals are computed once, by composite Gauss–Legendre quadrature (16 points per panel,
//! panels of at most 2/β_max), which integrates these smooth integrands to about 1e-14 relative.
//!
//! # Normalization
//! Every shape function is scaled so that `φ_k(L) = 1`: the modal coordinate `e_k` \[m\] is the tip
//! deflection mode `k` alone causes.

use nalgebra::{DMatrix, Vector3};
use serde::{Deserialize, Serialize};

use super::axial::{AxialRow, AxialRule};
use super::Beam;

/// Family of assumed-mode shape functions.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ModeShape {
    /// Eigenfunctions of a clamped-free Euler–Bernoulli beam (cantilever).
    ClampedFree,
    /// Eigenfunctions of a cantilever carrying a lumped tip load (mass M, rotary inertia J at
    /// x = L), as De Luca & Siciliano (1991) use: the beam's own frequencies with what it carries
    /// are exact with one mode each (see [`TipLoad`]). The default: a link that carries nothing
    /// gets the clamped-free shapes from it (zero tip load).
    #[default]
    ClampedMass,
}

impl ModeShape {
    /// Parse the YAML / URDF spelling (`clamped-free`, `clamped-mass`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "clamped-free" => Some(ModeShape::ClampedFree),
            "clamped-mass" => Some(ModeShape::ClampedMass),
            _ => None,
        }
    }

    /// The accepted spellings, for error messages.
    pub const NAMES: &'static [&'static str] = &["clamped-free", "clamped-mass"];

    /// The spelling of this value.
    pub fn name(self) -> &'static str {
        match self {
            ModeShape::ClampedFree => "clamped-free",
            ModeShape::ClampedMass => "clamped-mass",
        }
    }
}

/// How the points of a flexible link move with its modal coordinates.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BeamKinematics {
    /// Inextensible Euler–Bernoulli beam to second order: besides the transverse deflection
    /// `w(s) = Σ φ_k(s) d_k e_k`, the point at arc length `s` moves back along the neutral axis by
    /// the foreshortening `u(s) = −½ ∫₀ˢ |w′|² dσ = −½ eᵀ H(s) e` (`H(s) = ∫₀ˢ φ′ φ′ᵀ dσ`, per
    /// bending direction). Everything the link carries attaches at the foreshortened point. The
    /// geometric (motion-induced) stiffness follows from this kinematics, with a potential: energy
    /// is conserved with it.
    SecondOrder,
    /// Inextensible Euler–Bernoulli beam, exactly: the point at arc length `s` moves along the
    /// axis by `u(s) = ∫₀ˢ (√(1 − |w′|²) − 1) dσ` (all orders of the foreshortening), and the
    /// cross-section a body attaches to turns by the tangent angle `asin |w′|`. Evaluated on the
    /// run-time Gauss rule of [`super::axial`]; the curvature's correction and the twist are
    /// those of `SecondOrder`. Valid while every slope stays below a right angle to the axis
    /// (`|w′| < 1`; beyond it the dynamics returns NaN and the run stops). The default.
    #[default]
    Exact,
    /// The paper's linear kinematics (eq. 6): points move transversely only. Geometric stiffening
    /// is then an optional add-on term (`geometric_stiffening`) without a potential.
    Linear,
}

impl BeamKinematics {
    /// Parse the YAML / URDF spelling (`second-order`, `exact`, `linear`).
    pub fn parse(s: &str) -> Option<Self> {
        match s {
            "second-order" => Some(BeamKinematics::SecondOrder),
            "exact" => Some(BeamKinematics::Exact),
            "linear" => Some(BeamKinematics::Linear),
            _ => None,
        }
    }

    /// The accepted spellings, for error messages.
    pub const NAMES: &'static [&'static str] = &["second-order", "exact", "linear"];

    /// The spelling of this value.
    pub fn name(self) -> &'static str {
        match self {
            BeamKinematics::SecondOrder => "second-order",
            BeamKinematics::Exact => "exact",
            BeamKinematics::Linear => "linear",
        }
    }
}

/// The tip load a clamped-mass beam's shape functions are built for: mass `M` \[kg\] at x = L
/// and rotary inertia \[kg·m²\] about the axis of each bending rotation through the tip
/// (`inertia[0]` for the y modes, whose rotation axis is the beam's z, `inertia[1]` for the z
/// modes). It shapes the modes only; the bodies the link carries are modelled as bodies.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct TipLoad {
    /// Tip mass M \[kg\].
    pub mass: f64,
    /// Tip rotary inertia J \[kg·m²\] for the y and the z modes.
    pub inertia: [f64; 2],
}

/// The 2 × 2 boundary-condition matrix at the tip of a clamped beam with tip load, for
/// `x = βL`, `mu = M/(ρL)`, `j = J/(ρL³)`, with φ = C₁(sin βx − sinh βx) + C₂(cos βx − cosh βx)
/// (clamped root). Rows: moment `EI φ''(L) = ω² J φ'(L)` and shear `EI φ'''(L) = −ω² M φ(L)`,
/// both divided by β² resp. β³ and by cosh x. Also returns the scaled sums C₁ + C₂ of each row's
/// null vector (C₁, C₂) = (a_r2, −a_r1), written without cancellation.
fn tip_conditions(x: f64, mu: f64, j: f64) -> ([[f64; 2]; 2], [f64; 2]) {
    let em = (-x).exp();
    let em2 = em * em;
    let u = 2.0 * em / (1.0 + em2); // 1/cosh x
    let t = (1.0 - em2) / (1.0 + em2); // tanh x
    let tm1 = -2.0 * em2 / (1.0 + em2); // tanh x − 1
    let (s, c) = x.sin_cos();
    let jx3 = j * x * x * x;
    let mx = mu * x;
    let a = [
        [
            -s * u - t - jx3 * (c * u - 1.0),
            -c * u - 1.0 + jx3 * (s * u + t),
        ],
        [
            -c * u - 1.0 + mx * (s * u - t),
            s * u - t + mx * (c * u - 1.0),
        ],
    ];
    // Row 1: (C₁, C₂) = (a12, −a11); row 2: (a22, −a21).
    let sum1 = tm1 + u * (s - c) + jx3 * (tm1 + u * (s + c));
    let sum2 = -tm1 + u * (s + c) + mx * (tm1 + u * (c - s));
    (a, [sum1, sum2])
}

/// Roots `β_n L` of the clamped-mass frequency equation, ascending, for the mass ratio
/// `mu = M/(ρL)` and inertia ratio `j = J/(ρL³)`:
///
/// ```text
/// 1 + cos x cosh x + μx(cos x sinh x − sin x cosh x) − j x³(sin x cosh x + cos x sinh x)
///   + μ j x⁴(1 − cos x cosh x) = 0
/// ```
///
/// the determinant of the two tip conditions expanded and divided by −cosh x so that no large terms
/// cancel. With `mu = j = 0` these are the clamped-free roots. Bracketed on a grid of 1/200 rad
/// and refined by bisection to machine precision.
pub fn clamped_mass_roots(n: usize, mu: f64, j: f64) -> Vec<f64> {
    let det = |x: f64| {
        let em = (-x).exp();
        let u = 2.0 * em / (1.0 + em * em);
        let t = (1.0 - em * em) / (1.0 + em * em);
        let (s, c) = x.sin_cos();
        -(u + c) + mu * x * (s - t * c) + j * x.powi(3) * (s + t * c) - j * mu * x.powi(4) * (u - c)
    };
    let mut roots = Vec::with_capacity(n);
    let dx = 0.005;
    let mut x0 = 1e-3;
    let mut d0 = det(x0);
    while roots.len() < n && x0 < 1e4 {
        let x1 = x0 + dx;
        let d1 = det(x1);
        if d0 == 0.0 {
            roots.push(x0);
        } else if d0.signum() != d1.signum() {
            let (mut lo, mut hi, mut dlo) = (x0, x1, d0);
            for _ in 0..200 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let dm = det(mid);
                if dm.signum() == dlo.signum() {
                    lo = mid;
                    dlo = dm;
                } else {
                    hi = mid;
                }
            }
            roots.push(0.5 * (lo + hi));
        }
        x0 = x1;
        d0 = d1;
    }
    roots
}

/// One clamped-mass eigenfunction `φ = C₁(sin βx − sinh βx) + C₂(cos βx − cosh βx)`, scaled
/// to `φ(L) = 1`, evaluated with the hyperbolic parts as `½[(C₁ + C₂)e^{βx} + (C₂ − C₁)e^{−βx}]`
/// so that high modes keep their accuracy.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClampedMassMode {
    /// Wave number β [1/m].
    pub beta: f64,
    /// Beam length \[m\].
    pub length: f64,
    c1: f64,
    c2: f64,
    /// C₁ + C₂, accurate (small for high modes).
    sum: f64,
    scale: f64,
}

impl ClampedMassMode {
    /// The mode of root `beta_l` = βL of [`clamped_mass_roots`] for the same `mu`, `j`.
    pub fn new(beta_l: f64, length: f64, mu: f64, j: f64) -> Self {
        let (a, sums) = tip_conditions(beta_l, mu, j);
        let n1 = a[0][0].hypot(a[0][1]);
        let n2 = a[1][0].hypot(a[1][1]);
        let (c1, c2, sum) = if n1 >= n2 {
            (a[0][1], -a[0][0], sums[0])
        } else {
            (a[1][1], -a[1][0], sums[1])
        };
        let mut m = ClampedMassMode {
            beta: beta_l / length,
            length,
            c1,
            c2,
            sum,
            scale: 1.0,
        };
        m.scale = 1.0 / m.raw(length).0;
        m
    }

    fn raw(&self, x: f64) -> (f64, f64, f64) {
        let b = self.beta;
        let z = b * x;
        let (s, c) = z.sin_cos();
        let (ep, em) = (z.exp(), (-z).exp());
        let diff = self.c2 - self.c1;
        let h = 0.5 * (self.sum * ep + diff * em); // C₁ sinh z + C₂ cosh z
        let hd = 0.5 * (self.sum * ep - diff * em); // C₁ cosh z + C₂ sinh z
        let value = self.c1 * s + self.c2 * c - h;
        let slope = b * (self.c1 * c - self.c2 * s - hd);
        let curv = b * b * (-self.c1 * s - self.c2 * c - h);
        (value, slope, curv)
    }

    /// Scaled value φ(x) \[-\], slope φ'(x) [1/m] and curvature φ''(x) [1/m²].
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        let (v, s, c) = self.raw(x);
        (v * self.scale, s * self.scale, c * self.scale)
    }
}

/// One assumed-mode shape function of either family.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ModeFunction {
    /// Clamped-free eigenfunction.
    ClampedFree(ClampedFreeMode),
    /// Clamped-mass eigenfunction.
    ClampedMass(ClampedMassMode),
}

impl ModeFunction {
    /// Value φ(x) \[-\] (φ(L) = 1), slope φ'(x) [1/m] and curvature φ''(x) [1/m²].
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        match self {
            ModeFunction::ClampedFree(m) => m.eval(x),
            ModeFunction::ClampedMass(m) => m.eval(x),
        }
    }

    /// Wave number β [1/m].
    pub fn beta(&self) -> f64 {
        match self {
            ModeFunction::ClampedFree(m) => m.beta,
            ModeFunction::ClampedMass(m) => m.beta,
        }
    }
}

/// Roots `β_n L` of the clamped-free frequency equation `cos x · cosh x + 1 = 0`, ascending.
pub fn clamped_free_roots(n: usize) -> Vec<f64> {
    (1..=n)
        .map(|i| {
            // cos x + 1/cosh x = 0, started from the asymptote (2i − 1)π/2.
            let mut x = match i {
                1 => 1.875_104_068_711_961,
                2 => 4.694_091_132_974_175,
                _ => (2.0 * i as f64 - 1.0) * std::f64::consts::FRAC_PI_2,
            };
            for _ in 0..50 {
                let g = x.cos() + 1.0 / x.cosh();
                let dg = -x.sin() - x.tanh() / x.cosh();
                let dx = g / dg;
                x -= dx;
                if dx.abs() < 1e-15 * x {
                    break;
                }
            }
            x
        })
        .collect()
}

/// One clamped-free eigenfunction with its scale, evaluated in a form that stays accurate for
/// high modes (no difference of large hyperbolic terms).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ClampedFreeMode {
    /// Wave number β [1/m].
    pub beta: f64,
    /// Beam length \[m\].
    pub length: f64,
    /// `1 − σ`, with `σ = (cosh βL + cos βL)/(sinh βL + sin βL)`, computed without cancellation.
    one_minus_sigma_scaled: f64,
    /// Scale making the tip value 1.
    scale: f64,
}

impl ClampedFreeMode {
    /// The `n`-th mode (from 1) of a beam of length `length` with root `beta_l = β_n L`.
    pub fn new(beta_l: f64, length: f64) -> Self {
        let mut m = ClampedFreeMode {
            beta: beta_l / length,
            length,
            one_minus_sigma_scaled: 0.0,
            scale: 1.0,
        };
        // (1 − σ)·sinh(z) = c · sinh(z)/(sinh βL + sin βL), c = sin βL − cos βL − e^{−βL}.
        m.one_minus_sigma_scaled = beta_l.sin() - beta_l.cos() - (-beta_l).exp();
        let tip = m.raw(length).0;
        m.scale = 1.0 / tip;
        m
    }

    /// `h(z)/(sinh βL + sin βL)` for h = sinh or cosh, without overflow.
    fn ratio(&self, z: f64, cosh: bool) -> f64 {
        let bl = self.beta * self.length;
        let den = 1.0 - (-2.0 * bl).exp() + 2.0 * bl.sin() * (-bl).exp(); // (sinh+sin)·2e^{−βL}
        let num = if cosh {
            (z - bl).exp() + (-z - bl).exp()
        } else {
            (z - bl).exp() - (-z - bl).exp()
        };
        num / den
    }

    /// Unscaled (value, slope, curvature) at x.
    fn raw(&self, x: f64) -> (f64, f64, f64) {
        let b = self.beta;
        let z = b * x;
        let c = self.one_minus_sigma_scaled;
        // cosh z − σ sinh z = e^{−z} + (1−σ) sinh z ;  sinh z − σ cosh z = −e^{−z} + (1−σ) cosh z
        let ch_s = (-z).exp() + c * self.ratio(z, false);
        let sh_s = -(-z).exp() + c * self.ratio(z, true);
        // φ   = (cosh z − cos z) − σ (sinh z − sin z) = (cosh z − σ sinh z) − cos z + σ sin z
        // φ'  = β[(sinh z − σ cosh z) + sin z + σ cos z]
        // φ'' = β²[(cosh z − σ sinh z) + cos z − σ sin z]
        let s = self.sigma();
        let value = ch_s - z.cos() + s * z.sin();
        let slope = b * (sh_s + z.sin() + s * z.cos());
        let curv = b * b * (ch_s + z.cos() - s * z.sin());
        (value, slope, curv)
    }

    /// σ itself (bounded, close to 1 for high modes).
    fn sigma(&self) -> f64 {
        let bl = self.beta * self.length;
        let den = 1.0 - (-2.0 * bl).exp() + 2.0 * bl.sin() * (-bl).exp();
        // σ = (cosh βL + cos βL)/(sinh βL + sin βL) = (1 + e^{−2βL} + 2 cos βL e^{−βL})/den
        (1.0 + (-2.0 * bl).exp() + 2.0 * bl.cos() * (-bl).exp()) / den
    }

    /// Scaled value φ(x) [-], slope φ'(x) [1/m] and curvature φ''(x) [1/m²].
    pub fn eval(&self, x: f64) -> (f64, f64, f64) {
        let (v, s, c) = self.raw(x);
        (v * self.scale, s * self.scale, c * self.scale)
    }
}

/// Panels of the exact kinematics' run-time rule ([`AxialRule`]) for a beam of length `length`
/// whose highest mode has wavenumber `beta_max` [1/m]: panels of at most 4/β_max, at least two
/// (8 nodes up to three modes per direction; `u` within 6e-4 of its tip value inside a panel
/// and 1e-5 at the panel ends, test `exact_rule_matches_a_fine_quadrature_of_the_exact_integrand`).
pub(crate) fn axial_panels(beta_max: f64, length: f64) -> usize {
    ((beta_max * length / 4.0).ceil() as usize).max(2)
}

/// Gauss–Legendre nodes and weights on [−1, 1] (Newton on the Legendre recurrence).
pub fn gauss_legendre(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut x = vec![0.0; n];
    let mut w = vec![0.0; n];
    for i in 0..n.div_ceil(2) {
        let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 0.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, 0.0);
            for j in 0..n {
                let p2 = p1;
                p1 = p0;
                p0 = ((2 * j + 1) as f64 * z * p1 - j as f64 * p2) / (j + 1) as f64;
            }
            dp = n as f64 * (z * p0 - p1) / (z * z - 1.0);
            let dz = p0 / dp;
            z -= dz;
            if dz.abs() < 1e-16 {
                break;
            }
        }
        x[i] = -z;
        x[n - 1 - i] = z;
        w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
        w[n - 1 - i] = w[i];
    }
    (x, w)
}

/// Composite Gauss–Legendre rule on [0, L]: (nodes, weights).
pub fn composite_rule(length: f64, panels: usize, points: usize) -> (Vec<f64>, Vec<f64>) {
    let (gx, gw) = gauss_legendre(points);
    let h = length / panels as f64;
    let mut xs = Vec::with_capacity(panels * points);
    let mut ws = Vec::with_capacity(panels * points);
    for p in 0..panels {
        let a = p as f64 * h;
        for (x, w) in gx.iter().zip(&gw) {
            xs.push(a + 0.5 * h * (x + 1.0));
            ws.push(0.5 * h * w);
        }
    }
    (xs, ws)
}

/// A point of a beam's neutral axis with its shape data precomputed ([`BeamModes::axis_point`]).
#[derive(Clone, Debug)]
pub struct AxisPoint {
    /// Arc length \[m\].
    pub x: f64,
    /// `φ_k(x)` [m per unit e_k].
    pub values: Vec<f64>,
    /// `φ_k′(x)` [rad per unit e_k].
    pub slopes: Vec<f64>,
    /// `H(x) = ∫₀ˣ φ′φ′ᵀ (d_j·d_k) dσ` [1/m] (empty for linear kinematics).
    pub h: DMatrix<f64>,
    /// The exact kinematics' weights of `∫₀ˣ` on the beam's [`AxialRule`] (default otherwise).
    pub row: AxialRow,
}

/// Precomputed modal data of one flexible link, in its body frame.
///
/// With `ρ` the mass per length, `r(x) = o + x a` the undeformed neutral-axis point and
/// `ψ_k(x) = φ_k(x) d_k`:
/// - `first_moment[k]` = `E_k` = ∫ρ ψ_k dx [kg·m per unit e_k],
/// - `p_tensor[k]` = `P_k` = ∫ρ r ψ_kᵀ dx [kg·m²], from which `h_k = tr P_k`, `H_k = axial(P_k − P_kᵀ)`
///   and the first-order change of the inertia tensor follow,
/// - `mass[(j,k)]` = ∫ρ φ_j φ_k dx \[kg\] (for any pair of directions; `r_jk = mass_jk d_j·d_k`,
///   `R_jk = mass_jk d_j × d_k`),
/// - `stiffness[(j,k)]` = ∫EI φ_j'' φ_k'' dx (same direction) [N/m],
/// - `geo_*`: geometric-stiffness shape integrals ∫ w(x) φ_j' φ_k' dx (same direction) for the
///   weights w = 1, (L − x) and (L² − x²)/2.
#[derive(Clone, Debug, PartialEq)]
pub struct BeamModes {
    /// Shape functions, one per mode (y modes first, then z modes).
    pub shapes: Vec<ModeFunction>,
    /// Bending direction of each mode (unit, body frame).
    pub directions: Vec<Vector3<f64>>,
    /// Neutral axis (unit, body frame).
    pub axis: Vector3<f64>,
    /// Start of the neutral axis in the body frame \[m\].
    pub origin: Vector3<f64>,
    /// Length \[m\].
    pub length: f64,
    /// Mass per length [kg/m].
    pub mass_per_length: f64,
    /// `E_k` [kg·m].
    pub first_moment: Vec<Vector3<f64>>,
    /// `P_k` [kg·m²].
    pub p_tensor: Vec<nalgebra::Matrix3<f64>>,
    /// Modal mass matrix of the shape functions ∫ρ φ_j φ_k dx \[kg\].
    pub mass: DMatrix<f64>,
    /// Modal stiffness ∫EI φ_j'' φ_k'' dx [N/m] (zero between different directions).
    pub stiffness: DMatrix<f64>,
    /// Modal damping matrix [N·s/m]: `2 ζ ω_k m_kk` on the diagonal (ω_k the mode's own
    /// frequency, [`BeamModes::frequencies`]); diagonal, and the dynamics reads only its
    /// diagonal.
    pub damping: DMatrix<f64>,
    /// ∫ φ_j' φ_k' dx [1/m] (same direction).
    pub geo_unit: DMatrix<f64>,
    /// ∫ (L − x) φ_j' φ_k' dx [-] (same direction).
    pub geo_linear: DMatrix<f64>,
    /// ∫ (L² − x²)/2 · φ_j' φ_k' dx \[m\] (same direction).
    pub geo_quadratic: DMatrix<f64>,
    /// Natural frequency of each mode taken alone [rad/s]: `(β_k L)² √(EI/(ρ L⁴))`, of the
    /// clamped-free beam or of the clamped beam with its tip load.
    pub frequencies: Vec<f64>,
    /// The tip load the clamped-mass shapes were built for (zero for clamped-free).
    pub tip: TipLoad,
    /// How the beam's points move with `e` ([`BeamKinematics`]). The `fs_*` integrals below are
    /// those of the second-order (foreshortening) kinematics; they are empty for `Linear`.
    pub kinematics: BeamKinematics,
    /// For each mode, the range of modes that bend in the same direction (the y modes, or the z
    /// modes): `H_jk(x) = ∫₀ˣ φ_j′ φ_k′ dσ` is zero between different directions.
    pub blocks: Vec<std::ops::Range<usize>>,
    /// `G = ∫ρ H(x) dx` [kg/m], n × n: the foreshortening of the beam's first moment is
    /// `−½ a eᵀ G e`.
    pub fs_mass: DMatrix<f64>,
    /// `G₁ = ∫ρ x H(x) dx` \[kg\], n × n.
    pub fs_moment: DMatrix<f64>,
    /// `T_{j,kl} = ∫ρ φ_j H_kl dx` [kg/m], flat at `(j·n + k)·n + l`.
    pub fs_cubic: Vec<f64>,
    /// `Q_{jl,km} = ∫ρ H_jl H_km dx` [kg/m], flat at `((j·n + l)·n + k)·n + m` (non-zero only
    /// with j, l in one block and k, m in one block).
    pub fs_quartic: Vec<f64>,
    /// The quartic strain-energy tensor of the exact curvature to fourth order in `e`:
    /// `C_{jk,lm} = ∫ S_jk S_lm dx` [N·m² · 1/m⁴·m], `S_jk(x) = ½√EI (φ_j′φ_k″ + φ_k′φ_j″)` for
    /// modes of one direction, so that `½∫ (Σ_d √EI_d w_d′·w_d″)² dx = ½ Σ C e_j e_k e_l e_m`
    /// (flat like `fs_quartic`). With κ² = |w″|² + (w′·w″)²/(1 − |w′|²) of an inextensible
    /// curve, this is the first correction to `½∫EI|w″|²` (exact for equal EI in y and z).
    pub fs_curvature: Vec<f64>,
    /// The quartic tensors packed for evaluation ([`QuarticForms`]; empty for `Linear`).
    pub quartic: QuarticForms,
    /// The run-time rule of the exact kinematics ([`AxialRule`]; empty unless `Exact`).
    pub axial: AxialRule,
}

/// `Q = fs_quartic`, `C = fs_curvature` and `T = fs_cubic` repacked by their symmetries for the per-evaluation
/// contractions (built once with the beam).
///
/// Both tensors are `∫ X_p X_p′` over symmetric pairs `p = (j, k)` of modes of one direction
/// (`X = ρ^½ H` for Q, `X = S` for C), so a quartic form in `e` is a quadratic form in the packed
/// products `ε_p = e_j e_k` (j ≤ k): `Σ Q_{jk,lm} e_j e_k e_l e_m = εᵀ Q̂ ε` with `Q̂ = P × P`
/// (P = Σ over directions of n_d(n_d + 1)/2 pairs, against n⁴ entries of the full tensor).
/// `Q_{jl,km} e_l e_m` with one index of each pair free (the modal mass's quartic part
/// `∫ρ (He)(He)ᵀ`) has no such packing; it is kept per pair of direction blocks
/// ([`CrossBlock`]), the entries `(j, k)` of the pair innermost, so that
/// [`QuarticForms::cross_products`] forms every `B_jk` of the pair in one sweep.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QuarticForms {
    /// The packed pairs `(j, k)`, `j ≤ k`, one direction's block after the other.
    pub pairs: Vec<(usize, usize)>,
    /// `Q̂[p·P + p′] = Q_{p,p′}·w_{p′}` [kg/m], `w = 2` for `j ≠ k` (each off-diagonal product
    /// stands for both orders), so `(Q̂ ε)_p = Σ_{lm} Q_{p,lm} e_l e_m`.
    pub quartic: Vec<f64>,
    /// `Ĉ`, the same packing of `fs_curvature` [N·m² · 1/m³].
    pub curvature: Vec<f64>,
    /// `T̂[j·P + p] = T_{j,p}·w_p` [kg/m] of `fs_cubic` (n × P), so `(T̂ ε)_j = Σ_kl T_{j,kl} e_k e_l`.
    pub cubic: Vec<f64>,
    /// `T_{j,kl}` by columns: for each k, for each l in k's block, the n entries j
    /// (contiguous) [kg/m], so `A_·k = Σ_{l∈b(k)} e_l T_{·,kl}` is a few axpys.
    pub cubic_cols: Vec<f64>,
    /// The distinct direction blocks (ranges of modes).
    pub blocks: Vec<std::ops::Range<usize>>,
    /// `Q_{jl,km}` [kg/m] for the pairs `(j, k ≥ j)` of [`QuarticForms::cross_pairs`], by pair of
    /// direction blocks ([`QuarticForms::cross_blocks`]): for each block pair, for each `l` of
    /// its rows, for each `m` of its columns, the block pair's entries `(j, k)` (contiguous).
    pub cross: Vec<f64>,
    /// Every pair `(j, k)`, `j ≤ k`, of modes (`n(n + 1)/2` of them), grouped by the pair of
    /// direction blocks `(b(j), b(k))` ([`CrossBlock::entries`]).
    pub cross_pairs: Vec<(usize, usize)>,
    /// The pairs of direction blocks `(β, γ)`, β not after γ, in the order of `cross`.
    pub cross_blocks: Vec<CrossBlock>,
}

/// A pair of direction blocks `(β, γ)` of [`QuarticForms::cross`] (β = γ, or β before γ): the
/// pairs `(j ∈ β, k ∈ γ, k ≥ j)` and the modes `l ∈ β`, `m ∈ γ` they are summed over.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CrossBlock {
    /// β: the modes `l` (and `j`).
    pub rows: std::ops::Range<usize>,
    /// γ: the modes `m` (and `k`).
    pub cols: std::ops::Range<usize>,
    /// Where the block pair's `(j, k)` are in [`QuarticForms::cross_pairs`].
    pub entries: std::ops::Range<usize>,
}

impl QuarticForms {
    /// Packs the dense `q4 = Q_{jl,km}` and `c4 = C_{jk,lm}` (flat at `((j·n + l)·n + k)·n + m`)
    /// of `n` modes in `blocks`.
    fn new(
        n: usize,
        blocks: &[std::ops::Range<usize>],
        t3: &[f64],
        q4: &[f64],
        c4: &[f64],
    ) -> Self {
        if q4.is_empty() {
            return Self::default();
        }
        let mut distinct: Vec<std::ops::Range<usize>> = Vec::new();
        for b in blocks {
            if !distinct.contains(b) {
                distinct.push(b.clone());
            }
        }
        let mut pairs = Vec::new();
        for b in &distinct {
            for j in b.clone() {
                for k in j..b.end {
                    pairs.push((j, k));
                }
            }
        }
        let np = pairs.len();
        let at = |t: &[f64], (j, k): (usize, usize), (l, m): (usize, usize)| {
            t[((j * n + k) * n + l) * n + m]
        };
        let pack = |t: &[f64]| {
            let mut out = vec![0.0; np * np];
            for (p, &a) in pairs.iter().enumerate() {
                for (pp, &b) in pairs.iter().enumerate() {
                    let w = if b.0 == b.1 { 1.0 } else { 2.0 };
                    out[p * np + pp] = at(t, a, b) * w;
                }
            }
            out
        };
        let mut cross = Vec::new();
        let mut cross_pairs = Vec::new();
        let mut cross_blocks = Vec::new();
        for (bi, rows) in distinct.iter().enumerate() {
            for cols in &distinct[bi..] {
                let start = cross_pairs.len();
                for j in rows.clone() {
                    cross_pairs.extend(cols.clone().filter(|&k| k >= j).map(|k| (j, k)));
                }
                let entries = start..cross_pairs.len();
                for l in rows.clone() {
                    for m in cols.clone() {
                        for &(j, k) in &cross_pairs[entries.clone()] {
                            cross.push(q4[((j * n + l) * n + k) * n + m]);
                        }
                    }
                }
                cross_blocks.push(CrossBlock {
                    rows: rows.clone(),
                    cols: cols.clone(),
                    entries,
                });
            }
        }
        let mut cubic_cols = Vec::with_capacity(n * n * n);
        for k in 0..n {
            for l in blocks[k].clone() {
                cubic_cols.extend((0..n).map(|j| t3[(j * n + k) * n + l]));
            }
        }
        let mut cubic = vec![0.0; n * np];
        for j in 0..n {
            for (p, &(k, l)) in pairs.iter().enumerate() {
                let w = if k == l { 1.0 } else { 2.0 };
                cubic[j * np + p] = t3[(j * n + k) * n + l] * w;
            }
        }
        QuarticForms {
            cubic,
            cubic_cols,
            quartic: pack(q4),
            curvature: pack(c4),
            pairs,
            blocks: distinct,
            cross,
            cross_pairs,
            cross_blocks,
        }
    }

    /// Number P of packed pairs.
    pub fn len(&self) -> usize {
        self.pairs.len()
    }

    /// True for linear kinematics (nothing packed).
    pub fn is_empty(&self) -> bool {
        self.pairs.is_empty()
    }

    /// `ε_p = e_j e_k` for every packed pair, into `out` (length P).
    pub fn products(&self, e: &[f64], out: &mut [f64]) {
        for (o, &(j, k)) in out.iter_mut().zip(&self.pairs) {
            *o = e[j] * e[k];
        }
    }

    /// `out_j = Σ_l D_jl e_l` for a symmetric, block-diagonal D given on the packed pairs
    /// (`d[p]` = D at pair p), into `out` (length n).
    pub fn symmetric_times(&self, d: &[f64], e: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        for (&(j, l), &x) in self.pairs.iter().zip(d) {
            out[j] += x * e[l];
            if j != l {
                out[l] += x * e[j];
            }
        }
    }

    /// `out_j = Σ_l D_jl e_l` with `D = Q̂ ε` (`ε` the packed products of some `ė` or `e`,
    /// [`QuarticForms::products`]; `D_jl = Σ_km Q_{jl,km} ε_km`) \[kg/m · ε · e\], into `out`
    /// (length n): `packed_mat_vec` of `quartic` then [`QuarticForms::symmetric_times`], in
    /// one sweep (each `D_p` is used as it is formed, in the same order).
    pub fn quartic_times(&self, eps: &[f64], e: &[f64], out: &mut [f64]) {
        out.fill(0.0);
        let np = eps.len();
        for (&(j, l), row) in self.pairs.iter().zip(self.quartic.chunks_exact(np)) {
            let x = dot(row, eps);
            out[j] += x * e[l];
            if j != l {
                out[l] += x * e[j];
            }
        }
    }

    /// `B_jk = Σ_{l∈b(j), m∈b(k)} Q_{jl,km} e_l e_m = ∫ρ (He)_j (He)_k` \[kg\] for every pair
    /// `(j, k) = cross_pairs[p]`, into `out[p]` (length `n(n + 1)/2`), each as
    /// `Σ_l e_l (Σ_m Q_{jl,km} e_m)` (running sums, `l` and `m` ascending); `part` is scratch of
    /// at least the largest [`CrossBlock`]'s number of entries.
    pub fn cross_products(&self, e: &[f64], part: &mut [f64], out: &mut [f64]) {
        let mut q = self.cross.as_slice();
        for cb in &self.cross_blocks {
            let acc = &mut out[cb.entries.clone()];
            let ne = acc.len();
            let part = &mut part[..ne];
            for (i, &el) in e[cb.rows.clone()].iter().enumerate() {
                // part = Σ_m Q_{jl,km} e_m for every entry (j, k), then acc += e_l part.
                for (im, &em) in e[cb.cols.clone()].iter().enumerate() {
                    let (qlm, rest) = q.split_at(ne);
                    q = rest;
                    axpy(part, em, qlm, im == 0);
                }
                axpy(acc, el, part, i == 0);
            }
        }
    }

    /// The largest [`CrossBlock`]'s number of entries (the scratch of
    /// [`QuarticForms::cross_products`]).
    pub fn cross_scratch_len(&self) -> usize {
        self.cross_blocks
            .iter()
            .map(|c| c.entries.len())
            .max()
            .unwrap_or(0)
    }
}

/// Row-by-vector products `out_r = Σ_p a[r·P + p] x_p` of a packed matrix of rows of length
/// P = `x.len()` (one per entry of `out`).
pub(crate) fn packed_mat_vec(a: &[f64], x: &[f64], out: &mut [f64]) {
    let np = x.len();
    for (o, row) in out.iter_mut().zip(a.chunks_exact(np)) {
        *o = dot(row, x);
    }
}

/// `y += a x` over the shorter of the two slices, or for `first` the running sum's first term
/// `y = 0 + a x` (the same values as zeroing `y` first, without the memset call a fill of a few
/// entries compiles to).
#[inline(always)]
pub(crate) fn axpy(y: &mut [f64], a: f64, x: &[f64], first: bool) {
    if first {
        for (yi, &xi) in y.iter_mut().zip(x) {
            *yi = 0.0 + xi * a;
        }
    } else {
        for (yi, &xi) in y.iter_mut().zip(x) {
            *yi += xi * a;
        }
    }
}

/// `Σ_i a_i b_i` over the shorter of the two slices. From 8 entries on (the packed quartic
/// rows), in four interleaved partial sums, which the compiler keeps in SIMD lanes, and a
/// scalar tail; shorter ones (a block of modes) in one running sum.
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let len = a.len().min(b.len());
    if len < 8 {
        let mut sum = 0.0;
        for i in 0..len {
            sum += a[i] * b[i];
        }
        return sum;
    }
    let (ca, cb) = (a[..len].chunks_exact(4), b[..len].chunks_exact(4));
    let (ta, tb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0; 4];
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    let mut sum = (acc[0] + acc[2]) + (acc[1] + acc[3]);
    for (x, y) in ta.iter().zip(tb) {
        sum += x * y;
    }
    sum
}

/// Packed pairs up to which [`BeamModes::curvature_correction`] forms `e⊗e` on the stack.
const CURVATURE_STACK_PAIRS: usize = 128;

impl BeamModes {
    /// Compute the modal data of a beam (clamped-free shapes, or clamped-mass shapes for `tip`).
    pub fn new(beam: &Beam, tip: TipLoad) -> Self {
        let l = beam.length;
        let rho = beam.mass_per_length;
        let axis = beam.rotation.matrix().column(0).into_owned();
        let dy = beam.rotation.matrix().column(1).into_owned();
        let dz = beam.rotation.matrix().column(2).into_owned();
        let mut shapes = Vec::new();
        let mut directions = Vec::new();
        let mut eis = Vec::new();
        let mut frequencies = Vec::new();
        let tip = match beam.mode_shape {
            ModeShape::ClampedFree => TipLoad::default(),
            ModeShape::ClampedMass => tip,
        };
        for (count, dir, ei, j_tip) in [
            (beam.modes_y, dy, beam.flexural_rigidity_y, tip.inertia[0]),
            (beam.modes_z, dz, beam.flexural_rigidity_z, tip.inertia[1]),
        ] {
            let (mu, j) = (tip.mass / (rho * l), j_tip / (rho * l.powi(3)));
            let roots = match beam.mode_shape {
                ModeShape::ClampedFree => clamped_free_roots(count),
                ModeShape::ClampedMass => clamped_mass_roots(count, mu, j),
            };
            for bl in roots {
                shapes.push(match beam.mode_shape {
                    ModeShape::ClampedFree => {
                        ModeFunction::ClampedFree(ClampedFreeMode::new(bl, l))
                    }
                    ModeShape::ClampedMass => {
                        ModeFunction::ClampedMass(ClampedMassMode::new(bl, l, mu, j))
                    }
                });
                directions.push(dir);
                eis.push(ei);
                frequencies.push(bl * bl * (ei / (rho * l.powi(4))).sqrt());
            }
        }
        let n = shapes.len();
        let beta_max = shapes.iter().map(|s| s.beta()).fold(1.0 / l, f64::max);
        let panels = ((beta_max * l / 2.0).ceil() as usize).max(4);
        let (xs, ws) = composite_rule(l, panels, 16);

        let mut first_moment = vec![Vector3::zeros(); n];
        let mut p_tensor = vec![nalgebra::Matrix3::zeros(); n];
        let mut mass = DMatrix::zeros(n, n);
        let mut stiffness = DMatrix::zeros(n, n);
        let mut geo_unit = DMatrix::zeros(n, n);
        let mut geo_linear = DMatrix::zeros(n, n);
        let mut geo_quadratic = DMatrix::zeros(n, n);
        let mut vals = vec![(0.0, 0.0, 0.0); n];
        for (&x, &w) in xs.iter().zip(&ws) {
            for (k, s) in shapes.iter().enumerate() {
                vals[k] = s.eval(x);
            }
            let r = beam.origin + axis * x;
            for k in 0..n {
                let (v, _, _) = vals[k];
                first_moment[k] += directions[k] * (rho * v * w);
                p_tensor[k] += r * directions[k].transpose() * (rho * v * w);
                for j in 0..n {
                    mass[(j, k)] += rho * vals[j].0 * v * w;
                    let same = directions[j].dot(&directions[k]);
                    if same.abs() > 0.5 {
                        let sl = vals[j].1 * vals[k].1 * w * same;
                        stiffness[(j, k)] += eis[k] * vals[j].2 * vals[k].2 * w * same;
                        geo_unit[(j, k)] += sl;
                        geo_linear[(j, k)] += (l - x) * sl;
                        geo_quadratic[(j, k)] += 0.5 * (l * l - x * x) * sl;
                    }
                }
            }
        }
        let ny = beam.modes_y.min(n);
        let blocks: Vec<std::ops::Range<usize>> =
            (0..n).map(|k| if k < ny { 0..ny } else { ny..n }).collect();
        let second = beam.kinematics != BeamKinematics::Linear && n > 0;
        let fs = if second {
            second_order_integrals(&shapes, &blocks, &eis, rho, l, panels)
        } else {
            (
                DMatrix::zeros(0, 0),
                DMatrix::zeros(0, 0),
                Vec::new(),
                Vec::new(),
                Vec::new(),
            )
        };
        let mut damping = DMatrix::zeros(n, n);
        for k in 0..n {
            damping[(k, k)] = 2.0 * beam.damping_ratio * frequencies[k] * mass[(k, k)];
        }
        let quartic = QuarticForms::new(n, &blocks, &fs.2, &fs.3, &fs.4);
        let axial = if beam.kinematics == BeamKinematics::Exact && n > 0 {
            AxialRule::new(&shapes, l, axial_panels(beta_max, l))
        } else {
            AxialRule::default()
        };
        BeamModes {
            axial,
            shapes,
            directions,
            axis,
            origin: beam.origin,
            length: l,
            mass_per_length: rho,
            first_moment,
            p_tensor,
            mass,
            stiffness,
            damping,
            geo_unit,
            geo_linear,
            geo_quadratic,
            frequencies,
            tip,
            kinematics: beam.kinematics,
            blocks,
            fs_mass: fs.0,
            fs_moment: fs.1,
            fs_cubic: fs.2,
            fs_quartic: fs.3,
            quartic,
            fs_curvature: fs.4,
        }
    }

    /// Generalized elastic force of the curvature's quartic correction,
    /// `f_m = ∂V₄/∂e_m = 2 Σ C_{mk,lp} e_k e_l e_p` \[N\], added to `out[m]`; returns `V₄` \[J\].
    /// Zero for linear kinematics.
    pub fn curvature_correction(&self, e: &[f64], out: &mut [f64]) -> f64 {
        if !self.is_second_order() {
            return 0.0;
        }
        // ε goes on the stack; beyond CURVATURE_STACK_PAIRS pairs the products are formed in
        // the row sums instead.
        let np = self.quartic.len();
        let mut buf = [0.0; CURVATURE_STACK_PAIRS];
        let eps = (np <= CURVATURE_STACK_PAIRS).then(|| {
            self.quartic.products(e, &mut buf[..np]);
            &buf[..np]
        });
        self.curvature_sums(eps, e, out)
    }

    /// [`BeamModes::curvature_correction`] with the packed products `eps = e⊗e`
    /// ([`QuarticForms::products`] of the same `e`) already formed; the same sums in the same
    /// order (beyond its stack size the products are formed in the row sums there, so `eps` is
    /// not read).
    pub(crate) fn curvature_correction_with(&self, eps: &[f64], e: &[f64], out: &mut [f64]) -> f64 {
        if !self.is_second_order() {
            return 0.0;
        }
        debug_assert_eq!(eps.len(), self.quartic.len());
        self.curvature_sums((eps.len() <= CURVATURE_STACK_PAIRS).then_some(eps), e, out)
    }

    /// The sums of [`BeamModes::curvature_correction`] with the products `eps` (or, for `None`,
    /// formed in the row sums).
    fn curvature_sums(&self, eps: Option<&[f64]>, e: &[f64], out: &mut [f64]) -> f64 {
        // With g = Ĉ ε (packed, [`QuarticForms`]): f_m = 2 Σ_{k∈b(m)} e_k g_(mk) and
        // V₄ = ½ Σ_{m,k} e_m e_k g_(mk).
        let qf = &self.quartic;
        let np = qf.len();
        let mut v4 = 0.0;
        for (row, &(j, k)) in qf.curvature.chunks_exact(np).zip(&qf.pairs) {
            let g: f64 = match eps {
                Some(x) => row.iter().zip(x).map(|(c, x)| c * x).sum(),
                None => row
                    .iter()
                    .zip(&qf.pairs)
                    .map(|(c, &(l, m))| c * e[l] * e[m])
                    .sum(),
            };
            if j == k {
                out[j] += 2.0 * e[j] * g;
                v4 += 0.5 * e[j] * e[j] * g;
            } else {
                out[j] += 2.0 * e[k] * g;
                out[k] += 2.0 * e[j] * g;
                v4 += e[j] * e[k] * g;
            }
        }
        v4
    }

    /// The composite Gauss rule on [0, x] at the density of the build-time integrals (16-point
    /// panels of at most 2/β_max).
    fn rule_to(&self, x: f64) -> (Vec<f64>, Vec<f64>) {
        let beta_max = self
            .shapes
            .iter()
            .map(|s| s.beta())
            .fold(1.0 / self.length, f64::max);
        let panels = ((beta_max * x / 2.0).ceil() as usize).max(4);
        composite_rule(x, panels, 16)
    }

    /// True when the beam's points foreshorten (the second-order or the exact kinematics):
    /// the curvature correction, the twist and the foreshortened attachments apply.
    pub fn is_second_order(&self) -> bool {
        self.kinematics != BeamKinematics::Linear && !self.is_empty()
    }

    /// True when the beam uses the exact inextensible kinematics ([`AxialRule`]).
    pub fn is_exact(&self) -> bool {
        self.kinematics == BeamKinematics::Exact && !self.is_empty()
    }

    /// Axial displacement of the neutral-axis point at arc length `x` \[m\] for modal coordinates
    /// `e`: the foreshortening `u(x) = −½ ∫₀ˣ |w′|² dσ` of the second-order kinematics (zero for
    /// linear kinematics). Along [`BeamModes::axis`].
    pub fn foreshortening(&self, x: f64, e: &[f64]) -> f64 {
        if !self.is_second_order() {
            return 0.0;
        }
        let x = x.clamp(0.0, self.length);
        if x <= 0.0 {
            return 0.0;
        }
        if self.is_exact() {
            // The tip (tip deflections at every sample) without building a row.
            let row = (x < self.length).then(|| self.axial.row(x));
            let row = row.as_ref().unwrap_or(&self.axial.tip);
            return self.axial.displacement(row, &self.directions, e);
        }
        if x >= self.length {
            // H(L) = geo_unit: no quadrature at the tip.
            let mut u2 = 0.0;
            for (j, ej) in e.iter().enumerate() {
                for k in self.blocks[j].clone() {
                    u2 += ej * self.geo_unit[(j, k)] * e[k];
                }
            }
            return -0.5 * u2;
        }
        let (xs, ws) = self.rule_to(x);
        let mut sum = 0.0;
        for (&xi, &w) in xs.iter().zip(&ws) {
            let mut slope = Vector3::zeros();
            for (k, ek) in e.iter().enumerate() {
                slope += self.directions[k] * (self.shapes[k].eval(xi).1 * ek);
            }
            sum += w * slope.norm_squared();
        }
        -0.5 * sum
    }

    /// Number of modes.
    pub fn len(&self) -> usize {
        self.shapes.len()
    }

    /// True for a beam with no modes.
    pub fn is_empty(&self) -> bool {
        self.shapes.is_empty()
    }

    /// Elastic displacement [m per unit e_k] and rotation vector [rad per unit e_k] of mode `k`
    /// at the point `point` (body frame) rigidly attached to the cross-section at its projection
    /// `x` on the neutral axis (clamped to [0, L]).
    pub fn mode_at_point(&self, k: usize, point: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let x = (point - self.origin)
            .dot(&self.axis)
            .clamp(0.0, self.length);
        let offset = point - (self.origin + self.axis * x);
        let (v, s, _) = self.shapes[k].eval(x);
        let rot = self.axis.cross(&self.directions[k]) * s;
        (self.directions[k] * v + rot.cross(&offset), rot)
    }

    /// ∫_0^x φ_j' φ_k' dx (same direction) [1/m]: the geometric-stiffness integral of a constant
    /// axial force acting on `[0, x]` (a load carried by a joint at `x`).
    pub fn geo_unit_to(&self, x: f64) -> DMatrix<f64> {
        let n = self.len();
        let x = x.clamp(0.0, self.length);
        let mut g = DMatrix::zeros(n, n);
        if x <= 0.0 {
            return g;
        }
        let (xs, ws) = self.rule_to(x);
        let mut slope = vec![0.0; n];
        for (&xi, &w) in xs.iter().zip(&ws) {
            // Each shape once per node (not once per pair).
            for (s, f) in slope.iter_mut().zip(&self.shapes) {
                *s = f.eval(xi).1;
            }
            for j in 0..n {
                for k in 0..n {
                    let same = self.directions[j].dot(&self.directions[k]);
                    if same.abs() > 0.5 {
                        g[(j, k)] += slope[j] * slope[k] * w * same;
                    }
                }
            }
        }
        g
    }

    /// The twist of the cross-section at `x` of an inextensible beam without torsional strain,
    /// to second order: `β(x) = ½ eᵀ K(x) e` \[rad\] about the axis, with
    /// `K_jk(x) = ½ a·(d_j × d_k) ∫₀ˣ (φ_j′ φ_k″ − φ_j″ φ_k′) dσ` \[rad\] (symmetric, non-zero only
    /// between a y mode and a z mode).
    ///
    /// A cross-section frame carried along the bent neutral axis without twisting (body rate
    /// `κ·a = 0`) is not the smallest rotation taking the axis onto the local tangent: written
    /// as that rotation followed by a turn `β` about the axis, `β′ = ½ a·(w′ × w″) + O(e⁴)`
    /// (the holonomy of the non-planar curve). It vanishes for bending in one plane; for a beam
    /// that bends in both directions at once it turns what the beam carries about the beam's
    /// axis. Zero for linear kinematics.
    pub fn twist_to(&self, x: f64) -> DMatrix<f64> {
        let n = self.len();
        let x = x.clamp(0.0, self.length);
        let mut k = DMatrix::zeros(n, n);
        if x <= 0.0 || !self.is_second_order() {
            return k;
        }
        let (xs, ws) = self.rule_to(x);
        let mut sc = vec![(0.0, 0.0); n];
        for (&xi, &w) in xs.iter().zip(&ws) {
            // Each shape once per node (not once per pair): (φ′, φ″).
            for (v, f) in sc.iter_mut().zip(&self.shapes) {
                let (_, s, c) = f.eval(xi);
                *v = (s, c);
            }
            for j in 0..n {
                let (sj, cj) = sc[j];
                for l in 0..n {
                    let c = self
                        .axis
                        .dot(&self.directions[j].cross(&self.directions[l]));
                    if c.abs() > 1e-12 {
                        let (sl, cl) = sc[l];
                        k[(j, l)] += 0.5 * c * (sj * cl - cj * sl) * w;
                    }
                }
            }
        }
        k
    }

    /// Elastic displacement of the neutral axis at `x` \[m\] for modal coordinates `e`, body frame:
    /// the transverse deflection and, with second-order kinematics, the foreshortening along
    /// the axis ([`BeamModes::foreshortening`]).
    pub fn displacement(&self, x: f64, e: &[f64]) -> Vector3<f64> {
        let mut d = Vector3::zeros();
        for (k, ek) in e.iter().enumerate() {
            d += self.directions[k] * (self.shapes[k].eval(x).0 * ek);
        }
        d + self.axis * self.foreshortening(x, e)
    }

    /// The configuration-independent data of the neutral-axis point at `x` \[m\] (clamped to
    /// [0, L]), for evaluating its displacement and section rotation at many configurations
    /// ([`BeamModes::displacement_at`], [`BeamModes::rotation_at`]: O(n²) per call instead of
    /// the quadrature of [`BeamModes::foreshortening`]).
    pub fn axis_point(&self, x: f64) -> AxisPoint {
        let x = x.clamp(0.0, self.length);
        let (values, slopes) = self
            .shapes
            .iter()
            .map(|s| {
                let (v, sl, _) = s.eval(x);
                (v, sl)
            })
            .unzip();
        let h = if !self.is_second_order() {
            DMatrix::zeros(0, 0)
        } else if x >= self.length {
            self.geo_unit.clone()
        } else {
            self.geo_unit_to(x)
        };
        let row = if self.is_exact() {
            self.axial.row(x)
        } else {
            AxialRow::default()
        };
        AxisPoint {
            x,
            values,
            slopes,
            h,
            row,
        }
    }

    /// [`BeamModes::displacement`] at a precomputed point \[m\], body frame: the transverse
    /// deflection and the foreshortening `−½ eᵀH(x)e` along the axis.
    pub fn displacement_at(&self, p: &AxisPoint, e: &[f64]) -> Vector3<f64> {
        let mut d = Vector3::zeros();
        for (k, ek) in e.iter().enumerate() {
            d += self.directions[k] * (p.values[k] * ek);
        }
        if self.is_exact() {
            d += self.axis * self.axial.displacement(&p.row, &self.directions, e);
        } else if p.h.nrows() == e.len() {
            let mut u2 = 0.0;
            for (j, ej) in e.iter().enumerate() {
                for (k, ek) in e.iter().enumerate() {
                    u2 += ej * p.h[(j, k)] * ek;
                }
            }
            d += self.axis * (-0.5 * u2);
        }
        d
    }

    /// [`BeamModes::rotation`] at a precomputed point \[rad\].
    pub fn rotation_at(&self, p: &AxisPoint, e: &[f64]) -> Vector3<f64> {
        let mut r = Vector3::zeros();
        for (k, ek) in e.iter().enumerate() {
            r += self.axis.cross(&self.directions[k]) * (p.slopes[k] * ek);
        }
        r
    }

    /// Small rotation vector of the cross-section at `x` \[rad\] for modal coordinates `e`.
    pub fn rotation(&self, x: f64, e: &[f64]) -> Vector3<f64> {
        let mut r = Vector3::zeros();
        for (k, ek) in e.iter().enumerate() {
            r += self.axis.cross(&self.directions[k]) * (self.shapes[k].eval(x).1 * ek);
        }
        r
    }
}

/// The second-order kinematics integrals of [`BeamModes`]: `(G, G₁, T, Q, C)` on the composite
/// rule of `panels` 16-point panels over [0, L]. `H(x)` at every node is the integral over the
/// whole panels before it plus a 16-point rule over the part of its own panel.
#[allow(clippy::type_complexity)]
fn second_order_integrals(
    shapes: &[ModeFunction],
    blocks: &[std::ops::Range<usize>],
    eis: &[f64],
    rho: f64,
    length: f64,
    panels: usize,
) -> (DMatrix<f64>, DMatrix<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = shapes.len();
    let (gx, gw) = gauss_legendre(16);
    let h = length / panels as f64;
    let mut g0 = DMatrix::zeros(n, n);
    let mut g1 = DMatrix::zeros(n, n);
    let mut t3 = vec![0.0; n * n * n];
    let mut q4 = vec![0.0; n * n * n * n];
    let mut c4 = vec![0.0; n * n * n * n];
    let mut sx = DMatrix::<f64>::zeros(n, n);
    let mut hcum = DMatrix::<f64>::zeros(n, n);
    let mut hx = DMatrix::<f64>::zeros(n, n);
    let slopes = |x: f64, out: &mut Vec<f64>| {
        out.clear();
        out.extend(shapes.iter().map(|s| s.eval(x).1));
    };
    let mut sl = Vec::with_capacity(n);
    let add_outer = |hm: &mut DMatrix<f64>, sl: &[f64], w: f64| {
        for j in 0..n {
            for k in blocks[j].clone() {
                hm[(j, k)] += w * sl[j] * sl[k];
            }
        }
    };
    for p in 0..panels {
        let a = p as f64 * h;
        for (t, w) in gx.iter().zip(&gw) {
            let x = a + 0.5 * h * (t + 1.0);
            let wx = 0.5 * h * w;
            // H(x) = H(a) + ∫_a^x φ′φ′ᵀ.
            hx.copy_from(&hcum);
            let half = 0.5 * (x - a);
            for (ts, wsub) in gx.iter().zip(&gw) {
                slopes(a + half * (ts + 1.0), &mut sl);
                add_outer(&mut hx, &sl, half * wsub);
            }
            let vals: Vec<(f64, f64, f64)> = shapes.iter().map(|s| s.eval(x)).collect();
            let phi: Vec<f64> = vals.iter().map(|v| v.0).collect();
            for j in 0..n {
                for k in blocks[j].clone() {
                    sx[(j, k)] =
                        0.5 * eis[j].sqrt() * (vals[j].1 * vals[k].2 + vals[k].1 * vals[j].2);
                }
            }
            for j in 0..n {
                for k in blocks[j].clone() {
                    let sjk = wx * sx[(j, k)];
                    for l in 0..n {
                        for m in blocks[l].clone() {
                            c4[((j * n + k) * n + l) * n + m] += sjk * sx[(l, m)];
                        }
                    }
                }
            }
            let rw = rho * wx;
            for j in 0..n {
                for k in blocks[j].clone() {
                    g0[(j, k)] += rw * hx[(j, k)];
                    g1[(j, k)] += rw * x * hx[(j, k)];
                }
            }
            for (j, pj) in phi.iter().enumerate() {
                for k in 0..n {
                    for l in blocks[k].clone() {
                        t3[(j * n + k) * n + l] += rw * pj * hx[(k, l)];
                    }
                }
            }
            for j in 0..n {
                for l in blocks[j].clone() {
                    let hjl = rw * hx[(j, l)];
                    for k in 0..n {
                        for m in blocks[k].clone() {
                            q4[((j * n + l) * n + k) * n + m] += hjl * hx[(k, m)];
                        }
                    }
                }
            }
        }
        // Whole panel into the running integral.
        for (t, w) in gx.iter().zip(&gw) {
            slopes(a + 0.5 * h * (t + 1.0), &mut sl);
            add_outer(&mut hcum, &sl, 0.5 * h * w);
        }
    }
    (g0, g1, t3, q4, c4)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A precomputed axis point gives the displacement and section rotation of the direct
    /// evaluation (quadrature of the foreshortening at each call), inside the beam and at its tip,
    /// for both kinematics.
    #[test]
    fn axis_points_equal_the_direct_evaluation() {
        for kinematics in [BeamKinematics::SecondOrder, BeamKinematics::Linear] {
            let mut beam = crate::model::Beam::along_x(1.3, 25.0, 1.7, 3, 2);
            beam.flexural_rigidity_z = 40.0;
            beam.kinematics = kinematics;
            let m = BeamModes::new(&beam, TipLoad::default());
            let e: Vec<f64> = (0..m.len())
                .map(|k| 0.07 * (2.0 + k as f64).cos())
                .collect();
            for x in [0.0, 0.31, 0.9, 1.3] {
                let p = m.axis_point(x);
                let (a, b) = (m.displacement_at(&p, &e), m.displacement(x, &e));
                assert!((a - b).norm() < 1e-14, "{kinematics:?} x = {x}: {a} vs {b}");
                if kinematics == BeamKinematics::SecondOrder && x > 0.0 {
                    assert!(a.dot(&m.axis) < 0.0, "foreshortening at {x}");
                }
                let (r, s) = (m.rotation_at(&p, &e), m.rotation(x, &e));
                assert!((r - s).norm() < 1e-15, "{r} vs {s}");
            }
        }
    }

    /// The packed quartic forms are the dense tensors' contractions, on a beam whose two
    /// direction blocks differ in size (3 y modes, 2 z modes, unequal EI): V₄ and its gradient
    /// from `curvature_correction` against the full sums over `fs_curvature` (the gradient also
    /// against central differences of V₄), `εᵀQ̂ε` against `Σ Q e⁴`, `T̂ε` against `Σ_kl T_{j,kl} e_k e_l`, and the cross blocks
    /// against `Σ_lm Q_{jl,km} e_l e_m` for every (j, k).
    #[test]
    fn packed_quartic_forms_equal_the_dense_contractions() {
        let mut beam = crate::model::Beam::along_x(1.3, 25.0, 1.7, 3, 2);
        beam.flexural_rigidity_z = 40.0;
        beam.kinematics = BeamKinematics::SecondOrder;
        let m = BeamModes::new(&beam, TipLoad::default());
        let n = m.len();
        let e: Vec<f64> = (0..n).map(|k| 0.05 * (1.0 + k as f64).sin()).collect();
        let at =
            |t: &[f64], j: usize, k: usize, l: usize, p: usize| t[((j * n + k) * n + l) * n + p];
        let (mut v4, mut grad, mut q4) = (0.0, vec![0.0; n], 0.0);
        for j in 0..n {
            for k in 0..n {
                for l in 0..n {
                    for p in 0..n {
                        let c = at(&m.fs_curvature, j, k, l, p);
                        v4 += 0.5 * c * e[j] * e[k] * e[l] * e[p];
                        grad[j] += 2.0 * c * e[k] * e[l] * e[p];
                        q4 += at(&m.fs_quartic, j, k, l, p) * e[j] * e[k] * e[l] * e[p];
                    }
                }
            }
        }
        let mut out = vec![0.0; n];
        let v = m.curvature_correction(&e, &mut out);
        assert!(
            v4.abs() > 0.0 && (v - v4).abs() < 1e-13 * v4.abs(),
            "{v} vs {v4}"
        );
        let scale = grad.iter().fold(0.0_f64, |a, g| a.max(g.abs()));
        for k in 0..n {
            assert!(
                (out[k] - grad[k]).abs() < 1e-13 * scale,
                "{k}: {} vs {}",
                out[k],
                grad[k]
            );
            let h = 1e-5;
            let (mut ep, mut em) = (e.clone(), e.clone());
            ep[k] += h;
            em[k] -= h;
            let mut sink = vec![0.0; n];
            let d = (m.curvature_correction(&ep, &mut sink)
                - m.curvature_correction(&em, &mut sink))
                / (2.0 * h);
            assert!(
                (d - grad[k]).abs() < 1e-7 * scale,
                "{k}: {d} vs {}",
                grad[k]
            );
        }
        let qf = &m.quartic;
        assert_eq!(qf.len(), 6 + 3);
        let mut eps = vec![0.0; qf.len()];
        qf.products(&e, &mut eps);
        let mut dq = vec![0.0; qf.len()];
        packed_mat_vec(&qf.quartic, &eps, &mut dq);
        let packed: f64 = qf
            .pairs
            .iter()
            .zip(&eps)
            .zip(&dq)
            .map(|((&(j, k), x), d)| if j == k { x * d } else { 2.0 * x * d })
            .sum();
        assert!((packed - q4).abs() < 1e-13 * q4.abs(), "{packed} vs {q4}");
        let mut te = vec![0.0; n];
        packed_mat_vec(&qf.cubic, &eps, &mut te);
        for (j, &x) in te.iter().enumerate() {
            let mut dense = 0.0;
            for k in 0..n {
                for l in 0..n {
                    dense += m.fs_cubic[(j * n + k) * n + l] * e[k] * e[l];
                }
            }
            assert!(
                (x - dense).abs() <= 1e-13 * dense.abs().max(1e-30),
                "{j}: {x} vs {dense}"
            );
        }
        assert_eq!(qf.cross_pairs.len(), n * (n + 1) / 2);
        let mut cross = vec![0.0; qf.cross_pairs.len()];
        qf.cross_products(&e, &mut vec![0.0; qf.cross_scratch_len()], &mut cross);
        let mut dd = vec![0.0; n];
        for j in 0..n {
            // D e by the packed pairs against the dense D_jl = Σ_km Q_{jl,km} e_k e_m.
            let dense: f64 = (0..n)
                .map(|l| {
                    let mut d = 0.0;
                    for k in 0..n {
                        for p in 0..n {
                            d += at(&m.fs_quartic, j, l, k, p) * e[k] * e[p];
                        }
                    }
                    d * e[l]
                })
                .sum();
            qf.symmetric_times(&dq, &e, &mut dd);
            assert!(
                (dd[j] - dense).abs() <= 1e-13 * dense.abs().max(1e-30),
                "D e, {j}: {} vs {dense}",
                dd[j]
            );
        }
        for j in 0..n {
            for k in j..n {
                let mut dense = 0.0;
                for l in 0..n {
                    for p in 0..n {
                        dense += at(&m.fs_quartic, j, l, k, p) * e[l] * e[p];
                    }
                }
                let p = qf.cross_pairs.iter().position(|&x| x == (j, k)).unwrap();
                let b = cross[p];
                assert!(
                    (b - dense).abs() <= 1e-13 * dense.abs().max(1e-30),
                    "({j}, {k}): {b} vs {dense}"
                );
            }
        }
    }

    /// With no tip load the clamped-mass family is the clamped-free one.
    #[test]
    fn clamped_mass_without_load_is_clamped_free() {
        let (a, b) = (clamped_mass_roots(6, 0.0, 0.0), clamped_free_roots(6));
        for (x, y) in a.iter().zip(&b) {
            assert!((x - y).abs() < 1e-12 * y, "{x} vs {y}");
        }
        for &bl in &b[..6] {
            let (m, f) = (
                ClampedMassMode::new(bl, 2.0, 0.0, 0.0),
                ClampedFreeMode::new(bl, 2.0),
            );
            for i in 0..=20 {
                let x = 0.1 * i as f64;
                let (p, q) = (m.eval(x), f.eval(x));
                let scale = bl * bl / 4.0;
                assert!((p.0 - q.0).abs() < 1e-9, "βL {bl} x {x}: {p:?} {q:?}");
                assert!((p.1 - q.1).abs() < 1e-9 * bl, "βL {bl} x {x}: {p:?} {q:?}");
                assert!(
                    (p.2 - q.2).abs() < 1e-9 * scale,
                    "βL {bl} x {x}: {p:?} {q:?}"
                );
            }
        }
    }

    /// A tip mass equal to the beam's mass (μ = 1): the published roots (Blevins, *Formulas for
    /// natural frequency and mode shape*, cantilever with end mass: λ₁ = 1.24792, λ₂ = 4.03114),
    /// and every root satisfies the closed-form equation
    /// 1 + cos x cosh x + μx(cos x sinh x − sin x cosh x) = 0 (scaled by 1/cosh² x).
    #[test]
    fn tip_mass_roots_match_published_values_and_the_closed_form() {
        let r = clamped_mass_roots(6, 1.0, 0.0);
        assert!((r[0] - 1.24792).abs() < 1e-5, "{}", r[0]);
        assert!((r[1] - 4.03114).abs() < 1e-5, "{}", r[1]);
        for mu in [0.1, 1.0, 5.0] {
            for &x in &clamped_mass_roots(6, mu, 0.0) {
                let (ch, sh) = (x.cosh(), x.sinh());
                let g = (1.0 + x.cos() * ch + mu * x * (x.cos() * sh - x.sin() * ch)) / (ch * ch);
                assert!(g.abs() < 1e-12, "μ {mu}, root {x}: residual {g}");
            }
        }
    }

    /// The shapes satisfy their boundary conditions: clamped root, and at the tip
    /// EI φ''(L) = ω² J φ'(L), EI φ'''(L) = −ω² M φ(L) (φ''' by central differences of φ'').
    #[test]
    fn clamped_mass_shapes_satisfy_the_tip_conditions() {
        let (l, rho) = (1.5, 2.0);
        for (mu, j) in [(0.5, 0.0), (1.0, 0.02), (0.0, 0.1), (3.0, 0.3)] {
            for &bl in &clamped_mass_roots(4, mu, j) {
                let m = ClampedMassMode::new(bl, l, mu, j);
                let b4 = m.beta.powi(4);
                let (v0, s0, _) = m.eval(0.0);
                assert!(v0.abs() < 1e-12 && s0.abs() < 1e-11, "root: {v0} {s0}");
                let (v, s, c) = m.eval(l);
                assert!((v - 1.0).abs() < 1e-12);
                // ω²/EI = β⁴/ρ; M = μρL, J = jρL³.
                let moment = c - j * rho * l.powi(3) * b4 / rho * s;
                assert!(
                    moment.abs() < 1e-9 * b4.sqrt(),
                    "μ {mu} j {j} βL {bl}: moment {moment}"
                );
                let h = 1e-5 * l;
                let third = (m.eval(l + h).2 - m.eval(l - h).2) / (2.0 * h);
                let shear = third + mu * rho * l * b4 / rho * v;
                assert!(
                    shear.abs() < 1e-5 * m.beta.powi(3),
                    "μ {mu} j {j} βL {bl}: shear {shear}"
                );
            }
        }
    }

    #[test]
    fn roots_match_published_values() {
        let r = clamped_free_roots(5);
        let published = [
            1.875_104_07,
            4.694_091_13,
            7.854_757_44,
            10.995_540_73,
            14.137_168_39,
        ];
        for (a, b) in r.iter().zip(published) {
            assert!((a - b).abs() < 1e-8, "{a} vs {b}");
        }
    }

    #[test]
    fn gauss_legendre_integrates_polynomials_exactly() {
        let (x, w) = gauss_legendre(16);
        // ∫_{-1}^{1} x^30 dx = 2/31 (degree 31 = 2n − 1 is the limit).
        let s: f64 = x.iter().zip(&w).map(|(x, w)| w * x.powi(30)).sum();
        assert!((s - 2.0 / 31.0).abs() < 1e-15);
    }

    #[test]
    fn eigenfunctions_satisfy_boundary_conditions_and_are_orthogonal() {
        // Clamped at 0 (φ = φ' = 0), free at L (φ'' = φ''' = 0); ∫φ_iφ_j = 0 for i ≠ j.
        let l = 2.0;
        let modes: Vec<_> = clamped_free_roots(12)
            .into_iter()
            .map(|b| ClampedFreeMode::new(b, l))
            .collect();
        let (xs, ws) = composite_rule(l, 40, 16);
        for (i, m) in modes.iter().enumerate() {
            let (v0, s0, _) = m.eval(0.0);
            let (vl, _, cl) = m.eval(l);
            assert!(v0.abs() < 1e-10 && s0.abs() < 1e-9, "mode {i}: {v0} {s0}");
            assert!((vl - 1.0).abs() < 1e-12);
            assert!(
                cl.abs() < 1e-8 * m.beta * m.beta,
                "mode {i} curvature at tip {cl}"
            );
            for (j, n) in modes.iter().enumerate().take(i) {
                let dot: f64 = xs
                    .iter()
                    .zip(&ws)
                    .map(|(&x, w)| w * m.eval(x).0 * n.eval(x).0)
                    .sum();
                let nn: f64 = xs
                    .iter()
                    .zip(&ws)
                    .map(|(&x, w)| w * n.eval(x).0.powi(2))
                    .sum();
                assert!(dot.abs() < 1e-11 * nn, "modes {i},{j}: {dot}");
            }
        }
    }
}
