//! flexkane's dense kernels (`flexkane_integrators::linalg`) against faer's, on the matrices the
//! integrators factor: radau5's two reduced iteration matrices at h = 5 ms,
//! `E_γ = γ̂/h·M + C + K·h/γ̂` (real) and `E_αβ = c·M + C + K/c` with `c = (α̂ + iβ̂)/h`
//! (complex), and the mass matrix `M` itself (Cholesky, the composite forward dynamics). `M`,
//! `K` and `C` are the robot's at a state away from rest (the tangents are the linear-elastic
//! ones radau5 uses). Models: the paper robot with the defaults (18 coordinates), the UR5 with
//! flexible links (20) and the paper robot from its files with 16 modes per direction (70).
//!
//! Per model and kernel, `ours` and `faer`: for the LU, `DenseLu` with its column kernel and
//! with faer's `lu_in_place` (`LuKernel`; partial pivoting, sequential, scratch allocated once;
//! the latter includes turning faer's permutation into transpositions), and the solve for one
//! right-hand side by `DenseLu` and by faer's own; for the Cholesky factor of `M`, ours and
//! faer's `cholesky_in_place` and their solves. Each factors a fresh copy of the matrix in
//! every iteration (the copy is in both times). The solutions are checked to agree before
//! timing.
//!
//! What these numbers decided (`flexkane_integrators::linalg`'s docs): `DenseLu` takes faer's
//! factorization from 24 (complex) and 48 (real) coordinates on, its own below and for every
//! solve; the Cholesky kernel stays flexkane's (as fast at 18–54 coordinates, its solve faster
//! at every size; from 32 coordinates on the forward dynamics is the articulated-body recursion
//! anyway).
#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{criterion_group, criterion_main, Criterion};
use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::{MatMut, MatRef, Par};
use flexkane::sim::RobotSystem;
use flexkane_integrators::linalg::{
    cholesky_leading_in_place, cholesky_solve_leading, DenseLu, LuKernel, LuScalar,
};
use flexkane_integrators::system::SystemHandle;
use nalgebra::{Complex, DMatrix, DVector};
use std::hint::black_box;

/// RADAU5's transformed eigenvalues `(γ̂, α̂, β̂)` of A⁻¹ (Hairer's `u1`, `alph`, `beta`).
fn radau_shifts() -> (f64, f64, f64) {
    let (st9, st81) = (9f64.cbrt(), 81f64.cbrt());
    let u1 = 30.0 / (6.0 + st81 - st9);
    let alph = (12.0 - st81 + st9) / 60.0;
    let beta = (st81 + st9) * 3f64.sqrt() / 60.0;
    let cno = alph * alph + beta * beta;
    (u1, alph / cno, beta / cno)
}

/// `M`, `K`, `C` of `model` at a state away from rest.
fn matrices(model: &flexkane::model::Model) -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
    let n = model.dof();
    let y = DVector::from_fn(2 * n, |i, _| 1e-2 * (0.3 + 0.7 * ((i as f64) * 1.3).sin()));
    let (q, v) = (y.rows(0, n).into_owned(), y.rows(n, n).into_owned());
    let mut system = RobotSystem::new(model);
    let mut handle = SystemHandle::second_order(&mut system);
    let (mut m, mut k, mut c) = (
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
        DMatrix::zeros(n, n),
    );
    handle
        .mass_matrix(0.0, &q, &mut m)
        .expect("M at the bench state");
    handle
        .tangents(0.0, &q, &v, &mut k, &mut c)
        .expect("tangents at the bench state");
    (m, k, c)
}

/// The largest difference between two solutions, relative to the largest entry.
fn differ<T: nalgebra::ComplexField<RealField = f64> + Copy>(a: &[T], b: &[T]) -> f64 {
    let scale = a.iter().map(|x| x.modulus()).fold(0.0, f64::max);
    let d = a
        .iter()
        .zip(b)
        .map(|(x, y)| (*x - *y).modulus())
        .fold(0.0, f64::max);
    d / scale
}

/// ours and faer's LU (factorization, then one solve) of `a`.
fn lu_pair<T>(c: &mut Criterion, group: &str, a: &DMatrix<T>)
where
    T: LuScalar,
{
    let n = a.nrows();
    let rhs: Vec<T> = (0..n)
        .map(|i| T::from_real((i as f64 * 0.7).sin() + 0.1))
        .collect();
    let mut ours = DenseLu::<T>::with_kernel(n, LuKernel::Columns);
    let mut faer_lu = DenseLu::<T>::with_kernel(n, LuKernel::Faer);
    for lu in [&mut ours, &mut faer_lu] {
        lu.matrix_mut().copy_from(a);
        assert!(lu.factorize(), "{group}: singular");
    }
    // faer's own solve, from a factorization by faer's `lu_in_place` directly.
    let mut fa = a.clone();
    let (mut perm, mut perm_inv) = (vec![0usize; n], vec![0usize; n]);
    let req = faer::linalg::lu::partial_pivoting::factor::lu_in_place_scratch::<usize, T>(
        n,
        n,
        Par::Seq,
        Default::default(),
    )
    .or(
        faer::linalg::lu::partial_pivoting::solve::solve_in_place_scratch::<usize, T>(
            n,
            1,
            Par::Seq,
        ),
    );
    let mut buf = MemBuffer::new(req);
    faer::linalg::lu::partial_pivoting::factor::lu_in_place(
        MatMut::from_column_major_slice_mut(fa.as_mut_slice(), n, n),
        &mut perm,
        &mut perm_inv,
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    );
    let mut solve_faer = |x: &mut [T]| {
        let lu = MatRef::from_column_major_slice(fa.as_slice(), n, n);
        let p = faer::perm::PermRef::new_checked(&perm, &perm_inv, n);
        let x = MatMut::from_column_major_slice_mut(x, n, 1);
        faer::linalg::lu::partial_pivoting::solve::solve_in_place(
            lu,
            lu,
            p,
            x,
            Par::Seq,
            MemStack::new(&mut buf),
        );
    };
    let (mut x1, mut x2, mut x3) = (rhs.clone(), rhs.clone(), rhs.clone());
    ours.solve_in_place(&mut x1);
    faer_lu.solve_in_place(&mut x2);
    solve_faer(&mut x3);
    for (what, x) in [("DenseLu on faer's factors", &x2), ("faer's solve", &x3)] {
        let d = differ(&x1, x);
        assert!(d < 1e-10, "{group}: {what} differs by {d:e}");
    }

    let mut g = c.benchmark_group(group);
    for (name, lu) in [("factor/ours", &mut ours), ("factor/faer", &mut faer_lu)] {
        g.bench_function(name, |b| {
            b.iter(|| {
                lu.matrix_mut().copy_from(black_box(a));
                lu.factorize()
            })
        });
    }
    g.bench_function("solve/ours", |b| {
        b.iter(|| {
            x1.copy_from_slice(&rhs);
            ours.solve_in_place(black_box(&mut x1));
        })
    });
    g.bench_function("solve/faer", |b| {
        b.iter(|| {
            x3.copy_from_slice(&rhs);
            solve_faer(black_box(&mut x3));
        })
    });
    g.finish();
}

