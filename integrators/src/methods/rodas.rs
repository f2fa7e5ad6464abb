//! RODAS: the stiffly accurate Rosenbrock method of order 4(3) with six stages of Hairer &
//! Wanner (*Solving ODEs II*, §VI.4; coefficient set 1 of their code RODAS). Each step uses the
//! Jacobian at the step start (evaluated once per accepted step, reused after rejections) and one
//! LU factorization of (1/(γh))·I − J per step size. The error estimate is the last stage k₆
//! (embedded order 3). Dense output: cubic Hermite with the end-point derivatives (f at the new
//! point is the first stage of the next step, so it costs nothing extra).

use nalgebra::{DMatrix, DVector};

use crate::error::IntegratorError;
use crate::integrator::{
    check_tolerances, hermite, Integrator, MethodInfo, RejectReason, Step, StepOutcome, Tolerances,
};
use crate::linalg::DenseLu;
use crate::system::SystemHandle;

const GAMMA: f64 = 0.25;
const C: [f64; 6] = [0.0, 0.386, 0.21, 0.63, 1.0, 1.0];
const D: [f64; 6] = [0.25, -0.1043, 0.1035, -0.362_000_000_000_002_3e-1, 0.0, 0.0];
// a_ij (stage argument Y_i = y + Σ a_ij k_j); row 6 is row 5 plus k5.
const A: [[f64; 5]; 6] = [
    [0.0; 5],
    [1.544, 0.0, 0.0, 0.0, 0.0],
    [
        0.946_678_528_081_582_6,
        0.255_701_169_898_328_4,
        0.0,
        0.0,
        0.0,
    ],
    [
        3.314_825_187_068_521,
        2.896_124_015_972_201,
        0.998_641_913_997_781_7,
        0.0,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        0.0,
    ],
    [
        1.221_224_509_226_641,
        6.019_134_481_288_629,
        12.537_083_329_320_87,
        -0.687_886_036_105_895,
        1.0,
    ],
];
// c_ij (terms (c_ij/h)·k_j on the right-hand side of stage i).
const CC: [[f64; 5]; 6] = [
    [0.0; 5],
    [-5.6688, 0.0, 0.0, 0.0, 0.0],
    [
        -2.430_093_356_833_875,
        -0.206_359_915_709_191_5,
        0.0,
        0.0,
        0.0,
    ],
    [
        -0.107_352_905_815_137_5,
        -9.594_562_251_023_355,
        -20.470_286_148_096_16,
        0.0,
        0.0,
    ],
    [
        7.496_443_313_967_647,
        -10.246_804_314_643_52,
        -33.999_903_528_199_05,
        11.708_908_932_061_6,
        0.0,
    ],
    [
        8.083_246_795_921_522,
        -7.981_132_988_064_893,
        -31.521_594_328_743_71,
        16.319_305_431_231_36,
        -6.058_818_238_834_054,
    ],
];

/// RODAS 4(3) (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct Rodas {
    t: f64,
    t_prev: f64,
    y: DVector<f64>,
    y_prev: DVector<f64>,
    f0: DVector<f64>,
    f0_prev: DVector<f64>,
    ft: DVector<f64>,
    k: [DVector<f64>; 6],
    ys: DVector<f64>,
    fs: DVector<f64>,
    jac: DMatrix<f64>,
    jac_current: bool,
    lu: DenseLu<f64>,
    lu_valid: bool,
    lu_h: f64,
    tol: Option<Tolerances>,
}

impl Rodas {
    /// A new, uninitialized RODAS.
    pub fn new() -> Self {
        Self::default()
    }
}

