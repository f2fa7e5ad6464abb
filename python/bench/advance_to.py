"""What a control loop written in Python around `Simulator.advance_to` costs per 1 kHz tick.

The paper robot (14 coordinates, radau5 rtol 1e-6, atol 1e-8, gravity on) held by a PD law at
1 kHz for 2 s: once as a Python loop, one `advance_to(t_k+1, tau_k)` per tick with the law in
NumPy, and once as `Simulator.track` with the same law in Rust (`flexkane.PD`), the Rust tick.
The difference of the two per-tick times is what the Python loop adds on top of the Rust tick
(the call, its arguments, the law, `sim.q` / `sim.v`); the same calls with zero-length advances
time that Python side alone, without the run-to-run noise of the integration on a shared
machine. The integrator counters of both runs are printed too: with one integrator session
across the calls, the loop takes the same steps and Jacobians as `track` (the same numbers, bit
for bit), far fewer Jacobians than ticks.

    python python/bench/advance_to.py [--repeat 3] [--t-end 2.0]
"""

import argparse
import time
from pathlib import Path

import numpy as np

import flexkane

PAPER = Path(__file__).resolve().parents[2] / "robots" / "paper"
GAINS = dict(kp=[4e5, 4e5, 1e5], kd=[6e4, 6e4, 1.5e4], target=[0.3, -0.2, 0.1])
RATE = 1000.0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--t-end", type=float, default=2.0)
    args = ap.parse_args()
    model = flexkane.load(PAPER / "paper.urdf", PAPER / "paper_flex.yaml")
    idx = np.array(model.actuated)
    kp, kd, target = (np.array(GAINS[k]) for k in ("kp", "kd", "target"))
    ticks = int(round(args.t_end * RATE))
    period = 1.0 / RATE

    def loop():
        sim = flexkane.Simulator(model, rtol=1e-6, atol=1e-8)
        t0 = time.perf_counter()
        q, v = sim.q, sim.v
        for k in range(ticks):
            sim.advance_to((k + 1) * period, kp * (target - q[idx]) - kd * v[idx])
            q, v = sim.q, sim.v
        return time.perf_counter() - t0, sim.stats, q

    def python_side():
        # The same calls without integration: zero-length advances (the tau of the first tick
        # held, so the integrator has nothing to do): the call, its arguments, the lock released
        # and taken again, the law, `sim.q` / `sim.v`.
        sim = flexkane.Simulator(model, rtol=1e-6, atol=1e-8)
        q, v = sim.q, sim.v
        tau = kp * (target - q[idx]) - kd * v[idx]
        sim.advance_to(0.0, tau)
        t0 = time.perf_counter()
        for _ in range(ticks):
            kp * (target - q[idx]) - kd * v[idx]
            sim.advance_to(0.0, tau)
            q, v = sim.q, sim.v
        return time.perf_counter() - t0

    def rust():
        sim = flexkane.Simulator(model, rtol=1e-6, atol=1e-8)
        t0 = time.perf_counter()
        sim.track(ticks * period, flexkane.PD(**GAINS), rate=RATE, dt=0.01)
        return time.perf_counter() - t0, sim.stats, sim.q

    best_loop = best_rust = best_side = np.inf
    for _ in range(args.repeat):
        tl, sl, ql = loop()
        tr, sr, qr = rust()
        best_loop, best_rust = min(best_loop, tl), min(best_rust, tr)
        best_side = min(best_side, python_side())
    us_loop, us_rust = 1e6 * best_loop / ticks, 1e6 * best_rust / ticks
    dq = float(np.max(np.abs(ql - qr)))
    keys = ("accepted_steps", "rejected_steps", "jacobian_evals", "factorizations", "f_evals")
    print(f"paper robot, radau5 rtol 1e-6, PD at {RATE:.0f} Hz for {args.t_end} s "
          f"({ticks} ticks), best of {args.repeat}:")
    print(f"  Python loop over advance_to:  {best_loop:.3f} s = {us_loop:.1f} us/tick")
    print(f"  Rust tick (track, flexkane.PD): {best_rust:.3f} s = {us_rust:.1f} us/tick")
    print(f"  Python loop on top of the Rust tick: {us_loop - us_rust:.1f} us/tick")
    print(f"  the Python side alone (zero-length advances): {1e6 * best_side / ticks:.1f} us/tick")
    print("  counters  loop: " + ", ".join(f"{k} {sl[k]}" for k in keys))
    print("  counters track: " + ", ".join(f"{k} {sr.get(k)}" for k in keys))
    print(f"  max |q_loop - q_track| at the end: {dq:.3g}")


if __name__ == "__main__":
    main()
