//! A user-defined integrator, written outside the integrators crate, running a bundled flexible
//! robot (the paper's three-link robot, robots/paper) through flexkane's shared driver.
//!
//! The method is Bogacki–Shampine 3(2): third order with an embedded second-order estimate,
//! adaptive, without dense output (the driver then clips steps to land on output times). All a
//! method implements is `info`, `init`, `reset` and one step attempt; the driver does the rest.
//!
//! Run: `cargo run --release --example custom_integrator`
use std::path::Path;

use flexkane::kane::{self, Data};
use flexkane::sim::{RobotSystem, Simulator};
use flexkane_integrators::integrator::{Needs, Use};
use flexkane_integrators::prelude::*;
use flexkane_integrators::{
    CommonSettings, MethodInfo, RejectReason, Step, StepOutcome, Tolerances,
};
use nalgebra::DVector;

/// Bogacki–Shampine 3(2), first same as last.
#[derive(Default)]
struct BogackiShampine {
    t: f64,
    y: DVector<f64>,
    k: [DVector<f64>; 4],
    tmp: DVector<f64>,
    y_new: DVector<f64>,
    err: DVector<f64>,
    tol: Option<Tolerances>,
}

impl Integrator for BogackiShampine {
    fn info(&self) -> MethodInfo {
        MethodInfo {
            name: "bogacki-shampine".into(),
            order: 3,
            error_order: Some(2),
            adaptive: true,
            dense_output: false,
            own_step_control: false,
            needs: Needs {
                jacobian: Use::No,
                second_order: false,
                mass_matrix: false,
            },
            summary: "Bogacki–Shampine 3(2), explicit, adaptive (user-defined example)".into(),
        }
    }

    fn init(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t0: f64,
        y0: &DVector<f64>,
        tol: &Tolerances,
    ) -> Result<(), IntegratorError> {
        let n = sys.dim();
        self.y = DVector::zeros(n);
        self.k = std::array::from_fn(|_| DVector::zeros(n));
        self.tmp = DVector::zeros(n);
        self.y_new = DVector::zeros(n);
        self.err = DVector::zeros(n);
        self.tol = Some(tol.clone());
        self.reset(sys, t0, y0)
    }

    fn reset(
        &mut self,
        sys: &mut SystemHandle<'_>,
        t: f64,
        y: &DVector<f64>,
    ) -> Result<(), IntegratorError> {
        self.t = t;
        self.y.copy_from(y);
        sys.rhs(t, y, &mut self.k[0])
    }

    fn attempt_step(
        &mut self,
        sys: &mut SystemHandle<'_>,
        step: Step,
    ) -> Result<StepOutcome, IntegratorError> {
        let (t, h) = (self.t, step.h);
        let [k1, k2, k3, k4] = &mut self.k;
        self.tmp.copy_from(&self.y);
        self.tmp.axpy(0.5 * h, k1, 1.0);
        sys.rhs(t + 0.5 * h, &self.tmp, k2)?;
        self.tmp.copy_from(&self.y);
        self.tmp.axpy(0.75 * h, k2, 1.0);
        sys.rhs(t + 0.75 * h, &self.tmp, k3)?;
        self.y_new.copy_from(&self.y);
        self.y_new.axpy(2.0 / 9.0 * h, k1, 1.0);
        self.y_new.axpy(1.0 / 3.0 * h, k2, 1.0);
        self.y_new.axpy(4.0 / 9.0 * h, k3, 1.0);
        sys.rhs(step.t_end, &self.y_new, k4)?;
        // Error: third-order minus embedded second-order solution.
        self.err.fill(0.0);
        self.err.axpy(h * (2.0 / 9.0 - 7.0 / 24.0), k1, 1.0);
        self.err.axpy(h * (1.0 / 3.0 - 0.25), k2, 1.0);
        self.err.axpy(h * (4.0 / 9.0 - 1.0 / 3.0), k3, 1.0);
        self.err.axpy(-h / 8.0, k4, 1.0);
        let en = self
            .tol
            .as_ref()
            .expect("initialized")
            .norm(&self.err, &self.y, &self.y_new);
        if !(en <= 1.0) {
            return Ok(StepOutcome::rejected(
                RejectReason::ErrorTooLarge,
                Some(en),
                None,
            ));
        }
        self.y.copy_from(&self.y_new);
        std::mem::swap(k1, k4);
        self.t = step.t_end;
        Ok(StepOutcome::accepted(Some(en), None))
    }

    fn t(&self) -> f64 {
        self.t
    }

    fn y(&self) -> &DVector<f64> {
        &self.y
    }
}

fn main() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let opts = flexkane::io::LoadOptions {
        flexibility: Some(root.join("robots/paper/paper_flex.yaml")),
        ..Default::default()
    };
    let model = flexkane::io::load_robot(&root.join("robots/paper/paper.urdf"), &opts)
        .expect("bundled robot loads")
        .model;
    let (q0, mut v0) = (DVector::zeros(model.dof()), DVector::zeros(model.dof()));
    for c in ["joint1", "joint1.motor"] {
        v0[model.coordinates.index(c).expect("coordinate")] = 0.2;
    }
    let settings = CommonSettings {
        rtol: 1e-6,
        atol: Tolerance::Scalar(1e-8),
        ..CommonSettings::default()
    };
    let driver =
        Driver::new(Box::new(BogackiShampine::default()), settings).expect("valid settings");
    let mut sim =
        Simulator::with_driver(RobotSystem::new(&model), driver, &q0, &v0).expect("valid state");
    sim.set_sample_interval(0.25).expect("a positive interval");
    let j2 = model.coordinates.index("joint2").expect("coordinate");
    let mut data = Data::new(&model);
    let (mut e0, mut e_dev) = (None, 0.0f64);
    let report = sim.advance_to_with(1.0, &mut |s| {
        let e = kane::energy(&model, &mut data, s.q, s.v)
            .expect("the model's state")
            .total;
        e_dev = e_dev.max((e - *e0.get_or_insert(e)).abs());
        println!(
            "t = {:.2} s  joint2 = {:+.6} rad  energy = {:.6} J",
            s.t, s.q[j2], e
        );
        Flow::Continue
    });
    println!(
        "{}: {:?} at t = {} s; {} steps ({} rejected), {} f evaluations, energy drift {:.2e} J",
        sim.driver().info().name,
        report.status,
        report.t,
        report.stats.accepted_steps,
        report.stats.rejected_steps,
        report.stats.f_evals,
        e_dev
    );
}
