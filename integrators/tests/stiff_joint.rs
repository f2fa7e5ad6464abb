//! A flexible joint of the paper's stiffness: every method that can take the stiff mode reaches
//! the same motion.
//!
//! Invariant: a link (inertia J_l = 1 kg·m², gravity torque m·g·l·cos q_l with m = 5 kg,
//! l = 0.5 m) driven through a torsional spring k = 1.33e6 N·m/rad and damper c = 20 N·m·s/rad by
//! a locked-free rotor of reflected inertia J_m = 0.5 kg·m² falls for 1 s from rest at q = 0.
//! The spring mode is at ω ≈ √(k·(1/J_l + 1/J_m)) ≈ 2000 rad/s (≈ 318 Hz) against a motion of
//! about one second, the stiffness pattern of the flexible robots. Reference: RADAU5 at
//! rtol = 1e-10; every method at rtol = 1e-6 must agree with it to 1e-4 rad in both angles. The
//! step and evaluation counts are printed (`--nocapture`) to show which methods pay for the
//! stiff mode (the explicit ones need h < 2.8/ω for stability).

mod common;

use common::config;
use flexkane_integrators::prelude::*;
use nalgebra::{DMatrix, DVector};
use std::time::Instant;

struct FlexJoint {
    k: f64,
    c: f64,
    jl: f64,
    jm: f64,
    mgl: f64,
    /// Tangents without the gravity term (and `tangents_are_exact` false), as a multibody
    /// system that gives only its linear elastic parts.
    partial: bool,
}

impl FlexJoint {
    fn paper() -> Self {
        Self {
            k: 1.33e6,
            c: 20.0,
            jl: 1.0,
            jm: 0.5,
            mgl: 5.0 * 9.81 * 0.5,
            partial: false,
        }
    }
}

impl SecondOrderSystem for FlexJoint {
    fn dim(&self) -> usize {
        2
    }
    fn acceleration(
        &mut self,
        t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        a: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        self.force(t, q, v, a)?;
        a[0] /= self.jl;
        a[1] /= self.jm;
        Ok(())
    }
    fn mass_matrix(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        m: &mut DMatrix<f64>,
    ) -> Result<(), SystemError> {
        m.fill(0.0);
        m[(0, 0)] = self.jl;
        m[(1, 1)] = self.jm;
        Ok(())
    }
    fn force(
        &mut self,
        _t: f64,
        q: &DVector<f64>,
        v: &DVector<f64>,
        f: &mut DVector<f64>,
    ) -> Result<(), SystemError> {
        // q[0]: link angle, q[1]: rotor angle (link side). Spring torque on the link.
        let tau = self.k * (q[1] - q[0]) + self.c * (v[1] - v[0]);
        f[0] = tau - self.mgl * q[0].cos();
        f[1] = -tau;
        Ok(())
    }
    fn tangent_stiffness(
        &mut self,
        _t: f64,
        q: &DVector<f64>,
        _v: &DVector<f64>,
        k: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        k[(0, 0)] = self.k
            - if self.partial {
                0.0
            } else {
                self.mgl * q[0].sin()
            };
        k[(0, 1)] = -self.k;
        k[(1, 0)] = -self.k;
        k[(1, 1)] = self.k;
        Ok(true)
    }
    fn tangent_damping(
        &mut self,
        _t: f64,
        _q: &DVector<f64>,
        _v: &DVector<f64>,
        c: &mut DMatrix<f64>,
    ) -> Result<bool, SystemError> {
        c[(0, 0)] = self.c;
        c[(0, 1)] = -self.c;
        c[(1, 0)] = -self.c;
        c[(1, 1)] = self.c;
        Ok(true)
    }
    fn tangents_are_exact(&self) -> bool {
        !self.partial
    }
}

fn run(method: Method, rtol: f64) -> (DVector<f64>, flexkane_integrators::Stats, f64) {
    let mut cfg = config(method, rtol, rtol * 1e-2);
    if !method.is_adaptive() {
        // Fixed-step methods: a step that resolves the 318 Hz mode (about 30 steps per period);
        // the first-order ones need 20 times smaller for 1e-4 rad.
        let first_order = method.info().order == 1;
        cfg.common.initial_step = Some(if first_order { 5e-6 } else { 1e-4 });
    }
    let mut sys = FlexJoint::paper();
    let mut h = SystemHandle::second_order(&mut sys);
    let y0 = DVector::zeros(4);
    let start = Instant::now();
    let sol = common::solve_with(&cfg, &mut h, 0.0, &y0, 1.0);
    let wall = start.elapsed().as_secs_f64();
    (sol.summary.y, sol.summary.stats, wall)
}

