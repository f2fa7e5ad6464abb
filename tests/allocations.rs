//! "No heap allocation per dynamics evaluation" and "no allocation per integrator step", checked
//! by counting the allocator's calls.
//!
//! Invariants: after the first call has sized its workspace, `kane::forward_dynamics`,
//! `kane::inverse_dynamics`, `kane::mass_matrix` and `kane::energy` allocate nothing; and a run
//! of twice the simulated time (hundreds more steps, the same two output samples) makes exactly
//! as many allocations as the shorter run, for every integrator family and with the motors locked (prescribed motion): the allocations
//! of a run are its set-up, not its steps.
//!
//! One test function only: the counter is global, so no other test may run beside it.

mod common;

use std::alloc::System;

use flexkane::kane::{self, Data};
use flexkane::sim::{RobotSystem, Simulator};
use flexkane_integrators::{Flow, IntegratorConfig, Method, Tolerance};
use nalgebra::DVector;
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Allocator calls (allocations + reallocations) made by `f`.
fn allocations(f: impl FnOnce()) -> usize {
    let region = Region::new(GLOBAL);
    f();
    let c = region.change();
    c.allocations + c.reallocations
}

/// A simulation of `model` from `(q0, v0)` to `t_end` (motors held if `locked`): the allocations
/// it made, from building the simulator on, and its accepted steps.
fn run_counted(
    model: &flexkane::model::Model,
    cfg: &IntegratorConfig,
    (q0, v0): (&DVector<f64>, &DVector<f64>),
    locked: bool,
    t_end: f64,
) -> (usize, u64) {
    let mut steps = 0;
    let a = allocations(|| {
        let mut system = RobotSystem::new(model);
        if locked {
            // Motors held by their brakes: the prescribed-motion dynamics.
            system.lock_motors();
        }
        let mut sim = Simulator::new(system, cfg, q0, v0).unwrap();
        sim.set_sample_interval(t_end).unwrap();
        let r = sim.advance_to_with(t_end, &mut |_| Flow::Continue);
        assert!(r.status.is_completed(), "{}: {}", cfg.method, r.status);
        steps = r.stats.accepted_steps;
    });
    (a, steps)
}

/// A longer run (`(allocations, steps)` of [`run_counted`]), at least `more` steps longer, made
/// no more allocations than the shorter one.
fn same_allocations(label: &str, (a1, s1): (usize, u64), (a2, s2): (usize, u64), more: u64) {
    println!("{label}: {s1} steps: {a1} allocations; {s2} steps: {a2} allocations");
    assert!(s2 >= s1 + more, "{label}: {s1} and {s2} steps");
    assert_eq!(
        a2,
        a1,
        "{label}: {} more steps made {} more allocations",
        s2 - s1,
        a2 as i64 - a1 as i64
    );
}

#[test]
fn no_allocation_per_dynamics_evaluation_or_integrator_step() {
    let paper = common::bundled(
        "robots/paper/paper.urdf",
        Some("robots/paper/paper_flex.yaml"),
    );
    let ur5 = common::bundled(
        "robots/ur5_flex/ur5.urdf",
        Some("robots/ur5_flex/ur5_flex_links.yaml"),
    );
    for model in [&paper, &ur5] {
        let n = model.dof();
        let mut q = DVector::from_fn(n, |i, _| 0.1 * (i as f64 + 1.0).sin());
        // Modal coordinates of 1 cm at most (slopes well below the exact kinematics' limit on
        // the UR5's 0.4 m links).
        for b in &model.bodies {
            let (ms, mn) = b.mode_coords;
            for k in ms..ms + mn {
                q[k] *= 0.1;
            }
        }
        let v = DVector::from_fn(n, |i, _| 0.2 * (i as f64 + 2.0).cos());
        let tau = DVector::from_fn(n, |i, _| 5.0 * (i as f64).cos());
        let mut data = Data::new(model);
        // First calls size nothing further, but run them once outside the count anyway.
        kane::forward_dynamics(model, &mut data, &q, &v, &tau).unwrap();
        kane::inverse_dynamics(model, &mut data, &q, &v, &tau).unwrap();
        let a = allocations(|| {
            for _ in 0..100 {
                kane::forward_dynamics(model, &mut data, &q, &v, &tau).unwrap();
                kane::inverse_dynamics(model, &mut data, &q, &v, &tau).unwrap();
                kane::mass_matrix(model, &mut data, &q).unwrap();
                kane::energy(model, &mut data, &q, &v).unwrap();
            }
        });
        assert_eq!(
            a, 0,
            "{}: dynamics evaluations allocated {a} times",
            model.name
        );
    }

    // The paper's fall (yaw slewing at 0.2 rad/s, no torque), 0.2 s against 0.4 s.
    let n = paper.dof();
    let q0 = DVector::zeros(n);
    let mut v0 = DVector::zeros(n);
    for c in ["joint1", "joint1.motor"] {
        v0[paper.coordinates.index(c).unwrap()] = 0.2;
    }
    let methods = [
        (Method::Radau5, None),
        (Method::Rodas, None),
        (Method::Dopri5, None),
        (Method::GeneralizedAlpha, None),
        (Method::Newmark, None),
        (Method::ImplicitMidpoint, Some(5e-4)),
        (Method::Rk4, Some(2e-4)),
    ];
    for (method, step, locked) in
        methods
            .iter()
            .map(|&(m, h)| (m, h, false))
            .chain([(Method::Radau5, None, true)])
    {
        let mut cfg = IntegratorConfig::new(method);
        cfg.common.rtol = 1e-6;
        cfg.common.atol = Tolerance::Scalar(1e-8);
        cfg.common.initial_step = step;
        let run = |t_end: f64| run_counted(&paper, &cfg, (&q0, &v0), locked, t_end);
        let label = format!("{method}{}", if locked { " (motors locked)" } else { "" });
        same_allocations(&label, run(0.2), run(0.4), 100);
    }

    // A model past `LuScalar::FAER_FROM_DIM` of both the real and the complex iteration
    // matrices (the paper robot from its files with 12 modes per direction, 54 coordinates),
    // whose factorizations are faer's: still no allocation per step.
    let big = common::paper_files_modes(12);
    let nb = big.dof();
    assert!(nb >= 48, "{nb} coordinates");
    let q0 = DVector::zeros(nb);
    let mut v0 = DVector::zeros(nb);
    for c in ["joint1", "joint1.motor"] {
        v0[big.coordinates.index(c).unwrap()] = 0.2;
    }
    for method in [Method::Radau5, Method::Newmark] {
        let mut cfg = IntegratorConfig::new(method);
        cfg.common.rtol = 1e-6;
        cfg.common.atol = Tolerance::Scalar(1e-8);
        let run = |t_end: f64| run_counted(&big, &cfg, (&q0, &v0), false, t_end);
        // faer's matrix products keep a per-thread scratch, allocated at their first use in a
        // thread: a first run, not counted, makes it.
        run(0.01);
        same_allocations(
            &format!("{method}, {nb} coordinates"),
            run(0.1),
            run(0.2),
            20,
        );
    }
}
