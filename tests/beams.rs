//! A single flexible link against Euler–Bernoulli closed forms and published results:
//! - on a locked joint, the first three bending frequencies are `(β_n L)² √(EI/ρL⁴)` with
//!   β_n L = 1.87510, 4.69409, 7.85476 (within 0.1%);
//! - static tip deflection under its own weight `qL⁴/8EI` and under a tip load `PL³/3EI`
//!   (within 0.5%, quasi-static, enough modes);
//! - geometric stiffening: a uniform cantilever spinning about an axis through its root has, in
//!   the rotating frame, the first flapwise frequencies ω̄ = 3.6817, 4.1373, 4.7973, 5.5850 at
//!   Ω̄ = 1, 2, 3, 4 (ω̄ = ω/√(EI/ρL⁴); zero hub radius; Hodges & Rutkowski 1981, Wright et al.
//!   1982), and in-plane (lead-lag) frequencies with ω_lag² = ω_flap² − Ω² exactly;
//! - the spin-up of Kane, Ryan & Banerjee (1987): with the linear (unstiffened) model the beam
//!   diverges when spun above its first bending frequency (≈3.8 rad/s here); with stiffening the
//!   tip deflection stays bounded;
//! - a spatial motion excites both bending directions; mode counts per direction are respected.
mod common;

use common::*;
use flexkane::kane::{self, Data, Motors};
use flexkane::model::*;
use nalgebra::{DMatrix, DVector, Vector3};

/// How the beam's kinematics and geometric stiffness are modelled.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Kin {
    /// The paper's linear kinematics, no geometric stiffness.
    Linear,
    /// Linear kinematics with the geometric-stiffening add-on term.
    AddOn,
    /// Second-order (foreshortening) kinematics: the default.
    SecondOrder,
}

/// A cantilever along x on a revolute joint about `axis` at the origin.
fn cantilever(
    l: f64,
    ei: f64,
    rho: f64,
    my: usize,
    mz: usize,
    kin: Kin,
    axis: Vector3<f64>,
) -> ModelBuilder {
    let mut b = ModelBuilder::new("cantilever");
    b.root("base", RigidInertia::zero());
    let mut beam = Beam::along_x(l, ei, rho, my, mz);
    beam.geometric_stiffening = kin == Kin::AddOn;
    beam.kinematics = if kin == Kin::SecondOrder {
        BeamKinematics::SecondOrder
    } else {
        BeamKinematics::Linear
    };
    let m = rho * l;
    let inertia = RigidInertia {
        mass: m,
        com: Vector3::new(l / 2.0, 0.0, 0.0),
        inertia_com: nalgebra::Matrix3::from_diagonal(&Vector3::new(
            0.0,
            m * l * l / 12.0,
            m * l * l / 12.0,
        )),
    };
    b.add_body(
        BodySpec::new(
            "beam",
            0,
            Joint::revolute("hub", at(0.0, 0.0, 0.0), axis),
            inertia,
        )
        .with_beam(beam),
    );
    b
}

#[test]
fn locked_cantilever_frequencies_match_euler_bernoulli() {
    let (l, ei, rho) = (2.0, 50.0, 0.8);
    let mut b = cantilever(l, ei, rho, 5, 5, Kin::SecondOrder, Vector3::z());
    b.gravity(Vector3::zeros());
    let model = b.build().unwrap();
    let mut data = Data::new(&model);
    let modes = kane::natural_modes(
        &model,
        &mut data,
        &DVector::zeros(model.dof()),
        Motors::Locked,
    )
    .unwrap();
    let w0 = (ei / (rho * l.powi(4))).sqrt() / (2.0 * std::f64::consts::PI);
    for (n, bl) in [1.87510407_f64, 4.69409113, 7.85475744].iter().enumerate() {
        let exact = bl * bl * w0;
        // Each frequency appears twice (y and z bending).
        for f in [modes[2 * n].frequency_hz, modes[2 * n + 1].frequency_hz] {
            let rel = (f - exact).abs() / exact;
            assert!(rel < 1e-3, "mode {}: {f} Hz vs {exact} Hz ({rel:e})", n + 1);
        }
    }
}

