//! Trajectory tracking backend. Invariants checked:
//! - with a perfect model (rigid robot, computed torque on the same rigid model, continuous
//!   control) the closed-loop error obeys ë + K_d ė + K_p e = 0 exactly, so an initial error
//!   decays to the integration tolerance;
//! - the allocation QP never returns efforts outside their effort or rate limits, for random
//!   desired forces, limits and allocation matrices (proptest), including infeasible bounds
//!   (recorded status and fallback, no panic);
//! - for diagonal W and B = I the QP is separable and its answer is the closed form
//!   `u_i = clip(w_i² τ_i / (w_i² + ε), −e_i, e_i)`;
//! - updating the QP in place (clarabel data updates, presolve off) gives the same answers as
//!   building a fresh solver for every tick;
//! - references: a quintic and a trapezoid start and end at rest at their end points and respect
//!   their bounds; a cubic spline passes through its waypoints with the clamped end rates; the
//!   tip IK reproduces the forward kinematics;
//! - on the paper's robot (flexible joints and links), the elastic-joint feedforward leaves less
//!   residual tip vibration after a point-to-point move than rigid-model computed torque, with
//!   the same sensing, bandwidth and rate.
use std::path::Path;

use flexkane::control::*;
use flexkane::io::{load_robot, LoadOptions};
use flexkane::sim::{ControlRate, ControlSpec, RobotSystem, Simulator, StopReason};
use flexkane::Model;
use flexkane_integrators::{Flow, IntegratorConfig, Method, Tolerance};
use nalgebra::{DVector, Vector3};
use proptest::prelude::*;

fn robot(urdf: &str, flex: Option<&str>) -> Model {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/paper");
    let opts = LoadOptions {
        flexibility: flex.map(|f| dir.join(f)),
        ..Default::default()
    };
    load_robot(&dir.join(urdf), &opts).unwrap().model
}

#[test]
fn computed_torque_with_a_perfect_model_tracks_to_the_integration_tolerance() {
    let model = robot("paper_rigid.urdf", None);
    let n = model.n_joints();
    let th0 = DVector::from_row_slice(&[0.0, -0.3, 0.4]);
    let th1 = DVector::from_row_slice(&[0.6, 0.2, -0.1]);
    let reference = Quintic::new(th0.clone(), th1, 0.2, 1.5).unwrap();
    let (kp, kd) = (400.0, 40.0); // ω = 20 rad/s, critically damped
    let controller = ComputedTorque::new(&model, Gains::uniform(n, kp, kd)).unwrap();
    let spec = ControlSpec::new(
        Box::new(controller),
        Box::new(reference),
        Sensing::Link,
        ControlRate::Continuous,
    );
    let mut cfg = IntegratorConfig::new(Method::Dopri5);
    cfg.common.rtol = 1e-10;
    cfg.common.atol = Tolerance::Scalar(1e-12);
    // Start 0.05 rad off the reference on every joint.
    let q0 = th0.add_scalar(0.05);
    let mut sim = Simulator::with_control(
        RobotSystem::new(&model),
        &cfg,
        &q0,
        &DVector::zeros(n),
        spec,
    )
    .unwrap();
    sim.set_sample_interval(0.01).unwrap();
    let mut late: f64 = 0.0;
    let mut early: f64 = 0.0;
    let r = sim.advance_to_with(3.0, &mut |s| {
        let c = s.control.unwrap();
        let e = (c.reference.q.clone() - s.q).amax();
        if s.t < 0.05 {
            early = early.max(e);
        }
        if s.t >= 2.5 {
            late = late.max(e);
        }
        Flow::Continue
    });
    assert_eq!(r.status, StopReason::Completed);
    assert!(early > 0.04, "initial error {early}");
    // e(t) ≈ 0.05·(1 + 20t)e^{−20t}: 3e-20 rad at t = 2.5 s, far below the tolerance; what is
    // left is the integration error (rtol 1e-10 on angles of O(1)).
    assert!(late < 1e-8, "late error {late:e}");
    println!("computed torque, perfect model: initial error {early:.3} rad, max error over [2.5, 3] s {late:.2e} rad");
}

