//! The foreshortening beam kinematics (exact, the default, and second order), checked against
//! their definitions.
//!
//! Invariant: a point at arc length `x` of a flexible link sits at
//! `p(x) = o_world + R_world (r(x) + w(x) + a u(x))`, with `u(x) = ∫₀ˣ (√(1 − |w′|²) − 1) dσ`
//! for the exact inextensible beam and `u(x) = −½ ∫₀ˣ |w′|² dσ` to second order, and everything
//! the link carries hangs at its foreshortened tip. `u` is integrated here by its own composite
//! rule on `[0, x]` (not the engine's run-time rule). The engine's kinetic energy
//! `½ vᵀ M(q) v` and gravitational potential must then equal, by brute force, `½∫ρ|ṗ|² dx` and
//! `−∫ρ g·p dx` over the beams (ṗ by central differences of the point positions along the motion,
//! the integral by Gauss quadrature) plus the rigid bodies' own energies: an independent
//! construction that shares only the body poses and the shape functions with the engine.
//! Also: the composite mass matrix equals the column-by-column recursive one, and M is the Hessian
//! of the kinetic energy, with the foreshortening terms on.

mod common;

use approx::assert_relative_eq;
use common::*;
use flexkane::kane::{self, Data};
use flexkane::model::modal::composite_rule;
use flexkane::model::*;
use nalgebra::{DVector, Matrix3, Vector3};

/// A spatial chain whose flexible links carry only their beam's line mass (so the brute-force
/// energy of a link is the beam integral alone), with a rigid payload on the tip.
fn chain() -> Model {
    let mut b = ModelBuilder::new("chain");
    b.root("base", RigidInertia::zero());
    let beam1 = Beam::along_x(1.0, 30.0, 2.0, 2, 2);
    let modes1 = BeamModes::new(&beam1, TipLoad::default());
    let j1 = Joint::revolute("j1", at(0.0, 0.0, 0.3), Vector3::z());
    b.add_body(BodySpec::new("link1", 0, j1, line_mass_inertia(&beam1, &modes1)).with_beam(beam1));
    let beam2 = Beam::along_x(0.8, 12.0, 1.5, 1, 2);
    let modes2 = BeamModes::new(&beam2, TipLoad::default());
    let j2 = Joint::revolute("j2", at(1.0, 0.0, 0.0), Vector3::y());
    b.add_body(BodySpec::new("link2", 1, j2, line_mass_inertia(&beam2, &modes2)).with_beam(beam2));
    let j3 = Joint::fixed("tip", at(0.8, 0.0, 0.0));
    let payload = RigidInertia {
        mass: 0.7,
        com: Vector3::new(0.05, 0.02, -0.01),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(2e-3, 3e-3, 4e-3)),
    };
    b.add_body(BodySpec::new("payload", 2, j3, payload));
    b.build().unwrap()
}

/// World positions of the quadrature points of every flexible link, and the rigid bodies' poses.
fn points(model: &Model, data: &mut Data, q: &DVector<f64>) -> Vec<Vec<Vector3<f64>>> {
    kane::forward_kinematics(model, data, q).unwrap();
    model
        .bodies
        .iter()
        .enumerate()
        .map(|(i, b)| {
            let Some(modes) = &b.modes else {
                return Vec::new();
            };
            let (ms, mn) = b.mode_coords;
            let e = &q.as_slice()[ms..ms + mn];
            let (xs, _) = composite_rule(modes.length, 8, 16);
            let kb = &data.bodies[i];
            xs.iter()
                .map(|&x| {
                    let local = modes.origin + modes.axis * x + field(modes, x, e);
                    kb.pos_world + kb.rot_world * local
                })
                .collect()
        })
        .collect()
}

