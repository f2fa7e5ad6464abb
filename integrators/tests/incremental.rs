//! Incremental stepping: `Driver::start`, `step`, `advance_to`, `input_changed`.
//!
//! Invariants and references: (1) advancing tick by tick (100 calls) keeps the step size and
//! the method's state: as accurate against the closed-form damped oscillator as restarting the
//! driver at every tick, in no more steps;
//! (2) a mass driven by a zero-order-hold force that steps every 0.1 s has the exact piecewise
//! quadratic motion, which every method reproduces to its tolerance when told of each step
//! (`input_changed`); (3) `step` never passes its stop time and lands on it exactly, and
//! `advance_to` delivers its output times bit-for-bit; (4) stepping before `start` is an error.

mod common;

use std::cell::Cell;
use std::rc::Rc;

use common::{config, Oscillator};
use flexkane_integrators::prelude::*;
use flexkane_integrators::SettingsError;
use nalgebra::{DMatrix, DVector};

fn damped(k: f64, c: f64, q0: f64, v0: f64, t: f64) -> f64 {
    let w = k.sqrt();
    let z = c / (2.0 * w);
    let wd = w * (1.0 - z * z).sqrt();
    (-z * w * t).exp() * (q0 * (wd * t).cos() + (v0 + z * w * q0) / wd * (wd * t).sin())
}

fn oscillator() -> Oscillator {
    Oscillator {
        m: vec![1.0, 1.0],
        k: vec![1.0, 1e4],
        c: vec![0.1, 1.0],
        tangents: true,
    }
}

#[test]
fn advance_tick_by_tick_keeps_the_method_state() {
    for m in [
        Method::Radau5,
        Method::Dopri5,
        Method::Rodas,
        Method::GeneralizedAlpha,
    ] {
        let cfg = config(m, 1e-8, 1e-10);
        let y0 = DVector::from_vec(vec![1.0, 0.5, 0.0, 0.0]);
        let exact = [
            damped(1.0, 0.1, 1.0, 0.0, 1.0),
            damped(1e4, 1.0, 0.5, 0.0, 1.0),
        ];
        let err = |y: &DVector<f64>| (y[0] - exact[0]).abs().max((y[1] - exact[1]).abs());
        let dt = 1e-2;
        // Restarting at every tick (what the control loop did before).
        let mut sys = oscillator();
        let mut h = SystemHandle::second_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let mut y = y0.clone();
        let mut restart_jac = 0;
        let mut restart_steps = 0;
        for k in 0..100 {
            let (t0, t1) = (
                k as f64 * dt,
                if k == 99 { 1.0 } else { (k + 1) as f64 * dt },
            );
            let s = driver
                .run(&mut h, t0, &y, t1, &mut RunOptions::default(), &mut |_| {
                    Flow::Continue
                })
                .unwrap();
            restart_jac += s.stats.jacobian_evals;
            restart_steps += s.stats.steps();
            y = s.y;
        }
        let e_restart = err(&y);
        // Incremental: one session.
        let mut sys = oscillator();
        let mut h = SystemHandle::second_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        driver.start(&mut h, 0.0, &y0).unwrap();
        for k in 0..100 {
            let t1 = if k == 99 { 1.0 } else { (k + 1) as f64 * dt };
            driver.input_changed(&mut h).unwrap();
            let st = driver
                .advance_to(&mut h, t1, &[], None, &mut |_| Flow::Continue)
                .unwrap();
            assert_eq!(st, Status::Completed);
            assert_eq!(driver.t(), t1, "{m}: lands exactly on the tick");
        }
        let e_inc = err(driver.y());
        println!(
            "{m}: incremental {} steps, {} Jacobians, error {e_inc:.2e}; restart per tick {restart_steps} steps, {restart_jac} Jacobians, error {e_restart:.2e}",
            h.stats.steps(),
            h.stats.jacobian_evals
        );
        assert!(
            e_inc <= 2.0 * e_restart + 1e-7,
            "{m}: {e_inc} vs {e_restart}"
        );
        assert!(h.stats.steps() <= restart_steps, "{m}");
    }
}