#[test]
fn zero_order_hold_error_shrinks_with_the_control_period() {
    // With a 1 kHz or 4 kHz hold the same loop tracks to O(period) (and far above the
    // integration tolerance): the hold, not the integrator, limits the accuracy.
    let model = robot("paper_rigid.urdf", None);
    let n = model.n_joints();
    let th0 = DVector::from_row_slice(&[0.0, -0.3, 0.4]);
    let err = |period: f64| {
        let reference = Quintic::new(
            th0.clone(),
            DVector::from_row_slice(&[0.6, 0.2, -0.1]),
            0.2,
            1.5,
        )
        .unwrap();
        let c = ComputedTorque::new(&model, Gains::uniform(n, 400.0, 40.0)).unwrap();
        let spec = ControlSpec::new(
            Box::new(c),
            Box::new(reference),
            Sensing::Link,
            ControlRate::Period(period),
        );
        let mut cfg = IntegratorConfig::new(Method::Dopri5);
        cfg.common.rtol = 1e-10;
        cfg.common.atol = Tolerance::Scalar(1e-12);
        let mut sim = Simulator::with_control(
            RobotSystem::new(&model),
            &cfg,
            &th0,
            &DVector::zeros(n),
            spec,
        )
        .unwrap();
        sim.set_sample_interval(0.01).unwrap();
        assert_eq!(sim.advance_to(2.0).status, StopReason::Completed);
        sim.metrics()
            .unwrap()
            .max_error
            .iter()
            .cloned()
            .fold(0.0, f64::max)
    };
    let (e1, e4) = (err(1e-3), err(2.5e-4));
    assert!(e1 > 1e-7 && e4 < e1 / 3.0, "1 kHz {e1:e}, 4 kHz {e4:e}");
}

fn config(
    efforts: &[f64],
    rates: &[Option<f64>],
    extra_on_first: bool,
    weights: Vec<f64>,
    eps: f64,
) -> AllocationConfig {
    let n = efforts.len();
    let mut actuators: Vec<Actuator> = (0..n)
        .map(|i| Actuator {
            name: format!("m{i}"),
            joints: vec![(i, 1.0)],
            effort: Some(efforts[i]),
            rate: rates[i],
        })
        .collect();
    if extra_on_first {
        // A second motor on joint 0 through a 2:1 stage.
        actuators.push(Actuator {
            name: "m0b".into(),
            joints: vec![(0, 2.0)],
            effort: Some(efforts[0]),
            rate: None,
        });
    }
    AllocationConfig {
        n_joints: n,
        actuators,
        weights,
        regularization: eps,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]
    #[test]
    fn allocated_efforts_never_exceed_their_limits(
        tau in prop::collection::vec(-500.0f64..500.0, 3),
        efforts in prop::collection::vec(1.0f64..200.0, 3),
        rate in prop::option::of(10.0f64..5000.0),
        prev in prop::collection::vec(-1.5f64..1.5, 4),
        extra in any::<bool>(),
        w in prop::collection::vec(0.1f64..10.0, 3),
    ) {
        let cfg = config(&efforts, &[rate, None, rate], extra, w, 1e-6);
        let m = cfg.actuators.len();
        let limits: Vec<f64> = cfg.actuators.iter().map(|a| a.effort.unwrap()).collect();
        let mut alloc = Allocator::new(cfg.clone()).unwrap();
        // Previous efforts anywhere in ±1.5 × limit (beyond the limit after an override).
        let u_prev = DVector::from_fn(m, |j, _| prev[j] * limits[j]);
        alloc.reset(&u_prev).unwrap();
        let dt = 1e-3;
        let mut u = DVector::zeros(m);
        let out = alloc.allocate(&DVector::from_vec(tau), dt, &mut u);
        for j in 0..m {
            prop_assert!(u[j].abs() <= limits[j], "{j}: {} > {} ({:?})", u[j], limits[j], out);
            let r = cfg.actuators[j].rate;
            let feasible = r.is_none_or(|r| (u_prev[j].abs() - limits[j]) <= r * dt);
            if let (Some(r), true) = (r, feasible) {
                prop_assert!((u[j] - u_prev[j]).abs() <= r * dt * (1.0 + 1e-12), "rate {j}: {} vs {}", u[j] - u_prev[j], r * dt);
            }
        }
        prop_assert!(out.status.is_ok() || out.fallback);
    }
}

#[test]
fn box_constrained_least_squares_matches_the_closed_form() {
    let efforts = [50.0, 10.0, 3.0, 100.0];
    let w = vec![1.0, 2.0, 0.5, 3.0];
    let eps = 1e-3;
    let cfg = config(&efforts, &[None; 4], false, w.clone(), eps);
    let mut alloc = Allocator::new(cfg).unwrap();
    let mut u = DVector::zeros(4);
    for tau in [
        [20.0, -30.0, 2.0, -150.0],
        [-80.0, 5.0, -1.0, 40.0],
        [0.0, 10.0, 3.0, 99.0],
    ] {
        let out = alloc.allocate(&DVector::from_row_slice(&tau), 1e-3, &mut u);
        assert_eq!(out.status, QpStatus::Solved);
        for i in 0..4 {
            let w2 = w[i] * w[i];
            let exact = (w2 * tau[i] / (w2 + eps)).clamp(-efforts[i], efforts[i]);
            assert!(
                (u[i] - exact).abs() < 1e-6 * (1.0 + exact.abs()),
                "{i}: {} vs {exact}",
                u[i]
            );
        }
    }
}

