//! Cost of one control tick for the 6-DoF arm (robots/ur5_flex, 12 coordinates): measurement
//! update, the elastic-joint feedforward controller (three rigid inverse-dynamics passes along
//! the reference) and the clarabel allocation QP (6 actuators, effort and rate limits, updated
//! in place), and each part alone. Also computed torque on the rigid counterpart.
//!
//! Machine: 2 cores shared with other jobs (container), bench profile. Measured
//! (`cargo bench --bench control`, criterion median): full tick 30.6 µs (of which the
//! elastic-joint feedforward 4.6 µs, the rest measurement and the QP); computed torque alone
//! 1.5 µs; the allocation QP alone 41.6 µs when re-solved with its rate bounds active (the tick
//! case above re-solves an interior problem). A 1 kHz loop spends about 3 % of its period here.
use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use flexkane::control::*;
use flexkane::io::{load_robot, LoadOptions};
use nalgebra::DVector;

fn ur5() -> flexkane::Model {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("robots");
    let dir = root.join("ur5_flex");
    let opts = LoadOptions {
        flexibility: Some(dir.join("ur5_flex.yaml")),
        package_paths: vec![root.clone()],
        ..Default::default()
    };
    load_robot(&dir.join("ur5.urdf"), &opts)
        .expect("robots/ur5_flex loads")
        .model
}

fn bench(c: &mut Criterion) {
    let model = ur5();
    let map = JointMap::new(&model);
    let nj = map.len();
    let th0 = DVector::from_row_slice(&[0.0, -1.57, 0.0, -1.57, 0.0, 0.0]);
    let th1 = DVector::from_row_slice(&[1.5, -0.4, -1.4, -0.3, 1.2, 1.0]);
    let reference = Quintic::new(th0.clone(), th1, 0.0, 1.0).unwrap();
    let (q, _) = static_equilibrium(&model, &th0).unwrap();
    let v = DVector::from_element(model.dof(), 0.1);
    let mut meas = Measurement::new(&model, Sensing::Motor);
    let mut sample = RefSample::zeros(nj);
    let mut desired = DVector::zeros(nj);
    let mut u = DVector::zeros(nj);
    let mut ff =
        FlexibleFeedforward::new(&model, pd_gains(&model, &th0, 30.0, 1.0).unwrap()).unwrap();
    let mut ct = ComputedTorque::new(&model, Gains::bandwidth(nj, 30.0, 1.0)).unwrap();
    let mut cfg = AllocationConfig::one_per_joint(&model);
    for a in &mut cfg.actuators {
        a.rate = Some(2e4);
    }
    let mut alloc = Allocator::new(cfg).unwrap();
    let t = 0.4;
    // Each tick at a new state, as in a run: two states a hair apart (time and coordinates), in
    // turn, so that no dynamics call reuses the position pass its `Data` kept from the tick
    // before (`kane::Data`).
    let mut q2 = q.clone();
    q2[0] += 1e-9;
    let states = [(t, q.clone()), (t + 1e-9, q2)];
    // Each state's measurement and reference sample, for the controllers alone.
    let metered: Vec<(Measurement, RefSample)> = states
        .iter()
        .map(|(ti, qi)| {
            let mut m = Measurement::new(&model, Sensing::Motor);
            m.update(&model, &map, *ti, qi, &v);
            let mut r = RefSample::zeros(nj);
            reference.sample(*ti, &mut r);
            (m, r)
        })
        .collect();
    let mut g = c.benchmark_group("control_tick_ur5");
    let mut k = 0;
    g.bench_function("tick: measurement + flexible feedforward + QP", |b| {
        b.iter(|| {
            k ^= 1;
            let (ti, qi) = &states[k];
            meas.update(&model, &map, *ti, qi, &v);
            reference.sample(*ti, &mut sample);
            ff.compute(*ti, &reference, &sample, &meas, &mut desired)
                .unwrap();
            black_box(alloc.allocate(&desired, 1e-3, &mut u));
        })
    });
    g.bench_function("flexible feedforward alone", |b| {
        b.iter(|| {
            k ^= 1;
            let (m, r) = &metered[k];
            ff.compute(states[k].0, &reference, r, m, black_box(&mut desired))
                .unwrap()
        })
    });
    g.bench_function("computed torque alone", |b| {
        b.iter(|| {
            k ^= 1;
            let (m, r) = &metered[k];
            ct.compute(states[k].0, &reference, r, m, black_box(&mut desired))
                .unwrap()
        })
    });
    g.bench_function("allocation QP alone", |b| {
        b.iter(|| black_box(alloc.allocate(&desired, 1e-3, &mut u)))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
