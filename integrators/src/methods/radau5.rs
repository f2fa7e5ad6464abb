//! Radau IIA of order 5 in the design of Hairer & Wanner's RADAU5 (*Solving ODEs II*, §IV.8):
//! three-stage collocation, the stage system transformed by T⁻¹A⁻¹T = diag(γ̂, [[α̂, −β̂], [β̂, α̂]])
//! into one real and one complex n×n system solved by a simplified Newton iteration; the Jacobian
//! is reused across steps while the Newton contraction θ stays below `thet`, the factorizations
//! while the step-size ratio stays within [quot1, quot2]; the embedded error estimate is filtered
//! through (γ̂/h·I − J)⁻¹ (and refined on the first/after-rejection steps); the step size follows
//! Gustafsson's predictive controller; Newton starts from the extrapolated collocation
//! polynomial of the previous step, which also gives the dense output.
//!
//! For a second-order system (y = [q; v], y' = [v; a], M(q)·a = f(q, v)) the two linear systems
//! are reduced to half size as RADAU5 does for its `M1 = M2 = n/2` structure, and built from
//! the mass matrix and the tangents K = −∂f/∂q, C = −∂f/∂v ([`SystemHandle::mass_matrix`],
//! [`SystemHandle::tangents`], as the structural methods take them): with
//! J = [[0, I], [−M⁻¹K, −M⁻¹C]], (c·I − J)·[x₁; x₂] = [r₁; r₂] becomes
//! (c·M + C + K/c)·x₂ = M·r₂ − K·r₁/c, x₁ = (r₁ + x₂)/c, for the real shift c = γ̂/h and the
//! complex one c = (α̂ + iβ̂)/h: one eighth of the factorization work, and no M⁻¹K, M⁻¹C per
//! Jacobian. The factorizations are done in place in buffers allocated at `init`
//! ([`DenseLu`]).
//!
//! **Residual form.** When the second-order system provides [`SystemHandle::residual`]
//! (M(q)·a − f(t, q, v) at a trial a; a robot gets it by one inverse-dynamics pass), the stages
//! are evaluated as residuals instead of accelerations: the iterate implies the stage
//! accelerations a_s = (A⁻¹z^v/h)_s = (T·Λ·w^v/h)_s, and ρ_s = M(q_s)·a_s − f(t_s, q_s, v_s)
//! = −M(q_s)·(M(q_s)⁻¹f_s − a_s), so −T⁻¹ρ stands in for the M·r₂ of the reduced solve above
//! with M(q_s) in place of the matrices' M. No M is formed or factored per stage (an
//! inverse-dynamics pass costs about half a forward-dynamics one), and f at the new point is
//! taken from the converged last stage (c₃ = 1) instead of one more evaluation. The price is
//! in the contraction: the forward form applies M(q_s)⁻¹ exactly and is only off by
//! (M⁻¹ − M_s⁻¹)·K/c² on the stiff coordinates, the residual form is off by M_s − M on every
//! coordinate, so it converges only while M changes little over a step. The matrices therefore
//! take M at the predicted middle stage of the step that makes the Jacobian (in both forms: the
//! forward form's error term (M⁻¹ − M_s⁻¹)·K/c² is smallest there too; on the fall of the chart,
//! 10 % fewer instructions than with M at the step start, below), and keep it with the
//! Jacobian: both are renewed when a step's Newton contraction exceeds `thet` (the RADAU5 test,
//! which a stale M trips as a stale Jacobian does), so M is part of the Jacobian that is reused
//! across steps (the brakes-on chart run: 6 % fewer instructions than with one M per attempt, at
//! the same steps and error). A step whose residual iteration contracts slower than θ = 0.5 or
//! fails restarts with forward-dynamics stages, which the next 1, 2, 4, … 64 steps keep (reset
//! by a step whose residual iteration contracts well).
//!
//! Measured on the chart's fall (`scripts/instructions.py`, the plain run and rtol 1e-2, atol
//! 1e-3): M at the step start in the forward form and a switch at θ = 0.3 took 874.2 and
//! 593.7 M instructions; M at the middle stage 809.3 and 527.9 M; with the switch at 0.5, 787.8
//! and 506.0 M (at 0.15: 839.4 and 531.5 M). Brakes on, where nearly every stage is a residual,
//! is unchanged (460.5 and 191.3 M). Tried and not kept: renewing M at the current iterate when
//! the contraction is slow (816.1 and 516.9 M; 807.4 and 565.7 M when only in the residual
//! form), `thet` 0.01 or 0.1 (837.1 / 510.5 and 1043.3 / 599.3 M), no step growth after 3 or
//! more Newton iterations (within ±4 %, either way), f at the new point from the collocation in
//! the forward form too (801.7 and 496.1 M), a symmetric LDLᵀ of the reduced matrices instead of
//! the LU (half the multiply-adds, but at m = 18 the same instructions, 29.8 against 29.2
//! thousand per real-and-complex pair: both are 153 short column updates, whose loop overhead
//! dominates), and the missing parts of the tangents: differencing
//! the whole force for K and C (more Newton failures, 90 against 52 at rtol 1e-2). At the
//! chart's states the linear-elastic tangents' missing terms (gyroscopic, geometric stiffness,
//! ∂M/∂q·a) bound the linearized contraction by 0.01–0.08 at h = 5–30 ms, where the iteration
//! contracts by 0.05–0.5: the rest is the change of the Jacobian and of M over the step.
//!
//! Measured later (the fall and brakes on, plain / at rtol 1e-2 atol 1e-3; 763.2 / 494.1 and
//! 445.6 / 186.3 M with the middle stage evaluated first) and not kept:
//! - **The residual of the first and last stages premultiplied by M·M_s⁻¹**, M_s taken at their
//!   predicted configurations when the Jacobian is renewed after a step with θ > 0.01 (which
//!   turns the residual form into the forward form to first order): the fall 712.0 / 398.4 M
//!   (1570 → 214 forward evaluations), brakes on 452.6 / 174.1 M; but the flexible-joint UR5
//!   over 3 s took 19 % more instructions and at rtol 1e-2 drifted 1.19 % from its own
//!   converged run against 0.22 %, its stiff joints at large steps being where the forward form
//!   contracts worse ((M⁻¹ − M_s⁻¹)·K/c² above). The same with the correction
//!   ρ − γ̂/h·(M_s − M)·E_γ⁻¹ρ through the real iteration matrix (right in both limits): the fall
//!   734.0 / 466.8 M, brakes on 445.4 / 179.7 M, the UR5 +6 %, the UR5 with flexible links and
//!   the soft pendulum +2–8 %.
//!
//! And before the middle stage went first (plain runs, against 457.0 and 783.5 M):
//! - **M_s from the secant of the last two Jacobians' M** (no extra mass matrix) in the
//!   correction above: brakes on 476.9 M, the fall 759.1 M (514.4 M at rtol 1e-2 against 504.2).
//! - **Keeping the factorizations while h/h_LU stays within 1.15 or 1.3** (the increments scaled
//!   by h/h_LU, as CVODE does for its γ; the error estimate's filter refactorized): 4–39 %
//!   more steps (far more with that filter kept too).
//! - **A fresh f at the new point instead of the last stage's**, **two Newton iterations at
//!   least**, or **fnewt 0.003 / 0.01**: the error estimate's step-to-step scatter (err from 0.05
//!   to 2.4 at nearly the same h on the fall's first 2 s, led by link 2's first z mode's rate,
//!   which the 26 Hz oscillation of joint 3's free rotor drives through the inertia coupling)
//!   stays, and the runs take 7–36 % more instructions.
//! - **quot1 / quot2 0.8 / 1.5 or 0.9 / 1.3**: brakes on −3 to −4 %, the fall +3 to +4 %;
//!   **safety 0.8**: +21 % and +14 %.
//! - **The forward pause** (after the kept position pass): capped at 1 or 8 steps instead of
//!   64, or not doubled, the fall took 808.4 / 577.0 M and 777.8 / 479.1 M (763.2 / 494.1 M
//!   with 64); brakes on unchanged.
//!
//! As in RADAU5 the user tolerances are transformed: rtol' = 0.1·rtol^(2/3),
//! atol' = rtol'·atol/rtol. One "factorization" counts the pair (real + complex) as RADAU5's NDEC.

