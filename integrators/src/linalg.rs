//! Dense LU factorization with partial pivoting, in place in a buffer allocated once.
//!
//! The implicit methods factorize an iteration matrix of fixed size at almost every step;
//! nalgebra's `LU::new` takes its matrix by value and allocates the permutation each time. This
//! one keeps the matrix and the pivots in the struct and works for real and complex entries (the
//! RADAU5 complex system). Pivots are chosen by the 1-norm |re| + |im| as LAPACK's `zgetrf`
//! does.
//!
//! From [`LuScalar::FAER_FROM_DIM`] on (24 complex, 48 real) the factorization is faer's
//! (`lu_in_place`, partial pivoting, sequential, its scratch allocated with the struct); below,
//! and for every solve, it is the column-oriented kernel here, which skips the zero entries a
//! tree's matrices have. Measured on radau5's reduced iteration matrices at h = 5 ms of three
//! robots (`cargo bench --bench linalg`, criterion's estimate) and, between them, on dense
//! matrices (the minimum of 200 interleaved rounds of each kernel), factorization times:
//!
//! | n | complex: here / faer | real: here / faer |
//! | --- | --- | --- |
//! | 18 (paper robot) | 2.34 / 4.33 µs | 1.02 / 3.30 µs |
//! | 20 (UR5, flexible links) | 2.79 / 4.36 µs | 1.31 / 2.91 µs |
//! | 24 (dense) | 5.78 / 3.55 µs | 1.82 / 2.48 µs |
//! | 30 (dense) | 10.6 / 5.77 µs | 3.17 / 3.76 µs |
//! | 38 (dense) | 21.6 / 10.5 µs | 5.90 / 6.22 µs |
//! | 46 (dense) | 36.0 / 15.6 µs | 9.72 / 9.12 µs |
//! | 70 (paper robot, 16 modes per direction) | 126 / 67 µs | 41.8 / 35.2 µs |
//!
//! On the robots' matrices this kernel gains from their zeros (faer's complex factorization is
//! 1.3× faster than it on a dense 18 × 18, 1.9× slower on the paper robot's). faer's solves for
//! one right-hand side were slower up to 20 coordinates (0.37 / 0.65 µs real, 0.62 / 1.01 µs
//! complex at 18) and mixed at 70 (real 2.2 / 3.4 µs, complex 6.7 / 4.6 µs), so the solve stays
//! here, with faer's row permutation turned into the same transpositions. Whole runs (the
//! fall of the chart over 1 s, best of 11 interleaved): 8 modes per direction (38 coordinates,
//! faer's complex factorization) 28.3 → 26.8 ms, 16 modes (70, both) 179.2 → 176.8 ms. faer
//! picks its SIMD kernels at run time, so on another CPU a factorization from these dimensions on
//! may round differently.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use nalgebra::{Complex, ComplexField, DMatrix};

mod sealed {
    pub trait Sealed {}
    impl Sealed for f64 {}
    impl Sealed for nalgebra::Complex<f64> {}
}

/// The entries [`DenseLu`] factors: `f64` and `Complex<f64>`.
pub trait LuScalar:
    ComplexField<RealField = f64> + faer::traits::ComplexField + Copy + sealed::Sealed
{
    /// The dimension from which [`DenseLu::factorize`] uses faer's factorization (measured: the
    /// module docs).
    const FAER_FROM_DIM: usize;
}

impl LuScalar for f64 {
    const FAER_FROM_DIM: usize = 48;
}

impl LuScalar for Complex<f64> {
    const FAER_FROM_DIM: usize = 24;
}

/// Which factorization a [`DenseLu`] runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LuKernel {
    /// The column-oriented kernel of this module (skips zero entries).
    Columns,
    /// faer's `lu_in_place` (partial pivoting, sequential).
    Faer,
}

/// faer's permutation outputs and scratch, allocated once.
struct FaerWork {
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    row_at: Vec<usize>,
    req: StackReq,
    stack: MemBuffer,
}

impl FaerWork {
    fn new<T: LuScalar>(n: usize) -> Self {
        let req = faer::linalg::lu::partial_pivoting::factor::lu_in_place_scratch::<usize, T>(
            n,
            n,
            faer::Par::Seq,
            Default::default(),
        );
        Self {
            perm: vec![0; n],
            perm_inv: vec![0; n],
            row_at: vec![0; n],
            req,
            stack: MemBuffer::new(req),
        }
    }
}

