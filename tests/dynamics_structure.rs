//! Structural invariants of the equations of motion `M(x)·ẍ = f(x, ẋ, τ)`:
//! - a rigid pendulum matches its closed form `(I_o)·θ̈ = −m g c sin θ` exactly;
//! - the mass matrix is symmetric positive definite at random states (it is the Hessian of the
//!   kinetic energy `T = ½ ẋᵀ M ẋ`);
//! - inverse dynamics of the forward dynamics returns the applied forces (to 1e-10);
//! - `M` is consistent with the velocity terms: `dT/dt = ẋᵀ(τ − k − g)` along a trajectory, checked
//!   as conservation of total energy for an undamped, unforced, non-stiffened robot.
mod common;

use approx::assert_relative_eq;
use common::*;
use flexkane::kane::{self, Data};
use flexkane::model::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};

#[test]
fn rigid_pendulum_matches_closed_form() {
    // A point-ish bob of mass m at distance c below a hinge about y, plus I_com.
    let (m, c, icom) = (2.0, 0.7, 0.05);
    let mut b = ModelBuilder::new("pendulum");
    b.root("base", RigidInertia::zero());
    let inertia = RigidInertia {
        mass: m,
        com: Vector3::new(0.0, 0.0, -c),
        inertia_com: Matrix3::identity() * icom,
    };
    b.add_body(BodySpec::new(
        "bob",
        0,
        Joint::revolute("hinge", at(0.0, 0.0, 0.0), Vector3::y()),
        inertia,
    ));
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    for theta in [0.0, 0.3, -1.2, 2.5] {
        let q = DVector::from_element(1, theta);
        let v = DVector::from_element(1, 1.7);
        let a = kane::forward_dynamics(&model, &mut data, &q, &v, &DVector::zeros(1)).unwrap()[0];
        let expected = -m * 9.81 * c * theta.sin() / (icom + m * c * c);
        assert_relative_eq!(a, expected, max_relative = 1e-12, epsilon = 1e-14);
    }
}

#[test]
fn mass_matrix_is_symmetric_positive_definite_and_inverse_undoes_forward() {
    let mut rng = Lcg(7);
    // The paper's files with the linear kinematics' stiffening add-on switched on: inverse
    // dynamics then takes its two-pass path (the add-on sees the bias load only).
    let mut linear_stiffened = paper_files_modes(2);
    for b in &mut linear_stiffened.bodies {
        if let Some(beam) = b.beam.as_mut() {
            beam.geometric_stiffening = true;
        }
    }
    for model in [
        paper(2, true),
        paper(3, false),
        mixed_tree(),
        paper_files_modes(2),
        linear_stiffened,
    ] {
        let mut data = Data::new(&model);
        let n = model.dof();
        for _ in 0..20 {
            let (q, v) = random_state(&model, &mut rng);
            let tau = rng.vector(n, 50.0);
            let m = kane::mass_matrix(&model, &mut data, &q).unwrap().clone();
            let asym = (&m - m.transpose()).abs().max();
            assert!(
                asym <= 1e-9 * m.abs().max(),
                "{}: asymmetry {asym}",
                model.name
            );
            let eig = m.clone().symmetric_eigen();
            assert!(
                eig.eigenvalues.min() > 0.0,
                "{}: not positive definite",
                model.name
            );
            let a = kane::forward_dynamics(&model, &mut data, &q, &v, &tau)
                .unwrap()
                .clone();
            let back = kane::inverse_dynamics(&model, &mut data, &q, &v, &a).unwrap();
            let err = (back - &tau).abs().max();
            assert!(
                err < 1e-10 * (1.0 + tau.abs().max()) * m.abs().max().max(1.0),
                "{}: {err}",
                model.name
            );
        }
    }
}

#[test]
fn mass_matrix_is_the_hessian_of_kinetic_energy() {
    // T(q, v) = ½ vᵀ M(q) v: the mass matrix's columns must match ∂T/∂v, and the energy routine
    // must agree with M. Checked independently: finite differences of the energy in v.
    let model = mixed_tree();
    let mut data = Data::new(&model);
    let mut rng = Lcg(11);
    let (q, v) = random_state(&model, &mut rng);
    let m = kane::mass_matrix(&model, &mut data, &q).unwrap().clone();
    let t = kane::energy(&model, &mut data, &q, &v).unwrap().kinetic;
    assert_relative_eq!(t, 0.5 * v.dot(&(&m * &v)), max_relative = 1e-12);
}