/// The displacement of the neutral-axis point at `x` by the kinematics' definition: the
/// transverse `Σ φ_k d_k e_k` and the axial `u(x)`, integrated on `[0, x]` by a composite rule
/// of its own.
fn field(modes: &BeamModes, x: f64, e: &[f64]) -> Vector3<f64> {
    let mut d = Vector3::zeros();
    for ((s, dir), ek) in modes.shapes.iter().zip(&modes.directions).zip(e) {
        d += dir * (s.eval(x).0 * ek);
    }
    if x <= 0.0 || modes.kinematics == BeamKinematics::Linear {
        return d;
    }
    let (xs, ws) = composite_rule(x, 8, 16);
    let mut u = 0.0;
    for (&s, w) in xs.iter().zip(&ws) {
        let mut slope = Vector3::zeros();
        for ((f, dir), ek) in modes.shapes.iter().zip(&modes.directions).zip(e) {
            slope += dir * (f.eval(s).1 * ek);
        }
        let s2 = slope.norm_squared();
        u += w * match modes.kinematics {
            BeamKinematics::Exact => (1.0 - s2).sqrt() - 1.0,
            _ => -0.5 * s2,
        };
    }
    d + modes.axis * u
}

/// The chain with every flexible link on `kinematics`.
fn with_kinematics(mut model: Model, kinematics: BeamKinematics) -> Model {
    for b in model.bodies.iter_mut() {
        if let (Some(beam), Some(modes)) = (b.beam.as_mut(), b.modes.as_mut()) {
            beam.kinematics = kinematics;
            *modes = BeamModes::new(beam, modes.tip);
        }
    }
    model
}

/// Brute-force kinetic and gravitational energy at (q, v).
fn brute_energy(model: &Model, q: &DVector<f64>, v: &DVector<f64>) -> (f64, f64) {
    let mut data = Data::new(model);
    let h = 1e-6;
    let qp = q + v * h;
    let qm = q - v * h;
    let pp = points(model, &mut data, &qp);
    let poses_p: Vec<_> = (0..model.bodies.len())
        .map(|i| data.pose_world(i))
        .collect();
    let pm = points(model, &mut data, &qm);
    let poses_m: Vec<_> = (0..model.bodies.len())
        .map(|i| data.pose_world(i))
        .collect();
    let p0 = points(model, &mut data, q);
    let (mut kin, mut pot) = (0.0, 0.0);
    for (i, b) in model.bodies.iter().enumerate() {
        if let Some(modes) = &b.modes {
            let (_, ws) = composite_rule(modes.length, 8, 16);
            for (k, w) in ws.iter().enumerate() {
                let vel = (pp[i][k] - pm[i][k]) / (2.0 * h);
                let dm = modes.mass_per_length * w;
                kin += 0.5 * dm * vel.norm_squared();
                pot -= dm * model.gravity.dot(&p0[i][k]);
            }
        } else if b.inertia.mass > 0.0 {
            // Rigid body: ½ m |v_c|² + ½ ωᵀ I_c ω, from its poses.
            let c = nalgebra::Point3::from(b.inertia.com);
            let vc = (poses_p[i] * c - poses_m[i] * c) / (2.0 * h);
            let dr = (poses_p[i].rotation * poses_m[i].rotation.inverse()).scaled_axis();
            let omega = dr / (2.0 * h);
            let r = data
                .pose_world(i)
                .rotation
                .to_rotation_matrix()
                .into_inner();
            let ic = r * b.inertia.inertia_com * r.transpose();
            kin += 0.5 * b.inertia.mass * vc.norm_squared() + 0.5 * omega.dot(&(ic * omega));
            let cw = data.pose_world(i) * c;
            pot -= b.inertia.mass * model.gravity.dot(&cw.coords);
        }
    }
    (kin, pot)
}

/// A state with deflections of 10–25 % of the link lengths, so the foreshortening (and its
/// velocity) is far from negligible.
fn large_state(model: &Model, seed: u64) -> (DVector<f64>, DVector<f64>) {
    let mut rng = Lcg(seed);
    let mut q = rng.vector(model.dof(), 0.6);
    let v = rng.vector(model.dof(), 1.5);
    for (_, b) in model.flexible_bodies() {
        let (ms, mn) = b.mode_coords;
        let l = b.beam.as_ref().unwrap().length;
        for k in 0..mn {
            q[ms + k] *= 0.3 * l / (k as f64 + 1.0);
        }
    }
    (q, v)
}