use nalgebra::{Complex, DMatrix, DVector};

use crate::error::IntegratorError;
use crate::integrator::{
    check_tolerances, Integrator, MethodInfo, RejectReason, Step, StepOutcome, Tolerances,
};
use crate::linalg::DenseLu;
use crate::settings::Radau5Settings;
use crate::system::SystemHandle;

#[derive(Debug, Clone, Copy)]
struct Consts {
    c1: f64,
    c2: f64,
    c1m1: f64,
    c2m1: f64,
    c1mc2: f64,
    dd: [f64; 3],
    u1: f64,
    alph: f64,
    beta: f64,
}

fn consts() -> Consts {
    let sq6 = 6f64.sqrt();
    let c1 = (4.0 - sq6) / 10.0;
    let c2 = (4.0 + sq6) / 10.0;
    let st9 = 9f64.cbrt();
    let st81 = 81f64.cbrt();
    let u1 = 30.0 / (6.0 + st81 - st9);
    let mut alph = (12.0 - st81 + st9) / 60.0;
    let mut beta = (st81 + st9) * 3f64.sqrt() / 60.0;
    let cno = alph * alph + beta * beta;
    alph /= cno;
    beta /= cno;
    Consts {
        c1,
        c2,
        c1m1: c1 - 1.0,
        c2m1: c2 - 1.0,
        c1mc2: c1 - c2,
        dd: [
            -(13.0 + 7.0 * sq6) / 3.0,
            (-13.0 + 7.0 * sq6) / 3.0,
            -1.0 / 3.0,
        ],
        u1,
        alph,
        beta,
    }
}

#[allow(clippy::excessive_precision)]
/// Eigenvector transformation T of A⁻¹ (A = Radau IIA matrix) and its inverse.
pub const T: [[f64; 3]; 3] = [
    [
        9.123_239_487_089_294_3e-2,
        -0.141_255_295_020_954_21,
        -3.002_919_410_514_742_4e-2,
    ],
    [
        0.241_717_932_707_107_02,
        0.204_129_352_293_799_93,
        0.382_942_112_757_261_94,
    ],
    [0.966_048_182_615_092_94, 1.0, 0.0],
];
#[allow(clippy::excessive_precision)]
/// T⁻¹.
pub const TI: [[f64; 3]; 3] = [
    [
        4.325_579_890_063_155_4,
        0.339_199_251_815_809_87,
        0.541_770_539_935_874_87,
    ],
    [
        -4.178_718_591_551_904_7,
        -0.327_682_820_761_062_39,
        0.476_623_554_500_550_45,
    ],
    [
        -0.502_872_634_945_786_88,
        2.571_926_949_855_605_4,
        -0.596_039_204_828_224_92,
    ],
];

/// The Radau IIA (order 5) coefficient matrix A, exact.
pub fn radau_iia_matrix() -> [[f64; 3]; 3] {
    let s = 6f64.sqrt();
    [
        [
            (88.0 - 7.0 * s) / 360.0,
            (296.0 - 169.0 * s) / 1800.0,
            (-2.0 + 3.0 * s) / 225.0,
        ],
        [
            (296.0 + 169.0 * s) / 1800.0,
            (88.0 + 7.0 * s) / 360.0,
            (-2.0 - 3.0 * s) / 225.0,
        ],
        [(16.0 - s) / 36.0, (16.0 + s) / 36.0, 1.0 / 9.0],
    ]
}

/// The eigenvalues of A⁻¹ used by the transformed Newton iteration: (γ̂, α̂, β̂) with γ̂ real
/// and α̂ ± iβ̂ the complex pair.
pub fn radau_eigenvalues() -> (f64, f64, f64) {
    let c = consts();
    (c.u1, c.alph, c.beta)
}

/// The real and complex iteration matrices γ̂/h·I − J and (α̂ + iβ̂)/h·I − J, factorized: full
/// size from J, or reduced by the second-order structure and built from M, K, C (module docs).
struct Linear {
    /// Number m of coordinates when y = [q; v] (reduced systems of size m), else `None`.
    reduced: Option<usize>,
    real: DenseLu<f64>,
    complex: DenseLu<Complex<f64>>,
    /// The real and complex shifts of the last factorization.
    shift: (f64, Complex<f64>),
    /// J (full form only; 0 × 0 in the reduced form).
    jac: DMatrix<f64>,
    /// M, K = −∂f/∂q and C = −∂f/∂v of the second-order form, and the q, v they were taken
    /// at (reduced form only; 0 × 0 in the full form).
    mass: DMatrix<f64>,
    stiff: DMatrix<f64>,
    damp: DMatrix<f64>,
    /// The rows `lo..hi` of each column of `stiff` outside which it is zero (a robot's K is
    /// block diagonal: joint springs and each link's modal stiffness), set with it
    /// ([`Linear::set_stiffness_rows`]); K·x skips the rest.
    stiff_rows: Vec<(usize, usize)>,
    q: DVector<f64>,
    v: DVector<f64>,
    work: DVector<f64>,
    cwork: DVector<Complex<f64>>,
}

