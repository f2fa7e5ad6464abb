//! A controller written outside the crate, against `flexkane::prelude` alone (no other
//! dependency), on the paper's robot (flexible joints and links): motor-side PD (collocated,
//! hence stable with flexible joints) with gravity compensation. The feedforward is the holding
//! torque of the start pose plus the change of the rigid counterpart's gravity
//! (`gravity(model, data, q)`) along the reference; the motor reference adds the spring
//! deflection that torque needs (θ_m = θ + τ/k).
//!
//! The robot starts at rest in static equilibrium at the start angles (`static_equilibrium`:
//! springs and beams deflected as gravity holds them), where this controller's output is
//! exactly the holding torque, so nothing moves before the reference does; then a 2 s quintic
//! move at 1 kHz.
//!
//! The controller's output `out` holds one generalized force per moving joint [N·m], in
//! [`JointMap`] order (`JointMap::new(&model).names`), link side; the simulator applies it to
//! the joint's actuated coordinate (the motor of a flexible joint).
//!
//! Run: `cargo run --release --example custom_controller`.
use flexkane::prelude::*;

/// Motor-side PD with gravity compensation (see the module docs).
struct PdGravity {
    /// The rigid counterpart: its coordinates are the joint angles, in JointMap order.
    rigid: Model,
    data: Data,
    /// Holding torques at the start pose [N·m] and the rigid gravity there.
    hold: DVector<f64>,
    g0: DVector<f64>,
    /// Joint stiffness [N·m/rad] (None: rigid joint).
    stiffness: Vec<Option<f64>>,
    kp: f64,
    kd: f64,
}

impl Controller for PdGravity {
    fn name(&self) -> &str {
        "pd-gravity"
    }
    fn compute(
        &mut self,
        _t: f64,
        _reference: &dyn Reference,
        sample: &RefSample,
        m: &Measurement,
        out: &mut DVector<f64>,
    ) -> Result<(), ControlError> {
        let g = gravity(&self.rigid, &mut self.data, &sample.q)?;
        for i in 0..g.len() {
            let ff = self.hold[i] + g[i] - self.g0[i];
            let motor_ref = sample.q[i] + self.stiffness[i].map_or(0.0, |k| ff / k);
            out[i] =
                ff + self.kp * (motor_ref - m.motor_q[i]) + self.kd * (sample.v[i] - m.motor_v[i]);
        }
        Ok(())
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("robots/paper");
    let opts = LoadOptions {
        flexibility: Some(dir.join("paper_flex.yaml")),
        ..Default::default()
    };
    let model = load_robot(&dir.join("paper.urdf"), &opts)?.model;
    let joints = JointMap::new(&model);
    let theta0 = DVector::from_row_slice(&[0.0, -0.3, 0.4]);
    let theta1 = DVector::from_row_slice(&[0.3, 0.0, 0.0]);
    let (q0, hold) = static_equilibrium(&model, &theta0)?;
    println!(
        "start angles {:?} rad, holding torques {:?} N·m",
        theta0.as_slice(),
        hold.as_slice()
    );
    let rigid = model.rigid_counterpart();
    let mut data = Data::new(&rigid);
    let g0 = gravity(&rigid, &mut data, &theta0)?.clone();
    let controller = PdGravity {
        data,
        rigid,
        hold,
        g0,
        stiffness: joints.stiffness.clone(),
        kp: 2.0e4,
        kd: 4.0e3,
    };
    let reference = Quintic::new(theta0.clone(), theta1, 0.5, 2.0)?;
    let spec = ControlSpec::new(
        Box::new(controller),
        Box::new(reference),
        Sensing::Motor,
        ControlRate::Period(1e-3),
    );
    let v0 = DVector::zeros(model.dof());
    let mut sim = Simulator::with_control(
        RobotSystem::new(&model),
        &IntegratorConfig::default(),
        &q0,
        &v0,
        spec,
    )?;
    sim.set_sample_interval(0.01)?;
    // Before the move: at rest in equilibrium.
    let mut drift: f64 = 0.0;
    let r = sim.advance_to_with(0.5, &mut |s| {
        drift = drift.max((s.q - &q0).amax());
        Flow::Continue
    });
    println!(
        "t = 0 … 0.5 s, before the move: {}; max |q − q0| = {drift:.3e}",
        r.status
    );
    let r = sim.advance_to(4.0);
    let m = sim.metrics().expect("a control loop");
    println!(
        "t = 4 s: {} ({} steps, {} Jacobians)",
        r.status,
        sim.stats().steps(),
        sim.stats().jacobian_evals
    );
    for (k, j) in joints.names.iter().enumerate() {
        println!(
            "{j}: max tracking error {:.3e} rad, RMS {:.3e} rad",
            m.max_error[k], m.rms_error[k]
        );
    }
    Ok(())
}
