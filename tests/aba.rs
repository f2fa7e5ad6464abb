//! The articulated-body forward dynamics (`kane::forward_dynamics_aba`) against the composite
//! mass-matrix path (`kane::forward_dynamics`).
//!
//! Invariant: both solve `M(q)·ẍ = τ − c − k` for the same `M` and right-hand side, so their
//! accelerations agree to rounding — `max|Δẍ| / max|ẍ| ≤ 1e-10` — on every bundled robot and on
//! random trees (revolute, continuous, prismatic and fixed joints, flexible and rigid drives with
//! rotors, joints anywhere along a beam and off its axis, linear and second-order beams bending in
//! one or both directions) at random states with deflections of a few % of the link lengths. With
//! prescribed coordinates both equal `kane::forward_dynamics_prescribed`, drive forces included.
//! And a call allocates nothing.

mod common;

use common::*;
use flexkane::kane::{self, AbaData, Data};
use flexkane::model::*;
use nalgebra::{DMatrix, DVector, Matrix3, Vector3};
use stats_alloc::{Region, StatsAlloc, INSTRUMENTED_SYSTEM};
use std::alloc::System;

#[global_allocator]
static GLOBAL: &StatsAlloc<System> = &INSTRUMENTED_SYSTEM;

/// Every bundled robot (with each of its flexibility files).
fn robots() -> Vec<(&'static str, Model)> {
    [
        (
            "paper_files",
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex.yaml"),
        ),
        (
            "paper_defaults",
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex_defaults.yaml"),
        ),
        ("paper_inline", "robots/paper/paper_inline.urdf", None),
        (
            "paper_rigid_rotors",
            "robots/paper/paper_rigid.urdf",
            Some("robots/paper/paper_rigid_rotors.yaml"),
        ),
        (
            "soft_pendulum",
            "robots/soft_pendulum/soft_pendulum.urdf",
            Some("robots/soft_pendulum/soft_pendulum_flex.yaml"),
        ),
        (
            "deluca",
            "robots/deluca/deluca.urdf",
            Some("robots/deluca/deluca_flex.yaml"),
        ),
        ("ur5_rigid", "robots/ur5_flex/ur5.urdf", None),
        (
            "ur5_flex",
            "robots/ur5_flex/ur5.urdf",
            Some("robots/ur5_flex/ur5_flex.yaml"),
        ),
        (
            "ur5_flex_links",
            "robots/ur5_flex/ur5.urdf",
            Some("robots/ur5_flex/ur5_flex_links.yaml"),
        ),
    ]
    .into_iter()
    .map(|(name, urdf, flex)| (name, bundled(urdf, flex)))
    .collect()
}

/// Random state: joint angles O(1) rad (prismatic O(0.1 m)), motor angles within a few mrad of
/// their joint's (a loaded drive's spring deflection τ/k), modal coordinates (tip
/// deflection per unit coordinate) up to 3 % of the link length, speeds O(1).
fn state(model: &Model, rng: &mut Lcg) -> (DVector<f64>, DVector<f64>, DVector<f64>) {
    let n = model.dof();
    let mut q = rng.vector(n, 1.0);
    let mut v = rng.vector(n, 1.0);
    let tau = rng.vector(n, 5.0);
    for b in &model.bodies[1..] {
        if let (Some(jc), Some(j)) = (b.joint_coord, b.joint.as_ref()) {
            if j.kind == JointKind::Prismatic {
                q[jc] *= 0.1;
            }
        }
        if let (Some(jc), Some(mc)) = (b.joint_coord, b.motor_coord) {
            // Spring deflections of a few mrad (τ/k of a loaded drive), not O(1).
            q[mc] = q[jc] + 0.005 * rng.next();
            v[mc] = v[jc] + 0.05 * rng.next();
        }
        let (ms, mn) = b.mode_coords;
        let l = b.beam.as_ref().map_or(1.0, |beam| beam.length);
        // Up to 3 % of the length in the first mode of each direction, less in the higher ones
        // (as ω₁/ω_k, the way a static deflection's modal content falls): every slope stays
        // well below the right angle where the exact kinematics ends, even with 16 modes.
        let freq = b.modes.as_ref().map(|m| m.frequencies.clone());
        for k in ms..ms + mn {
            let fall = freq.as_ref().map_or(1.0, |f| {
                let first = f.iter().cloned().fold(f64::INFINITY, f64::min);
                first / f[k - ms]
            });
            q[k] *= 0.03 * l * fall;
            v[k] *= 0.3 * l * fall;
        }
    }
    (q, v, tau)
}

