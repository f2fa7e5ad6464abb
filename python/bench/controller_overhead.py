"""What a Python controller costs per tick on top of the Rust tick.

The paper robot (14 coordinates, radau5 rtol 1e-6) held by a PD law at 1 kHz for 2 s (2001
ticks), once with the law in Python (NumPy, called with the lock at every tick) and once with
the same law in Rust (`flexkane.PD`): both runs are bit-identical (same ticks, same states,
same integrator steps), so the difference of their wall times divided by the ticks is the
price of the Python call (GIL, NumPy arrays in and out, the user's arithmetic); the Simulator
also times those calls from inside the loop (`summary["controller_time"]`), which is not blurred
by the run-to-run noise of the integration on a shared machine. Also the loop written in Python
around `advance_to` (one call per tick).

    python python/bench/controller_overhead.py [--repeat 7]
"""

import argparse
import time
from pathlib import Path

import numpy as np

import flexkane

PAPER = Path(__file__).resolve().parents[2] / "robots" / "paper"
GAINS = dict(kp=[4e5, 4e5, 1e5], kd=[6e4, 6e4, 1.5e4], target=[0.3, -0.2, 0.1])
T_END, RATE = 2.0, 1000.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    model = flexkane.load(PAPER / "paper.urdf", PAPER / "paper_flex.yaml")
    idx = np.array(model.actuated)
    kp, kd, target = (np.array(GAINS[k]) for k in ("kp", "kd", "target"))

    def python_pd(t, q, v):
        return kp * (target - q[idx]) - kd * v[idx]

    def run(controller):
        sim = flexkane.Simulator(model, rtol=1e-6, atol=1e-8)
        t0 = time.perf_counter()
        r = sim.track(T_END, controller, rate=RATE, dt=0.01)
        return time.perf_counter() - t0, r, sim.stats

    def run_loop():
        sim = flexkane.Simulator(model, rtol=1e-6, atol=1e-8)
        t0 = time.perf_counter()
        q, v = sim.q, sim.v
        for k in range(int(T_END * RATE)):
            sim.advance_to((k + 1) / RATE, python_pd(k / RATE, q, v))
            q, v = sim.q, sim.v
        return time.perf_counter() - t0

    best = {"rust": np.inf, "python": np.inf, "loop": np.inf, "calls": np.inf}
    for _ in range(args.repeat):
        tr, rr, sr = run(flexkane.PD(**GAINS))
        tp, rp, sp = run(python_pd)
        tl = run_loop()
        assert np.array_equal(rr.values, rp.values) and sr == sp
        best["rust"] = min(best["rust"], tr)
        best["python"] = min(best["python"], tp)
        best["loop"] = min(best["loop"], tl)
        best["calls"] = min(best["calls"], rp.summary["controller_time"])
    ticks = sp["ticks"]
    per = {k: 1e6 * v / ticks for k, v in best.items()}
    print(f"paper robot, radau5, {ticks} ticks at {RATE:.0f} Hz, "
          f"{sp['accepted_steps']} steps, best of {args.repeat}:")
    print(f"  Rust PD (flexkane.PD):          {best['rust']:.3f} s  = {per['rust']:.1f} us/tick")
    print(f"  Python PD in Simulator.track:   {best['python']:.3f} s  = {per['python']:.1f} us/tick")
    print(f"  Python loop over advance_to:    {best['loop']:.3f} s  = {per['loop']:.1f} us/tick")
    print(f"  difference Python - Rust:       {per['python'] - per['rust']:.1f} us/tick")
    print(f"  Python controller calls, timed inside the loop (lock, arrays in and out, the law): "
          f"{per['calls']:.1f} us/tick")


if __name__ == "__main__":
    main()