/// ours and faer's Cholesky (factorization, then one solve) of the SPD `a`.
fn cholesky_pair(c: &mut Criterion, group: &str, a: &DMatrix<f64>) {
    let n = a.nrows();
    let rhs: Vec<f64> = (0..n).map(|i| (i as f64 * 0.7).sin() + 0.1).collect();
    let mut ours = a.clone();
    cholesky_leading_in_place(&mut ours, n).expect("M positive definite");
    let mut fa = a.clone();
    let mut buf = MemBuffer::new(
        faer::linalg::cholesky::llt::factor::cholesky_in_place_scratch::<f64>(
            n,
            Par::Seq,
            Default::default(),
        ),
    );
    let mut nobuf = MemBuffer::new(StackReq::EMPTY);
    let mut factor_faer = |fa: &mut DMatrix<f64>| {
        fa.copy_from(a);
        let m = MatMut::from_column_major_slice_mut(fa.as_mut_slice(), n, n);
        faer::linalg::cholesky::llt::factor::cholesky_in_place(
            m,
            Default::default(),
            Par::Seq,
            MemStack::new(&mut buf),
            Default::default(),
        )
        .is_ok()
    };
    assert!(factor_faer(&mut fa));
    let mut solve_faer = |fa: &DMatrix<f64>, x: &mut [f64]| {
        let l = MatRef::from_column_major_slice(fa.as_slice(), n, n);
        faer::linalg::cholesky::llt::solve::solve_in_place(
            l,
            MatMut::from_column_major_slice_mut(x, n, 1),
            Par::Seq,
            MemStack::new(&mut nobuf),
        );
    };
    let (mut x1, mut x2) = (rhs.clone(), rhs.clone());
    cholesky_solve_leading(&ours, &mut x1);
    solve_faer(&fa, &mut x2);
    let d = differ(&x1, &x2);
    assert!(d < 1e-10, "{group}: the two solutions differ by {d:e}");

    let mut g = c.benchmark_group(group);
    g.bench_function("factor/ours", |b| {
        b.iter(|| {
            ours.copy_from(black_box(a));
            cholesky_leading_in_place(&mut ours, n).is_ok()
        })
    });
    g.bench_function("factor/faer", |b| {
        b.iter(|| factor_faer(black_box(&mut fa)))
    });
    g.bench_function("solve/ours", |b| {
        b.iter(|| {
            x1.copy_from_slice(&rhs);
            cholesky_solve_leading(&ours, black_box(&mut x1));
        })
    });
    g.bench_function("solve/faer", |b| {
        b.iter(|| {
            x2.copy_from_slice(&rhs);
            solve_faer(&fa, black_box(&mut x2));
        })
    });
    g.finish();
}

fn bench(c: &mut Criterion) {
    let (gamma, alpha, beta) = radau_shifts();
    let h = 5e-3;
    for (name, model) in [
        (
            "paper_defaults",
            common::bundled(
                "robots/paper/paper.urdf",
                Some("robots/paper/paper_flex_defaults.yaml"),
            ),
        ),
        (
            "ur5_flex_links",
            common::bundled(
                "robots/ur5_flex/ur5.urdf",
                Some("robots/ur5_flex/ur5_flex_links.yaml"),
            ),
        ),
        ("paper_files_16modes", common::paper_files_modes(16)),
    ] {
        let (m, k, cm) = matrices(&model);
        let n = m.nrows();
        let g = gamma / h;
        let real = &m * g + &cm + &k / g;
        let s = Complex::new(alpha / h, beta / h);
        let complex = DMatrix::from_fn(n, n, |i, j| {
            s * m[(i, j)] + Complex::from(cm[(i, j)]) + Complex::from(k[(i, j)]) / s
        });
        lu_pair(c, &format!("linalg/{name}_n{n}/lu_real"), &real);
        lu_pair(c, &format!("linalg/{name}_n{n}/lu_complex"), &complex);
        cholesky_pair(c, &format!("linalg/{name}_n{n}/cholesky_mass"), &m);
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