impl Linear {
    fn new(n: usize, reduced: Option<usize>) -> Self {
        let nd = reduced.unwrap_or(n);
        let m = reduced.unwrap_or(0);
        Self {
            reduced,
            real: DenseLu::new(nd),
            complex: DenseLu::new(nd),
            shift: (0.0, Complex::new(0.0, 0.0)),
            jac: if reduced.is_some() {
                DMatrix::zeros(0, 0)
            } else {
                DMatrix::zeros(n, n)
            },
            mass: DMatrix::zeros(m, m),
            stiff: DMatrix::zeros(m, m),
            damp: DMatrix::zeros(m, m),
            stiff_rows: vec![(0, 0); m],
            q: DVector::zeros(m),
            v: DVector::zeros(m),
            work: DVector::zeros(4 * m),
            cwork: DVector::zeros(nd),
        }
    }

    /// Records the rows of each column of K outside which it is zero (after K is set).
    fn set_stiffness_rows(&mut self) {
        let m = self.stiff.nrows();
        for (col, rows) in self
            .stiff
            .as_slice()
            .chunks_exact(m.max(1))
            .zip(self.stiff_rows.iter_mut())
        {
            *rows = match col.iter().position(|&x| x != 0.0) {
                Some(lo) => (
                    lo,
                    m - col.iter().rev().position(|&x| x != 0.0).unwrap_or(0),
                ),
                None => (0, 0),
            };
        }
    }

    /// Builds and factorizes both matrices; false if either is singular.
    fn factor(&mut self, fac1: f64, c: Complex<f64>) -> bool {
        self.shift = (fac1, c);
        match self.reduced {
            None => {
                let jac = &self.jac;
                let n = jac.nrows();
                let e1 = self.real.matrix_mut();
                for j in 0..n {
                    for i in 0..n {
                        e1[(i, j)] = -jac[(i, j)];
                    }
                    e1[(j, j)] += fac1;
                }
                let e2 = self.complex.matrix_mut();
                for j in 0..n {
                    for i in 0..n {
                        e2[(i, j)] = Complex::new(-jac[(i, j)], 0.0);
                    }
                    e2[(j, j)] += c;
                }
            }
            Some(m) => {
                let (mm, kk, cc) = (&self.mass, &self.stiff, &self.damp);
                debug_assert_eq!(mm.len(), m * m);
                let inv1 = 1.0 / fac1;
                let invc = Complex::new(1.0, 0.0) / c;
                // Entry by entry on the column-major storage (all four are m × m), without a
                // bounds check per (i, j).
                let mkc = mm.as_slice().iter().zip(kk.as_slice()).zip(cc.as_slice());
                let e1 = self.real.matrix_mut().as_mut_slice();
                for (e, ((&mij, &kij), &cij)) in e1.iter_mut().zip(mkc.clone()) {
                    *e = fac1 * mij + cij + kij * inv1;
                }
                let e2 = self.complex.matrix_mut().as_mut_slice();
                for (e, ((&mij, &kij), &cij)) in e2.iter_mut().zip(mkc) {
                    *e = c * mij + invc * kij + cij;
                }
            }
        }
        let ok1 = self.real.factorize();
        let ok2 = self.complex.factorize();
        ok1 && ok2
    }

    /// (γ̂/h·I − J)·x = v, in place.
    fn solve_real(&mut self, v: &mut DVector<f64>) {
        self.solve_real_as(v, false);
    }

    /// [`Linear::solve_real`]; in the reduced form with `premultiplied`, the second half of `v`
    /// holds M·r₂ already (the residual form of the stage equations, module docs).
    fn solve_real_as(&mut self, v: &mut DVector<f64>, premultiplied: bool) {
        let fac1 = self.shift.0;
        match self.reduced {
            None => self.real.solve_in_place(v.as_mut_slice()),
            Some(m) => {
                let (r1, r2) = v.as_mut_slice().split_at_mut(m);
                let (mr2, kr1) = self.work.as_mut_slice()[..2 * m].split_at_mut(m);
                if premultiplied {
                    mr2.copy_from_slice(r2);
                } else {
                    mat_vec(&self.mass, r2, mr2);
                }
                stiff_times(&self.stiff, &self.stiff_rows, r1, kr1);
                for i in 0..m {
                    r2[i] = mr2[i] - kr1[i] / fac1;
                }
                self.real.solve_in_place(r2);
                for i in 0..m {
                    r1[i] = (r1[i] + r2[i]) / fac1;
                }
            }
        }
    }

    /// ((α̂ + iβ̂)/h·I − J)·(x + iy) = re + i·im, in place; `premultiplied` as in
    /// [`Linear::solve_real_as`].
    fn solve_complex(&mut self, re: &mut DVector<f64>, im: &mut DVector<f64>, premultiplied: bool) {
        let c = self.shift.1;
        match self.reduced {
            None => {
                for i in 0..re.len() {
                    self.cwork[i] = Complex::new(re[i], im[i]);
                }
                self.complex.solve_in_place(self.cwork.as_mut_slice());
                for i in 0..re.len() {
                    re[i] = self.cwork[i].re;
                    im[i] = self.cwork[i].im;
                }
            }
            Some(m) => {
                let invc = Complex::new(1.0, 0.0) / c;
                let (mr, rest) = self.work.as_mut_slice().split_at_mut(m);
                let (mi, rest) = rest.split_at_mut(m);
                let (kr, ki) = rest.split_at_mut(m);
                if premultiplied {
                    mr.copy_from_slice(&re.as_slice()[m..]);
                    mi.copy_from_slice(&im.as_slice()[m..]);
                } else {
                    mat_vec(&self.mass, &re.as_slice()[m..], mr);
                    mat_vec(&self.mass, &im.as_slice()[m..], mi);
                }
                stiff_times(&self.stiff, &self.stiff_rows, &re.as_slice()[..m], kr);
                stiff_times(&self.stiff, &self.stiff_rows, &im.as_slice()[..m], ki);
                for i in 0..m {
                    self.cwork[i] = Complex::new(mr[i], mi[i]) - Complex::new(kr[i], ki[i]) * invc;
                }
                self.complex.solve_in_place(self.cwork.as_mut_slice());
                for i in 0..m {
                    let x2 = self.cwork[i];
                    let x1 = (Complex::new(re[i], im[i]) + x2) * invc;
                    re[i] = x1.re;
                    im[i] = x1.im;
                    re[m + i] = x2.re;
                    im[m + i] = x2.im;
                }
            }
        }
    }
}