fn rel(a: &DVector<f64>, b: &DVector<f64>) -> f64 {
    (a - b).amax() / b.amax().max(f64::MIN_POSITIVE)
}

/// Worst relative disagreement of the two paths over `states` random states.
fn worst(model: &Model, seed: u64, states: usize) -> f64 {
    let mut data = Data::new(model);
    let mut data2 = Data::new(model);
    let mut aba = AbaData::new(model);
    let mut rng = Lcg(seed);
    let mut w: f64 = 0.0;
    for _ in 0..states {
        let (q, v, tau) = state(model, &mut rng);
        let reference = kane::forward_dynamics(model, &mut data, &q, &v, &tau)
            .unwrap()
            .clone();
        let a = kane::forward_dynamics_aba(model, &mut data2, &mut aba, &q, &v, &tau).unwrap();
        w = w.max(rel(a, &reference));
    }
    w
}

#[test]
fn agrees_with_the_composite_path_on_every_bundled_robot() {
    for (name, model) in robots() {
        let w = worst(&model, 7, 20);
        println!(
            "{name:>20}: dof {:3}, max|Δẍ|/max|ẍ| = {w:.2e}",
            model.dof()
        );
        assert!(w <= 1e-10, "{name}: {w:e}");
    }
}

#[test]
fn agrees_on_the_paper_robot_with_many_modes() {
    for modes in [1, 2, 4] {
        for stiff in [false, true] {
            let model = paper(modes, stiff);
            let w = worst(&model, 11, 5);
            println!("paper {modes} modes/direction, stiffening {stiff}: {w:.2e}");
            assert!(w <= 1e-10, "{modes} modes: {w:e}");
        }
    }
}

/// Many modes on the linear kinematics: the flexible links are eliminated through their
/// constant modal mass (`kane::MODAL_BLOCK_MIN_MODES`: the child's rank-6 image on an
/// orthonormal basis of its attachment partials), free, with random prescribed coordinates (a
/// body with one of its own prescribed falls back to the dense elimination) and with the motors
/// locked. `M` is ill-conditioned here (cond·ε above 1e-10), so as in
/// `agrees_on_long_chains_and_many_modes` the articulated-body accelerations are judged by the
/// normwise backward error of the free rows: within 4× Cholesky's or at the rounding level
/// (1e-15; measured up to 4e-16 through the modal block, Cholesky's up to 5e-17).
#[test]
fn agrees_on_the_paper_files_with_many_modes_through_the_modal_block() {
    for modes in [kane::MODAL_BLOCK_MIN_MODES / 2, 8, 32] {
        let model = paper_files_modes(modes);
        let mut aba = AbaData::new(&model);
        let structured = aba.modal_block_bodies();
        assert_eq!(
            structured.len(),
            2,
            "{modes} modes/direction: {structured:?}"
        );
        let mut data = Data::new(&model);
        let mut data2 = Data::new(&model);
        let mut rng = Lcg(13);
        let motors: Vec<(usize, f64)> = model
            .bodies
            .iter()
            .filter_map(|b| b.motor_coord)
            .map(|c| (c, 0.0))
            .collect();
        for case in 0..9 {
            let (q, v, tau) = state(&model, &mut rng);
            let pres = match case % 3 {
                0 => Vec::new(),
                1 => random_prescribed(&model, &mut rng),
                _ => motors.clone(),
            };
            let r = kane::forward_dynamics_prescribed(&model, &mut data, &q, &v, &tau, &pres)
                .unwrap()
                .clone();
            let a = kane::forward_dynamics_aba_prescribed(
                &model, &mut data2, &mut aba, &q, &v, &tau, &pres,
            )
            .unwrap()
            .clone();
            let free: Vec<usize> = (0..model.dof())
                .filter(|c| !pres.iter().any(|(p, _)| p == c))
                .collect();
            let be = |x: &DVector<f64>| {
                let m = data.mass.select_rows(&free).select_columns(&free);
                let f = DVector::from_fn(free.len(), |i, _| {
                    let row = free[i];
                    data.force[row]
                        - pres
                            .iter()
                            .map(|&(p, ap)| data.mass[(row, p)] * ap)
                            .sum::<f64>()
                });
                let xf = DVector::from_fn(free.len(), |i, _| x[free[i]]);
                backward_error(&m, &f, &xf)
            };
            let (be_chol, be_aba) = (be(&r), be(&a));
            println!(
                "paper files, {modes} modes/direction ({} coordinates), {} prescribed: max|Δẍ|/max|ẍ| = {:.2e}; backward error Cholesky {be_chol:.1e}, ABA {be_aba:.1e}",
                model.dof(),
                pres.len(),
                rel(&a, &r)
            );
            assert!(
                be_aba <= 4.0 * be_chol + 1e-15,
                "{modes} modes: {be_aba:e} vs {be_chol:e}"
            );
        }
    }
}