#[test]
fn stiff_flexible_joint_all_methods_agree() {
    let (reference, _, _) = run(Method::Radau5, 1e-10);
    println!(
        "reference (radau5, rtol 1e-10): q_link = {:.9} rad, q_rotor = {:.9} rad",
        reference[0], reference[1]
    );
    for m in Method::ALL {
        let (y, s, wall) = run(m, 1e-6);
        let d = (y[0] - reference[0]).abs().max((y[1] - reference[1]).abs());
        println!(
            "{:<18} steps {:>7} (rej {:>4})  f {:>8}  jac {:>5}  LU {:>5}  wall {:>8.2} ms  |dq| {d:.2e}",
            m.name(),
            s.steps(),
            s.rejected_steps,
            s.f_evals,
            s.jacobian_evals,
            s.factorizations,
            wall * 1e3
        );
        assert!(d < 1e-4, "{m}: differs from the reference by {d}");
    }
}

/// RADAU5 reduces its two linear systems to half size for a second-order system (module docs of
/// `methods::radau5`). The reduction is exact algebra, so the same joint integrated through the
/// first-order view (full 4 × 4 systems) must take the same path up to rounding: the step counts
/// agree to 1 % (rounding can tip a step-size decision) and the states to 1e-7, ten times the
/// requested rtol of 1e-8 on angles of about 3 rad.
#[test]
fn radau5_second_order_reduction_matches_full_systems() {
    let cfg = config(Method::Radau5, 1e-8, 1e-10);
    let y0 = DVector::zeros(4);
    let mut sys = FlexJoint::paper();
    let mut h = SystemHandle::second_order(&mut sys);
    let reduced = common::solve_with(&cfg, &mut h, 0.0, &y0, 1.0);
    let mut sys = FlexJoint::paper();
    let mut adapter = flexkane_integrators::SecondOrderAdapter::new(&mut sys);
    let mut h = SystemHandle::first_order(&mut adapter);
    let full = common::solve_with(&cfg, &mut h, 0.0, &y0, 1.0);
    let (a, b) = (&reduced.summary, &full.summary);
    println!(
        "reduced: {} steps, full: {} steps; y = {:?}",
        a.stats.steps(),
        b.stats.steps(),
        a.y.as_slice()
    );
    let d = (&a.y - &b.y).amax();
    assert!(d < 1e-7, "reduced and full RADAU5 differ by {d}");
    let (sa, sb) = (a.stats.accepted_steps as f64, b.stats.accepted_steps as f64);
    assert!((sa - sb).abs() <= 0.01 * sb, "steps {sa} vs {sb}");
}

/// Rodas needs the exact Jacobian. A system whose tangents leave out a term (here gravity) says so
/// with `tangents_are_exact() = false`, and Rodas then differences f: it must reach the reference
/// as the exact-tangent run does, with about the same number of steps (within 10 %), paying 2n
/// f evaluations per Jacobian.
#[test]
fn rodas_differences_f_when_tangents_are_partial() {
    let (reference, _, _) = run(Method::Radau5, 1e-10);
    let cfg = config(Method::Rodas, 1e-6, 1e-8);
    let y0 = DVector::zeros(4);
    let mut out = Vec::new();
    for partial in [false, true] {
        let mut sys = FlexJoint {
            partial,
            ..FlexJoint::paper()
        };
        let mut h = SystemHandle::second_order(&mut sys);
        let sol = common::solve_with(&cfg, &mut h, 0.0, &y0, 1.0);
        let d = (sol.summary.y[0] - reference[0])
            .abs()
            .max((sol.summary.y[1] - reference[1]).abs());
        println!(
            "partial tangents {partial}: steps {} (rej {}), f {}, |dq| {d:.2e}",
            sol.summary.stats.steps(),
            sol.summary.stats.rejected_steps,
            sol.summary.stats.f_evals
        );
        assert!(
            d < 1e-4,
            "partial = {partial}: differs from the reference by {d}"
        );
        out.push(sol.summary.stats);
    }
    let (exact, fd) = (out[0].accepted_steps as f64, out[1].accepted_steps as f64);
    assert!((fd - exact).abs() <= 0.1 * exact, "steps {fd} vs {exact}");
    // Each differenced Jacobian costs 2n = 4 f evaluations against 1 for the analytic one.
    let extra = out[1].f_evals as i64 - out[0].f_evals as i64;
    assert!(extra >= 3 * out[1].jacobian_evals as i64, "extra f {extra}");
    // Without the fallback (partial tangents used as if exact) this run took 2102 steps and
    // missed the reference by 1.4e-4 rad.
}