impl Clone for FaerWork {
    fn clone(&self) -> Self {
        Self {
            perm: self.perm.clone(),
            perm_inv: self.perm_inv.clone(),
            row_at: self.row_at.clone(),
            req: self.req,
            stack: MemBuffer::new(self.req),
        }
    }
}

impl std::fmt::Debug for FaerWork {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FaerWork")
            .field("perm", &self.perm)
            .finish_non_exhaustive()
    }
}

/// An n × n LU factorization P·A = L·U stored in place (unit lower L below the diagonal, U on
/// and above it).
#[derive(Debug, Clone)]
pub struct DenseLu<T: LuScalar> {
    a: DMatrix<T>,
    piv: Vec<usize>,
    ok: bool,
    /// faer's work arrays, from [`LuScalar::FAER_FROM_DIM`] on.
    faer: Option<FaerWork>,
}

impl<T: LuScalar> Default for DenseLu<T> {
    /// An empty (0 × 0) factorization; size it with [`DenseLu::new`].
    fn default() -> Self {
        Self::new(0)
    }
}

impl<T: LuScalar> DenseLu<T> {
    /// Buffers for an n × n matrix (the only allocation), with faer's factorization from
    /// [`LuScalar::FAER_FROM_DIM`] on and the kernel of this module below.
    pub fn new(n: usize) -> Self {
        let kernel = if n >= T::FAER_FROM_DIM {
            LuKernel::Faer
        } else {
            LuKernel::Columns
        };
        Self::with_kernel(n, kernel)
    }

    /// Buffers for an n × n matrix factored by `kernel` (for comparisons: `benches/linalg.rs`).
    pub fn with_kernel(n: usize, kernel: LuKernel) -> Self {
        Self {
            a: DMatrix::from_element(n, n, T::zero()),
            piv: vec![0; n],
            ok: false,
            faer: (kernel == LuKernel::Faer).then(|| FaerWork::new::<T>(n)),
        }
    }

    /// Dimension n.
    pub fn dim(&self) -> usize {
        self.piv.len()
    }

    /// The matrix to be factorized: fill it, then call [`DenseLu::factorize`].
    pub fn matrix_mut(&mut self) -> &mut DMatrix<T> {
        self.ok = false;
        &mut self.a
    }

    /// Factorizes the matrix in place. Returns false if it is singular (an exactly zero pivot)
    /// or has a non-finite entry; [`DenseLu::solve_in_place`] must not be used then.
    pub fn factorize(&mut self) -> bool {
        let n = self.dim();
        self.ok = false;
        if self.faer.is_some() {
            return self.factorize_faer();
        }
        for k in 0..n {
            // Pivot: the largest |re| + |im| in column k at or below the diagonal.
            let mut p = k;
            let mut best = self.a[(k, k)].norm1();
            for i in k + 1..n {
                let v = self.a[(i, k)].norm1();
                if v > best {
                    best = v;
                    p = i;
                }
            }
            if !(best > 0.0) || !best.is_finite() {
                return false;
            }
            self.piv[k] = p;
            if p != k {
                self.a.swap_rows(k, p);
            }
            let a = self.a.as_mut_slice();
            let inv = T::one() / a[k + k * n];
            for x in &mut a[k * n + k + 1..(k + 1) * n] {
                *x *= inv;
            }
            // The trailing columns: a[k+1.., j] −= a[k+1.., k]·a[k, j] (contiguous slices).
            let (left, right) = a.split_at_mut((k + 1) * n);
            let col_k = &left[k * n + k + 1..];
            for col_j in right.chunks_exact_mut(n) {
                let akj = col_j[k];
                if akj == T::zero() {
                    continue;
                }
                for (x, &l) in col_j[k + 1..].iter_mut().zip(col_k) {
                    *x -= l * akj;
                }
            }
        }
        self.ok = true;
        true
    }

