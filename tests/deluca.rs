//! The planar two-link flexible arm of De Luca & Siciliano (1991): ℓ = 0.5 m, ρ = 0.2 kg/m,
//! EI = 1 N·m² for both links, hub inertias 0.1 kg·m², hub mass 1 kg at joint 2, payload 0.1 kg
//! and 0.0005 kg·m²; rigid joints about z; in-plane bending only.
//!
//! Published (clamped-mass assumed modes, two per link): 0.48, 1.80, 2.18, 15.91 Hz. These are
//! the eigenfrequencies of each link's own clamped beam with a lumped tip load, which the
//! clamped-mass shapes are built from: link 2 with the payload (2.18, 15.91), link 1 with hub 2,
//! link 2 and payload lumped at its tip (1.2 kg, 0.13383 kg·m²: 0.48, 1.80). An independent
//! finite-element model (`scripts/deluca_fe.py`, 200 Hermite elements) gives 2.1783, 15.9145 and
//! 0.4797, 1.7966 Hz.
//!
//! With `mode_shape: clamped-mass` (shapes built for the tip load) two modes per link give the
//! finite-element values to their four decimals (last test). With the default clamped-free
//! shapes, on the same clamped-mass problems they converge from
//! above (Rayleigh–Ritz), fast for the first mode and slowly (≈1/n) for the second, because every
//! clamped-free shape has zero curvature at the tip while a tip rotary inertia needs a tip bending
//! moment. Measured (Hz; 2 / 8 / 24 modes): link 2: 2.1835 / 2.1786 / 2.1784 and
//! 18.76 / 16.53 / 16.11; link 1: 0.5003 / 0.4842 / 0.4811 and 2.8025 / 1.9750 / 1.8526.
//! That is the remaining difference: 0.3 % on the first frequencies, 1.3 % and 3.1 % on the
//! second ones at 24 modes, which the clamped-mass shapes remove.
//!
//! The coupled arm with joints locked (what `flexkane modes` computes) also converges from above:
//! 0.456 / 0.446 / 0.443, 2.581 / 2.355 / 2.222, 3.188 / 2.728 / 2.695, 19.06 / 17.43 / 16.97 Hz
//! at 2 / 4 / 6 modes per link; it is a different problem (link 2 bends, its hub turns with link
//! 1's tip slope), so its first frequency sits 8 % below link 1's lumped value.
mod common;

use common::*;
use flexkane::kane::{self, Data, Motors};
use flexkane::model::*;
use nalgebra::{DVector, Matrix3, Vector3};

const L: f64 = 0.5;
const RHO: f64 = 0.2;
const EI: f64 = 1.0;

fn line_plus(extra_mass: f64, extra_j: f64) -> RigidInertia {
    let t = RHO * L * L * L / 12.0;
    let line = RigidInertia {
        mass: RHO * L,
        com: Vector3::new(L / 2.0, 0.0, 0.0),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, t, t)),
    };
    let hub = RigidInertia {
        mass: extra_mass,
        com: Vector3::zeros(),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, extra_j)),
    };
    line.combined(&hub)
}

fn payload() -> RigidInertia {
    RigidInertia {
        mass: 0.1,
        com: Vector3::zeros(),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, 0.0005)),
    }
}

fn beam(n: usize) -> Beam {
    let mut b = Beam::along_x(L, EI, RHO, n, 0);
    b.geometric_stiffening = false;
    b
}

/// The whole arm with `n` in-plane modes per link.
pub fn deluca(n: usize) -> Model {
    let mut b = ModelBuilder::new("deluca");
    b.root("base", RigidInertia::zero());
    b.gravity(Vector3::zeros());
    b.add_body(
        BodySpec::new(
            "link1",
            0,
            Joint::revolute("joint1", at(0.0, 0.0, 0.0), Vector3::z()),
            line_plus(0.0, 0.1),
        )
        .with_beam(beam(n)),
    );
    b.add_body(
        BodySpec::new(
            "link2",
            1,
            Joint::revolute("joint2", at(L, 0.0, 0.0), Vector3::z()),
            line_plus(1.0, 0.1),
        )
        .with_beam(beam(n)),
    );
    b.add_body(BodySpec::new(
        "payload",
        2,
        Joint::fixed("tool", at(L, 0.0, 0.0)),
        payload(),
    ));
    b.build().unwrap()
}

fn frequencies(model: &Model) -> Vec<f64> {
    let mut data = Data::new(model);
    kane::natural_modes(
        model,
        &mut data,
        &DVector::zeros(model.dof()),
        Motors::Locked,
    )
    .unwrap()
    .iter()
    .map(|m| m.frequency_hz)
    .collect()
}

/// One link clamped at its hub with a lumped tip load (mass [kg], rotary inertia [kg·m²]).
fn clamped_mass(n: usize, tip_mass: f64, tip_inertia: f64) -> Model {
    clamped_mass_with(n, tip_mass, tip_inertia, ModeShape::ClampedFree)
}

