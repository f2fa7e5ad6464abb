//! Cost of the output layer per `states.csv` row, against the dynamics it records.
//!
//! Model: the paper's three-link robot with two modes per bending direction (14 coordinates:
//! 3 motors, 3 joints, 8 modes; 37 columns). Rows cycle through 64 random states so the number
//! formatting sees realistic digits. `states_row` writes to a real file (page cache) and includes
//! the final flush; `energy` is the `kane::energy` call a driver makes for the `energy.total`
//! column; `forward_dynamics` is one right-hand-side evaluation, for scale. `plot` draws the
//! standard figures (PNG and SVG, rigid overlay) of a 10 s run sampled every 1 ms.
//!
//! Machine: 2-core Intel Xeon shared with other jobs (load average 7–8 during the runs, so the
//! absolute figures are inflated and vary by up to 2× between runs; the ratios are the useful
//! part), rustc 1.95, `cargo bench --bench output`. Measured 2026-12-12 (two runs):
//! format_f64 73–93 ns per number (Rust's own `{}` formatting: 131 ns), states_row 3.4–3.5 µs
//! per 37-column row, energy 2.6 µs, forward_dynamics 20–29 µs; a row costs about a sixth of
//! one right-hand-side evaluation. plot: 194 ms for the four figures in both formats.

#[path = "../tests/common/mod.rs"]
mod common;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use flexkane::kane;
use flexkane::output::csv::{format_f64, StatesWriter};
use flexkane::output::plot::{self, PlotOptions};
use nalgebra::DVector;

fn bench(c: &mut Criterion) {
    let model = common::paper(2, false);
    let n = model.dof();
    assert_eq!(n, 14);
    let mut rng = common::Lcg(42);
    let states: Vec<_> = (0..64)
        .map(|_| {
            let (q, v) = common::random_state(&model, &mut rng);
            (q, v, rng.vector(n, 100.0))
        })
        .collect();
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("bench-output");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("states.csv");

    let mut g = c.benchmark_group("output");
    g.measurement_time(Duration::from_secs(3));
    g.bench_function("format_f64", |b| {
        let mut s = String::with_capacity(64);
        let xs: Vec<f64> = states
            .iter()
            .flat_map(|(q, _, _)| q.iter().copied())
            .collect();
        let mut i = 0;
        b.iter(|| {
            s.clear();
            format_f64(&mut s, black_box(xs[i % xs.len()]));
            i += 1;
            black_box(s.len())
        })
    });
    g.bench_function(BenchmarkId::new("states_row", n), |b| {
        b.iter_custom(|iters| {
            let mut w = StatesWriter::create(&model, &path).unwrap();
            let start = Instant::now();
            for i in 0..iters {
                let (q, v, tau) = &states[i as usize % states.len()];
                w.write_row(
                    i as f64 * 1e-3,
                    q.as_slice(),
                    v.as_slice(),
                    tau.as_slice(),
                    -1234.5678,
                )
                .unwrap();
            }
            w.flush().unwrap();
            start.elapsed()
        })
    });
    let mut data = kane::Data::new(&model);
    g.bench_function(BenchmarkId::new("energy", n), |b| {
        let mut i = 0;
        b.iter(|| {
            let (q, v, _) = &states[i % states.len()];
            i += 1;
            black_box(kane::energy(&model, &mut data, q, v).unwrap().total)
        })
    });
    g.bench_function(BenchmarkId::new("forward_dynamics", n), |b| {
        let mut i = 0;
        b.iter(|| {
            let (q, v, tau) = &states[i % states.len()];
            i += 1;
            black_box(kane::forward_dynamics(&model, &mut data, q, v, tau).unwrap()[0])
        })
    });
    g.finish();
    let _ = std::fs::remove_file(&path);

    // The standard figures of a 10 s run sampled every 1 ms (10 001 rows), with a rigid overlay.
    let rigid = model.rigid_counterpart();
    let (flex_csv, rigid_csv) = (dir.join("plot_states.csv"), dir.join("plot_rigid.csv"));
    for (m, p) in [(&model, &flex_csv), (&rigid, &rigid_csv)] {
        let mut w = StatesWriter::create(m, p).unwrap();
        let mut q = DVector::zeros(m.dof());
        let zero = DVector::zeros(m.dof());
        for k in 0..=10_000 {
            let t = k as f64 * 1e-3;
            for (i, x) in q.iter_mut().enumerate() {
                *x = 0.1 * (t * (1.0 + i as f64)).sin() + 0.01 * (40.0 * t).cos();
            }
            w.write_row(t, q.as_slice(), q.as_slice(), zero.as_slice(), -1.0)
                .unwrap();
        }
        w.finish().unwrap();
    }
    let out = dir.join("figures");
    std::fs::create_dir_all(&out).unwrap();
    let mut g = c.benchmark_group("plot");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("plot_states_10001_rows", |b| {
        b.iter(|| {
            plot::plot_states(
                &flex_csv,
                Some(&rigid_csv),
                &out,
                &PlotOptions::for_model(&model),
            )
            .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
