"""A parameter sweep from Python over a thread pool (and a process pool), with its speed-up.

Each task is one call of `flexkane.simulate` (the CLI's scenario run): the paper robot's fall
from a different initial angle of joint 2, 3 s with the default radau5, returning the peak tip
deflection of link 2. `simulate` releases the interpreter lock while it integrates, so plain threads run the
tasks in parallel; processes do too (and are what a cluster scheduler runs).

    python python/examples/sweep.py [--workers 2] [--tasks 8]

The same `run_one` runs unchanged as a Ray task (`ray.remote(run_one).remote(x)`) or a Dask
task (`client.submit(run_one, x)`), see the README's "Python" section.
"""

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor, ThreadPoolExecutor
from pathlib import Path

import numpy as np

import flexkane

FALL = Path(__file__).resolve().parents[2] / "robots" / "paper" / "fall.yaml"


def run_one(joint2: float) -> float:
    """Peak |tip deflection| of link 2 [m] over 3 s of the fall from joint2 [rad]."""
    r = flexkane.simulate(FALL, t_end=3.0, set={"joint2": joint2})
    return float(np.hypot(r["tip.link2.y"], r["tip.link2.z"]).max())


def cpu_seconds():
    """CPU time of this process and of its finished children [s]."""
    t = os.times()
    return t.user + t.system + t.children_user + t.children_system


def timed(pool_cls, workers, xs):
    """Wall time [s], CPU time / wall time (the cores kept busy), results."""
    c0, t0 = cpu_seconds(), time.perf_counter()
    with pool_cls(max_workers=workers) as pool:
        out = list(pool.map(run_one, xs))
    wall = time.perf_counter() - t0
    return wall, (cpu_seconds() - c0) / wall, out


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--tasks", type=int, default=8)
    args = ap.parse_args()
    xs = list(np.linspace(-0.6, 0.6, args.tasks))
    run_one(0.0)  # warm up (page cache, allocator)
    c0, t_serial = cpu_seconds(), time.perf_counter()
    serial = [run_one(x) for x in xs]
    t_serial = time.perf_counter() - t_serial
    busy_serial = (cpu_seconds() - c0) / t_serial
    t_threads, busy_threads, threaded = timed(ThreadPoolExecutor, args.workers, xs)
    t_procs, busy_procs, processed = timed(ProcessPoolExecutor, args.workers, xs)
    assert threaded == serial and processed == serial  # deterministic runs
    for x, peak in zip(xs, serial):
        print(f"joint2 = {x:+.3f} rad: peak |tip link2| = {peak:.4f} m")
    print(f"{args.tasks} tasks on {os.cpu_count()} cores (cores kept busy = CPU time / wall time):")
    print(f"  serial:        {t_serial:.2f} s, {busy_serial:.2f} cores busy")
    print(f"  {args.workers} threads:     {t_threads:.2f} s, {busy_threads:.2f} cores busy, "
          f"speed-up {t_serial / t_threads:.2f}x")
    print(f"  {args.workers} processes:   {t_procs:.2f} s, {busy_procs:.2f} cores busy, "
          f"speed-up {t_serial / t_procs:.2f}x")


if __name__ == "__main__":
    main()
