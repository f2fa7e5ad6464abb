"""A parameter sweep from Python over a thread pool (and a process pool), with its speed-up.

Each task is one call of `flexkane.simulate` (the CLI's scenario run): the paper robot's fall
from a different initial angle of joint 2, 1 s with dopri5, returning the peak tip deflection of
link 2. `simulate` releases the interpreter lock while it integrates, so plain threads run the
tasks in parallel; processes do too (and are what a cluster scheduler runs).

    python python/examples/sweep.py [--workers 2] [--tasks 8]

The same `run_one` runs unchanged as a Ray task (`ray.remote(run_one).remote(x)`) or a Dask
task (`client.submit(run_one, x)`), see the README's "Python" section.
"""

import argparse
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np

import flexkane

FALL = Path(__file__).resolve().parents[2] / "robots" / "paper" / "fall.yaml"


def run_one(joint2: float) -> float:
    """Peak |tip deflection| of link 2 [m] over 1 s of the fall from joint2 [rad]."""
    r = flexkane.simulate(FALL, t_end=1.0, integrator="dopri5", set={"joint2": joint2})
    return float(np.hypot(r["tip.link2.y"], r["tip.link2.z"]).max())


def timed(pool_cls, workers, xs):
    t0 = time.perf_counter()
    with pool_cls(max_workers=workers) as pool:
        out = list(pool.map(run_one, xs))
    return time.perf_counter() - t0, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tasks", type=int, default=8)
    args = ap.parse_args()
    xs = list(np.linspace(-0.6, 0.6, args.tasks))
    run_one(0.0)  # warm up (page cache, allocator)
    t_serial = time.perf_counter()
    serial = [run_one(x) for x in xs]
    t_serial = time.perf_counter() - t_serial
    t_threads, threaded = timed(ThreadPoolExecutor, args.workers, xs)
    t_procs, processed = timed(ProcessPoolExecutor, args.workers, xs)
    assert threaded == serial and processed == serial  # deterministic runs
    for x, peak in zip(xs, serial):
        print(f"joint2 = {x:+.3f} rad: peak |tip link2| = {peak:.4f} m")
    print(f"{args.tasks} tasks: serial {t_serial:.2f} s; {args.workers} threads {t_threads:.2f} s "
          f"(speed-up {t_serial / t_threads:.2f}x); {args.workers} processes {t_procs:.2f} s "
          f"(speed-up {t_serial / t_procs:.2f}x)")


if __name__ == "__main__":
    main()