#[test]
fn energies_equal_the_beam_integrals_of_the_foreshortened_field() {
    for kinematics in [BeamKinematics::Exact, BeamKinematics::SecondOrder] {
        let model = with_kinematics(chain(), kinematics);
        let mut data = Data::new(&model);
        for seed in [1, 2, 3] {
            let (q, v) = large_state(&model, seed);
            let e = kane::energy(&model, &mut data, &q, &v).unwrap();
            let (kin, pot) = brute_energy(&model, &q, &v);
            eprintln!(
                "{kinematics:?} seed {seed}: kinetic {:.2e}, gravity {:.2e} relative to the brute force",
                (e.kinetic - kin).abs() / kin,
                (e.gravity - pot).abs() / pot.abs()
            );
            // The exact kinematics lumps the beam's mass at the 4 nodes per panel of its axial
            // rule for the terms with u: at these deflections (up to 30 % of the length) that
            // is up to 3.4e-7 of the kinetic energy and 2.6e-7 of the gravity potential (8 nodes
            // per panel: below 1e-8 and 1e-10). The second order integrates exactly.
            let (tk, tg) = match kinematics {
                BeamKinematics::Exact => (1e-6, 1e-6),
                _ => (1e-8, 1e-10),
            };
            assert_relative_eq!(e.kinetic, kin, max_relative = tk);
            assert_relative_eq!(e.gravity, pot, max_relative = tg, epsilon = 1e-10);
        }
    }
}

#[test]
fn exact_and_second_order_fields_differ_by_the_higher_orders() {
    // The exact kinematics is not the second-order one at these deflections: the second-order
    // model's kinetic energy differs from the brute-force integral of the exact field by 1.5e-5
    // relative here, 1500 times the tolerance above (so the test above tells the two apart).
    let exact = chain();
    let second = with_kinematics(chain(), BeamKinematics::SecondOrder);
    let (q, v) = large_state(&exact, 1);
    let mut data = Data::new(&second);
    let e = kane::energy(&second, &mut data, &q, &v).unwrap();
    let (kin, _) = brute_energy(&exact, &q, &v);
    assert!(
        ((e.kinetic - kin) / kin).abs() > 1e-6,
        "second order {} vs exact field {kin}",
        e.kinetic
    );
}

#[test]
fn linear_kinematics_differs_from_the_field_by_the_foreshortening() {
    // The same chain with kinematics: linear is *not* the foreshortened field: its energies
    // differ from the brute-force integrals of the exact field by far more than the tolerance
    // above (so the test above can tell the two apart).
    let model = chain();
    let lin = with_kinematics(chain(), BeamKinematics::Linear);
    let (q, v) = large_state(&model, 1);
    let mut data = Data::new(&lin);
    let e = kane::energy(&lin, &mut data, &q, &v).unwrap();
    let (kin, _) = brute_energy(&model, &q, &v);
    assert!(
        ((e.kinetic - kin) / kin).abs() > 1e-4,
        "linear {} vs exact field {kin}",
        e.kinetic
    );
}

#[test]
fn payload_hangs_at_the_foreshortened_tip() {
    let model = chain();
    let mut data = Data::new(&model);
    let (q, _) = large_state(&model, 4);
    kane::forward_kinematics(&model, &mut data, &q).unwrap();
    let b2 = &model.bodies[2];
    let modes = b2.modes.as_ref().unwrap();
    let (ms, mn) = b2.mode_coords;
    let e = &q.as_slice()[ms..ms + mn];
    let tip_local = modes.origin + modes.axis * modes.length + modes.displacement(modes.length, e);
    let tip_world = data.bodies[2].pos_world + data.bodies[2].rot_world * tip_local;
    assert_relative_eq!(data.bodies[3].pos_world, tip_world, epsilon = 1e-12);
    // The foreshortening itself: −½ ∫|w′|², checked against the tip-deflection output.
    let u = modes.foreshortening(modes.length, e);
    assert!(u < -1e-3, "foreshortening {u}");
    let tip = kane::tip_deflections(&model, &q)
        .unwrap()
        .find(|t| t.body == 2)
        .unwrap();
    assert_relative_eq!(tip.displacement_beam.x, u, epsilon = 1e-12);
}