/// Static equilibrium of the modal coordinates with the joint held: Newton on f(e) = 0.
fn static_tip(model: &Model) -> f64 {
    let mut data = Data::new(model);
    let n = model.dof();
    let coords = kane::free_coordinates(model, Motors::Locked);
    let mut q = DVector::zeros(n);
    let zero = DVector::zeros(n);
    for _ in 0..6 {
        let lin = kane::linearize(model, &mut data, &q, &coords).unwrap();
        let f = kane::generalized_forces(model, &mut data, &q, &zero, &zero)
            .unwrap()
            .clone();
        let fr = DVector::from_iterator(coords.len(), coords.iter().map(|&c| f[c]));
        let de = lin.stiffness.clone().lu().solve(&fr).unwrap();
        for (k, &c) in coords.iter().enumerate() {
            q[c] += de[k];
        }
    }
    let tip = kane::tip_deflections(model, &q)
        .unwrap()
        .next()
        .unwrap()
        .displacement_body
        .z;
    tip
}

#[test]
fn static_tip_deflection_under_own_weight_and_tip_load() {
    let (l, ei, rho, g) = (1.5, 200.0, 2.0, 9.81);
    // Own weight: q = ρg, δ = qL⁴/(8EI), downwards.
    let model = cantilever(l, ei, rho, 0, 4, Kin::Linear, Vector3::z())
        .build()
        .unwrap();
    let tip = static_tip(&model);
    let exact = -rho * g * l.powi(4) / (8.0 * ei);
    assert!(
        ((tip - exact) / exact).abs() < 5e-3,
        "own weight: {tip} vs {exact}"
    );
    // Tip load: a point mass P/g on a fixed joint at the tip of a (nearly) massless beam.
    let p = 3.0;
    let mut b = cantilever(l, ei, 1e-6, 0, 4, Kin::Linear, Vector3::z());
    let mass = RigidInertia {
        mass: p / g,
        com: Vector3::zeros(),
        inertia_com: nalgebra::Matrix3::zeros(),
    };
    b.add_body(BodySpec::new(
        "weight",
        1,
        Joint::fixed("tip", at(l, 0.0, 0.0)),
        mass,
    ));
    let model = b.build().unwrap();
    let tip = static_tip(&model);
    let exact = -p * l.powi(3) / (3.0 * ei);
    assert!(
        ((tip - exact) / exact).abs() < 5e-3,
        "tip load: {tip} vs {exact}"
    );
}

/// First modal frequency of the deflection in the rotating frame at steady spin Ω.
fn rotating_frequency(model: &Model, omega: f64, direction: char) -> f64 {
    let mut data = Data::new(model);
    let n = model.dof();
    let q = DVector::zeros(n);
    let mut v = DVector::zeros(n);
    v[0] = omega;
    let zero = DVector::zeros(n);
    let idx: Vec<usize> = (0..n)
        .filter(|&i| matches!(model.coordinates.kinds[i], CoordKind::Mode { direction: d, .. } if d == direction))
        .collect();
    let m_full = kane::mass_matrix(model, &mut data, &q).unwrap().clone();
    let mut k = DMatrix::zeros(idx.len(), idx.len());
    for (b, &j) in idx.iter().enumerate() {
        let h = 1e-6;
        let mut qp = q.clone();
        qp[j] = h;
        let fp = kane::generalized_forces(model, &mut data, &qp, &v, &zero)
            .unwrap()
            .clone();
        qp[j] = -h;
        let fm = kane::generalized_forces(model, &mut data, &qp, &v, &zero)
            .unwrap()
            .clone();
        for (a, &i) in idx.iter().enumerate() {
            k[(a, b)] = (fm[i] - fp[i]) / (2.0 * h);
        }
    }
    let m = DMatrix::from_fn(idx.len(), idx.len(), |a, b| m_full[(idx[a], idx[b])]);
    let lin = kane::Linearization {
        coordinates: idx.clone(),
        mass: m,
        stiffness: (&k + k.transpose()) * 0.5,
    };
    let modes = kane::modes_of(model, &lin).unwrap();
    modes[0].frequency_hz * 2.0 * std::f64::consts::PI
}

