//! Static check, no integrator: a horizontal cantilever under a vertical dead load P at its tip
//! against the elastica (Bisshopp & Drucker, "Large deflection of cantilever beams", Q. Appl.
//! Math. 3, 1945).
//!
//! The elastica `EI θ″ = −P cos θ`, θ(0) = 0, θ′(L) = 0 (θ the slope angle), is solved here by
//! shooting on θ′(0) with RK4 (2000 steps, bisection to 1e-14): its tip deflections are
//! checked against Bisshopp & Drucker's table (α = PL²/EI = 1: δ_v/L = 0.30172,
//! δ_h/L = 0.05643). flexkane's static equilibrium (Newton on the modal coordinates of the
//! generalized forces at rest) with second-order kinematics: a vertical load does no work on the
//! axial foreshortening, so the transverse deflection is set by the bending energy alone, and
//! linear theory's `½∫EI w″²` would give α/3; the quartic correction of the exact curvature
//! (`κ² = w″² + (w′w″)² + …` of an inextensible curve) brings it to the elastica to the next
//! order. The table printed and the bounds asserted below say where that stops being enough.

mod common;

use common::*;
use flexkane::kane::{self, Data};
use flexkane::model::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

/// Elastica tip deflections (δ_v/L, δ_h/L) for the load parameter α = PL²/EI.
fn elastica(alpha: f64) -> (f64, f64) {
    // Non-dimensional: s ∈ [0, 1], θ″ = −α cos θ.
    let shoot = |k0: f64| -> (f64, f64, f64) {
        let n = 2000;
        let h = 1.0 / n as f64;
        let (mut th, mut k, mut x, mut y) = (0.0f64, k0, 0.0f64, 0.0f64);
        let f = |th: f64, k: f64| (k, -alpha * th.cos(), th.cos(), th.sin());
        for _ in 0..n {
            let a = f(th, k);
            let b = f(th + 0.5 * h * a.0, k + 0.5 * h * a.1);
            let c = f(th + 0.5 * h * b.0, k + 0.5 * h * b.1);
            let d = f(th + h * c.0, k + h * c.1);
            th += h / 6.0 * (a.0 + 2.0 * b.0 + 2.0 * c.0 + d.0);
            k += h / 6.0 * (a.1 + 2.0 * b.1 + 2.0 * c.1 + d.1);
            x += h / 6.0 * (a.2 + 2.0 * b.2 + 2.0 * c.2 + d.2);
            y += h / 6.0 * (a.3 + 2.0 * b.3 + 2.0 * c.3 + d.3);
        }
        (k, x, y)
    };
    // θ′(1) = 0; θ′(0) lies in (0, α].
    let (mut lo, mut hi) = (0.0, alpha);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if shoot(mid).0 > 0.0 {
            hi = mid;
        } else {
            lo = mid;
        }
        if hi - lo < 1e-14 {
            break;
        }
    }
    let (_, x, y) = shoot(0.5 * (lo + hi));
    (y, 1.0 - x)
}

/// Cantilever (L = 1, EI = 1, almost massless beam) on a held joint with a point mass at its tip;
/// gravity chosen so the tip load is `alpha`.
fn loaded_cantilever(alpha: f64, modes: usize) -> Model {
    let (l, ei, rho) = (1.0, 1.0, 1e-6);
    let mut b = ModelBuilder::new("elastica");
    b.gravity(Vector3::new(0.0, 0.0, -alpha));
    b.root("base", RigidInertia::zero());
    let beam = Beam::along_x(l, ei, rho, 0, modes);
    let modes_data = BeamModes::new(&beam, TipLoad::default());
    b.add_body(
        BodySpec::new(
            "beam",
            0,
            Joint::revolute("hold", at(0.0, 0.0, 0.0), Vector3::y()),
            line_mass_inertia(&beam, &modes_data),
        )
        .with_beam(Beam {
            mode_shape: ModeShape::ClampedMass,
            ..beam
        }),
    );
    let point = RigidInertia {
        mass: 1.0,
        com: Vector3::zeros(),
        inertia_com: Matrix3::zeros(),
    };
    b.add_body(BodySpec::new(
        "load",
        1,
        Joint::fixed("tip", at(l, 0.0, 0.0)),
        point,
    ));
    b.build().unwrap()
}

