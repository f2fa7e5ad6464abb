//! The shared driver: exact landing, events, failures that keep what was computed, interruption,
//! restarts and settings.
//!
//! Invariants and references: (1) every requested output time and the stop time appear in the
//! output bit-for-bit (no accumulated t + Σh round-off), with states matching the closed form
//! e^(−t) of y' = −y to the tolerance; (2) a ball dropped from 10 m under g = 9.81 m/s² reaches
//! the ground at t* = √(2·10/9.81) s, which every method locates to the event tolerance (their
//! dense outputs are exact for this quadratic motion); the zeros of cos t are at π/2 + kπ;
//! (3) an unstable explicit step (RK4 with hλ = −10, |R(hλ)| ≈ 291 per step) overflows and
//! the run returns NonFinite with the time of the offending step and the last finite state after
//! the samples so far have been delivered; (4) a controller loop that restarts the integrator at
//! every tick reproduces one long run to the tolerance.

mod common;

use std::sync::atomic::{AtomicBool, Ordering};

use common::{config, Oscillator};
use flexkane_integrators::prelude::*;
use flexkane_integrators::{CommonSettings, SettingsError};
use nalgebra::{DMatrix, DVector};

struct Decay(f64);
impl OdeSystem for Decay {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) -> Result<(), SystemError> {
        dy[0] = self.0 * y[0];
        Ok(())
    }
}

/// Free fall q̈ = −g with a ground at q = 0.
struct Ball;
const G: f64 = 9.81;
impl SecondOrderSystem for Ball {
    fn dim(&self) -> usize {
        1
    }
    fn acceleration(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        a: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        a[0] = -G;
        Ok(())
    }
    fn mass_matrix(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        m: &mut DMatrix<f64>,
    ) -> Result<(), SystemError> {
        m[(0, 0)] = 2.0;
        Ok(())
    }
    fn force(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        f[0] = -2.0 * G;
        Ok(())
    }
}

#[test]
fn lands_exactly_on_output_and_stop_times() {
    let outputs = vec![0.1, 0.25, 1.0 / 3.0, 0.5, 0.7, 0.7 + 1e-9, 1.1];
    let t_end = 0.7 + 2.0 / 3.0;
    for m in [
        Method::Dopri5,
        Method::Radau5,
        Method::Rodas,
        Method::Rk4,
        Method::BackwardEuler,
    ] {
        let mut cfg = config(m, 1e-8, 1e-10);
        if !m.is_adaptive() {
            cfg.common.initial_step = Some(if m == Method::Rk4 { 1e-3 } else { 1e-5 });
        }
        let mut sys = Decay(-1.0);
        let mut h = SystemHandle::first_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let mut opts = RunOptions {
            output_times: outputs.clone(),
            ..RunOptions::default()
        };
        let sol = driver
            .solve(
                &mut h,
                0.0,
                &DVector::from_element(1, 1.0),
                t_end,
                &mut opts,
            )
            .unwrap();
        let out_t: Vec<f64> = sol
            .t
            .iter()
            .zip(&sol.kind)
            .filter(|(_, k)| **k == SampleKind::Output)
            .map(|(t, _)| *t)
            .collect();
        assert_eq!(out_t, outputs, "{m}");
        assert_eq!(*sol.t.last().unwrap(), t_end, "{m}");
        assert_eq!(*sol.kind.last().unwrap(), SampleKind::Final);
        assert_eq!(sol.summary.t, t_end);
        // Backward Euler's global error is (h/2)·t·e^(−t) ≤ 1.9e-6 at h = 1e-5.
        let tol = if m == Method::BackwardEuler {
            3e-6
        } else {
            1e-7
        };
        for (t, y) in sol.t.iter().zip(&sol.y) {
            assert!(
                (y[0] - (-t).exp()).abs() < tol,
                "{m}: t = {t}: {} vs {}",
                y[0],
                (-t).exp()
            );
        }
        println!(
            "{m}: {} accepted steps, {} f evals",
            sol.summary.stats.accepted_steps, sol.summary.stats.f_evals
        );
    }
}

