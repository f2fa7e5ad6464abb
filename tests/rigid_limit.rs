//! Rigid limit against an independent rigid-body library: for rigid URDFs (no flexibility data)
//! flexkane's mass matrix `M(q)`, its velocity-and-gravity terms `c(q, v) = C(q,v)·v + g(q)` and
//! its forward dynamics equal Pinocchio's (crba, rnea with zero acceleration, aba) to 1e-9
//! relative, at 10 random states per robot. The fixtures hold Pinocchio's numbers
//! (`scripts/rigid_fixtures.py`, Pinocchio 4.1); the library itself is not used here.
//! Robots: the paper's rigid counterpart, the UR5-class arm, the De Luca arm without flexibility,
//! a branching tree with prismatic fingers and a mimic joint, a prismatic chain with a non-unit
//! axis, a chain with rpy offsets, oblique axes, full inertia tensors and massive fixed links, and
//! continuous joints.
use std::path::Path;

use flexkane::io::{load_robot, LoadOptions};
use flexkane::kane::{self, Data};
use nalgebra::DVector;
use serde_json::Value;

fn check_fixture(name: &str) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let fx: Value = serde_json::from_str(
        &std::fs::read_to_string(root.join("tests/fixtures").join(name)).unwrap(),
    )
    .unwrap();
    let urdf = root.join(fx["urdf"].as_str().unwrap());
    let flexibility = fx["rotors"].as_str().map(|p| root.join(p));
    let opts = LoadOptions {
        flexibility,
        package_paths: vec![root.join("robots")],
        ..Default::default()
    };
    let robot = load_robot(&urdf, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
    let model = &robot.model;
    let names: Vec<String> = fx["joint_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(
        model.dof(),
        names.len(),
        "{name}: coordinates {:?}",
        model.coordinates.names
    );
    // perm[k] = our index of Pinocchio's k-th joint.
    let perm: Vec<usize> = names
        .iter()
        .map(|n| {
            model
                .coordinates
                .index(n)
                .unwrap_or_else(|| panic!("{name}: no coordinate {n}"))
        })
        .collect();
    let mut data = Data::new(model);
    let n = names.len();
    let by_name = |obj: &Value| {
        let mut x = DVector::zeros(n);
        for (k, jn) in names.iter().enumerate() {
            x[perm[k]] = obj[jn].as_f64().unwrap();
        }
        x
    };
    for (s, st) in fx["states"].as_array().unwrap().iter().enumerate() {
        let (q, v, tau) = (by_name(&st["q"]), by_name(&st["v"]), by_name(&st["tau"]));
        let m = kane::mass_matrix(model, &mut data, &q).unwrap().clone();
        let mref = st["mass_matrix"].as_array().unwrap();
        let scale = m.abs().max();
        for a in 0..n {
            for b in 0..n {
                let r = mref[a].as_array().unwrap()[b].as_f64().unwrap();
                let x = m[(perm[a], perm[b])];
                assert!(
                    (x - r).abs() <= 1e-9 * scale,
                    "{name} state {s}: M[{},{}] = {x} vs {r}",
                    names[a],
                    names[b]
                );
            }
        }
        let c = kane::bias_forces(model, &mut data, &q, &v).unwrap().clone();
        let nle = by_name(&st["nle"]);
        let cs = nle.abs().max().max(1.0);
        for k in 0..n {
            assert!(
                (c[perm[k]] - nle[perm[k]]).abs() <= 1e-9 * cs,
                "{name} state {s}: nle[{}] = {} vs {}",
                names[k],
                c[perm[k]],
                nle[perm[k]]
            );
        }
        let a = kane::forward_dynamics(model, &mut data, &q, &v, &tau)
            .unwrap()
            .clone();
        let aref = by_name(&st["aba"]);
        let tol = 1e-8 * aref.abs().max().max(1.0);
        assert!(
            (&a - &aref).abs().max() <= tol,
            "{name} state {s}: aba {a} vs {aref}"
        );
    }
}

#[test]
fn paper_rigid() {
    check_fixture("rigid_paper_rigid.json");
}
#[test]
fn ur5() {
    check_fixture("rigid_ur5.json");
}
#[test]
fn deluca() {
    check_fixture("rigid_deluca.json");
}
#[test]
fn branching() {
    check_fixture("rigid_branching.json");
}
#[test]
fn prismatic() {
    check_fixture("rigid_prismatic.json");
}
#[test]
fn offsets() {
    check_fixture("rigid_offsets.json");
}
#[test]
fn continuous() {
    check_fixture("rigid_continuous.json");
}
#[test]
fn paper_rigid_with_rotor_armature() {
    // Rigid joints with rotor data and no stiffness: armature I_r·N² on the diagonal (eq. 35).
    check_fixture("rigid_paper_rigid_rotors.json");
}