    /// [`DenseLu::factorize`] by faer's `lu_in_place`, its row permutation turned into the
    /// transpositions of `piv` (so that [`DenseLu::solve_in_place`] is the same for both).
    fn factorize_faer(&mut self) -> bool {
        let n = self.dim();
        let Some(w) = self.faer.as_mut() else {
            return false;
        };
        // faer neither stops at a zero pivot nor checks the entries: non-finite input is
        // refused here, a zero or non-finite pivot after.
        if !self.a.iter().all(|x| x.is_finite()) {
            return false;
        }
        let m = faer::MatMut::from_column_major_slice_mut(self.a.as_mut_slice(), n, n);
        faer::linalg::lu::partial_pivoting::factor::lu_in_place(
            m,
            &mut w.perm,
            &mut w.perm_inv,
            faer::Par::Seq,
            MemStack::new(&mut w.stack),
            Default::default(),
        );
        for k in 0..n {
            let d = self.a[(k, k)].norm1();
            if !(d > 0.0) || !d.is_finite() {
                return false;
            }
        }
        // Row k of P·A is row perm[k] of A. Swapping b[k] with b[piv[k]] for k = 0, 1, … must
        // bring b[perm[k]] to position k: track which original row sits where (perm_inv, no
        // longer needed, holds the positions).
        let (row_at, at) = (&mut w.row_at, &mut w.perm_inv);
        for (i, (r, a)) in row_at.iter_mut().zip(at.iter_mut()).enumerate() {
            (*r, *a) = (i, i);
        }
        for k in 0..n {
            let p = at[w.perm[k]];
            self.piv[k] = p;
            row_at.swap(k, p);
            at[row_at[k]] = k;
            at[row_at[p]] = p;
        }
        self.ok = true;
        true
    }

    /// Whether the last [`DenseLu::factorize`] succeeded.
    pub fn is_factorized(&self) -> bool {
        self.ok
    }

    /// Solves A·x = b in place (`b` becomes x). `b` has length n.
    ///
    /// # Panics
    /// If the matrix is not factorized or `b` has the wrong length (programming errors).
    pub fn solve_in_place(&self, b: &mut [T]) {
        assert!(
            self.ok,
            "DenseLu::solve_in_place before a successful factorize"
        );
        let n = self.dim();
        assert_eq!(b.len(), n, "DenseLu::solve_in_place: wrong length");
        for k in 0..n {
            let p = self.piv[k];
            if p != k {
                b.swap(k, p);
            }
        }
        let a = self.a.as_slice();
        // L y = P b (unit diagonal), column oriented.
        for (j, col) in a.chunks_exact(n).enumerate() {
            let (head, tail) = b.split_at_mut(j + 1);
            let bj = head[j];
            if bj != T::zero() {
                for (x, &l) in tail.iter_mut().zip(&col[j + 1..]) {
                    *x -= l * bj;
                }
            }
        }
        // U x = y.
        for (j, col) in a.chunks_exact(n).enumerate().rev() {
            let (head, tail) = b.split_at_mut(j);
            tail[0] /= col[j];
            let bj = tail[0];
            if bj != T::zero() {
                for (x, &u) in head.iter_mut().zip(&col[..j]) {
                    *x -= u * bj;
                }
            }
        }
    }
}

/// Cholesky factorization A = L·Lᵀ of a symmetric positive definite n × n matrix, in place
/// (L in the lower triangle of `a`; the strict upper triangle is left as it was). Returns the
/// index of the first non-positive (or non-finite) pivot on failure.
pub fn cholesky_in_place(a: &mut DMatrix<f64>) -> Result<(), usize> {
    let n = a.nrows();
    cholesky_leading_in_place(a, n).map_err(|(j, _)| j)
}

/// Cholesky factorization of the leading `n × n` block of `a` in place (`n ≤ a.nrows()`; L in
/// its lower triangle, the rest of `a` untouched). Column-oriented (contiguous in the
/// column-major storage) and skipping zero entries of L, which a tree's mass matrix has many
/// of. On failure returns the index and the value of the first non-positive (or non-finite)
/// pivot. No allocation.
pub fn cholesky_leading_in_place(a: &mut DMatrix<f64>, n: usize) -> Result<(), (usize, f64)> {
    let stride = a.nrows();
    debug_assert!(n <= stride && n <= a.ncols());
    let s = a.as_mut_slice();
    for j in 0..n {
        // a[j..n, j] −= L[j..n, 0..j]·L[j, 0..j]ᵀ, column by column.
        let (left, right) = s.split_at_mut(j * stride);
        let col_j = &mut right[j..n];
        for k in 0..j {
            let ljk = left[j + k * stride];
            if ljk != 0.0 {
                let col_k = &left[k * stride + j..k * stride + n];
                for (x, &lk) in col_j.iter_mut().zip(col_k) {
                    *x -= lk * ljk;
                }
            }
        }
        let d = s[j + j * stride];
        if !(d > 0.0) || !d.is_finite() {
            return Err((j, d));
        }
        let d = d.sqrt();
        let col_j = &mut s[j * stride + j..j * stride + n];
        col_j[0] = d;
        let inv = 1.0 / d;
        for x in &mut col_j[1..] {
            *x *= inv;
        }
    }
    Ok(())
}