/// q̈ = u/m with u held between ticks: u_k = +1, −1, +1, … N every 0.1 s.
struct Pushed {
    u: Rc<Cell<f64>>,
}
impl SecondOrderSystem for Pushed {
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
        a[0] = self.u.get() / 2.0;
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
        f[0] = self.u.get();
        Ok(())
    }
}

#[test]
fn held_input_steps_are_followed_exactly() {
    for m in [
        Method::Radau5,
        Method::Dopri5,
        Method::Rodas,
        Method::GeneralizedAlpha,
        Method::Newmark,
        Method::Trapezoidal,
        Method::Rk4,
    ] {
        let mut cfg = config(m, 1e-9, 1e-12);
        if matches!(m, Method::Rk4 | Method::Trapezoidal) {
            cfg.common.initial_step = Some(0.01);
        }
        let u = Rc::new(Cell::new(0.0));
        let mut sys = Pushed { u: Rc::clone(&u) };
        let mut h = SystemHandle::second_order(&mut sys);
        let mut driver = Driver::from_config(&cfg).unwrap();
        let (mut q, mut v) = (0.3, -0.1);
        u.set(1.0);
        driver
            .start(&mut h, 0.0, &DVector::from_vec(vec![q, v]))
            .unwrap();
        for k in 0..10 {
            let uk = if k % 2 == 0 { 1.0 } else { -1.0 };
            if k > 0 {
                u.set(uk);
                driver.input_changed(&mut h).unwrap();
            }
            let t1 = (k + 1) as f64 * 0.1;
            driver
                .advance_to(&mut h, t1, &[], None, &mut |_| Flow::Continue)
                .unwrap();
            // Exact: constant acceleration uk/2 over 0.1 s.
            let a = uk / 2.0;
            q += v * 0.1 + 0.5 * a * 0.01;
            v += a * 0.1;
            let y = driver.y();
            assert!(
                (y[0] - q).abs() < 1e-9 && (y[1] - v).abs() < 1e-9,
                "{m} at t = {t1}: ({}, {}) vs exact ({q}, {v})",
                y[0],
                y[1]
            );
        }
    }
}

#[test]
fn step_and_outputs_land_exactly() {
    let cfg = config(Method::Radau5, 1e-6, 1e-9);
    let mut sys = Oscillator::single(1.0, 4.0, 0.0);
    let mut h = SystemHandle::second_order(&mut sys);
    let mut driver = Driver::from_config(&cfg).unwrap();
    let y0 = DVector::from_vec(vec![1.0, 0.0]);
    let e = driver.step(&mut h, 1.0).unwrap_err();
    assert!(matches!(
        e,
        IntegratorError::Settings(SettingsError::NotStarted)
    ));
    driver.start(&mut h, 0.0, &y0).unwrap();
    let mut t = 0.0;
    while t < 0.7 {
        let (a, b) = driver.step(&mut h, 0.7).unwrap();
        assert_eq!(a, t, "steps are contiguous");
        assert!(b > a && b <= 0.7);
        t = b;
    }
    assert_eq!(t, 0.7, "the last step lands on the stop time");
    let times = [0.75, 0.8, 1.0 / 3.0 + 0.5, 1.2];
    let mut got = Vec::new();
    driver
        .advance_to(&mut h, 1.2, &times, None, &mut |s| {
            got.push((s.t, s.y[0]));
            Flow::Continue
        })
        .unwrap();
    assert_eq!(got.iter().map(|g| g.0).collect::<Vec<_>>(), times.to_vec());
    for (t, q) in got {
        assert!((q - (2.0 * t).cos()).abs() < 1e-5, "t = {t}: {q}");
    }
    assert_eq!(driver.t(), 1.2);
}

/// The default configuration is the command line's: radau5, rtol 1e-6, atol 1e-8.
#[test]
fn default_config_is_radau5_with_the_cli_tolerances() {
    let c = IntegratorConfig::default();
    assert_eq!(c.method, Method::Radau5);
    assert_eq!(c.common.rtol, 1e-6);
    assert_eq!(c.common.atol, Tolerance::Scalar(1e-8));
    assert_eq!(c, IntegratorConfig::radau5());
}