#[test]
fn agrees_on_the_mixed_tree() {
    for stiff in [false, true] {
        let model = mixed_tree_with(stiff);
        let w = worst(&model, 3, 20);
        println!("mixed tree, stiffening {stiff}: {w:.2e}");
        assert!(w <= 1e-10, "{w:e}");
    }
}

fn unit(rng: &mut Lcg) -> Vector3<f64> {
    loop {
        let a = Vector3::new(rng.next(), rng.next(), rng.next());
        if a.norm() > 0.2 {
            return a.normalize();
        }
    }
}

fn pick(rng: &mut Lcg, n: usize) -> usize {
    (((rng.next() + 1.0) * 0.5 * n as f64) as usize).min(n - 1)
}

/// A random tree of `nb` bodies: every joint kind, flexible and rigid drives (with and without
/// rotors), flexible links of 0–2 modes per direction (linear or second-order, optionally
/// stiffened, neutral axis along a random direction), joints anywhere along the parent's beam
/// and off its axis, random joint-origin rotations and off-diagonal inertias.
fn random_tree(rng: &mut Lcg, nb: usize) -> Model {
    let mut b = ModelBuilder::new("random");
    b.root("base", RigidInertia::zero());
    // Per body: its length along its axis, and that axis.
    let mut extent: Vec<(f64, Vector3<f64>)> = vec![(0.0, Vector3::x())];
    for i in 1..=nb {
        let parent = pick(rng, i);
        let (lp, ap) = extent[parent];
        let off = 0.05 * Vector3::new(rng.next(), rng.next(), rng.next());
        let p = ap * (lp * 0.5 * (rng.next() + 1.0)) + off;
        let origin = at_rpy(
            p.x,
            p.y,
            p.z,
            0.6 * rng.next(),
            0.6 * rng.next(),
            0.6 * rng.next(),
        );
        let axis = unit(rng);
        let name = format!("j{i}");
        let kind = rng.next();
        let mut joint = if kind < -0.7 {
            Joint::fixed(&name, origin)
        } else if kind < -0.35 {
            let mut j = Joint::prismatic(&name, origin, axis);
            if rng.next() > 0.0 {
                j.drive.rotor_inertia = 1e-3;
                j.drive.gear_ratio = 10.0;
            }
            j
        } else {
            let mut j = Joint::revolute(&name, origin, axis);
            if rng.next() > 0.5 {
                j.kind = JointKind::Continuous;
            }
            j
        };
        if matches!(joint.kind, JointKind::Revolute | JointKind::Continuous) {
            let d = rng.next();
            if d > 0.0 {
                joint = flexible(joint, 200.0 + 100.0 * rng.next(), 30.0, 1e-4);
            } else if d > -0.5 {
                joint.drive.rotor_inertia = 2e-4;
                joint.drive.gear_ratio = -20.0;
            }
            joint.damping = 0.1 * (rng.next() + 1.0);
        }
        let l = 0.4 + 0.4 * (rng.next() + 1.0);
        let m = 0.5 + (rng.next() + 1.0);
        let flexible_link = rng.next() > -0.4;
        let dir = if flexible_link && rng.next() > 0.3 {
            unit(rng)
        } else {
            Vector3::x()
        };
        let t = m * l * l / 12.0;
        let c = 0.01 * m;
        let inertia = RigidInertia {
            mass: m,
            com: dir * (l / 2.0) + 0.02 * Vector3::new(rng.next(), rng.next(), rng.next()),
            inertia_com: (Matrix3::identity() - dir * dir.transpose()) * t
                + Matrix3::new(
                    2.0 * c,
                    0.1 * c,
                    -0.2 * c,
                    0.1 * c,
                    3.0 * c,
                    0.3 * c,
                    -0.2 * c,
                    0.3 * c,
                    2.5 * c,
                ),
        };
        let mut spec = BodySpec::new(&format!("b{i}"), parent, joint, inertia);
        if flexible_link {
            let (mut my, mut mz) = (pick(rng, 3), pick(rng, 3));
            if my + mz == 0 {
                my = 1;
                if rng.next() > 0.0 {
                    mz = 2;
                }
            }
            let mut beam = Beam::along_x(l, 20.0 + 30.0 * (rng.next() + 1.0), 0.6 * m / l, my, mz);
            beam.rotation = Beam::frame_for_axis(&dir).unwrap();
            if rng.next() > 0.3 {
                beam.kinematics = BeamKinematics::SecondOrder;
            } else {
                beam.kinematics = BeamKinematics::Linear;
                beam.geometric_stiffening = rng.next() > 0.0;
            }
            beam.damping_ratio = 0.02 * (rng.next() + 1.0);
            spec = spec.with_beam(beam);
        }
        b.add_body(spec);
        extent.push((l, dir));
    }
    b.build().unwrap()
}