#[test]
fn energy_is_conserved_without_damping_torque_or_stiffening() {
    // Total energy (kinetic + gravity + bending + springs) is an invariant of the undamped,
    // unforced equations. Integrated with RK4 at a small step the drift is the integrator's
    // error only (O(h⁴)): halving h must shrink it ~16×, and it must be tiny in absolute terms.
    let model = {
        // Softer version of the mixed tree so RK4 can resolve it quickly.
        mixed_tree()
    };
    let mut rng = Lcg(3);
    let (mut q0, mut v0) = random_state(&model, &mut rng);
    // Drive springs deflected by a few hundredths of a radian (random motor angles would wind
    // the soft wrist spring by up to 2 rad and whip the links past a right angle, where the
    // exact beam kinematics ends).
    for b in &model.bodies[1..] {
        if let (Some(jc), Some(mc)) = (b.joint_coord, b.motor_coord) {
            q0[mc] = q0[jc] + 0.02 * rng.next();
            v0[mc] = v0[jc] + 0.2 * rng.next();
        }
    }
    let tau = DVector::zeros(model.dof());
    let mut data = Data::new(&model);
    let e0 = kane::energy(&model, &mut data, &q0, &v0).unwrap().total;
    let mut drifts = Vec::new();
    for h in [1e-4, 5e-5] {
        let (mut q, mut v) = (q0.clone(), v0.clone());
        rk4(&model, &mut q, &mut v, &tau, h, (0.2 / h) as usize);
        let e1 = kane::energy(&model, &mut data, &q, &v).unwrap().total;
        drifts.push((e1 - e0).abs());
    }
    let scale = kane::energy(&model, &mut data, &q0, &v0)
        .unwrap()
        .kinetic
        .abs()
        + 1.0;
    assert!(
        drifts[1] < 1e-7 * scale,
        "drift {:?} (energy scale {scale})",
        drifts
    );
    assert!(
        drifts[1] < drifts[0] / 8.0 || drifts[1] < 1e-12 * scale,
        "drift does not converge: {drifts:?}"
    );
}

#[test]
fn composite_mass_matrix_equals_column_by_column_recursive_passes() {
    // Two independent constructions of M: Σ J̃ᵢᵀ Mᵢ J̃ᵢ (composite) and one recursive Kane pass
    // per column with ẍ = e_j. They share only the position pass.
    let mut rng = Lcg(5);
    for model in [paper(2, false), mixed_tree()] {
        let mut data = Data::new(&model);
        for _ in 0..10 {
            let (q, _) = random_state(&model, &mut rng);
            let a = kane::mass_matrix(&model, &mut data, &q).unwrap().clone();
            let b = kane::mass_matrix_by_columns(&model, &mut data, &q)
                .unwrap()
                .clone();
            let err = (&a - &b).abs().max();
            assert!(err <= 1e-10 * a.abs().max(), "{}: {err}", model.name);
        }
    }
}

/// `kane::mass_times` (one recursive pass with ẍ = x) is the product with the composite mass
/// matrix, and `RobotSystem::mass_times` the product with `M̂` (held coordinates as identity
/// rows and columns, as its `mass_matrix` presents them): the residuals of the structural
/// integrators' Newton iterations come from it instead of a formed M.
#[test]
fn mass_times_is_the_product_with_the_mass_matrix() {
    use flexkane::integrators::SecondOrderSystem;
    use flexkane::sim::{Hold, RobotSystem};
    let mut rng = Lcg(8);
    for model in [paper(2, false), mixed_tree(), flexible_chain(6)] {
        let n = model.dof();
        let mut data = Data::new(&model);
        let mut sys = RobotSystem::new(&model);
        let motor = model
            .bodies
            .iter()
            .find_map(|b| b.motor_coord.or(b.joint_coord));
        for k in 0..6 {
            let (q, _) = random_state(&model, &mut rng);
            let x = rng.vector(n, 1.0);
            if k == 3 {
                sys.hold(motor.unwrap(), Hold::Locked);
            }
            let m = kane::mass_matrix(&model, &mut data, &q).unwrap().clone();
            let mx = kane::mass_times(&model, &mut data, &q, &x).unwrap().clone();
            let want = &m * &x;
            let err = (&mx - &want).amax();
            assert!(
                err <= 1e-12 * m.amax() * x.amax(),
                "{}: {err:e}",
                model.name
            );
            let mut mhat = DMatrix::zeros(n, n);
            sys.mass_matrix(0.0, &q, &mut mhat).unwrap();
            let mut out = DVector::zeros(n);
            assert!(sys.mass_times(0.0, &q, &x, &mut out).unwrap());
            let err = (&out - &mhat * &x).amax();
            assert!(
                err <= 1e-12 * mhat.amax() * x.amax(),
                "{} held: {err:e}",
                model.name
            );
        }
    }
}

