//! Spin-up of a flexible beam by a prescribed hub motion (a kinematic drive), after Kane, Ryan &
//! Banerjee, "Dynamics of a cantilever beam attached to a moving base", J. Guidance 10(2), 1987.
//!
//! The hub angle follows θ̇ = (Ωs/T)·[t − (T/2π)·sin(2πt/T)] for t < T = 15 s, then Ωs; the
//! beam (L = 10 m, ρA = 1.2 kg/m, EI = 1.4e4 N·m², 3 clamped-free modes in the plane of
//! rotation, no gravity) is clamped to the hub. The engine integrates the free modal coordinates
//! and reports the torque the drive needs (`Data::drive` of `forward_dynamics_prescribed`).
//! Printed: peak tip deflection in the rotating frame and peak drive torque for Ωs = 4, 6 and
//! 10 rad/s, with and without geometric stiffening. The linear (unstiffened) model loses its
//! bending stiffness to the centrifugal softening once Ωs exceeds the first bending frequency
//! (√(EI/ρA)·1.875²/L² = 3.80 rad/s) and diverges; with stiffening the deflection stays bounded
//! (Kane et al.'s Fig. 2–4). Also printed, as an independent order of magnitude: the quasi-static
//! tip deflection of the unstiffened beam under the peak angular-acceleration load
//! ρA·θ̈_max·x, θ̈_max = 2Ωs/T: 11·ρA·θ̈_max·L⁵/(120·EI) (stiffening lowers the dynamic peak
//! below it).
//!
//! Run: `cargo run --release --example spin_up`.
use flexkane::kane::{self, Data};
use flexkane::model::{Beam, BodySpec, Joint, ModelBuilder, RigidInertia};
use flexkane::sim::{Hold, RobotSystem, Simulator};
use flexkane::Model;
use flexkane_integrators::{Flow, IntegratorConfig, Method, Tolerance};
use nalgebra::{DVector, Isometry3, Matrix3, Vector3};

const L: f64 = 10.0;
const RHO_A: f64 = 1.2;
const EI: f64 = 1.4e4;
const T_UP: f64 = 15.0;
const T_END: f64 = 30.0;

fn beam_model(stiffening: bool) -> Model {
    let mut b = ModelBuilder::new("spin_up");
    b.gravity(Vector3::zeros());
    b.root("hub", RigidInertia::zero());
    let mut beam = Beam::along_x(L, EI, RHO_A, 3, 0);
    beam.geometric_stiffening = stiffening;
    let m = RHO_A * L;
    let inertia = RigidInertia {
        mass: m,
        com: Vector3::new(L / 2.0, 0.0, 0.0),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, m * L * L / 12.0, m * L * L / 12.0)),
    };
    let joint = Joint::revolute("hub_joint", Isometry3::identity(), Vector3::z());
    b.add_body(BodySpec::new("beam", 0, joint, inertia).with_beam(beam));
    b.build().expect("valid spin-up model")
}

/// Hub angle [rad], rate [rad/s] and acceleration [rad/s²] of the spin-up profile.
fn profile(omega_s: f64, t: f64) -> (f64, f64, f64) {
    let two_pi = 2.0 * std::f64::consts::PI;
    if t < T_UP {
        let th = omega_s / T_UP
            * (t * t / 2.0 + (T_UP / two_pi).powi(2) * ((two_pi * t / T_UP).cos() - 1.0));
        let w = omega_s / T_UP * (t - T_UP / two_pi * (two_pi * t / T_UP).sin());
        let a = omega_s / T_UP * (1.0 - (two_pi * t / T_UP).cos());
        (th, w, a)
    } else {
        (omega_s * T_UP / 2.0 + omega_s * (t - T_UP), omega_s, 0.0)
    }
}

struct Outcome {
    peak_tip: f64,
    t_peak: f64,
    peak_torque: f64,
    diverged_at: Option<f64>,
    final_tip: f64,
}

fn spin_up(omega_s: f64, stiffening: bool) -> Outcome {
    let model = beam_model(stiffening);
    let n = model.dof();
    let hub = model
        .coordinates
        .index("hub_joint")
        .expect("hub coordinate");
    let mut system = RobotSystem::new(&model);
    system.hold(
        hub,
        Hold::Prescribed(Box::new(move |t| profile(omega_s, t))),
    );
    let mut cfg = IntegratorConfig::new(Method::Dopri5);
    cfg.common.rtol = 1e-8;
    cfg.common.atol = Tolerance::Scalar(1e-10);
    let zero = DVector::zeros(n);
    let mut sim = Simulator::new(system, &cfg, &zero, &zero).expect("simulator");
    sim.set_sample_interval(0.01).expect("interval");
    let mut data = Data::new(&model);
    let mut out = Outcome {
        peak_tip: 0.0,
        t_peak: 0.0,
        peak_torque: 0.0,
        diverged_at: None,
        final_tip: 0.0,
    };
    let r = sim.advance_to_with(T_END, &mut |s| {
        let tip = kane::tip_deflections(&model, s.q)
            .ok()
            .and_then(|mut tips| tips.next())
            .map(|d| d.displacement_beam.y)
            .unwrap_or(0.0);
        let (_, _, a) = profile(omega_s, s.t);
        if kane::forward_dynamics_prescribed(&model, &mut data, s.q, s.v, s.tau, &[(hub, a)])
            .is_ok()
        {
            out.peak_torque = out.peak_torque.max(data.drive[hub].abs());
        }
        if tip.abs() > out.peak_tip {
            out.peak_tip = tip.abs();
            out.t_peak = s.t;
        }
        out.final_tip = tip;
        if !tip.is_finite() || tip.abs() > L {
            out.diverged_at = Some(s.t);
            return Flow::Stop;
        }
        Flow::Continue
    });
    if !r.status.is_completed() && r.status != flexkane::sim::StopReason::Interrupted {
        out.diverged_at.get_or_insert(r.t);
        eprintln!("  (integration stopped: {})", r.status);
    }
    out
}

fn main() {
    let w1 = 1.875104_f64.powi(2) / (L * L) * (EI / RHO_A).sqrt();
    println!("first clamped-free bending frequency: {w1:.3} rad/s");
    println!("| Ωs [rad/s] | stiffening | peak abs tip [m] (at t [s]) | quasi-static estimate [m] | tip at the end [m] | peak drive torque [N·m] | outcome |");
    println!("|---|---|---|---|---|---|---|");
    for omega_s in [4.0, 6.0, 10.0] {
        for stiffening in [true, false] {
            let o = spin_up(omega_s, stiffening);
            let outcome = match o.diverged_at {
                Some(t) => format!("diverged: |tip| > L at t = {t:.2} s"),
                None => "bounded".to_string(),
            };
            let quasi_static = 11.0 * RHO_A * (2.0 * omega_s / T_UP) * L.powi(5) / (120.0 * EI);
            println!(
                "| {omega_s} | {} | {:.4} ({:.2}) | {quasi_static:.3} | {:.4} | {:.1} | {outcome} |",
                if stiffening { "on" } else { "off" },
                o.peak_tip,
                o.t_peak,
                o.final_tip,
                o.peak_torque
            );
        }
    }
}