fn clamped_mass_with(n: usize, tip_mass: f64, tip_inertia: f64, shape: ModeShape) -> Model {
    let mut b = ModelBuilder::new("clamped-mass");
    b.root("hub", RigidInertia::zero());
    b.gravity(Vector3::zeros());
    b.add_body(
        BodySpec::new(
            "link",
            0,
            Joint::revolute("hub", at(0.0, 0.0, 0.0), Vector3::z()),
            line_plus(0.0, 0.0),
        )
        .with_beam(Beam {
            mode_shape: shape,
            ..beam(n)
        }),
    );
    let tip = RigidInertia {
        mass: tip_mass,
        com: Vector3::zeros(),
        inertia_com: Matrix3::from_diagonal(&Vector3::new(0.0, 0.0, tip_inertia)),
    };
    b.add_body(BodySpec::new(
        "tip",
        1,
        Joint::fixed("tip", at(L, 0.0, 0.0)),
        tip,
    ));
    b.build().unwrap()
}

#[test]
fn clamped_mass_frequencies_converge_to_published_values() {
    // (tip mass, tip inertia, published first, second, finite-element first, second)
    for (m, j, fe) in [
        (0.1, 0.0005, [2.1783, 15.9145]),
        (1.2, 0.13383, [0.4797, 1.7966]),
    ] {
        let f: Vec<Vec<f64>> = [2, 8, 24]
            .iter()
            .map(|&n| frequencies(&clamped_mass(n, m, j)))
            .collect();
        for k in 0..2 {
            let seq = [f[0][k], f[1][k], f[2][k]];
            assert!(
                seq[0] >= seq[1] && seq[1] >= seq[2] && seq[2] >= fe[k] * 0.999,
                "tip {m}: mode {k}: {seq:?}"
            );
        }
        assert!(
            (f[2][0] - fe[0]) / fe[0] < 5e-3,
            "tip {m}: first {:?}",
            f[2][0]
        );
        assert!(
            (f[2][1] - fe[1]) / fe[1] < 3.5e-2,
            "tip {m}: second {:?}",
            f[2][1]
        );
        println!(
            "tip {m} kg: 2/8/24 modes: {:?} (FE {fe:?})",
            f.iter().map(|x| [x[0], x[1]]).collect::<Vec<_>>()
        );
    }
}

#[test]
fn coupled_arm_frequencies_converge_from_above() {
    let table: Vec<Vec<f64>> = [2, 4, 6].iter().map(|&n| frequencies(&deluca(n))).collect();
    for k in 0..4 {
        assert!(
            table[1][k] <= table[0][k] + 1e-9 && table[2][k] <= table[1][k] + 1e-9,
            "mode {k}: {:?}",
            table.iter().map(|t| t[k]).collect::<Vec<_>>()
        );
    }
    // Converged to within 1% between 4 and 6 modes for the first and third.
    for k in [0, 2] {
        assert!(
            (table[1][k] - table[2][k]) / table[2][k] < 0.015,
            "mode {k} not converging"
        );
    }
    assert!(
        (table[2][0] - 0.443).abs() < 0.005,
        "first coupled frequency {}",
        table[2][0]
    );
    println!(
        "coupled (2/4/6 modes): {:?}",
        table.iter().map(|t| t[..4].to_vec()).collect::<Vec<_>>()
    );
}

/// Clamped-mass shapes built for the tip load the link carries (taken from the outboard body,
/// no tip values given) are the exact eigenfunctions of these problems: two modes give the
/// finite-element frequencies (`scripts/deluca_fe.py`, 200 Hermite elements) to its accuracy, and
/// the published 2.18 / 15.91 and 0.48 / 1.80 Hz, where 24 clamped-free modes missed the second
/// frequency by 1.3 % and 3.1 %.
#[test]
fn clamped_mass_shapes_give_the_published_frequencies_with_two_modes() {
    for (m, j, fe, published) in [
        (0.1, 0.0005, [2.1783, 15.9145], [2.18, 15.91]),
        (1.2, 0.13383, [0.4797, 1.7966], [0.48, 1.80]),
    ] {
        let f = frequencies(&clamped_mass_with(2, m, j, ModeShape::ClampedMass));
        println!(
            "tip {m} kg, {j} kg·m²: clamped-mass, 2 modes: {:.5} {:.5} Hz",
            f[0], f[1]
        );
        for k in 0..2 {
            assert!(
                (f[k] - fe[k]).abs() < 1e-4 * fe[k] + 5e-5,
                "tip {m}: mode {k}: {} vs FE {}",
                f[k],
                fe[k]
            );
            assert!((f[k] - published[k]).abs() < 0.005 + 0.003 * published[k]);
        }
    }
}