#[test]
fn geometric_stiffening_matches_published_rotating_beam_frequencies() {
    // Non-dimensional beam: L = ρ = EI = 1, so Ω̄ = Ω and ω̄ = ω. Both the second-order
    // kinematics (the stiffness comes out of the foreshortening) and the linear kinematics with
    // the add-on term must give the published values.
    for kin in [Kin::SecondOrder, Kin::AddOn] {
        let mut b = cantilever(1.0, 1.0, 1.0, 5, 5, kin, Vector3::z());
        b.gravity(Vector3::zeros());
        let model = b.build().unwrap();
        for (omega, published) in [(1.0, 3.6817), (2.0, 4.1373), (3.0, 4.7973), (4.0, 5.5850)] {
            let flap = rotating_frequency(&model, omega, 'z');
            let lag = rotating_frequency(&model, omega, 'y');
            let lag_exact = (published * published - omega * omega).sqrt();
            assert!(
                (flap - published).abs() / published < 1e-3,
                "{kin:?} Ω̄={omega}: flap {flap} vs {published}"
            );
            assert!(
                (lag - lag_exact).abs() / lag_exact < 1e-3,
                "{kin:?} Ω̄={omega}: lag {lag} vs {lag_exact}"
            );
        }
    }
}

/// Spin-up of Kane, Ryan & Banerjee (1987): θ̇ = (Ωs/T)[t − (T/2π) sin(2πt/T)] for t < T, then
/// Ωs. Returns the peak |tip deflection| in the rotating frame over [0, t_end].
pub fn spin_up(kin: Kin, omega_s: f64, t_end: f64) -> f64 {
    let (l, ei, rho, t_up) = (10.0, 1.4e4, 1.2, 15.0);
    let mut b = cantilever(l, ei, rho, 3, 0, kin, Vector3::z());
    b.gravity(Vector3::zeros());
    let model = b.build().unwrap();
    let two_pi = 2.0 * std::f64::consts::PI;
    let drive = |t: f64| {
        if t < t_up {
            let th = omega_s / t_up
                * (t * t / 2.0 + (t_up / two_pi).powi(2) * ((two_pi * t / t_up).cos() - 1.0));
            let w = omega_s / t_up * (t - t_up / two_pi * (two_pi * t / t_up).sin());
            let a = omega_s / t_up * (1.0 - (two_pi * t / t_up).cos());
            (th, w, a)
        } else {
            let th0 = omega_s / t_up * (t_up * t_up / 2.0);
            (th0 + omega_s * (t - t_up), omega_s, 0.0)
        }
    };
    let n = model.dof();
    let mut data = Data::new(&model);
    let tau = DVector::zeros(n);
    let (mut q, mut v) = (DVector::zeros(n), DVector::zeros(n));
    let h = 2e-3;
    let steps = (t_end / h) as usize;
    let mut peak: f64 = 0.0;
    let mut acc = |t: f64, q: &DVector<f64>, v: &DVector<f64>| {
        let (th, w, a) = drive(t);
        let (mut q, mut v) = (q.clone(), v.clone());
        q[0] = th;
        v[0] = w;
        kane::forward_dynamics_prescribed(&model, &mut data, &q, &v, &tau, &[(0, a)])
            .unwrap()
            .clone()
    };
    for s in 0..steps {
        let t = s as f64 * h;
        let a1 = acc(t, &q, &v);
        let (q2, v2) = (&q + &v * (h / 2.0), &v + &a1 * (h / 2.0));
        let a2 = acc(t + h / 2.0, &q2, &v2);
        let (q3, v3) = (&q + &v2 * (h / 2.0), &v + &a2 * (h / 2.0));
        let a3 = acc(t + h / 2.0, &q3, &v3);
        let (q4, v4) = (&q + &v3 * h, &v + &a3 * h);
        let a4 = acc(t + h, &q4, &v4);
        q += (&v + &v2 * 2.0 + &v3 * 2.0 + &v4) * (h / 6.0);
        v += (&a1 + &a2 * 2.0 + &a3 * 2.0 + &a4) * (h / 6.0);
        let (th, w, _) = drive(t + h);
        q[0] = th;
        v[0] = w;
        let tip = kane::tip_deflections(&model, &q)
            .unwrap()
            .next()
            .unwrap()
            .displacement_body
            .y;
        peak = peak.max(tip.abs());
        if !tip.is_finite() || peak > 1e3 {
            return f64::INFINITY;
        }
    }
    peak
}