/// Solves L·Lᵀ·x = b in place for the factor of [`cholesky_in_place`].
pub fn cholesky_solve_in_place(l: &DMatrix<f64>, b: &mut [f64]) {
    cholesky_solve_leading(l, b)
}

/// How many reciprocal pivots [`cholesky_solve_leading`] keeps on the stack (beyond, it divides).
const RECIPROCAL_PIVOTS: usize = 64;

/// Solves L·Lᵀ·x = b in place with the leading `b.len()` block of the factor of
/// [`cholesky_leading_in_place`]. No allocation.
pub fn cholesky_solve_leading(l: &DMatrix<f64>, b: &mut [f64]) {
    let n = b.len();
    let stride = l.nrows();
    let s = l.as_slice();
    // The reciprocal pivots first, while nothing waits on them: the substitutions below then
    // multiply, and their chains of dependent steps carry no division.
    let mut inv = [0.0; RECIPROCAL_PIVOTS];
    let inv = &mut inv[..n.min(RECIPROCAL_PIVOTS)];
    for (j, x) in inv.iter_mut().enumerate() {
        *x = 1.0 / s[j * stride + j];
    }
    let pivot = |j: usize, x: f64| -> f64 {
        match inv.get(j) {
            Some(r) => x * r,
            None => x / s[j * stride + j],
        }
    };
    for j in 0..n {
        let col = &s[j * stride + j..j * stride + n];
        b[j] = pivot(j, b[j]);
        let bj = b[j];
        if bj != 0.0 {
            for (x, &c) in b[j + 1..n].iter_mut().zip(&col[1..]) {
                *x -= c * bj;
            }
        }
    }
    for j in (0..n).rev() {
        let col = &s[j * stride + j..j * stride + n];
        let mut x = b[j];
        for (&bi, &c) in b[j + 1..n].iter().zip(&col[1..]) {
            x -= c * bi;
        }
        b[j] = pivot(j, x);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Complex, DVector};

    /// A·x = b for a pivoting-heavy real matrix (zero leading entry) matches nalgebra's LU.
    #[test]
    fn real_solve_matches_nalgebra() {
        let n = 7;
        let a = DMatrix::from_fn(n, n, |i, j| {
            if i == j && i == 0 {
                0.0
            } else {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 }
            }
        });
        let b = DVector::from_fn(n, |i, _| (i as f64).sin());
        let mut lu = DenseLu::<f64>::new(n);
        lu.matrix_mut().copy_from(&a);
        assert!(lu.factorize());
        let mut x = b.clone();
        lu.solve_in_place(x.as_mut_slice());
        let r = &a * &x - &b;
        assert!(r.amax() < 1e-12, "residual {}", r.amax());
        let xr = a.lu().solve(&b).unwrap();
        assert!((x - xr).amax() < 1e-12);
    }

    /// The complex shifted system (α + iβ)·I − J of RADAU5.
    #[test]
    fn complex_solve_has_small_residual() {
        let n = 6;
        let j = DMatrix::from_fn(n, n, |i, k| ((i + 2 * k) as f64).cos() * 3.0);
        let a = DMatrix::from_fn(n, n, |i, k| {
            Complex::new(-j[(i, k)], 0.0)
                + if i == k {
                    Complex::new(2.0, 1.5)
                } else {
                    Complex::new(0.0, 0.0)
                }
        });
        let b = DVector::from_fn(n, |i, _| Complex::new(i as f64, 1.0 - i as f64));
        let mut lu = DenseLu::<Complex<f64>>::new(n);
        lu.matrix_mut().copy_from(&a);
        assert!(lu.factorize());
        let mut x = b.clone();
        lu.solve_in_place(x.as_mut_slice());
        let r = &a * &x - &b;
        assert!(r.iter().all(|z| z.norm() < 1e-12));
    }

    /// A pivoting-heavy matrix of dimension `n` (zero leading entry, rows out of order).
    fn pivoting(n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(n, n, |i, j| {
            if i == j && i == 0 {
                0.0
            } else {
                ((i * 7 + j * 3) % 11) as f64 - 5.0 + if i == j { 0.5 } else { 0.0 }
            }
        })
    }

    /// `x` of A·x = b by a `DenseLu` on faer's path, with its largest residual.
    fn faer_solve<T: LuScalar>(a: &DMatrix<T>, b: &DVector<T>) -> (DVector<T>, f64) {
        let mut lu = DenseLu::<T>::new(a.nrows());
        assert!(lu.faer.is_some(), "n {} is on faer's path", a.nrows());
        lu.matrix_mut().copy_from(a);
        assert!(lu.factorize());
        let mut x = b.clone();
        lu.solve_in_place(x.as_mut_slice());
        let r = a * &x - b;
        (x, r.iter().map(|z| z.modulus()).fold(0.0, f64::max))
    }

    /// From `FAER_FROM_DIM` on the factorization is faer's and the solve ours, through the
    /// transpositions made from faer's permutation: A·x = b to rounding, real and complex, and
    /// the same x as nalgebra's LU.
    #[test]
    fn faer_factorization_solves_as_nalgebra() {
        for n in [f64::FAER_FROM_DIM, f64::FAER_FROM_DIM + 5] {
            let a = pivoting(n);
            let b = DVector::from_fn(n, |i, _| (i as f64).sin());
            let (x, r) = faer_solve(&a, &b);
            assert!(r < 1e-11, "n {n}: residual {r}");
            let xr = a.clone().lu().solve(&b).unwrap();
            assert!((&x - xr).amax() < 1e-10 * x.amax());
        }
        let n = Complex::<f64>::FAER_FROM_DIM + 3;
        let re = pivoting(n);
        let a = DMatrix::from_fn(n, n, |i, k| {
            Complex::new(re[(i, k)], ((i + 2 * k) as f64).cos())
        });
        let b = DVector::from_fn(n, |i, _| Complex::new(i as f64, 1.0 - i as f64));
        let (_, r) = faer_solve(&a, &b);
        assert!(r < 1e-10, "complex residual {r}");
        // Below the crossover: our kernel.
        assert!(DenseLu::<Complex<f64>>::new(n - 4).faer.is_none());
    }

    /// On faer's path too a singular or non-finite matrix is reported.
    #[test]
    fn faer_factorization_reports_singular_and_non_finite() {
        let n = f64::FAER_FROM_DIM;
        let mut a = pivoting(n);
        let row = a.row(3).into_owned();
        a.set_row(7, &row);
        let mut lu = DenseLu::<f64>::new(n);
        lu.matrix_mut().copy_from(&a);
        assert!(!lu.factorize());
        assert!(!lu.is_factorized());
        let mut a = pivoting(n);
        a[(n - 1, 2)] = f64::NAN;
        lu.matrix_mut().copy_from(&a);
        assert!(!lu.factorize());
    }

    /// A singular matrix is reported, not divided by zero.
    #[test]
    fn singular_is_reported() {
        let mut lu = DenseLu::<f64>::new(3);
        lu.matrix_mut().copy_from(&DMatrix::from_row_slice(
            3,
            3,
            &[1., 2., 3., 2., 4., 6., 0., 1., 1.],
        ));
        assert!(!lu.factorize());
        assert!(!lu.is_factorized());
    }

    /// L·Lᵀ·x = b for a symmetric positive definite matrix.
    #[test]
    fn cholesky_solves_spd_system() {
        let n = 9;
        let b0 = DMatrix::from_fn(n, n, |i, j| ((i * 5 + j * 2) % 7) as f64 - 3.0);
        let a = &b0 * b0.transpose() + DMatrix::<f64>::identity(n, n) * 0.3;
        let rhs = DVector::from_fn(n, |i, _| 1.0 + i as f64);
        let mut l = a.clone();
        cholesky_in_place(&mut l).unwrap();
        let mut x = rhs.clone();
        cholesky_solve_in_place(&l, x.as_mut_slice());
        assert!((&a * &x - &rhs).amax() < 1e-10);
        let mut bad = a.clone();
        bad[(4, 4)] = -1e6;
        assert_eq!(cholesky_in_place(&mut bad), Err(4));
    }
}