#[test]
fn locates_ground_impact_of_falling_ball() {
    let t_star = (2.0 * 10.0 / G).sqrt();
    for m in [
        Method::Dopri5,
        Method::Rk4,
        Method::Radau5,
        Method::Rodas,
        Method::Newmark,
        Method::GeneralizedAlpha,
        Method::SymplecticEuler,
    ] {
        let mut cfg = config(m, 1e-8, 1e-10);
        if !m.is_adaptive() {
            cfg.common.initial_step = Some(0.01);
        }
        let mut sys = Ball;
        let mut h = SystemHandle::second_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let mut opts = RunOptions {
            events: vec![Event::new(|_t, y| y[0])
                .direction(Direction::Falling)
                .time_tol(1e-12)],
            ..RunOptions::default()
        };
        let y0 = DVector::from_vec(vec![10.0, 0.0]);
        let sol = driver.solve(&mut h, 0.0, &y0, 10.0, &mut opts).unwrap();
        let Status::Event { index, t } = sol.summary.status else {
            panic!("{m}: no event: {:?}", sol.summary.status)
        };
        assert_eq!(index, 0);
        // Symplectic Euler's trajectory is not the exact parabola (order 1): its own impact time
        // differs by O(h); the others reproduce the parabola exactly.
        let tol = if m == Method::SymplecticEuler {
            0.02
        } else {
            1e-9
        };
        println!(
            "{m}: impact at {t:.12} (exact {t_star:.12}), q = {:.3e}",
            sol.summary.y[0]
        );
        assert!((t - t_star).abs() < tol, "{m}: {t} vs {t_star}");
        assert_eq!(sol.summary.t, t);
        assert!(sol.kind.contains(&SampleKind::Event(0)));
        if m != Method::SymplecticEuler {
            assert!(
                sol.summary.y[0].abs() < 1e-8,
                "{m}: q at impact {}",
                sol.summary.y[0]
            );
        }
        assert!(driver.integrator().t() == t);
    }
}

#[test]
fn non_terminal_events_and_directions() {
    for (dir, expect) in [
        (Direction::Either, vec![1.0, 3.0, 5.0]),
        (Direction::Falling, vec![1.0, 5.0]),
        (Direction::Rising, vec![3.0]),
    ] {
        let cfg = config(Method::Dopri5, 1e-10, 1e-12);
        let mut sys = Oscillator::single(1.0, 1.0, 0.0);
        let mut h = SystemHandle::second_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let mut opts = RunOptions {
            events: vec![Event::new(|_t, y| y[0]).direction(dir).terminal(false)],
            ..RunOptions::default()
        };
        let sol = driver
            .solve(
                &mut h,
                0.0,
                &DVector::from_vec(vec![1.0, 0.0]),
                10.0,
                &mut opts,
            )
            .unwrap();
        let ev: Vec<f64> = sol
            .t
            .iter()
            .zip(&sol.kind)
            .filter(|(_, k)| matches!(k, SampleKind::Event(_)))
            .map(|(t, _)| *t)
            .collect();
        assert_eq!(ev.len(), expect.len(), "{dir:?}: {ev:?}");
        for (t, k) in ev.iter().zip(&expect) {
            assert!((t - k * std::f64::consts::FRAC_PI_2).abs() < 1e-8, "{t}");
        }
        assert_eq!(sol.summary.status, Status::Completed);
    }
}