#[test]
fn mass_matrix_is_consistent_with_the_recursive_pass_and_the_energy() {
    for model in [chain(), mixed_tree()] {
        let mut data = Data::new(&model);
        let (q, v) = large_state(&model, 7);
        let m = kane::mass_matrix(&model, &mut data, &q).unwrap().clone();
        let mc = kane::mass_matrix_by_columns(&model, &mut data, &q)
            .unwrap()
            .clone();
        let scale = m.amax();
        assert!(
            (&m - &mc).amax() < 1e-11 * scale,
            "{}: composite vs columns {}",
            model.name,
            (&m - &mc).amax()
        );
        let t = kane::energy(&model, &mut data, &q, &v).unwrap().kinetic;
        assert_relative_eq!(t, 0.5 * v.dot(&(&m * &v)), max_relative = 1e-12);
    }
}

/// `c(q, v)` of Lagrange's equations from the mass matrix alone: `Ṁ v − ∂T/∂q` with
/// `T = ½ vᵀ M(q) v`, by central differences of `M` (gravity off).
fn lagrange_bias(model: &Model, q: &DVector<f64>, v: &DVector<f64>) -> DVector<f64> {
    let n = model.dof();
    let mut data = Data::new(model);
    let h = 1e-6;
    let mut dm = Vec::with_capacity(n);
    for j in 0..n {
        let mut qp = q.clone();
        qp[j] += h;
        let mp = kane::mass_matrix(model, &mut data, &qp).unwrap().clone();
        qp[j] -= 2.0 * h;
        let mm = kane::mass_matrix(model, &mut data, &qp).unwrap().clone();
        dm.push((mp - mm) / (2.0 * h));
    }
    let mut mdot = nalgebra::DMatrix::zeros(n, n);
    for (j, d) in dm.iter().enumerate() {
        mdot += d * v[j];
    }
    let mut c = &mdot * v;
    for (i, d) in dm.iter().enumerate() {
        c[i] -= 0.5 * v.dot(&(d * v));
    }
    c
}

#[test]
fn velocity_terms_are_those_of_lagrange_equations() {
    // The recursive pass's velocity terms (Coriolis, centrifugal, the foreshortening's
    // ėᵀHė accelerations) must equal Ṁv − ∂T/∂q computed from M(q) alone: energy conservation
    // cannot see a wrong gyroscopic term, this can.
    for mut model in [chain(), mixed_tree()] {
        model.gravity = Vector3::zeros();
        let mut data = Data::new(&model);
        for seed in [3, 9] {
            let (q, v) = large_state(&model, seed);
            let c = kane::bias_forces(&model, &mut data, &q, &v)
                .unwrap()
                .clone();
            let cl = lagrange_bias(&model, &q, &v);
            let scale = cl.amax().max(1e-12);
            assert!(
                (&c - &cl).amax() < 1e-6 * scale,
                "{} seed {seed}: max diff {:e} (scale {scale:e})\nengine {c}\nlagrange {cl}",
                model.name,
                (&c - &cl).amax()
            );
        }
    }
}

/// The frame a cross-section carries, found independently: the beam's unit tangent
/// `t = √(1 − |w′|²) a + w′` (inextensible) and a frame transported along it without twisting,
/// `F′ = [t × t′]× F` (the rod has no torsional strain), integrated by RK4 from the root frame.
fn transported_frame(modes: &BeamModes, e: &[f64], steps: usize) -> Matrix3<f64> {
    let tangent = |x: f64| -> (Vector3<f64>, Vector3<f64>) {
        let (mut w1, mut w2) = (Vector3::zeros(), Vector3::zeros());
        for (k, ek) in e.iter().enumerate() {
            let (_, s, c) = modes.shapes[k].eval(x);
            w1 += modes.directions[k] * (s * ek);
            w2 += modes.directions[k] * (c * ek);
        }
        let root = (1.0 - w1.norm_squared()).sqrt();
        let t = modes.axis * root + w1;
        let dt = w2 - modes.axis * (w1.dot(&w2) / root);
        (t, dt)
    };
    let rate = |x: f64, f: &Matrix3<f64>| -> Matrix3<f64> {
        let (t, dt) = tangent(x);
        nalgebra::Matrix3::new(
            0.0,
            -(t.cross(&dt)).z,
            (t.cross(&dt)).y,
            (t.cross(&dt)).z,
            0.0,
            -(t.cross(&dt)).x,
            -(t.cross(&dt)).y,
            (t.cross(&dt)).x,
            0.0,
        ) * f
    };
    let h = modes.length / steps as f64;
    let mut f = Matrix3::identity();
    for i in 0..steps {
        let x = i as f64 * h;
        let k1 = rate(x, &f);
        let k2 = rate(x + 0.5 * h, &(f + k1 * (0.5 * h)));
        let k3 = rate(x + 0.5 * h, &(f + k2 * (0.5 * h)));
        let k4 = rate(x + h, &(f + k3 * h));
        f += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    }
    f
}