/// out = A·x for a square column-major A.
fn mat_vec(a: &DMatrix<f64>, x: &[f64], out: &mut [f64]) {
    let m = a.nrows();
    out.fill(0.0);
    for (j, col) in a
        .as_slice()
        .chunks_exact(m.max(1))
        .enumerate()
        .take(a.ncols())
    {
        let xj = x[j];
        if xj != 0.0 {
            for i in 0..m {
                out[i] += col[i] * xj;
            }
        }
    }
}

/// The first `n` entries of each of three stage vectors, as slices (loops over them carry no
/// bounds checks and vectorize).
#[inline(always)]
fn heads(v: &[DVector<f64>; 3], n: usize) -> [&[f64]; 3] {
    let [a, b, c] = v;
    [&a.as_slice()[..n], &b.as_slice()[..n], &c.as_slice()[..n]]
}

/// [`heads`], mutable.
#[inline(always)]
fn heads_mut(v: &mut [DVector<f64>; 3], n: usize) -> [&mut [f64]; 3] {
    let [a, b, c] = v;
    [
        &mut a.as_mut_slice()[..n],
        &mut b.as_mut_slice()[..n],
        &mut c.as_mut_slice()[..n],
    ]
}

/// out = K·x for a square column-major K whose column j is zero outside rows
/// `rows[j].0..rows[j].1` ([`Linear::set_stiffness_rows`]).
fn stiff_times(k: &DMatrix<f64>, rows: &[(usize, usize)], x: &[f64], out: &mut [f64]) {
    let m = k.nrows();
    out.fill(0.0);
    for ((col, &(lo, hi)), &xj) in k.as_slice().chunks_exact(m.max(1)).zip(rows).zip(x) {
        if xj != 0.0 {
            for (o, &kij) in out[lo..hi].iter_mut().zip(&col[lo..hi]) {
                *o += kij * xj;
            }
        }
    }
}

/// The order in which the stages are evaluated: the middle one first, at the configuration the
/// matrices' M was just taken at on a step that renews them (`prepare_linear_systems`), so that
/// the system can reuse that position pass (a robot's `Data` keeps the last one).
const STAGE_ORDER: [usize; 3] = [1, 0, 2];

/// The Newton contraction rate above which a step in the residual form switches to
/// forward-dynamics stages ([`Radau5::leave_residual_form`]).
const RESIDUAL_THETA_MAX: f64 = 0.5;

/// Row `i` of the stage-`s` derivative that the transformed stage increments `w` imply:
/// (A⁻¹z/h)_s = (T·Λ·w/h)_s with `(fac1, alphn, betan) = (γ̂, α̂, β̂)/h` (Λ as in the module
/// docs). On a speed row of a second-order system this is the stage acceleration.
fn stage_acceleration(
    w: &[DVector<f64>; 3],
    (fac1, alphn, betan): (f64, f64, f64),
    s: usize,
    i: usize,
) -> f64 {
    stage_acceleration_of(w[0][i], w[1][i], w[2][i], (fac1, alphn, betan), s)
}

/// [`stage_acceleration`] from row `i`'s entries `(w₁, w₂, w₃)` of the transformed stages.
#[inline(always)]
fn stage_acceleration_of(
    w1: f64,
    w2: f64,
    w3: f64,
    (fac1, alphn, betan): (f64, f64, f64),
    s: usize,
) -> f64 {
    let (l1, l2, l3) = (fac1 * w1, alphn * w2 - betan * w3, betan * w2 + alphn * w3);
    T[s][0] * l1 + T[s][1] * l2 + T[s][2] * l3
}

/// How the simplified Newton iteration of a step ended.
enum Newton {
    /// Converged after this many iterations.
    Converged {
        /// Newton iterations done.
        iterations: u32,
    },
    /// Stopped (no convergence in time, divergence, a non-finite value): the step is rejected
    /// with this outcome.
    Rejected(StepOutcome),
}

/// RADAU5 (see the module docs).
pub struct Radau5 {
    s: Radau5Settings,
    k: Consts,
    n: usize,
    t: f64,
    t_prev: f64,
    y: DVector<f64>,
    f0: DVector<f64>,
    z: [DVector<f64>; 3],
    w: [DVector<f64>; 3],
    fz: [DVector<f64>; 3],
    r: [DVector<f64>; 3],
    ys: DVector<f64>,
    cont: [DVector<f64>; 4],
    scal: DVector<f64>,
    tmp: DVector<f64>,
    ftmp: DVector<f64>,
    lin: Linear,
    /// Whether the system can be evaluated as residuals M·a − f (a second-order system that
    /// provides [`SystemHandle::residual`]; false once it answered that it has none).
    residual_supported: bool,
    /// Whether the current step evaluates its stages as residuals (module docs).
    use_residual: bool,
    /// Steps still to take with forward-dynamics stages after the residual form converged
    /// slowly, and the length of the next such pause (doubled each time, reset by a step
    /// whose residual iteration contracts well).
    forward_steps_left: u32,
    forward_pause: u32,
    /// Stage position, speed, acceleration and residual of the residual form (length m).
    stage: [DVector<f64>; 4],
    lu_valid: bool,
    lu_h: f64,
    jac_valid: bool,
    caljac: bool,
    first: bool,
    reject: bool,
    h_old: f64,
    hacc: f64,
    erracc: f64,
    faccon: f64,
    theta: f64,
    rtol: f64,
    atol: DVector<f64>,
    fnewt: f64,
    nit: u32,
    accept_all: bool,
}

impl Radau5 {
    /// A new, uninitialized RADAU5 with the given parameters.
    pub fn new(settings: Radau5Settings) -> Self {
        let e = || DVector::zeros(0);
        Self {
            s: settings,
            k: consts(),
            n: 0,
            t: 0.0,
            t_prev: 0.0,
            y: e(),
            f0: e(),
            z: [e(), e(), e()],
            w: [e(), e(), e()],
            fz: [e(), e(), e()],
            r: [e(), e(), e()],
            ys: e(),
            cont: [e(), e(), e(), e()],
            scal: e(),
            tmp: e(),
            ftmp: e(),
            lin: Linear::new(0, None),
            residual_supported: false,
            use_residual: false,
            forward_steps_left: 0,
            forward_pause: 1,
            stage: [e(), e(), e(), e()],
            lu_valid: false,
            lu_h: 0.0,
            jac_valid: false,
            caljac: false,
            first: true,
            reject: false,
            h_old: 0.0,
            hacc: 0.0,
            erracc: 1e-2,
            faccon: 1.0,
            theta: 0.0,
            rtol: 0.0,
            atol: e(),
            fnewt: 0.03,
            nit: 7,
            accept_all: false,
        }
    }