#[test]
fn blow_up_returns_non_finite_with_time_and_samples() {
    let mut cfg = config(Method::Rk4, 1e-6, 1e-8);
    let h_step = 0.01;
    cfg.common.initial_step = Some(h_step);
    let mut sys = Decay(-1000.0);
    let mut h = SystemHandle::first_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let outputs: Vec<f64> = (1..100).map(|i| 0.1 * i as f64).collect();
    let mut opts = RunOptions {
        output_times: outputs,
        ..RunOptions::default()
    };
    let mut delivered = Vec::new();
    let err = driver
        .run(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            10.0,
            &mut opts,
            &mut |s| {
                delivered.push((s.t, s.y[0]));
                Flow::Continue
            },
        )
        .unwrap_err();
    let IntegratorError::NonFinite { t, component } = err.error else {
        panic!("expected NonFinite, got {:?}", err.error)
    };
    println!(
        "blow-up at t = {t}, component {component}, {} samples delivered",
        delivered.len()
    );
    assert_eq!(component, 0);
    // |R(−10)| ≈ 291 per step overflows f64 (1.8e308) after about 125 steps.
    let growth = (1.0f64 - 10.0 + 50.0 - 1000.0 / 6.0 + 10000.0 / 24.0).abs();
    let steps = (f64::MAX.ln() / growth.ln()).ceil();
    assert!(
        (t / h_step - steps).abs() <= 2.0,
        "t = {t}, expected about {}",
        steps * h_step
    );
    assert_eq!(err.partial.status, Status::Failed);
    assert!(err.partial.y[0].is_finite());
    assert!((err.partial.t - (t - h_step)).abs() < 1e-9);
    assert_eq!(err.partial.samples, delivered.len());
    // Initial sample plus every output time before the blow-up.
    let expected = 1
        + (1..100)
            .filter(|i| 0.1 * *i as f64 <= err.partial.t)
            .count();
    assert_eq!(delivered.len(), expected);
}