#[test]
fn agrees_on_random_trees() {
    let mut rng = Lcg(2024);
    let mut total: f64 = 0.0;
    for t in 0..40 {
        let nb = 2 + pick(&mut rng, 9);
        let model = random_tree(&mut rng, nb);
        let w = worst(&model, 100 + t, 5);
        total = total.max(w);
        assert!(
            w <= 1e-10,
            "tree {t} ({nb} bodies, dof {}): {w:e}",
            model.dof()
        );
    }
    println!("random trees: worst {total:.2e}");
}

/// Normwise backward error `‖M·ẍ − f‖∞ / (‖M‖∞·‖ẍ‖∞ + ‖f‖∞)` of an acceleration.
fn backward_error(m: &DMatrix<f64>, f: &DVector<f64>, x: &DVector<f64>) -> f64 {
    let norm_m = m
        .row_iter()
        .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max);
    (m * x - f).amax() / (norm_m * x.amax() + f.amax())
}

/// Long chains and many modes: `M` is ill-conditioned (cond ≈ 4e4, 6e7, 5e8, 1e10 for 2, 12,
/// 24, 48 links; 1e8 for the paper robot with 16 modes per direction), so two backward-stable
/// solves of the same system differ by up to cond·ε in the max norm. Checked: the agreement
/// where cond·ε allows 1e-10, and everywhere that the articulated-body accelerations are as
/// backward-stable as the Cholesky solve (backward error within a few ε of it).
#[test]
fn agrees_on_long_chains_and_many_modes() {
    let models = [
        ("chain 2", flexible_chain(2), true),
        ("chain 6", flexible_chain(6), true),
        ("chain 12", flexible_chain(12), false),
        ("chain 24", flexible_chain(24), false),
        ("chain 48", flexible_chain(48), false),
        ("paper 16 modes", paper(16, false), false),
    ];
    for (name, model, tight) in &models {
        let mut data = Data::new(model);
        let mut data2 = Data::new(model);
        let mut aba = AbaData::new(model);
        let mut rng = Lcg(5);
        for _ in 0..3 {
            let (q, v, tau) = state(model, &mut rng);
            let r = kane::forward_dynamics(model, &mut data, &q, &v, &tau)
                .unwrap()
                .clone();
            let a = kane::forward_dynamics_aba(model, &mut data2, &mut aba, &q, &v, &tau)
                .unwrap()
                .clone();
            let w = rel(&a, &r);
            let be_chol = backward_error(&data.mass, &data.force, &r);
            let be_aba = backward_error(&data.mass, &data.force, &a);
            println!(
                "{name:>15}: max|Δẍ|/max|ẍ| = {w:.2e}; backward error Cholesky {be_chol:.1e}, ABA {be_aba:.1e}"
            );
            if *tight {
                assert!(w <= 1e-10, "{name}: {w:e}");
            }
            assert!(
                be_aba <= 4.0 * be_chol + 1e-15,
                "{name}: {be_aba:e} vs {be_chol:e}"
            );
        }
    }
}