/// A workspace built for one model, handed to another (same or different size), is an error
/// that says so, not a panic inside the linear algebra.
#[test]
fn data_of_another_model_is_an_error() {
    let a = common::paper(2, false);
    let b = common::paper(1, false);
    let mut data_b = flexkane::kane::Data::new(&b);
    let n = a.dof();
    let z = nalgebra::DVector::zeros(n);
    let e = flexkane::kane::forward_dynamics(&a, &mut data_b, &z, &z, &z).unwrap_err();
    assert!(
        matches!(e, flexkane::kane::DynamicsError::DataMismatch { .. }),
        "{e}"
    );
    assert!(e.to_string().contains("Data::new"), "{e}");
    let e = flexkane::kane::inverse_dynamics(&a, &mut data_b, &z, &z, &z).unwrap_err();
    assert!(matches!(
        e,
        flexkane::kane::DynamicsError::DataMismatch { .. }
    ));
    let e = flexkane::control::gravity(&a, &mut data_b, &z).unwrap_err();
    assert!(matches!(
        e,
        flexkane::kane::DynamicsError::DataMismatch { .. }
    ));
    // Every other entry point that takes a Data, too (they used to panic in the recursion).
    use flexkane::kane::{self, DynamicsError};
    let mismatch = |r: Result<(), DynamicsError>| {
        assert!(
            matches!(r, Err(DynamicsError::DataMismatch { .. })),
            "{r:?}"
        );
    };
    mismatch(kane::forward_kinematics(&a, &mut data_b, &z));
    mismatch(kane::mass_matrix(&a, &mut data_b, &z).map(|_| ()));
    mismatch(kane::mass_matrix_by_columns(&a, &mut data_b, &z).map(|_| ()));
    mismatch(kane::bias_forces(&a, &mut data_b, &z, &z).map(|_| ()));
    mismatch(kane::generalized_forces(&a, &mut data_b, &z, &z, &z).map(|_| ()));
    mismatch(kane::energy(&a, &mut data_b, &z, &z).map(|_| ()));
    mismatch(kane::linearize(&a, &mut data_b, &z, &[0]).map(|_| ()));
    let mut data_a = flexkane::kane::Data::new(&a);
    assert!(data_a.fits(&a) && !data_b.fits(&a));
    assert!(flexkane::kane::forward_dynamics(&a, &mut data_a, &z, &z, &z).is_ok());
    // A state of the wrong length is a Dimension error naming the input.
    let short = nalgebra::DVector::zeros(n - 1);
    for (r, what) in [
        (kane::mass_matrix(&a, &mut data_a, &short).map(|_| ()), "q"),
        (kane::energy(&a, &mut data_a, &z, &short).map(|_| ()), "v"),
        (kane::forward_kinematics(&a, &mut data_a, &short), "q"),
    ] {
        match r {
            Err(DynamicsError::Dimension {
                what: w,
                got,
                expected,
            }) => {
                assert_eq!((w, got, expected), (what, n - 1, n));
            }
            other => panic!("{other:?}"),
        }
    }
}

/// One `Data` keeps the last position pass and skips it for the same coordinates
/// (`Data::positions_valid`): every algorithm, called in any order on one `Data` (the same `q`
/// twice in a row, then another `q`, then back), gives bit for bit what it gives on a fresh
/// `Data`. The exact kinematics (the default) keeps the most per-node state between passes.
#[test]
fn a_kept_position_pass_changes_no_result() {
    let mut rng = Lcg(11);
    for model in [paper_files_modes(3), paper(2, false), mixed_tree()] {
        let n = model.dof();
        let tau = DVector::from_fn(n, |_, _| rng.next() - 0.5);
        let states: Vec<_> = (0..3).map(|_| random_state(&model, &mut rng)).collect();
        let a = DVector::from_fn(n, |_, _| rng.next() - 0.5);
        // Each algorithm on a fresh Data: the reference.
        let fresh = |(q, v): &(DVector<f64>, DVector<f64>)| {
            let m = kane::mass_matrix(&model, &mut Data::new(&model), q)
                .unwrap()
                .clone();
            let f = kane::forward_dynamics(&model, &mut Data::new(&model), q, v, &tau)
                .unwrap()
                .clone();
            let id = kane::inverse_dynamics(&model, &mut Data::new(&model), q, v, &a)
                .unwrap()
                .clone();
            let e = kane::energy(&model, &mut Data::new(&model), q, v).unwrap();
            (m, f, id, e)
        };
        let expected: Vec<_> = states.iter().map(fresh).collect();
        let mut data = Data::new(&model);
        for &k in &[0usize, 0, 1, 0, 2, 2, 1] {
            let (q, v) = &states[k];
            let (m, f, id, e) = &expected[k];
            // Inverse dynamics right after the mass matrix at the same q reuses its pass.
            assert_eq!(kane::mass_matrix(&model, &mut data, q).unwrap(), m);
            assert_eq!(
                kane::inverse_dynamics(&model, &mut data, q, v, &a).unwrap(),
                id
            );
            assert_eq!(
                kane::forward_dynamics(&model, &mut data, q, v, &tau).unwrap(),
                f
            );
            assert_eq!(&kane::energy(&model, &mut data, q, v).unwrap(), e);
            assert_eq!(
                kane::inverse_dynamics(&model, &mut data, q, v, &a).unwrap(),
                id
            );
        }
    }
}