    fn factor(&mut self, sys: &mut SystemHandle<'_>, h: f64) -> bool {
        sys.stats.factorizations += 1;
        let (fac1, alphn, betan) = self.shifts(h);
        let ok = self.lin.factor(fac1, Complex::new(alphn, betan));
        self.lu_valid = ok;
        self.lu_h = h;
        ok
    }

    fn scaled_norm(&self, v: &DVector<f64>) -> f64 {
        let n = self.n;
        let mut s = 0.0;
        for (&x, &sc) in v.as_slice()[..n].iter().zip(&self.scal.as_slice()[..n]) {
            let r = x / sc;
            s += r * r;
        }
        (s / self.n.max(1) as f64).sqrt()
    }

    fn reject_newton(&mut self, sys: &mut SystemHandle<'_>, h_new: f64) -> StepOutcome {
        sys.stats.newton_failures += 1;
        self.reject = true;
        if !self.caljac {
            self.jac_valid = false;
        }
        StepOutcome::rejected(RejectReason::NewtonFailure, None, Some(h_new))
    }

    /// The error scale `atol_i + rtol·|y_i|` (transformed tolerances) at the step start.
    fn update_scale(&mut self) {
        for i in 0..self.n {
            self.scal[i] = self.atol[i] + self.rtol * self.y[i].abs();
        }
    }

    /// A new Jacobian at the step start when the kept one is invalid, and new factorizations of
    /// the iteration matrices when they are invalid or were made for another step size `h`;
    /// false when a matrix is singular.
    fn prepare_linear_systems(
        &mut self,
        sys: &mut SystemHandle<'_>,
        h: f64,
    ) -> Result<bool, IntegratorError> {
        if !self.jac_valid {
            let lin = &mut self.lin;
            match lin.reduced {
                None => {
                    sys.jacobian(self.t, &self.y, Some(&self.f0), &mut lin.jac)?;
                }
                Some(m) => {
                    lin.q.copy_from(&self.y.rows(0, m));
                    lin.v.copy_from(&self.y.rows(m, m));
                    sys.tangents(self.t, &lin.q, &lin.v, &mut lin.stiff, &mut lin.damp)?;
                    lin.set_stiffness_rows();
                    // M at the predicted middle stage (c₂ ≈ 0.64) of the step that makes the
                    // Jacobian: either form's contraction is set by how far the stages' M(q_s)
                    // are from the M of the matrices (module docs), and a contraction past
                    // `thet` renews both.
                    let q = &mut self.stage[0];
                    for i in 0..m {
                        q[i] = self.y[i] + self.z[1][i];
                    }
                    sys.mass_matrix(self.t + self.k.c2 * h, q, &mut lin.mass)?;
                }
            }
            self.jac_valid = true;
            self.caljac = true;
            self.lu_valid = false;
        }
        if !self.lu_valid || self.lu_h != h {
            return Ok(self.factor(sys, h));
        }
        Ok(true)
    }

    /// Newton's starting values for a step of size `h`: zero on the first step (or after a
    /// reset), else the previous step's collocation polynomial extrapolated to the new stage
    /// times (`z`, and `w = T⁻¹z`).
    fn starting_values(&mut self, h: f64) {
        let k = self.k;
        if self.first || self.h_old == 0.0 {
            for i in 0..3 {
                self.z[i].fill(0.0);
                self.w[i].fill(0.0);
            }
        } else {
            let c3q = h / self.h_old;
            let cq = [k.c1 * c3q, k.c2 * c3q, c3q];
            for i in 0..self.n {
                let (a1, a2, a3) = (self.cont[1][i], self.cont[2][i], self.cont[3][i]);
                for s in 0..3 {
                    self.z[s][i] = cq[s] * (a1 + (cq[s] - k.c2m1) * (a2 + (cq[s] - k.c1m1) * a3));
                }
                let (z1, z2, z3) = (self.z[0][i], self.z[1][i], self.z[2][i]);
                for s in 0..3 {
                    self.w[s][i] = TI[s][0] * z1 + TI[s][1] * z2 + TI[s][2] * z3;
                }
            }
        }
    }

    /// The simplified Newton iteration on the transformed stage system, from the starting
    /// values: at most `nit` iterations, stopped early (rejecting the step, with a smaller
    /// suggested step) when a stage value is not finite or the contraction rate predicts no
    /// convergence in time.
    fn newton(&mut self, sys: &mut SystemHandle<'_>, h: f64) -> Result<Newton, IntegratorError> {
        let nit = self.nit;
        self.faccon = self.faccon.max(f64::EPSILON).powf(0.8);
        self.theta = self.s.thet.abs();
        let mut newt: u32 = 0;
        let mut dynold = 0.0f64;
        let mut thqold = 0.0f64;
        let shifts = self.shifts(h);
        loop {
            if newt >= nit {
                if self.leave_residual_form(h) {
                    (newt, dynold, thqold) = (0, 0.0, 0.0);
                    continue;
                }
                return Ok(Newton::Rejected(self.reject_newton(sys, 0.5 * h)));
            }
            let finite = self.evaluate_stages(sys, h)?;
            let dyno = if finite {
                self.newton_increment(sys, shifts)
            } else {
                f64::NAN
            };
            newt += 1;
            let outcome = if !dyno.is_finite() {
                Some(0.5)
            } else {
                self.contraction_check(newt, dyno, dynold, &mut thqold)
            };
            let slow = self.use_residual && newt > 1 && self.theta > RESIDUAL_THETA_MAX;
            if (outcome.is_some() || slow) && self.leave_residual_form(h) {
                (newt, dynold, thqold) = (0, 0.0, 0.0);
                continue;
            }
            if let Some(fac) = outcome {
                return Ok(Newton::Rejected(self.reject_newton(sys, fac * h)));
            }
            if self.use_residual && newt > 1 {
                self.forward_pause = 1;
            }
            dynold = dyno.max(f64::EPSILON);
            self.apply_increment();
            if self.faccon * dyno <= self.fnewt {
                return Ok(Newton::Converged { iterations: newt });
            }
        }
    }