/// `prescribed` drawn at random from the model's coordinates (joints, motors, modes).
fn random_prescribed(model: &Model, rng: &mut Lcg) -> Vec<(usize, f64)> {
    let mut out = Vec::new();
    for c in 0..model.dof() {
        if rng.next() > 0.4 {
            out.push((c, 2.0 * rng.next()));
        }
    }
    out
}

fn check_prescribed(
    model: &Model,
    seed: u64,
    pick_prescribed: impl Fn(&Model, &mut Lcg) -> Vec<(usize, f64)>,
) -> f64 {
    let mut data = Data::new(model);
    let mut data2 = Data::new(model);
    let mut aba = AbaData::new(model);
    let mut rng = Lcg(seed);
    let mut w: f64 = 0.0;
    for _ in 0..5 {
        let (q, v, tau) = state(model, &mut rng);
        let pres = pick_prescribed(model, &mut rng);
        let reference =
            kane::forward_dynamics_prescribed(model, &mut data, &q, &v, &tau, &pres).unwrap();
        let a =
            kane::forward_dynamics_aba_prescribed(model, &mut data2, &mut aba, &q, &v, &tau, &pres)
                .unwrap();
        w = w.max(rel(a, reference));
        let scale = data.drive.amax().max(data.force.amax());
        let dd = (&data2.drive - &data.drive).amax() / scale;
        w = w.max(dd);
    }
    w
}

#[test]
fn prescribed_and_locked_coordinates_agree() {
    let mut models: Vec<(String, Model)> = robots()
        .into_iter()
        .map(|(n, m)| (n.to_string(), m))
        .collect();
    models.push(("mixed_tree".into(), mixed_tree_with(true)));
    let mut rng = Lcg(77);
    for t in 0..15 {
        let nb = 2 + pick(&mut rng, 7);
        models.push((format!("tree{t}"), random_tree(&mut rng, nb)));
    }
    for (name, model) in &models {
        // Random subsets of every kind of coordinate.
        let w = check_prescribed(model, 9, random_prescribed);
        assert!(w <= 1e-10, "{name}: {w:e}");
        // Motors locked (held at zero acceleration), as `inputs: { motors: locked }` does.
        let locked = check_prescribed(model, 10, |m, _| {
            m.bodies
                .iter()
                .filter_map(|b| b.motor_coord)
                .map(|c| (c, 0.0))
                .collect()
        });
        assert!(locked <= 1e-10, "{name} locked: {locked:e}");
        println!("{name:>20}: prescribed {w:.2e}, motors locked {locked:.2e}");
    }
}