#[test]
fn in_place_updates_give_the_same_answers_as_fresh_solves() {
    let cfg = config(
        &[40.0, 20.0, 60.0],
        &[Some(2e4), None, Some(5e3)],
        true,
        vec![1.0, 2.0, 0.5],
        1e-4,
    );
    let mut kept = Allocator::new(cfg.clone()).unwrap();
    let m = cfg.actuators.len();
    let (mut u, mut uf) = (DVector::zeros(m), DVector::zeros(m));
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((seed >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    };
    for tick in 0..40 {
        let tau = DVector::from_fn(3, |_, _| 80.0 * rnd());
        let prev = kept.previous().clone();
        let a = kept.allocate(&tau, 1e-3, &mut u);
        let mut fresh = Allocator::new(cfg.clone()).unwrap();
        fresh.reset(&prev).unwrap();
        let b = fresh.allocate(&tau, 1e-3, &mut uf);
        assert_eq!(a.status, b.status, "tick {tick}");
        assert!((&u - &uf).amax() < 1e-7, "tick {tick}: {u} vs {uf}");
    }
    // Changing the weights in place (update_P) also matches a fresh build.
    kept.set_weights(&[3.0, 1.0, 1.0], 1e-2).unwrap();
    let mut c2 = cfg.clone();
    c2.weights = vec![3.0, 1.0, 1.0];
    c2.regularization = 1e-2;
    let mut fresh = Allocator::new(c2).unwrap();
    fresh.reset(kept.previous()).unwrap();
    let tau = DVector::from_row_slice(&[30.0, -10.0, 5.0]);
    kept.allocate(&tau, 1e-3, &mut u);
    fresh.allocate(&tau, 1e-3, &mut uf);
    assert!((&u - &uf).amax() < 1e-7, "{u} vs {uf}");
}

#[test]
fn crossed_bounds_are_a_recorded_outcome_with_a_saturating_fallback() {
    let cfg = config(&[10.0], &[Some(100.0)], false, vec![1.0], 1e-6);
    let mut alloc = Allocator::new(cfg).unwrap();
    // Previous effort 30 (limits lowered since): the rate bound [29.9, 30.1] misses [−10, 10].
    alloc.reset(&DVector::from_element(1, 30.0)).unwrap();
    let mut u = DVector::zeros(1);
    let out = alloc.allocate(&DVector::from_element(1, 25.0), 1e-3, &mut u);
    assert_eq!(out.status, QpStatus::PrimalInfeasible);
    assert!(out.fallback);
    assert_eq!(u[0], 10.0);
    // Non-finite demand: fallback to the previous efforts, saturated.
    let out = alloc.allocate(&DVector::from_element(1, f64::NAN), 1e-3, &mut u);
    assert!(out.fallback && u[0].abs() <= 10.0);
}

#[test]
fn references_start_and_end_at_rest_and_respect_their_bounds() {
    let q0 = DVector::from_row_slice(&[0.0, 1.0]);
    let q1 = DVector::from_row_slice(&[2.0, 0.5]);
    let mut s = RefSample::zeros(2);
    let quintic = Quintic::new(q0.clone(), q1.clone(), 1.0, 2.0).unwrap();
    quintic.sample(3.0, &mut s);
    assert!((&s.q - &q1).amax() < 1e-15 && s.v.amax() == 0.0);
    quintic.sample(2.0, &mut s);
    // Peak speed of the quintic: 15/8 · Δq / T.
    assert!((s.v[0] - 15.0 / 8.0 * 2.0 / 2.0).abs() < 1e-12);
    let vmax = DVector::from_row_slice(&[0.5, 1.0]);
    let amax = DVector::from_row_slice(&[1.0, 0.1]);
    let trap = Trapezoidal::new(q0.clone(), q1.clone(), 0.0, &vmax, &amax).unwrap();
    let tf = trap.end_time();
    let mut prev_q = q0.clone();
    for k in 0..=1000 {
        let t = tf * k as f64 / 1000.0;
        trap.sample(t, &mut s);
        for i in 0..2 {
            assert!(
                s.v[i].abs() <= vmax[i] * (1.0 + 1e-12) && s.a[i].abs() <= amax[i] * (1.0 + 1e-12)
            );
        }
        prev_q.copy_from(&s.q);
    }
    assert!((&prev_q - &q1).amax() < 1e-12);
    // Clamped spline: waypoints and end rates.
    let times = vec![0.0, 1.0, 2.5, 3.0];
    let pts: Vec<DVector<f64>> = [0.0, 1.0, -0.5, 0.2]
        .iter()
        .map(|&x| DVector::from_element(1, x))
        .collect();
    let ends = SplineEnds::Clamped {
        start: DVector::from_element(1, 0.3),
        end: DVector::from_element(1, -0.2),
    };
    let spline = CubicSpline::new(times.clone(), &pts, ends).unwrap();
    for (t, p) in times.iter().zip(&pts).skip(1).take(2) {
        spline.sample(*t, &mut s);
        assert!((s.q[0] - p[0]).abs() < 1e-12);
    }
    spline.sample(1e-9, &mut s);
    assert!((s.v[0] - 0.3).abs() < 1e-6, "start rate {}", s.v[0]);
    spline.sample(3.0 - 1e-9, &mut s);
    assert!((s.v[0] + 0.2).abs() < 1e-6, "end rate {}", s.v[0]);
}

#[test]
fn tip_ik_reproduces_the_forward_kinematics() {
    let model = robot("paper_rigid.urdf", None);
    let body = model.body_of_link("link3").unwrap();
    let tip = Vector3::new(1.3589, 0.0, 0.0);
    let mut ik = TipIk::new(model.clone(), body, tip).unwrap();
    let q0 = DVector::from_row_slice(&[0.0, -0.3, 0.4]);
    let q1 = DVector::from_row_slice(&[0.5, 0.1, 0.2]);
    let (p0, p1) = (ik.position(&q0).unwrap(), ik.position(&q1).unwrap());
    let line = Quintic::new(
        DVector::from_column_slice(p0.as_slice()),
        DVector::from_column_slice(p1.as_slice()),
        0.0,
        2.0,
    )
    .unwrap();
    let joint_ref = ik.joint_reference(&line, &q0, 0.02).unwrap();
    let (mut sj, mut st) = (RefSample::zeros(3), RefSample::zeros(3));
    for k in 0..=20 {
        let t = 0.1 * k as f64;
        joint_ref.sample(t, &mut sj);
        line.sample(t, &mut st);
        let p = ik.position(&sj.q).unwrap();
        let err = (p - Vector3::new(st.q[0], st.q[1], st.q[2])).norm();
        // Spline interpolation between the 20 ms IK grid points: sub-millimetre.
        assert!(err < 1e-4, "t = {t}: tip off the line by {err:e} m");
    }
}

/// Residual tip vibration (sum over links, RMS about the mean in the settle window) of a short
/// point-to-point move of the paper's robot.
fn paper_residual(model: &Model, flexible: bool, shaper: &Shaper) -> TrackingMetrics {
    let nj = model.n_joints();
    let th0 = DVector::from_row_slice(&[0.0, -0.3, 0.4]);
    let quintic = Quintic::new(
        th0.clone(),
        DVector::from_row_slice(&[0.5, 0.0, 0.1]),
        0.2,
        1.8,
    )
    .unwrap();
    let reference = Shaped::new(quintic, shaper.clone());
    let (omega, zeta) = (12.0, 1.0);
    let controller: Box<dyn Controller> = if flexible {
        Box::new(
            FlexibleFeedforward::new(model, pd_gains(model, &th0, omega, zeta).unwrap()).unwrap(),
        )
    } else {
        Box::new(ComputedTorque::new(model, Gains::bandwidth(nj, omega, zeta)).unwrap())
    };
    let reference_end = reference.end_time();
    let spec = ControlSpec::new(
        controller,
        Box::new(reference),
        Sensing::Motor,
        ControlRate::Period(2e-3),
    )
    .with_allocation(AllocationConfig::one_per_joint(model));
    let (q0, _) = static_equilibrium(model, &th0).unwrap();
    let mut cfg = IntegratorConfig::new(Method::Dopri5);
    cfg.common.rtol = 1e-6;
    cfg.common.atol = Tolerance::Scalar(1e-8);
    let mut sim = Simulator::with_control(
        RobotSystem::new(model),
        &cfg,
        &q0,
        &DVector::zeros(model.dof()),
        spec,
    )
    .unwrap();
    sim.set_sample_interval(0.005).unwrap();
    assert_eq!(
        sim.advance_to(reference_end + 1.5).status,
        StopReason::Completed
    );
    sim.metrics().unwrap()
}

#[test]
fn flexible_feedforward_leaves_less_residual_vibration_than_rigid_computed_torque() {
    // Both controllers get the same reference, ZVD-shaped for the lowest linearized mode (the
    // arm's coupled bending mode, ~0.46 Hz, which no joint-space controller sees with motor
    // encoders): what differs is only whether the joint springs are accounted for.
    let model = robot("paper.urdf", Some("paper_flex.yaml"));
    let (q_eq, _) =
        static_equilibrium(&model, &DVector::from_row_slice(&[0.0, -0.3, 0.4])).unwrap();
    let (zvd, freqs) = Shaper::from_modes(&model, &q_eq, ShaperKind::Zvd, 1, 0.0, 0.05).unwrap();
    assert!(freqs[0] > 0.3 && freqs[0] < 0.6, "lowest mode {freqs:?} Hz");
    let rigid = paper_residual(&model, false, &zvd);
    let flex = paper_residual(&model, true, &zvd);
    let sum = |m: &TrackingMetrics| m.residual_tip_rms.iter().sum::<f64>();
    println!(
        "residual tip RMS [m]: rigid CT {:?}, flexible {:?}; settle samples {}",
        rigid.residual_tip_rms, flex.residual_tip_rms, flex.settle_samples
    );
    assert!(flex.settle_samples > 100);
    assert!(
        sum(&flex) < 0.5 * sum(&rigid),
        "flexible {} vs rigid {}",
        sum(&flex),
        sum(&rigid)
    );
    // The spring feedforward also removes the static sag error that rigid CT leaves.
    assert!(flex.residual_error_rms[1] < 0.5 * rigid.residual_error_rms[1]);
    assert_eq!(flex.qp_failures, 0);
}

/// A controller that returns NaN for its second joint from t ≥ `from` \[s\], or an error.
struct Faulty {
    from: f64,
    error: bool,
}
impl Controller for Faulty {
    fn name(&self) -> &str {
        "faulty"
    }
    fn compute(
        &mut self,
        t: f64,
        _reference: &dyn Reference,
        _sample: &RefSample,
        _measurement: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        out.fill(0.0);
        if t >= self.from {
            if self.error {
                return Err(ControlError::Invalid {
                    what: "state".into(),
                    reason: "out of range".into(),
                });
            }
            out[1] = f64::NAN;
        }
        Ok(())
    }
}

/// A NaN or an error from the controller ends the advance as a controller failure naming the
/// controller (and the joint for a NaN), at the failing tick, with the state before it finite.
#[test]
fn a_failing_or_nan_controller_is_a_controller_failure() {
    let model = robot("paper.urdf", Some("paper_flex.yaml"));
    let names = JointMap::new(&model).names;
    for error in [false, true] {
        for rate in [ControlRate::Period(1e-3), ControlRate::Continuous] {
            let n = model.n_joints();
            let reference = Quintic::new(DVector::zeros(n), DVector::zeros(n), 0.0, 1.0).unwrap();
            let spec = ControlSpec::new(
                Box::new(Faulty { from: 0.05, error }),
                Box::new(reference),
                Sensing::Motor,
                rate,
            );
            let q0 = DVector::zeros(model.dof());
            let mut sim = Simulator::with_control(
                RobotSystem::new(&model),
                &IntegratorConfig::new(Method::Radau5),
                &q0,
                &q0,
                spec,
            )
            .unwrap();
            let r = sim.advance_to(0.2);
            let StopReason::ControllerFailure {
                controller,
                joint,
                t,
                message,
            } = &r.status
            else {
                panic!("{rate:?}, error {error}: {}", r.status)
            };
            assert_eq!(controller, "faulty");
            if error {
                assert_eq!(joint, &None);
                assert!(message.contains("out of range"), "{message}");
            } else {
                assert_eq!(joint.as_deref(), Some(names[1].as_str()), "{message}");
            }
            let t = t.unwrap();
            assert!((0.05..0.06).contains(&t), "{rate:?}: failed at {t}");
            assert!(r.t <= t + 1e-3 && r.t < 0.2, "{rate:?}: stopped at {}", r.t);
            assert!(r.q.iter().chain(r.v.iter()).all(|x| x.is_finite()));
            let json = serde_json::to_value(&r.status).unwrap();
            assert_eq!(json["kind"], "controller_failure");
        }
    }
}