#[test]
fn stop_flag_and_callback_stop_keep_the_computed_part() {
    let flag = AtomicBool::new(false);
    let cfg = config(Method::Dopri5, 1e-8, 1e-10);
    let mut sys = Decay(-1.0);
    let mut h = SystemHandle::first_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let mut opts = RunOptions {
        output_times: (1..10).map(|i| i as f64).collect(),
        stop: Some(&flag),
        ..RunOptions::default()
    };
    let mut n = 0;
    let s = driver
        .run(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            10.0,
            &mut opts,
            &mut |s| {
                n += 1;
                if s.t >= 3.0 {
                    flag.store(true, Ordering::Relaxed);
                }
                Flow::Continue
            },
        )
        .unwrap();
    assert_eq!(s.status, Status::Interrupted);
    assert!(s.t >= 3.0 && s.t < 10.0, "{}", s.t);
    assert!((s.y[0] - (-s.t).exp()).abs() < 1e-7);
    assert_eq!(s.samples, n);

    let mut opts = RunOptions {
        output_times: (1..10).map(|i| i as f64).collect(),
        ..RunOptions::default()
    };
    let s = driver
        .run(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            10.0,
            &mut opts,
            &mut |s| {
                if s.t >= 5.0 {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            },
        )
        .unwrap();
    assert_eq!(s.status, Status::Interrupted);
    assert_eq!(s.t, 5.0);
}

#[test]
fn max_steps_and_step_size_underflow() {
    let mut cfg = config(Method::Dopri5, 1e-8, 1e-10);
    cfg.common.max_steps = 10;
    let mut sys = Decay(-1.0);
    let mut h = SystemHandle::first_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let e = driver
        .solve(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            100.0,
            &mut RunOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(e.error, IntegratorError::MaxSteps { steps: 10, t } if t > 0.0 && t < 100.0),
        "{e}"
    );
    assert!(e.partial.summary.t > 0.0 && e.partial.summary.y[0].is_finite());
    assert_eq!(
        e.partial.t.len(),
        1,
        "only the initial sample was collected"
    );

    // A stiff decay with a large minimum step: the explicit method cannot keep the error.
    let mut cfg = config(Method::Dopri5, 1e-10, 1e-12);
    cfg.common.min_step = 1e-2;
    cfg.common.initial_step = Some(0.05);
    let mut sys = Decay(-1e4);
    let mut h = SystemHandle::first_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let e = driver
        .solve(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            1.0,
            &mut RunOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(e.error, IntegratorError::StepSizeUnderflow { t, h } if t == 0.0 && h < 1e-2),
        "{e}"
    );
    println!("{e}");
}

#[test]
fn needs_are_checked_up_front() {
    let cfg = config(Method::Newmark, 1e-6, 1e-8);
    let mut sys = Decay(-1.0);
    let mut h = SystemHandle::first_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let e = driver
        .solve(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            1.0,
            &mut RunOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(
            e.error,
            IntegratorError::Settings(SettingsError::Unmet { .. })
        ),
        "{e}"
    );
    assert_eq!(h.stats.f_evals, 0, "nothing evaluated before the check");
    println!("{e}");
    // Fixed-step methods need a step.
    let e = Driver::from_config(&config(Method::Rk4, 1e-6, 1e-8))
        .err()
        .unwrap();
    assert!(matches!(e, SettingsError::MissingStep { .. }), "{e}");
    // Per-component atol of the wrong length.
    let mut cfg = config(Method::Dopri5, 1e-6, 1e-8);
    cfg.common.atol = Tolerance::PerComponent(vec![1e-8, 1e-8]);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let e = driver
        .solve(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            1.0,
            &mut RunOptions::default(),
        )
        .unwrap_err();
    assert!(
        matches!(
            e.error,
            IntegratorError::Settings(SettingsError::ToleranceLength {
                given: 2,
                expected: 1
            })
        ),
        "{e}"
    );
}

/// Closed-form free response of q'' + c q' + k q = 0 (unit mass, underdamped).
fn damped(k: f64, c: f64, q0: f64, v0: f64, t: f64) -> f64 {
    let w = k.sqrt();
    let z = c / (2.0 * w);
    let wd = w * (1.0 - z * z).sqrt();
    (-z * w * t).exp() * (q0 * (wd * t).cos() + (v0 + z * w * q0) / wd * (wd * t).sin())
}

/// The lead's controller loop restarts the integrator at every control tick; the result must
/// be as accurate as one long run (errors against the closed form within a factor 2).
#[test]
fn restart_per_control_tick_matches_one_run() {
    for m in [
        Method::Radau5,
        Method::Dopri5,
        Method::Rodas,
        Method::GeneralizedAlpha,
    ] {
        let cfg = config(m, 1e-8, 1e-10);
        let mut sys = Oscillator {
            m: vec![1.0, 1.0],
            k: vec![1.0, 1e4],
            c: vec![0.1, 1.0],
            tangents: true,
        };
        let y0 = DVector::from_vec(vec![1.0, 0.5, 0.0, 0.0]);
        let mut h = SystemHandle::second_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let long = driver
            .solve(&mut h, 0.0, &y0, 1.0, &mut RunOptions::default())
            .unwrap();
        let mut driver = Driver::from_config(&cfg).unwrap();
        let mut y = y0.clone();
        let dt = 1e-2;
        let mut total = 0;
        for k in 0..100 {
            let t0 = k as f64 * dt;
            let t1 = if k == 99 { 1.0 } else { (k + 1) as f64 * dt };
            let s = driver
                .run(&mut h, t0, &y, t1, &mut RunOptions::default(), &mut |_| {
                    Flow::Continue
                })
                .unwrap();
            assert_eq!(s.t, t1);
            total += s.stats.accepted_steps;
            y = s.y;
        }
        let exact = [
            damped(1.0, 0.1, 1.0, 0.0, 1.0),
            damped(1e4, 1.0, 0.5, 0.0, 1.0),
        ];
        let e_long = (long.summary.y[0] - exact[0])
            .abs()
            .max((long.summary.y[1] - exact[1]).abs());
        let e_tick = (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
        println!(
            "{m}: ticked {total} steps vs one run {}, errors vs closed form: ticked {e_tick:.2e}, one run {e_long:.2e}",
            long.summary.stats.accepted_steps
        );
        assert!(e_tick <= 2.0 * e_long + 1e-7, "{m}: {e_tick} vs {e_long}");
    }
}

/// The adapter's Jacobian (from the tangents and M) matches forward differences of the
/// first-order right-hand side.
#[test]
fn adapter_jacobian_matches_finite_differences() {
    let mut a = Oscillator {
        m: vec![2.0, 0.5],
        k: vec![3.0, 7.0],
        c: vec![0.3, 0.1],
        tangents: true,
    };
    let mut b = Oscillator {
        tangents: false,
        ..Oscillator {
            m: vec![2.0, 0.5],
            k: vec![3.0, 7.0],
            c: vec![0.3, 0.1],
            tangents: true,
        }
    };
    let y = DVector::from_vec(vec![0.3, -0.2, 1.0, 0.4]);
    let mut ja = DMatrix::zeros(4, 4);
    let mut jb = DMatrix::zeros(4, 4);
    let mut ha = SystemHandle::second_order(&mut a);
    assert!(ha.jacobian(0.0, &y, None, &mut ja).unwrap());
    let mut hb = SystemHandle::second_order(&mut b);
    assert!(!hb.jacobian(0.0, &y, None, &mut jb).unwrap());
    assert!((ja - jb).amax() < 1e-6);
}

#[test]
fn settings_serde_and_names() {
    for m in Method::ALL {
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, format!("\"{}\"", m.name()));
        let back: Method = serde_json::from_str(&s).unwrap();
        assert_eq!(back, m);
        assert_eq!(m.name().parse::<Method>().unwrap(), m);
    }
    let e = "radau".parse::<Method>().unwrap_err().to_string();
    assert!(
        e.contains("radau5") && e.contains("generalized-alpha") && e.contains("`radau`"),
        "{e}"
    );
    let cfg: IntegratorConfig = serde_json::from_str(
        r#"{"method": "hht-alpha", "common": {"rtol": 1e-5, "atol": [1e-6, 1e-7]}, "hht_alpha": {"alpha": 0.1}}"#,
    )
    .unwrap();
    assert_eq!(cfg.method, Method::HhtAlpha);
    assert_eq!(cfg.common.atol, Tolerance::PerComponent(vec![1e-6, 1e-7]));
    assert_eq!(cfg.hht_alpha.alpha, 0.1);
    assert_eq!(
        cfg.common.newton_max_iter,
        CommonSettings::default().newton_max_iter
    );
    let e =
        serde_json::from_str::<IntegratorConfig>(r#"{"method": "rk4", "common": {"rtoll": 1e-5}}"#)
            .unwrap_err()
            .to_string();
    assert!(e.contains("rtoll"), "{e}");
    let mut cfg = IntegratorConfig::new(Method::GeneralizedAlpha);
    cfg.generalized_alpha.rho_inf = 1.5;
    assert!(cfg.validate().unwrap_err().to_string().contains("rho_inf"));
    let c = CommonSettings {
        rtol: 0.0,
        ..CommonSettings::default()
    };
    assert!(c.validate().is_err());
}

/// Structural and implicit methods give the same answer with finite-difference tangents as with
/// the analytic ones (the system's `tangent_*` return `Ok(false)`).
#[test]
fn finite_difference_tangents_match_analytic() {
    for m in [
        Method::Newmark,
        Method::HhtAlpha,
        Method::GeneralizedAlpha,
        Method::Radau5,
        Method::BackwardEuler,
    ] {
        // Same constant steps for both runs, so only the tangents differ.
        let mut cfg = config(m, 1e-8, 1e-10);
        cfg.common.initial_step = Some(1e-3);
        cfg.common.fixed_step = true;
        let mut results = Vec::new();
        for tangents in [true, false] {
            let mut sys = Oscillator {
                m: vec![1.0, 2.0],
                k: vec![4.0, 1e5],
                c: vec![0.1, 5.0],
                tangents,
            };
            let mut h = SystemHandle::second_order(&mut sys);
            let y0 = DVector::from_vec(vec![1.0, 0.1, 0.0, 0.0]);
            let sol = common::solve_with(&cfg, &mut h, 0.0, &y0, 0.5);
            results.push(sol.summary.y);
        }
        let d = (&results[0] - &results[1]).amax();
        assert!(d < 1e-8, "{m}: {d}");
    }
}

/// y' = −y that cannot be evaluated at negative y (like a mass matrix that stops being positive
/// definite far off the solution): the solution e^(−t) never goes there, only trial stages of a
/// too-large step do.
struct PositiveOnly {
    refused: usize,
}
impl OdeSystem for PositiveOnly {
    fn dim(&self) -> usize {
        1
    }
    fn rhs(&mut self, _t: f64, y: &DVector<f64>, dy: &mut DVector<f64>) -> Result<(), SystemError> {
        if y[0] < 0.0 {
            self.refused += 1;
            return Err(SystemError::InvalidState(format!("y = {} < 0", y[0])));
        }
        dy[0] = -y[0];
        Ok(())
    }
}

#[test]
fn a_trial_stage_the_system_refuses_is_a_rejected_step_not_a_failure() {
    // An initial step of 5 puts dopri5's stages at negative y; the driver must shrink the step
    // and go on to the closed form, and a fixed-step run must still report the error.
    {
        let method = Method::Dopri5;
        let mut cfg = config(method, 1e-8, 1e-10);
        cfg.common.initial_step = Some(5.0);
        let mut sys = PositiveOnly { refused: 0 };
        let mut h = SystemHandle::first_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let mut opts = RunOptions {
            output_times: vec![3.0],
            ..RunOptions::default()
        };
        let mut last = f64::NAN;
        let sol = driver
            .run(
                &mut h,
                0.0,
                &DVector::from_element(1, 1.0),
                3.0,
                &mut opts,
                &mut |s| {
                    last = s.y[0];
                    Flow::Continue
                },
            )
            .unwrap_or_else(|e| panic!("{method:?}: {}", e.error));
        let rejected = sol.stats.rejected_steps;
        drop(h);
        println!(
            "{method:?}: {} evaluations refused, {rejected} steps rejected, y(3) = {last}",
            sys.refused
        );
        assert!(sys.refused > 0, "{method:?}: the test must probe y < 0");
        assert!(
            (last - (-3.0f64).exp()).abs() < 1e-6,
            "{method:?}: y(3) = {last}"
        );
    }
    let mut cfg = config(Method::Rk4, 1e-6, 1e-8);
    cfg.common.initial_step = Some(5.0);
    let mut sys = PositiveOnly { refused: 0 };
    let mut h = SystemHandle::first_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let err = driver
        .run(
            &mut h,
            0.0,
            &DVector::from_element(1, 1.0),
            10.0,
            &mut RunOptions::default(),
            &mut |_| Flow::Continue,
        )
        .unwrap_err();
    assert!(
        matches!(err.error, IntegratorError::System { .. }),
        "{:?}",
        err.error
    );
}

/// `atol: {scaled: f}` deserializes, is refused by a driver given no state scale (a clear error,
/// not a silent default), and once given the scale s runs exactly as the per-component atol f·s.
#[test]
fn scaled_tolerance_resolves_against_the_state_scale() {
    let cfg: IntegratorConfig = serde_json::from_str(
        r#"{"method": "dopri5", "common": {"rtol": 1e-3, "atol": {"scaled": 1e-2}}}"#,
    )
    .unwrap();
    assert_eq!(
        cfg.common.atol,
        Tolerance::Scaled(flexkane_integrators::ScaledTolerance { scaled: 1e-2 })
    );
    let bad: Result<IntegratorConfig, _> =
        serde_json::from_str(r#"{"method": "dopri5", "common": {"atol": {"scaled": -1.0}}}"#);
    let bad = bad.unwrap();
    assert!(
        Driver::from_config(&bad).is_err(),
        "a negative fraction is refused"
    );
    let run = |cfg: &IntegratorConfig, scale: Option<&[f64]>| {
        let mut sys = Decay(-3.0);
        let mut h = SystemHandle::first_order(&mut sys);
        let mut driver = Driver::from_config(cfg).unwrap();
        if let Some(s) = scale {
            driver.set_state_scale(s);
        }
        let mut opts = RunOptions::default();
        driver.solve(&mut h, 0.0, &DVector::from_element(1, 2.0), 1.0, &mut opts)
    };
    let e = run(&cfg, None).unwrap_err().to_string();
    assert!(e.contains("scaled") && e.contains("set_state_scale"), "{e}");
    let scaled = run(&cfg, Some(&[0.5])).unwrap();
    let mut per = cfg.clone();
    per.common.atol = Tolerance::PerComponent(vec![5e-3]);
    let direct = run(&per, None).unwrap();
    assert_eq!(scaled.t, direct.t);
    assert_eq!(scaled.y.last(), direct.y.last());
    let y1 = scaled.y.last().unwrap()[0];
    assert!((y1 - 2.0 * (-3.0f64).exp()).abs() < 1e-2, "{y1}");
}