#[test]
fn errors_like_the_composite_path() {
    let model = paper(2, false);
    let mut data = Data::new(&model);
    let mut aba = AbaData::new(&model);
    let n = model.dof();
    let short = DVector::zeros(n - 1);
    let z = DVector::zeros(n);
    assert!(matches!(
        kane::forward_dynamics_aba(&model, &mut data, &mut aba, &short, &z, &z),
        Err(kane::DynamicsError::Dimension { what: "q", .. })
    ));
    assert!(matches!(
        kane::forward_dynamics_aba_prescribed(&model, &mut data, &mut aba, &z, &z, &z, &[(n, 0.0)]),
        Err(kane::DynamicsError::Dimension { .. })
    ));
    let other = mixed_tree();
    let mut aba_other = AbaData::new(&other);
    assert!(kane::forward_dynamics_aba(&model, &mut data, &mut aba_other, &z, &z, &z).is_err());
    // A massless tip body on a revolute joint: not positive definite at that joint.
    let mut b = ModelBuilder::new("massless");
    b.root("base", RigidInertia::zero());
    b.add_body(BodySpec::new(
        "l1",
        0,
        Joint::revolute("j1", at(0.0, 0.0, 0.0), Vector3::z()),
        rod(1.0, 1.0),
    ));
    b.add_body(BodySpec::new(
        "l2",
        1,
        Joint::revolute("j2", at(1.0, 0.0, 0.0), Vector3::z()),
        RigidInertia::zero(),
    ));
    let m = b.build().unwrap();
    let mut d = Data::new(&m);
    let mut a = AbaData::new(&m);
    let z = DVector::zeros(m.dof());
    match kane::forward_dynamics_aba(&m, &mut d, &mut a, &z, &z, &z) {
        Err(kane::DynamicsError::NotPositiveDefinite { name, .. }) => assert_eq!(name, "j2"),
        r => panic!("expected NotPositiveDefinite, got {r:?}"),
    }
}

/// Allocator calls made by `f`. The counter is global and other tests run beside this one, so
/// a call is deemed allocation-free when some repetition of it saw no allocation at all (an
/// allocating call can never pass).
fn allocation_free(mut f: impl FnMut()) -> bool {
    for _ in 0..2000 {
        let region = Region::new(GLOBAL);
        f();
        let c = region.change();
        if c.allocations + c.reallocations == 0 {
            return true;
        }
        std::thread::yield_now();
    }
    false
}

#[test]
fn no_allocation_per_call() {
    for (name, model) in robots().into_iter().chain([
        ("tree", mixed_tree()),
        ("paper files, 8 modes (modal block)", paper_files_modes(8)),
    ]) {
        let mut data = Data::new(&model);
        let mut aba = AbaData::new(&model);
        let mut rng = Lcg(1);
        let (q, v, tau) = state(&model, &mut rng);
        let pres: Vec<(usize, f64)> = model
            .bodies
            .iter()
            .filter_map(|b| b.motor_coord.or(b.joint_coord))
            .take(2)
            .map(|c| (c, 0.5))
            .collect();
        kane::forward_dynamics_aba(&model, &mut data, &mut aba, &q, &v, &tau).unwrap();
        assert!(
            allocation_free(|| {
                kane::forward_dynamics_aba(&model, &mut data, &mut aba, &q, &v, &tau).unwrap();
                kane::forward_dynamics_aba_prescribed(
                    &model, &mut data, &mut aba, &q, &v, &tau, &pres,
                )
                .unwrap();
            }),
            "{name} allocates"
        );
    }
}