#[test]
fn what_a_link_carries_turns_with_a_cross_section_carried_without_twist() {
    // Link 1 of the chain bends in y and z at once: the frame of the body on its tip must be the
    // frame transported along the bent axis without twisting. That frame is not the smallest
    // rotation taking the axis onto the tip tangent: it also turns about the tangent by the
    // holonomy β = ½∫ a·(w′ × w″) (second order). The engine keeps β to second order and the
    // tangent angle to third, so the two frames agree to O(|w′|⁴), far below β itself.
    let model = chain();
    let mut data = Data::new(&model);
    let b1 = &model.bodies[1];
    let modes = b1.modes.as_ref().unwrap();
    let (ms, mn) = b1.mode_coords;
    for (target, seed) in [(0.05, 1u64), (0.1, 2), (0.2, 3)] {
        // A random bending of both directions, scaled to the target tip slope [rad].
        let mut rng = Lcg(seed);
        let mut q = DVector::zeros(model.dof());
        let e0 = rng.vector(mn, 1.0);
        let s0 = modes.rotation(modes.length, e0.as_slice()).norm();
        for k in 0..mn {
            q[ms + k] = e0[k] * target / s0;
        }
        kane::forward_kinematics(&model, &mut data, &q).unwrap();
        let e = &q.as_slice()[ms..ms + mn];
        let exact = transported_frame(modes, e, 4000);
        // Body 2 sits on link 1's tip with joint j2 at zero: its frame relative to link 1 is the
        // cross-section's.
        let ours = data.bodies[2].rot;
        let r = ours.transpose() * exact;
        let angle = 0.5
            * Vector3::new(
                r[(2, 1)] - r[(1, 2)],
                r[(0, 2)] - r[(2, 0)],
                r[(1, 0)] - r[(0, 1)],
            )
            .norm();
        // The twist alone: the angle about the tangent between the smallest rotation and the
        // transported frame.
        let beta = 0.5 * {
            let k = modes.twist_to(modes.length);
            let ev = DVector::from_column_slice(e);
            ev.dot(&(&k * &ev))
        };
        let slope = modes.rotation(modes.length, e).norm();
        println!(
            "slope {slope:.3} rad: twist β {beta:.3e} rad, engine vs transported frame {angle:.3e} rad"
        );
        assert!(beta.abs() > 1e-4, "the test state must twist: β = {beta}");
        assert!(
            angle < 0.03 * beta.abs() && angle < slope.powi(4),
            "frame off by {angle:e} rad (β {beta:e}, slope {slope})"
        );
    }
}

#[test]
fn a_link_bent_past_a_right_angle_is_an_error_naming_it() {
    // The exact kinematics ends where a slope reaches the right angle (|w′| = 1): a state past
    // it is reported, not turned into NaN accelerations.
    let model = chain();
    let mut data = Data::new(&model);
    let n = model.dof();
    let mut q = DVector::zeros(n);
    let (ms, _) = model.bodies[2].mode_coords;
    q[ms] = 1.5; // link2's first y mode: a 1.5 m tip deflection of a 0.8 m link
    let zero = DVector::zeros(n);
    let mut at =
        |q: &DVector<f64>| kane::forward_dynamics(&model, &mut data, q, &zero, &zero).map(|_| ());
    match at(&q).unwrap_err() {
        kane::DynamicsError::SlopeBeyondRightAngle { link, slope, x } => {
            assert_eq!(link, "link2");
            assert!(!(slope < 1.0) && (0.0..=0.8).contains(&x), "{slope} at {x}");
        }
        other => panic!("expected the slope error, got {other}"),
    }
    // A 10 % deflection is fine.
    q[ms] = 0.08;
    at(&q).unwrap();
}