impl Integrator for Rodas {
    fn info(&self) -> MethodInfo {
        super::Method::Rodas.info()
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
        self.tol = Some(tol.clone());
        for v in [
            &mut self.y,
            &mut self.y_prev,
            &mut self.f0,
            &mut self.f0_prev,
            &mut self.ft,
            &mut self.ys,
            &mut self.fs,
        ] {
            *v = DVector::zeros(n);
        }
        for k in self.k.iter_mut() {
            *k = DVector::zeros(n);
        }
        self.jac = DMatrix::zeros(n, n);
        self.lu = DenseLu::new(n);
        self.lu_valid = false;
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
        self.y_prev.copy_from(y);
        sys.rhs(t, &self.y, &mut self.f0)?;
        self.f0_prev.copy_from(&self.f0);
        self.jac_current = false;
        Ok(())
    }

    fn input_changed(&mut self, sys: &mut SystemHandle<'_>) -> Result<(), IntegratorError> {
        sys.rhs(self.t, &self.y, &mut self.f0)?;
        // f_t (by differences in t) depends on the input: evaluate it again.
        self.jac_current = false;
        Ok(())
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let n = self.y.len();
        let (t, h) = (self.t, step.h);
        if !self.jac_current {
            sys.jacobian_exact(t, &self.y, Some(&self.f0), &mut self.jac)?;
            sys.time_derivative(t, &self.y, &self.f0, &mut self.ft)?;
            self.jac_current = true;
            self.lu_valid = false;
        }
        if !self.lu_valid || self.lu_h != h {
            let fac = 1.0 / (GAMMA * h);
            let m = self.lu.matrix_mut();
            for j in 0..n {
                for i in 0..n {
                    m[(i, j)] = -self.jac[(i, j)];
                }
                m[(j, j)] += fac;
            }
            sys.stats.factorizations += 1;
            if !self.lu.factorize() {
                self.lu_valid = false;
                return Ok(StepOutcome::rejected(
                    RejectReason::SingularMatrix,
                    None,
                    Some(0.5 * h),
                ));
            }
            self.lu_valid = true;
            self.lu_h = h;
        }
        for s in 0..6 {
            if s == 0 {
                self.fs.copy_from(&self.f0);
            } else {
                for i in 0..n {
                    let mut acc = self.y[i];
                    for j in 0..s {
                        acc += A[s][j] * self.k[j][i];
                    }
                    self.ys[i] = acc;
                }
                sys.rhs(t + C[s] * h, &self.ys, &mut self.fs)?;
            }
            let (done, rest) = self.k.split_at_mut(s);
            let ks = &mut rest[0];
            for i in 0..n {
                let mut acc = self.fs[i] + h * D[s] * self.ft[i];
                for (j, kj) in done.iter().enumerate() {
                    acc += CC[s][j] / h * kj[i];
                }
                ks[i] = acc;
            }
            sys.stats.linear_solves += 1;
            self.lu.solve_in_place(ks.as_mut_slice());
        }
        // y_new = Y6 + k6, Y6 = y + Σ a6j k_j.
        for i in 0..n {
            let mut acc = self.y[i];
            for j in 0..5 {
                acc += A[5][j] * self.k[j][i];
            }
            self.ys[i] = acc + self.k[5][i];
        }
        let tol = self.tol.as_ref().expect("init called");
        let err = tol.norm(&self.k[5], &self.y, &self.ys);
        if (err.is_nan() || err > 1.0) && !tol.accept_all {
            return Ok(StepOutcome::rejected(
                RejectReason::ErrorTooLarge,
                Some(err),
                None,
            ));
        }
        self.y_prev.copy_from(&self.y);
        self.f0_prev.copy_from(&self.f0);
        self.y.copy_from(&self.ys);
        self.t_prev = t;
        self.t = step.t_end;
        if crate::integrator::first_non_finite(&self.y).is_none() {
            sys.rhs(self.t, &self.y, &mut self.f0)?;
        }
        self.jac_current = false;
        Ok(StepOutcome::accepted(Some(err), None))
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
        let th = (t - self.t_prev) / h;
        hermite(th, h, &self.y_prev, &self.f0_prev, &self.y, &self.f0, out);
        true
    }
}