/// A simulation picks the path by the measured crossover (`kane::ABA_CROSSOVER_DOF`): a chain
/// of 8 flexible links (48 coordinates) runs by the articulated-body recursion, the paper robot
/// (14) by the composite path, and the chain's motion is the same by either (both paths give
/// the accelerations to round-off; radau5 at rtol 1e-8 over 0.2 s of a fall under gravity).
#[test]
fn a_simulation_takes_the_faster_path_and_the_same_motion() {
    use flexkane::prelude::*;
    let model = flexible_chain(8);
    assert_eq!(
        RobotSystem::new(&model).forward_path(),
        kane::ForwardPath::ArticulatedBody
    );
    let paper = common::paper(2, false);
    assert_eq!(
        RobotSystem::new(&paper).forward_path(),
        kane::ForwardPath::Composite
    );
    let mut config = IntegratorConfig::default();
    config.common.rtol = 1e-8;
    config.common.atol = Tolerance::Scalar(1e-10);
    let n = model.dof();
    let (q0, v0) = (DVector::zeros(n), DVector::zeros(n));
    let run = |path: kane::ForwardPath| {
        let sys = RobotSystem::new(&model).with_forward_path(path);
        let mut sim = Simulator::new(sys, &config, &q0, &v0).unwrap();
        let r = sim.advance_to(0.2);
        assert_eq!(r.status, StopReason::Completed, "{path:?}");
        r.q
    };
    let qa = run(kane::ForwardPath::ArticulatedBody);
    let qc = run(kane::ForwardPath::Composite);
    let d = (&qa - &qc).amax() / qc.amax();
    println!("8-link chain, 0.2 s: ABA vs composite trajectory, max |Δq| / max |q| = {d:.2e}");
    assert!(qc.amax() > 1e-3, "the chain must move");
    assert!(d < 1e-6, "{d:e}");
}

/// `kane::aba_mass_factor` + `kane::aba_mass_solve`: M⁻¹-products by the recursion, without
/// forming M. Every column of the identity solved against `M̂` (M with the held coordinates' rows
/// and columns replaced by the identity's, as `RobotSystem::mass_matrix` gives it): as
/// backward-stable as a Cholesky solve of `M̂` (normwise backward error within 4× of it), on the
/// many-modes paper robot (its links through the modal block), the mixed tree and random trees,
/// nothing held and random coordinates held; and no allocation per factor or solve.
#[test]
fn mass_solves_by_the_recursion_invert_the_mass_matrix() {
    let mut models: Vec<(String, Model)> = vec![
        ("paper files, 8 modes".into(), paper_files_modes(8)),
        ("mixed tree".into(), mixed_tree_with(true)),
        ("chain 6".into(), flexible_chain(6)),
    ];
    let mut rng = Lcg(99);
    for t in 0..6 {
        let nb = 2 + pick(&mut rng, 7);
        models.push((format!("tree{t}"), random_tree(&mut rng, nb)));
    }
    for (name, model) in &models {
        let n = model.dof();
        let mut data = Data::new(model);
        let mut aba = AbaData::new(model);
        for case in 0..2 {
            let (q, _, _) = state(model, &mut rng);
            let held: Vec<usize> = if case == 0 {
                Vec::new()
            } else {
                (0..n).filter(|_| rng.next() > 0.5).collect()
            };
            let mut m = kane::mass_matrix(model, &mut data, &q).unwrap().clone();
            for &c in &held {
                m.row_mut(c).fill(0.0);
                m.column_mut(c).fill(0.0);
                m[(c, c)] = 1.0;
            }
            let chol = m.clone().cholesky().expect("M̂ positive definite");
            kane::aba_mass_factor(model, &mut data, &mut aba, &q, &held).unwrap();
            let (mut worst_aba, mut worst_chol): (f64, f64) = (0.0, 0.0);
            let mut x = vec![0.0; n];
            for j in 0..n {
                x.fill(0.0);
                x[j] = 1.0;
                kane::aba_mass_solve(model, &mut data, &mut aba, &mut x).unwrap();
                let e = DVector::from_fn(n, |i, _| f64::from(u8::from(i == j)));
                let xa = DVector::from_column_slice(&x);
                let xc = chol.solve(&e);
                worst_aba = worst_aba.max(backward_error(&m, &e, &xa));
                worst_chol = worst_chol.max(backward_error(&m, &e, &xc));
            }
            println!(
                "{name:>20}: dof {n:3}, {} held: backward error of M̂⁻¹ by the recursion {worst_aba:.1e}, by Cholesky {worst_chol:.1e}",
                held.len()
            );
            assert!(
                worst_aba <= 4.0 * worst_chol + 1e-15,
                "{name}: {worst_aba:e} vs {worst_chol:e}"
            );
        }
        let (q, _, _) = state(model, &mut rng);
        let held: Vec<usize> = vec![0];
        assert!(
            allocation_free(|| {
                kane::aba_mass_factor(model, &mut data, &mut aba, &q, &held).unwrap();
                x_solve(model, &mut data, &mut aba);
            }),
            "{name} allocates"
        );
    }
}