#[test]
fn spin_up_diverges_without_stiffening_and_stays_bounded_with_it() {
    // Below the first frequency (Ωs = 2 < 3.8 rad/s) both models stay bounded and agree roughly.
    let lin2 = spin_up(Kin::Linear, 2.0, 20.0);
    let stiff2 = spin_up(Kin::SecondOrder, 2.0, 20.0);
    assert!(lin2 < 1.0 && stiff2 < 1.0, "Ωs = 2: {lin2} {stiff2}");
    // Above it (Ωs = 6): the linear model's tip deflection grows past the beam length.
    let lin6 = spin_up(Kin::Linear, 6.0, 25.0);
    let stiff6 = spin_up(Kin::SecondOrder, 6.0, 25.0);
    let addon6 = spin_up(Kin::AddOn, 6.0, 25.0);
    assert!(
        lin6 > 10.0,
        "linear model at Ωs = 6 should diverge, peak {lin6}"
    );
    // Quasi-static estimate of the peak: the angular-acceleration load ρ·θ̈·x with θ̈_max = 2Ωs/T
    // gives 11·ρθ̈L⁵/(120·EI) ≈ 0.63 m on the unstiffened beam; stiffening lowers it.
    assert!(
        stiff6 < 1.0,
        "stiffened model at Ωs = 6 should stay bounded, peak {stiff6}"
    );
    // The second-order kinematics and the linear add-on agree (the add-on is the first-order
    // geometric stiffness of the same centrifugal load).
    assert!(
        (stiff6 - addon6).abs() < 0.01 * addon6,
        "Ωs = 6: second-order {stiff6} vs add-on {addon6}"
    );
    println!("peak |tip| [m]: Ωs=2 linear {lin2:.4} second-order {stiff2:.4}; Ωs=6 linear {lin6:.3e} second-order {stiff6:.4} add-on {addon6:.4}");
}

#[test]
fn spatial_motion_excites_both_bending_directions_and_mode_counts_are_respected() {
    let model = mixed_tree();
    let names = &model.coordinates.names;
    assert!(names.contains(&"trunk.y2".to_string()) && names.contains(&"trunk.z1".to_string()));
    assert!(!names.contains(&"trunk.z2".to_string()) && !names.contains(&"trunk.y3".to_string()));
    assert_eq!(names.iter().filter(|n| n.starts_with("arm_a.z")).count(), 2);
    // Start at rest with twisted springs: a spatial motion.
    let mut q = DVector::zeros(model.dof());
    q[model.coordinates.index("j1.motor").unwrap()] = 0.4;
    q[model.coordinates.index("j4.motor").unwrap()] = 0.3;
    let mut v = DVector::zeros(model.dof());
    rk4(
        &model,
        &mut q,
        &mut v,
        &DVector::zeros(model.dof()),
        1e-4,
        2000,
    );
    for name in ["arm_a.y1", "arm_a.z1", "trunk.y1", "trunk.z1"] {
        let x = q[model.coordinates.index(name).unwrap()];
        assert!(x.abs() > 1e-6, "{name} not excited: {x}");
    }
}