/// Static equilibrium of the modal coordinates (joint held at 0) by Newton's method.
fn static_tip(model: &Model) -> (f64, f64) {
    let n = model.dof();
    let modes: Vec<usize> = (0..n)
        .filter(|&i| matches!(model.coordinates.kinds[i], CoordKind::Mode { .. }))
        .collect();
    let mut data = Data::new(model);
    let zero = DVector::zeros(n);
    let mut q = DVector::zeros(n);
    let beam = model.bodies[1]
        .modes
        .as_ref()
        .expect("the cantilever is flexible");
    let shape_peak: Vec<f64> = beam
        .shapes
        .iter()
        .map(|s| {
            (0..=200)
                .map(|i| s.eval(beam.length * i as f64 / 200.0).0.abs())
                .fold(1.0, f64::max)
        })
        .collect();
    let residual = |data: &mut Data, q: &DVector<f64>| -> DVector<f64> {
        let f = kane::generalized_forces(model, data, q, &zero, &zero).unwrap();
        DVector::from_iterator(modes.len(), modes.iter().map(|&i| f[i]))
    };
    for _ in 0..50 {
        let r = residual(&mut data, &q);
        if r.norm() < 1e-13 {
            break;
        }
        let mut jac = DMatrix::zeros(modes.len(), modes.len());
        for (b, &j) in modes.iter().enumerate() {
            // A step of 1e-7 in the largest deflection the mode causes (the clamped-mass shapes
            // of a nearly massless beam under its tip load reach ~1e6 inside for a unit tip).
            let h = 1e-7 / shape_peak[b];
            let mut qp = q.clone();
            qp[j] += h;
            let rp = residual(&mut data, &qp);
            qp[j] -= 2.0 * h;
            let rm = residual(&mut data, &qp);
            jac.set_column(b, &((rp - rm) / (2.0 * h)));
        }
        let dx = jac.lu().solve(&(-r)).expect("regular tangent");
        for (a, &i) in modes.iter().enumerate() {
            q[i] += dx[a];
        }
    }
    let tip = kane::tip_deflections(model, &q).unwrap().next().unwrap();
    (-tip.displacement_beam.z, -tip.displacement_beam.x)
}

#[test]
fn the_elastica_solver_reproduces_bisshopp_drucker() {
    let (v, h) = elastica(1.0);
    assert!((v - 0.30172).abs() < 2e-5, "δv/L {v}");
    assert!((h - 0.05643).abs() < 2e-5, "δh/L {h}");
}

#[test]
fn second_order_cantilever_against_the_elastica() {
    println!("| α = PL²/EI | elastica δv/L | flexkane δv/L | error | elastica δh/L | flexkane δh/L | error |");
    let mut rows = Vec::new();
    for alpha in [0.15, 0.3, 0.45, 0.6, 1.0] {
        let (ev, eh) = elastica(alpha);
        let (fv, fh) = static_tip(&loaded_cantilever(alpha, 3));
        let (errv, errh) = ((fv - ev) / ev, (fh - eh) / eh);
        println!(
            "| {alpha} | {ev:.5} | {fv:.5} | {:+.2} % | {eh:.5} | {fh:.5} | {:+.2} % |",
            100.0 * errv,
            100.0 * errh
        );
        rows.push((alpha, ev, errv, errh));
    }
    // Without the curvature correction the transverse deflection would be linear theory's
    // α/3 (+1.0 % at 10 % deflection, +4.0 % at 20 %, +10.5 % at 30 %). With it the error is one
    // order higher: below 0.1 % up to 10 % deflection (α = 0.3), below 1 % at 20 % (α = 0.6).
    for &(alpha, ev, errv, errh) in &rows {
        let linear = (alpha / 3.0 - ev) / ev;
        assert!(
            errv.abs() < linear.abs() / 3.0,
            "α {alpha}: {errv} vs linear {linear}"
        );
        if alpha <= 0.3 {
            assert!(
                errv.abs() < 1e-3 && errh.abs() < 1e-2,
                "α {alpha}: {errv} {errh}"
            );
        }
        if alpha <= 0.6 {
            assert!(
                errv.abs() < 1e-2 && errh.abs() < 3e-2,
                "α {alpha}: {errv} {errh}"
            );
        }
    }
}