    /// When the current step iterates in the residual form: switch it to forward-dynamics
    /// stages from its starting values again, pause the residual form for the next
    /// `forward_pause` steps (doubling the pause, up to 64) and return true. The residual form's
    /// simplified Newton iteration contracts by about the change of M over the step relative to
    /// M on the slow (rigid-body) coordinates, where the forward form applies M(q_s)⁻¹ exactly:
    /// when the configuration sweeps the inertia fast, the forward form converges and the
    /// residual form does not (module docs).
    fn leave_residual_form(&mut self, h: f64) -> bool {
        if !self.use_residual {
            return false;
        }
        self.use_residual = false;
        self.forward_steps_left = self.forward_pause;
        self.forward_pause = (2 * self.forward_pause).min(64);
        self.theta = self.s.thet.abs();
        self.starting_values(h);
        true
    }

    /// f at the three stages `y + z_s`, times `t + c_s·h`, into `fz`; false when a value is not
    /// finite.
    fn evaluate_stages(
        &mut self,
        sys: &mut SystemHandle<'_>,
        h: f64,
    ) -> Result<bool, IntegratorError> {
        if self.use_residual {
            if let Some(finite) = self.evaluate_residuals(sys, h)? {
                return Ok(finite);
            }
            self.use_residual = false;
            self.residual_supported = false;
        }
        let cs = [self.k.c1, self.k.c2, 1.0];
        for s in STAGE_ORDER {
            for i in 0..self.n {
                self.ys[i] = self.y[i] + self.z[s][i];
            }
            sys.rhs(self.t + cs[s] * h, &self.ys, &mut self.fz[s])?;
        }
        Ok(!self.fz.iter().any(|f| f.iter().any(|x| !x.is_finite())))
    }

    /// The transformed system's shifts (γ̂, α̂, β̂)/h for a step of size `h`.
    fn shifts(&self, h: f64) -> (f64, f64, f64) {
        (self.k.u1 / h, self.k.alph / h, self.k.beta / h)
    }

    /// The residual form of [`Radau5::evaluate_stages`] for a second-order system: at each
    /// stage, position q₀ + z_s^q, speed v₀ + z_s^v and the stage acceleration the iterate
    /// implies, a_s = (A⁻¹z^v/h)_s = (T·Λ·w^v/h)_s; `fz[s]` gets the speed (the q rows of f) and
    /// the residual M(q_s)·a_s − f(t_s, q_s, v_s) (the v rows). `None` when the system has no
    /// residual (nothing evaluated), else whether every value is finite.
    fn evaluate_residuals(
        &mut self,
        sys: &mut SystemHandle<'_>,
        h: f64,
    ) -> Result<Option<bool>, IntegratorError> {
        let m = self.n / 2;
        let cs = [self.k.c1, self.k.c2, 1.0];
        let shifts = self.shifts(h);
        let [q, v, a, res] = &mut self.stage;
        let (y0, y1) = self.y.as_slice().split_at(m);
        let [w1, w2, w3] = &self.w;
        let wv = [
            &w1.as_slice()[m..],
            &w2.as_slice()[m..],
            &w3.as_slice()[m..],
        ];
        for s in STAGE_ORDER {
            let (z0, z1) = self.z[s].as_slice().split_at(m);
            let (qs, vs, as_) = (
                &mut q.as_mut_slice()[..m],
                &mut v.as_mut_slice()[..m],
                &mut a.as_mut_slice()[..m],
            );
            let (y0, y1, z0, z1) = (&y0[..m], &y1[..m], &z0[..m], &z1[..m]);
            let (wv1, wv2, wv3) = (&wv[0][..m], &wv[1][..m], &wv[2][..m]);
            for i in 0..m {
                qs[i] = y0[i] + z0[i];
                vs[i] = y1[i] + z1[i];
                as_[i] = stage_acceleration_of(wv1[i], wv2[i], wv3[i], shifts, s);
            }
            if !sys.residual(self.t + cs[s] * h, q, v, a, res)? {
                return Ok(None);
            }
            let f = &mut self.fz[s];
            f.rows_mut(0, m).copy_from(v);
            f.rows_mut(m, m).copy_from(res);
        }
        Ok(Some(
            !self.fz.iter().any(|f| f.iter().any(|x| !x.is_finite())),
        ))
    }

    /// One Newton increment of the transformed stages into `r`: the residual
    /// `T⁻¹f(z) − Λ/h·w` (with `(fac1, alphn, betan) = (γ̂, α̂, β̂)/h`) solved with the real and
    /// complex iteration matrices. Returns its scaled RMS norm.
    fn newton_increment(
        &mut self,
        sys: &mut SystemHandle<'_>,
        (fac1, alphn, betan): (f64, f64, f64),
    ) -> f64 {
        let n = self.n;
        // In the residual form the v rows hold M·(a(y_s) − a_s) ≈ −ρ_s already: their
        // transformed right-hand side is −T⁻¹ρ (module docs).
        let first_residual_row = if self.use_residual { n / 2 } else { n };
        {
            // On slices of length n: the loops carry no bounds checks and vectorize.
            let [f1, f2, f3] = heads(&self.fz, n);
            let [w1, w2, w3] = heads(&self.w, n);
            let [r1, r2, r3] = heads_mut(&mut self.r, n);
            for i in 0..n {
                let (f1, f2, f3) = (f1[i], f2[i], f3[i]);
                let a1 = TI[0][0] * f1 + TI[0][1] * f2 + TI[0][2] * f3;
                let a2 = TI[1][0] * f1 + TI[1][1] * f2 + TI[1][2] * f3;
                let a3 = TI[2][0] * f1 + TI[2][1] * f2 + TI[2][2] * f3;
                if i >= first_residual_row {
                    r1[i] = -a1;
                    r2[i] = -a2;
                    r3[i] = -a3;
                } else {
                    r1[i] = a1 - fac1 * w1[i];
                    r2[i] = a2 - alphn * w2[i] + betan * w3[i];
                    r3[i] = a3 - betan * w2[i] - alphn * w3[i];
                }
            }
        }
        sys.stats.linear_solves += 2;
        let premultiplied = self.use_residual;
        self.lin.solve_real_as(&mut self.r[0], premultiplied);
        let [_, r1, r2] = &mut self.r;
        self.lin.solve_complex(r1, r2, premultiplied);
        sys.stats.newton_iterations += 1;
        let mut s = 0.0;
        let scal = &self.scal.as_slice()[..n];
        for r in &self.r {
            for (&x, &sc) in r.as_slice()[..n].iter().zip(scal) {
                let q = x / sc;
                s += q * q;
            }
        }
        (s / (3 * n.max(1)) as f64).sqrt()
    }

