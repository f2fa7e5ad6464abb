//! `kane::forward_dynamics` called in a loop on one of the models of `benches/dynamics.rs`, at
//! the same state: for counting the instructions one call executes (`python3
//! scripts/instructions.py --per-call paper,paper_files` runs this under callgrind at two call
//! counts and prints the difference per call), where wall time on a shared machine is too noisy
//! to resolve a few per cent.
//!
//! Models: `paper` (the paper robot built in code, the default exact kinematics, 2 modes per
//! direction, as the bench `forward_dynamics/paper`), `paper_files` (its files: the paper's
//! linear model), `paper_defaults` (`paper_flex_defaults.yaml`: exact kinematics, 3
//! clamped-mass modes per direction), `ur5_rigid`, `ur5_flexible_joints_links`.
//!
//! Run: `cargo run --release --example forward_calls -- <model> [calls]` (default 100 000);
//! prints the mean wall time per call [µs].
#[path = "../tests/common/mod.rs"]
mod common;

use flexkane::kane::{self, Data};
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "paper".into());
    let calls: usize = match args.next().map(|x| x.parse()) {
        None => 100_000,
        Some(Ok(n)) => n,
        Some(Err(e)) => {
            eprintln!("calls: {e}");
            std::process::exit(2);
        }
    };
    let model = match name.as_str() {
        "paper" => common::paper(2, false),
        "paper_files" => common::bundled(
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex.yaml"),
        ),
        "paper_defaults" => common::bundled(
            "robots/paper/paper.urdf",
            Some("robots/paper/paper_flex_defaults.yaml"),
        ),
        "ur5_rigid" => common::bundled("robots/ur5_flex/ur5.urdf", None),
        "ur5_flexible_joints_links" => common::bundled(
            "robots/ur5_flex/ur5.urdf",
            Some("robots/ur5_flex/ur5_flex_links.yaml"),
        ),
        other => {
            eprintln!("unknown model {other:?} (paper, paper_files, paper_defaults, ur5_rigid, ur5_flexible_joints_links)");
            std::process::exit(2);
        }
    };
    let n = model.dof();
    let (q, v, tau) = common::bench_state(&model);
    let mut data = Data::new(&model);
    let start = std::time::Instant::now();
    for _ in 0..calls {
        // Each call at the same state does the whole work, the position pass included.
        data.invalidate_positions();
        if let Err(e) = kane::forward_dynamics(
            &model,
            &mut data,
            black_box(&q),
            black_box(&v),
            black_box(&tau),
        ) {
            eprintln!("forward dynamics failed: {e}");
            std::process::exit(1);
        }
    }
    let per_call = start.elapsed().as_secs_f64() * 1e6 / calls.max(1) as f64;
    println!("{name}: {n} coordinates, {calls} calls, {per_call:.3} µs per call");
}