fn x_solve(model: &Model, data: &mut Data, aba: &mut AbaData) {
    let mut x = [0.0; 512];
    let n = model.dof();
    x[0] = 1.0;
    kane::aba_mass_solve(model, data, aba, &mut x[..n]).unwrap();
}

/// The first-order Jacobian of an articulated-body simulation (`RobotSystem` on
/// `kane::ForwardPath::ArticulatedBody`) takes its M⁻¹K and M⁻¹C from the recursion
/// (`SecondOrderSystem::factor_mass`/`solve_mass`), with a motor held: its block −M̂⁻¹K is as
/// backward-stable as the composite path's (Cholesky of the formed M̂), and the two agree within
/// cond(M̂)·ε.
#[test]
fn the_jacobian_of_an_aba_simulation_uses_the_recursion() {
    use flexkane::integrators::{OdeSystem, SecondOrderAdapter, SecondOrderSystem};
    use flexkane::prelude::*;
    use flexkane::sim::Hold;
    let model = paper_files_modes(8);
    let n = model.dof();
    let mut rng = Lcg(4);
    let (q, v, _) = state(&model, &mut rng);
    let y = DVector::from_iterator(2 * n, q.iter().chain(v.iter()).copied());
    let motor = model.bodies.iter().find_map(|b| b.motor_coord).unwrap();
    let (mut m, mut k) = (DMatrix::zeros(n, n), DMatrix::zeros(n, n));
    let jac = |path: kane::ForwardPath, m: &mut DMatrix<f64>, k: &mut DMatrix<f64>| {
        let mut sys = RobotSystem::new(&model).with_forward_path(path);
        sys.hold(motor, Hold::Locked);
        let by_recursion = sys.factor_mass(0.0, &q).unwrap();
        sys.mass_matrix(0.0, &q, m).unwrap();
        assert!(sys.tangent_stiffness(0.0, &q, &v, k).unwrap());
        let mut adapter = SecondOrderAdapter::new(&mut sys);
        let mut j = DMatrix::zeros(2 * n, 2 * n);
        assert!(adapter.jacobian(0.0, &y, &mut j).unwrap());
        (j, by_recursion)
    };
    let (ja, by_recursion) = jac(kane::ForwardPath::ArticulatedBody, &mut m, &mut k);
    let (jc, by_recursion_c) = jac(kane::ForwardPath::Composite, &mut m, &mut k);
    assert!(by_recursion && !by_recursion_c);
    let be = |j: &DMatrix<f64>| {
        let x = -j.view((n, 0), (n, n)).into_owned();
        let norm = |a: &DMatrix<f64>| {
            a.row_iter()
                .map(|r| r.iter().map(|x| x.abs()).sum::<f64>())
                .fold(0.0, f64::max)
        };
        norm(&(&m * &x - &k)) / (norm(&m) * norm(&x) + norm(&k))
    };
    let (be_a, be_c) = (be(&ja), be(&jc));
    let eig = m.clone().symmetric_eigen().eigenvalues;
    let cond = eig.max() / eig.min();
    let d = (&ja - &jc).amax() / jc.amax();
    println!(
        "paper files, 8 modes: −M̂⁻¹K backward error by the recursion {be_a:.1e}, by Cholesky {be_c:.1e}; max|ΔJ|/max|J| = {d:.2e} (cond(M̂)·ε = {:.1e})",
        cond * f64::EPSILON
    );
    assert!(be_a <= 4.0 * be_c + 1e-15, "{be_a:e} vs {be_c:e}");
    assert!(d <= cond * f64::EPSILON, "{d:e}");
}