    /// The contraction rate θ after iteration `newt` (increment norm `dyno`, previous
    /// `dynold`, previous rate in `thqold`) and the convergence factor `faccon`; from the second
    /// iteration on (and before the last), `Some(factor)` of the step size to retry with when
    /// the iteration diverges (θ ≥ 0.99) or would not converge within `nit` iterations.
    fn contraction_check(
        &mut self,
        newt: u32,
        dyno: f64,
        dynold: f64,
        thqold: &mut f64,
    ) -> Option<f64> {
        let nit = self.nit;
        if !(newt > 1 && newt < nit) {
            return None;
        }
        let thq = dyno / dynold;
        self.theta = if newt == 2 {
            thq
        } else {
            (thq * *thqold).sqrt()
        };
        *thqold = thq;
        if self.theta < 0.99 {
            self.faccon = self.theta / (1.0 - self.theta);
            let left = (nit - 1 - newt) as i32;
            let dyth = self.faccon * dyno * self.theta.powi(left) / self.fnewt;
            if dyth >= 1.0 {
                let qnewt = dyth.clamp(1e-4, 20.0);
                return Some(0.8 * qnewt.powf(-1.0 / (4.0 + left as f64)));
            }
            None
        } else {
            Some(0.5)
        }
    }

    /// `w += r` and the stage increments `z = T·w`.
    fn apply_increment(&mut self) {
        let n = self.n;
        let [w1, w2, w3] = heads_mut(&mut self.w, n);
        let [r1, r2, r3] = heads(&self.r, n);
        let [z1, z2, z3] = heads_mut(&mut self.z, n);
        for i in 0..n {
            w1[i] += r1[i];
            w2[i] += r2[i];
            w3[i] += r3[i];
            let (a, b, c) = (w1[i], w2[i], w3[i]);
            z1[i] = T[0][0] * a + T[0][1] * b + T[0][2] * c;
            z2[i] = T[1][0] * a + T[1][1] * b + T[1][2] * c;
            z3[i] = T[2][0] * a + T[2][1] * b + T[2][2] * c;
        }
    }

    /// The scaled norm of the embedded error estimate `(γ̂/h·I − J)⁻¹(f0 + Σ_s e_s/h·z_s)`
    /// (at least 1e-10; infinite when not finite), refined by one more evaluation of f on the
    /// first step and after a rejection when it is ≥ 1.
    fn error_estimate(
        &mut self,
        sys: &mut SystemHandle<'_>,
        h: f64,
    ) -> Result<f64, IntegratorError> {
        let n = self.n;
        let k = self.k;
        let hee = [k.dd[0] / h, k.dd[1] / h, k.dd[2] / h];
        for i in 0..n {
            self.ftmp[i] = hee[0] * self.z[0][i] + hee[1] * self.z[1][i] + hee[2] * self.z[2][i];
            self.tmp[i] = self.ftmp[i] + self.f0[i];
        }
        let mut tmp = std::mem::replace(&mut self.tmp, DVector::zeros(0));
        sys.stats.linear_solves += 1;
        self.lin.solve_real(&mut tmp);
        let mut err = self.scaled_norm(&tmp).max(1e-10);
        if err >= 1.0 && (self.first || self.reject) {
            for i in 0..n {
                self.ys[i] = self.y[i] + tmp[i];
            }
            if let Err(e) = sys.rhs(self.t, &self.ys, &mut self.fz[0]) {
                // Keep the workspace for the retry at a smaller step.
                self.tmp = tmp;
                return Err(e);
            }
            for i in 0..n {
                tmp[i] = self.fz[0][i] + self.ftmp[i];
            }
            sys.stats.linear_solves += 1;
            self.lin.solve_real(&mut tmp);
            err = self.scaled_norm(&tmp).max(1e-10);
        }
        self.tmp = tmp;
        if !err.is_finite() {
            err = f64::INFINITY;
        }
        Ok(err)
    }

    /// The step-size ratio `quot = h/h_new` from the error norm `err` (with the safety factor
    /// reduced for many Newton iterations `newt`, clamped to [fac_r, fac_l]) and `h_new`.
    fn step_size_ratio(&self, h: f64, newt: u32, err: f64) -> (f64, f64) {
        let safe = self.s.safety;
        let cfac = safe * (1.0 + 2.0 * self.nit as f64);
        let fac = safe.min(cfac / (newt as f64 + 2.0 * self.nit as f64));
        let quot = self.s.fac_r.max(self.s.fac_l.min(err.powf(0.25) / fac));
        (quot, h / quot)
    }

    /// Accept the step: `h_new` (from `quot`) corrected by Gustafsson's predictive controller,
    /// the state and the dense output advanced, f at the new point; the suggested next step is
    /// `h` itself (keeping the factorizations) when the Newton contraction was fast and the
    /// ratio is within [quot1, quot2].
    fn accept(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
        err: f64,
        mut quot: f64,
        mut hnew: f64,
    ) -> Result<StepOutcome, IntegratorError> {
        let h = step.h;
        let safe = self.s.safety;
        if self.s.predictive && !self.first && self.hacc > 0.0 {
            let facgus = (self.hacc / h) * (err * err / self.erracc).powf(0.25) / safe;
            let facgus = facgus.clamp(self.s.fac_r, self.s.fac_l);
            quot = quot.max(facgus);
            hnew = h / quot;
        }
        self.hacc = h;
        self.erracc = err.max(1e-2);
        if !self.use_residual {
            self.forward_steps_left = self.forward_steps_left.saturating_sub(1);
        }
        self.first = false;
        self.advance_collocation();
        self.t_prev = self.t;
        self.t = step.t_end;
        self.h_old = h;
        if self.use_residual {
            // f at the new point from the converged collocation: the speed, and the last
            // stage's acceleration (c₃ = 1; M·a = f there to the Newton tolerance), instead of
            // one more forward-dynamics evaluation.
            let m = self.n / 2;
            let shifts = self.shifts(h);
            for i in 0..m {
                self.f0[i] = self.y[m + i];
                self.f0[m + i] = stage_acceleration(&self.w, shifts, 2, m + i);
            }
        } else if crate::integrator::first_non_finite(&self.y).is_none() {
            sys.rhs(self.t, &self.y, &mut self.f0)?;
        }
        if self.reject {
            hnew = hnew.min(h);
        }
        self.reject = false;
        let qt = hnew / h;
        let suggested = if self.theta <= self.s.thet && qt >= self.s.quot1 && qt <= self.s.quot2 {
            h
        } else {
            if self.theta > self.s.thet {
                self.jac_valid = false;
            }
            hnew
        };
        self.caljac = false;
        Ok(StepOutcome::accepted(Some(err), Some(suggested)))
    }

    /// `y += z_3` (the solution at the step end) and the coefficients of the collocation
    /// polynomial through the stages (the dense output, and the next step's starting values).
    fn advance_collocation(&mut self) {
        let k = self.k;
        let (c1, c2) = (k.c1, k.c2);
        for i in 0..self.n {
            let (z1, z2, z3) = (self.z[0][i], self.z[1][i], self.z[2][i]);
            self.y[i] += z3;
            let c1c = (z2 - z3) / k.c2m1;
            let ak = (z1 - z2) / k.c1mc2;
            let acont3 = (ak - z1 / c1) / c2;
            let c2c = (ak - c1c) / k.c1m1;
            self.cont[0][i] = self.y[i];
            self.cont[1][i] = c1c;
            self.cont[2][i] = c2c;
            self.cont[3][i] = c2c - acont3;
        }
    }
}

impl Integrator for Radau5 {
    fn info(&self) -> MethodInfo {
        super::Method::Radau5.info()
    }

    fn init(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        tol: &Tolerances,
    ) -> Result<(), IntegratorError> {
        let n = sys.dim();
        check_tolerances(tol, n)?;
        self.n = n;
        // RADAU5's tolerance transformation.
        self.rtol = 0.1 * tol.rtol.powf(2.0 / 3.0);
        self.atol = tol.atol.map(|a| self.rtol * a / tol.rtol);
        self.fnewt = tol.newton_tol.unwrap_or_else(|| {
            (10.0 * f64::EPSILON / self.rtol).max(0.03f64.min(self.rtol.sqrt()))
        });
        self.nit = tol.newton_max_iter;
        self.accept_all = tol.accept_all;
        let e = || DVector::zeros(n);
        self.y = e();
        self.f0 = e();
        self.z = [e(), e(), e()];
        self.w = [e(), e(), e()];
        self.fz = [e(), e(), e()];
        self.r = [e(), e(), e()];
        self.ys = e();
        self.cont = [e(), e(), e(), e()];
        self.scal = e();
        self.tmp = e();
        self.ftmp = e();
        self.jac_valid = false;
        let reduced = sys.second_order_dim().filter(|&m| 2 * m == n);
        self.lin = Linear::new(n, reduced);
        self.residual_supported = reduced.is_some();
        self.forward_steps_left = 0;
        self.forward_pause = 1;
        let m = reduced.unwrap_or(0);
        self.stage = std::array::from_fn(|_| DVector::zeros(m));
        self.lu_valid = false;
        self.faccon = 1.0;
        self.reset(sys, t0, y0)
    }

    fn reset(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.t = t;
        self.t_prev = t;
        self.y.copy_from(y);
        sys.rhs(t, &self.y, &mut self.f0)?;
        self.cont[0].copy_from(y);
        for c in self.cont.iter_mut().skip(1) {
            c.fill(0.0);
        }
        self.first = true;
        self.reject = false;
        self.h_old = 0.0;
        self.hacc = 0.0;
        self.erracc = 1e-2;
        // A kept Jacobian is only a first guess at the new point.
        self.caljac = false;
        Ok(())
    }

    fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        // f0 enters the error estimate; the Jacobian, the factorization, the step-size history
        // and the extrapolated starting values are kept (Newton corrects the latter).
        sys.rhs(self.t, &self.y, &mut self.f0)
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let h = step.h;
        self.update_scale();
        self.use_residual = self.residual_supported && self.forward_steps_left == 0;
        self.starting_values(h);
        if !self.prepare_linear_systems(sys, h)? {
            self.reject = true;
            return Ok(StepOutcome::rejected(
                RejectReason::SingularMatrix,
                None,
                Some(0.5 * h),
            ));
        }
        let newt = match self.newton(sys, h)? {
            Newton::Converged { iterations } => iterations,
            Newton::Rejected(outcome) => return Ok(outcome),
        };
        let err = self.error_estimate(sys, h)?;
        let (quot, hnew) = self.step_size_ratio(h, newt, err);
        if err < 1.0 || self.accept_all {
            self.accept(sys, step, err, quot, hnew)
        } else {
            let suggested = if self.first { 0.1 * h } else { hnew };
            self.reject = true;
            if !self.caljac {
                self.jac_valid = false;
            }
            Ok(StepOutcome::rejected(
                RejectReason::ErrorTooLarge,
                Some(err),
                Some(suggested),
            ))
        }
    }

    fn t(&self) -> f64 {
        self.t
    }
    fn y(&self) -> &DVector<f64> {
        &self.y
    }
    fn dense_output(&self, t: f64, out: &mut DVector<f64>) -> bool {
        let h = self.t - self.t_prev;
        if h == 0.0 {
            out.copy_from(&self.y);
            return true;
        }
        let s = (t - self.t) / h;
        let k = &self.k;
        for i in 0..self.n {
            out[i] = self.cont[0][i]
                + s * (self.cont[1][i]
                    + (s - k.c2m1) * (self.cont[2][i] + (s - k.c1m1) * self.cont[3][i]));
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// T⁻¹·A⁻¹·T must be diag(γ̂, [[α̂, −β̂], [β̂, α̂]]) and T·T⁻¹ = I (checks the typed constants).
    #[test]
    fn transformation_diagonalizes_inverse_radau_matrix() {
        let a = DMatrix::from_fn(3, 3, |i, j| radau_iia_matrix()[i][j]);
        let t = DMatrix::from_fn(3, 3, |i, j| T[i][j]);
        let ti = DMatrix::from_fn(3, 3, |i, j| TI[i][j]);
        let id = &t * &ti;
        assert!((id - DMatrix::<f64>::identity(3, 3)).abs().max() < 1e-14);
        let ainv = a.try_inverse().unwrap();
        let l = &ti * ainv * &t;
        let (g, al, be) = radau_eigenvalues();
        let expect = DMatrix::from_row_slice(3, 3, &[g, 0.0, 0.0, 0.0, al, -be, 0.0, be, al]);
        assert!((l - expect).abs().max() < 1e-12);
    }
}
