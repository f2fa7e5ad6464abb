"""Error versus wall time at matched accuracy: MuJoCo lumped chains against flexkane (issue 12).

One invocation on one machine:

* MuJoCo: the lumped-segment chain of scripts/reference_chain.py (the full 3-D chain, every
  bending hinge and joint; rigid finite elements, half-length end pieces, two bending hinges
  EI/l per node, Spong rotors) with 5, 10, 20, 40 segments per flexible link, integrated by
  `implicitfast` and by `RK4`, each at its own largest stable step, found by bisection: stable =
  finishes 10 s without blow-up (NaN, MuJoCo's bad-acceleration reset) and within 2x the error of
  a 4x-finer step. Wall time = the mj_step loop for 10 s (no sampling overhead inside: the loop is
  mj_step(nstep) between samples; the samples' kinematics are computed afterwards). Chains longer
  than --finer-max (20) segments, whose single run takes minutes, are not bisected: they start from
  the step / linear-limit ratio the 20-segment chain found, shrink by 1.15 until a run finishes,
  skip the 4x-finer check and are timed once (--mj-repeat-max); --rk4-max N leaves RK4 out above N
  segments (a 40-segment RK4 run is about 15 minutes on a loaded 2-core machine).
* flexkane: the CLI binary given by --flexkane (default target/release/flexkane), through a
  generated scenario and flexibility overlay in a temp dir: the paper robot's physical data
  (robots/paper/paper_flex.yaml without its modelling options, so flexkane's defaults apply) with
  1-3 modes per direction, integrators radau5, dopri5, generalized-alpha, hht-alpha at a few
  tolerances / steps, and the plain defaults run (no integrator options), marked. Wall time =
  `wall_time − output_time` of its summary.json: the run without the output samples' energy and
  states.csv rows, as MuJoCo's loop is timed without its samples' kinematics (binaries older
  than the `output_time` field: `wall_time`).
* Score: the worst deviation of link 2's tip deflection (components y and z, each in % of its
  own peak in the reference; a component whose peak is below 1e-3 of the other's, e.g. y in the
  planar brakes-on case, is left out) from tests/fixtures/reference/<case>.csv, over 10 s for
  the brakes-on case (paper_locked_g1), and over [0, horizon] for the fall (paper_fall_g1), the
  horizon being the time up to which the reference's own refinements agree within 1 % of the
  peaks (its .json, agreement_horizon_1pct).
* Timing: best of N (--repeat, default 3), the runs interleaved (every setting once per round).

Output: a markdown table (printed, and written to docs/img/pareto.md) and log-log PNGs of error
vs wall time: docs/img/pareto_locked.png, docs/img/pareto_fall.png.

Run: pip install mujoco numpy pyyaml matplotlib; cargo build --release;
     python3 scripts/pareto.py [--flexkane PATH] [--quick] [--repeat N] [--cases locked,fall]
     (the committed docs/img/pareto.* come from `python3 scripts/pareto.py --rk4-max 20`: 23 minutes
     on the shared 2-core machine, most of it MuJoCo's 20- and 40-segment chains)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time

import numpy as np
import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import reference_chain as rc  # noqa: E402

ROOT = rc.ROOT
IMG = os.path.join(ROOT, "docs", "img")
CASES = {"locked": "paper_locked_g1", "fall": "paper_fall_g1"}
LINK = "link2"
# Modelling options stripped from the paper's overlay so that flexkane's defaults apply.
MODEL_OPTIONS = {"geometric_stiffening", "kinematics", "mode_shape", "tip_mass", "tip_inertia"}


# ----------------------------------------------------------------------------------------------
# Reference and score
# ----------------------------------------------------------------------------------------------


def load_reference(case):
    path = os.path.join(rc.FIXTURES, case)
    with open(path + ".json") as f:
        meta = json.load(f)
    with open(path + ".csv") as f:
        header = f.readline().strip().split(",")
    data = np.loadtxt(path + ".csv", delimiter=",", skiprows=1)
    cols = {h: data[:, i] for i, h in enumerate(header)}
    horizon = meta["agreement_horizon_1pct"] if case.startswith("paper_fall") else meta["t_end"]
    return cols, horizon, meta


def score(ref, horizon, t, series):
    """Worst deviation [% of the reference peak] of tip.link2.y / .z over [0, horizon];
    `series` maps column -> values at times t. None if the run did not reach the horizon."""
    if t[-1] < horizon - 1e-9:
        return None
    tr = ref["t"]
    m = tr <= horizon + 1e-9
    peaks = {c: np.max(np.abs(ref[c][m])) for c in (f"tip.{LINK}.y", f"tip.{LINK}.z")}
    top = max(peaks.values())
    worst = 0.0
    for c, p in peaks.items():
        if p < 1e-3 * top:
            continue
        v = np.interp(tr[m], t, series[c])
        if not np.all(np.isfinite(v)):
            return float("inf")
        worst = max(worst, 100.0 * np.max(np.abs(v - ref[c][m])) / p)
    return worst


# ----------------------------------------------------------------------------------------------
# MuJoCo
# ----------------------------------------------------------------------------------------------


class MjRun:
    """One MuJoCo chain (full 3-D) for a case, S segments, an integrator."""

    def __init__(self, case, S, integrator):
        import mujoco

        # The bisection's blown-up trials are expected: keep MuJoCo's warnings off the terminal
        # and out of MUJOCO_LOG.TXT (the runs detect them through data.warning).
        mujoco.set_mju_user_warning(lambda msg: None)
        self.mujoco = mujoco
        self.case, self.S, self.integrator = case, S, integrator
        self.model, self.info, _ = rc.make_model(case, S, dt=1e-4, integrator=integrator, planar=False)
        self.omega = rc.omega_max(self.model)
        self.sampler = rc.Sampler(self.model, self.info)

    def run(self, dt, t_end, sample=rc.SAMPLE_DT):
        """Returns (finished, wall, t, series). The wall time is that of the mj_step loop."""
        mujoco, model = self.mujoco, self.model
        model.opt.timestep = dt
        data = mujoco.MjData(model)
        rc.set_initial(model, data, self.info, rc.CASES[self.case]["v0"])
        per = max(1, int(math.floor(sample / dt + 1e-9)))  # samples at most `sample` apart
        n = int(math.ceil(t_end / (per * dt) - 1e-9))  # the last one at or just past t_end
        qpos = np.empty((n + 1, model.nq))
        qpos[0] = data.qpos
        bad = mujoco.mjtWarning.mjWARN_BADQACC
        wall = 0.0
        for i in range(1, n + 1):
            t0 = time.perf_counter()
            mujoco.mj_step(model, data, nstep=per)
            wall += time.perf_counter() - t0
            if data.warning[bad].number > 0 or not np.all(np.isfinite(data.qpos)):
                return False, wall, None, None
            qpos[i] = data.qpos
        t = np.arange(n + 1) * per * dt
        wall *= t_end / t[-1]  # the loop ran up to one sample interval past t_end
        rows = np.empty((n + 1, len(self.sampler.cols)))
        for i in range(n + 1):
            data.qpos[:] = qpos[i]
            mujoco.mj_kinematics(model, data)
            rows[i] = self.sampler(data)
        series = {c: rows[:, k] for k, c in enumerate(self.sampler.cols)}
        if np.max(np.abs(series[f"tip.{LINK}.z"])) > 7.11:  # past the link's length: blown up
            return False, wall, None, None
        return True, wall, t, series


def largest_stable_step(mj, ref, horizon, t_end, log, rel=1.05, check_finer=True, ratio_hint=None):
    """Bisection on dt for the largest step that finishes 10 s and whose error is within 2x that
    of a 4x finer step. Brackets around the linear stability estimate (2/omega_max for
    implicitfast, 2.785/omega_max for RK4; omega_max of the chain at rest), then bisects until
    the bracket is within `rel`. A run that blows up stops at once, so the failed trials are cheap.
    `check_finer` False (the 40-segment chains, whose 4x finer run alone takes minutes) skips the
    accuracy condition."""
    lim = (2.785 if mj.integrator == "RK4" else 2.0) / mj.omega
    cache = {}

    def ok(dt):
        if dt not in cache:
            fin, wall, t, s = mj.run(dt, t_end)
            cache[dt] = (fin, wall, score(ref, horizon, t, s) if fin else None)
        return cache[dt]

    if ratio_hint is not None:
        # The long chains: start from the ratio step / linear limit the bisection found on the
        # next shorter chain, and shrink by 1.15 until a run finishes (no bisection: each run of
        # a 40-segment chain takes minutes).
        dt = ratio_hint * lim
        for _ in range(6):
            if ok(dt)[0]:
                log(f"    MuJoCo {mj.case} S = {mj.S} {mj.integrator}: omega_max {mj.omega:.4g} rad/s, linear limit "
                    f"{lim:.3g} s, step {dt:.3g} s from the shorter chain's ratio {ratio_hint:.3f} (error "
                    f"{fmt_err(ok(dt)[2])}; {len(cache)} runs; no bisection, no 4x-finer check)")
                return dt, cache
            dt /= 1.15
        return None, cache

    lo = hi = None
    dt = lim
    for _ in range(8):
        if ok(dt)[0]:
            lo = dt
            if hi is not None:
                break
            dt *= 1.15
        else:
            hi = dt
            if lo is not None:
                break
            dt /= 1.15
    if lo is None:
        return None, cache
    if hi is None:
        hi = lo * 1.15
    while hi / lo > rel:
        mid = math.sqrt(lo * hi)
        if ok(mid)[0]:
            lo = mid
        else:
            hi = mid
    finer = "skipped"
    if check_finer:
        for _ in range(6):
            e = ok(lo)[2]
            fin4, _, e4 = ok(lo / 4)
            if fin4 and e is not None and e4 is not None and e <= 2 * max(e4, 1e-6):
                break
            lo /= 1.5
        finer = fmt_err(ok(lo / 4)[2])
    log(f"    MuJoCo {mj.case} S = {mj.S} {mj.integrator}: omega_max {mj.omega:.4g} rad/s, "
        f"linear limit {lim:.3g} s, largest stable step {lo:.3g} s (error {fmt_err(ok(lo)[2])}, "
        f"4x finer {finer}; {len(cache)} runs)")
    return lo, cache


# ----------------------------------------------------------------------------------------------
# flexkane
# ----------------------------------------------------------------------------------------------


def overlay(tmp, modes):
    """paper_flex.yaml's physical data with `modes` per direction; modelling options removed."""
    with open(os.path.join(ROOT, "robots", "paper", "paper_flex.yaml")) as f:
        y = yaml.safe_load(f)
    for k in list(y):
        if k in MODEL_OPTIONS:
            del y[k]
    for ln, lk in (y.get("links") or {}).items():
        for k in list(lk):
            if k in MODEL_OPTIONS or k.startswith("modes"):
                del lk[k]
        lk["modes"] = modes
    path = os.path.join(tmp, f"paper_flex_m{modes}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(y, f)
    return path


def scenario(tmp, case, modes):
    c = rc.CASES[case]
    s = {
        "robot": os.path.join(ROOT, "robots", "paper", "paper.urdf"),
        "flexibility": overlay(tmp, modes),
        "gravity": [0.0, 0.0, c["g"]],
        "initial": {"q": {}, "v": dict(c["v0"])},
        "duration": c["t_end"],
        "output": {"dt": rc.SAMPLE_DT, "plots": False},
        "inputs": {"motors": "locked" if c["locked"] else "free"},
    }
    path = os.path.join(tmp, f"{case}_m{modes}.yaml")
    with open(path, "w") as f:
        yaml.safe_dump(s, f)
    return path


def flexkane_settings(quick):
    """(label, CLI options). The first is the plain defaults run."""
    out = [("defaults", []),
           ("radau5 rtol 1e-6 atol 1e-8 (the former defaults)",
            ["--integrator", "radau5", "--rtol", "1e-6", "--atol", "1e-8"])]
    tols = [1e-3, 1e-4, 1e-6] if not quick else [1e-3, 1e-5]
    for m in ("radau5", "dopri5"):
        for r in tols:
            out.append((f"{m} rtol {r:g}", ["--integrator", m, "--rtol", f"{r:g}", "--atol", f"{r * 1e-2:g}"]))
    # Engineering tolerances: a loose relative tolerance with an absolute one at the scale of
    # the deflections that matter (0.3-1 mm; modal coordinates are tip deflections in m).
    for r, a in [(1e-2, 1e-3), (1e-2, 3e-4), (3e-3, 3e-4)]:
        out.append((f"radau5 rtol {r:g} atol {a:g}",
                    ["--integrator", "radau5", "--rtol", f"{r:g}", "--atol", f"{a:g}"]))
    for m in ("generalized-alpha", "hht-alpha"):
        for r in ([1e-3, 1e-4] if not quick else [1e-3]):
            out.append((f"{m} rtol {r:g}", ["--integrator", m, "--rtol", f"{r:g}", "--atol", f"{r * 1e-2:g}"]))
        for h in ([2e-3, 5e-4] if not quick else [1e-3]):
            out.append((f"{m} step {h:g}", ["--integrator", m, "--step", f"{h:g}"]))
    return out


def run_flexkane(exe, scen, opts, out, prefix=()):
    """(wall time, t, columns, note, total wall time) of one `flexkane simulate` run: the wall
    time without the output samples (`wall_time − output_time`), the total with them
    (`wall_time`); `prefix` goes before the binary (a wrapper such as valgrind,
    scripts/instructions.py)."""
    cmd = list(prefix) + [exe, "simulate", scen, "--out", out, "--no-plots", "--quiet"] + opts
    p = subprocess.run(cmd, capture_output=True, text=True)
    summ = os.path.join(out, "summary.json")
    states = os.path.join(out, "states.csv")
    if not os.path.exists(summ) or not os.path.exists(states):
        return None, None, None, (p.stderr.strip().splitlines() or ["no output"])[-1], None
    with open(summ) as f:
        s = json.load(f)
    with open(states) as f:
        header = f.readline().strip().split(",")
    try:
        data = np.loadtxt(states, delimiter=",", skiprows=1, ndmin=2)
    except ValueError:
        return None, None, None, "unreadable states.csv", None
    series = {h: data[:, i] for i, h in enumerate(header)}
    stop = s.get("stop") or {}
    note = "" if p.returncode == 0 else (f"exit {p.returncode}: {stop.get('kind', '')} at t = "
                                         f"{s.get('final_time', float('nan')):.3g} s (wall time of the run up to there)")
    # The integration alone: MuJoCo's timed loop leaves its samples' kinematics out, so the
    # output samples' energy and states.csv rows are left out here (`output_time`, which older
    # binaries do not write).
    total = float(s["wall_time"])
    return total - float(s.get("output_time", 0.0)), series["t"], series, note, total


# ----------------------------------------------------------------------------------------------
# Main
# ----------------------------------------------------------------------------------------------


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--flexkane", default=os.path.join(ROOT, "target", "release", "flexkane"))
    ap.add_argument("--quick", action="store_true", help="fewer settings (segments 5, 10, 20; fewer tolerances)")
    ap.add_argument("--repeat", type=int, default=3, help="best of N timings (default 3)")
    ap.add_argument("--cases", default="locked,fall")
    ap.add_argument("--segments", default=None, help="MuJoCo segments (default 5,10,20,40; --quick 5,10,20)")
    ap.add_argument("--finer-max", type=int, default=20,
                    help="check the 4x finer step for chains up to this many segments (default 20)")
    ap.add_argument("--rk4-max", type=int, default=40,
                    help="run MuJoCo's RK4 only for chains up to this many segments (default 40)")
    ap.add_argument("--mj-repeat-max", type=int, default=20,
                    help="time chains above this many segments once (their runs take minutes)")
    ap.add_argument("--modes", default="1,2,3", help="flexkane modes per direction")
    ap.add_argument("--no-mujoco", action="store_true")
    ap.add_argument("--merge", action="store_true",
                    help="keep the other cases' results from an earlier pareto.json in --out")
    ap.add_argument("--reference", default=None, help="reference fixtures dir (default tests/fixtures/reference)")
    ap.add_argument("--out", default=IMG, help="where pareto.md and the PNGs go")
    args = ap.parse_args(argv)
    if args.reference:
        rc.FIXTURES = os.path.abspath(args.reference)
    exe = os.path.abspath(args.flexkane)
    if not os.path.exists(exe):
        ap.error(f"flexkane binary not found: {exe} (cargo build --release, or --flexkane PATH)")
    segs = [int(s) for s in (args.segments or ("5,10,20" if args.quick else "5,10,20,40")).split(",")]
    modes = [int(m) for m in args.modes.split(",")]
    import mujoco


    def log(s):
        print(s, flush=True)

    results = {}
    t_start = time.perf_counter()
    for key in args.cases.split(","):
        case = CASES[key]
        ref, horizon, meta = load_reference(case)
        t_end = rc.CASES[case]["t_end"]
        log(f"{case}: scored over [0, {horizon:g}] s" + (" (the reference's agreement horizon)" if key == "fall" else ""))
        entries = []
        # MuJoCo: bisection (its runs give the error), then timing rounds.
        mj_runs = []
        ratios = {}
        if not args.no_mujoco:
            for S in segs:
                for integ in ("implicitfast", "RK4"):
                    if integ == "RK4" and S > args.rk4_max:
                        continue
                    mj = MjRun(case, S, integ)
                    long = S > args.finer_max
                    dt, cache = largest_stable_step(mj, ref, horizon, t_end, log, check_finer=not long,
                                                    ratio_hint=ratios.get(integ) if long else None)
                    if dt is not None and not long:
                        ratios[integ] = dt * mj.omega / (2.785 if integ == "RK4" else 2.0)
                    if dt is None:
                        log(f"    MuJoCo S = {S} {integ}: no stable step found")
                        continue
                    mj_runs.append((mj, dt, cache[dt][2], [cache[dt][1]]))
        tmp = tempfile.mkdtemp(prefix="pareto_")
        fk = []
        for m in modes:
            scen = scenario(tmp, case, m)
            for label, opts in flexkane_settings(args.quick):
                fk.append(dict(modes=m, label=label, opts=opts, scen=scen, walls=[], totals=[], err=None, note=""))
        for r in range(args.repeat):
            for e in fk:
                out = os.path.join(tmp, "run")
                wall, t, series, note, with_output = run_flexkane(exe, e["scen"], e["opts"], out)
                shutil.rmtree(out, ignore_errors=True)
                e["note"] = note or ""
                if wall is None:
                    continue
                e["walls"].append(wall)
                e["totals"].append(with_output)
                if e["err"] is None:
                    s = score(ref, horizon, t, series)
                    e["err"] = s
                    if s is None:
                        e["note"] = (e["note"] + f" stopped at t = {t[-1]:g} s").strip()
            for mj, dt, err, walls in mj_runs:
                if r == 0 and walls:
                    continue  # the bisection's run at this step is the first timing
                if mj.S > args.mj_repeat_max:
                    continue
                fin, wall, _, _ = mj.run(dt, t_end)
                walls.append(wall)
            log(f"  round {r + 1}/{args.repeat} done ({time.perf_counter() - t_start:.0f} s)")
        shutil.rmtree(tmp, ignore_errors=True)
        for mj, dt, err, walls in mj_runs:
            entries.append(dict(engine="MuJoCo", setting=f"{mj.S} segments, {mj.integrator}, dt {dt:.3g} s",
                                S=mj.S, integrator=mj.integrator, dt=dt, wall=min(walls), err=err,
                                nv=int(mj.model.nv),
                                note=f"nv {mj.model.nv}" + ("" if len(walls) >= args.repeat else
                                                            f"; timed {len(walls)}x" +
                                                            ("" if mj.S <= args.finer_max else ", step from the shorter chain's ratio, 4x-finer check skipped"))))
        for e in fk:
            entries.append(dict(engine="flexkane", setting=f"{e['modes']} modes/dir, {e['label']}",
                                modes=e["modes"], label=e["label"], defaults=e["label"] == "defaults",
                                wall=min(e["walls"]) if e["walls"] else None, err=e["err"],
                                note="; ".join(x for x in (e["note"], f"{min(e['totals']):.3g} s with the output"
                                                           if e["totals"] else "") if x)))
        results[key] = dict(case=case, horizon=horizon, entries=entries)
    total = time.perf_counter() - t_start
    for r in results.values():
        r["invocation"] = dict(seconds=round(total), quick=args.quick, repeat=args.repeat, segments=segs,
                               modes=modes, when=time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime()))
    old = os.path.join(args.out, "pareto.json")
    if args.merge and os.path.exists(old):
        with open(old) as f:
            prev = json.load(f)
        for k, v in prev.items():
            results.setdefault(k, v)
        results = {k: results[k] for k in CASES if k in results}
    write_outputs(results, args, exe, mujoco.__version__, total)


def fmt_err(e):
    if e is None:
        return "did not finish"
    if not np.isfinite(e):
        return "diverged"
    return f"{e:.3g} %"


def write_outputs(results, args, exe, mj_version, total):
    os.makedirs(args.out, exist_ok=True)
    try:
        # The repository the binary sits in (e.g. /work/main for /work/main/target/release/flexkane).
        ver = subprocess.run(["git", "-C", os.path.dirname(exe), "log", "-1", "--format=%h (%cd)", "--date=short"],
                             capture_output=True, text=True).stdout.strip() or "?"
        ver += ", binary of " + time.strftime("%Y-%m-%d %H:%M UTC", time.gmtime(os.path.getmtime(exe)))
    except OSError:
        ver = "?"
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as f:
            for line in f:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    md = ["# Error vs wall time: MuJoCo lumped chains and flexkane on the paper robot",
          "",
          f"`python3 scripts/pareto.py {' '.join(sys.argv[1:])}` (interleaved timing rounds; "
          f"{cpu}, {os.cpu_count()} cores; MuJoCo {mj_version}; flexkane binary `{exe}`, "
          f"repository at {ver}).",
          "",
          "Error: worst deviation of link 2's tip deflection (y and z, each in % of its reference peak; "
          "a component with no peak, y in the brakes-on case, left out) from the converged reference "
          "`tests/fixtures/reference/<case>.csv`. Wall time: MuJoCo the mj_step loop for 10 s; "
          "flexkane `wall_time − output_time` of summary.json (the run without its output samples' energy and states.csv rows, as MuJoCo's loop is timed without its samples' kinematics; the note gives the best `wall_time`, output included). **defaults** = `flexkane simulate` with no integrator options.",
          ""]
    for key, r in results.items():
        title = {"locked": "Brakes on (`paper_locked_g1`), 10 s",
                 "fall": f"The fall (`paper_fall_g1`), 10 s run, scored over [0, {r['horizon']:g}] s "
                         "(the reference's own refinements agree within 1 % of the peaks up to there)"}[key]
        inv = r.get("invocation", {})
        md += [f"## {title}", "",
               f"Invocation: {inv.get('when', '?')}, {inv.get('seconds', '?')} s, MuJoCo segments "
               f"{inv.get('segments', '?')}, flexkane modes {inv.get('modes', '?')}, best of {inv.get('repeat', '?')}.", "", "| engine | setting | wall time for 10 s | error | note |", "| --- | --- | --- | --- | --- |"]
        ents = sorted(r["entries"], key=lambda e: (e["engine"] != "MuJoCo", e["wall"] if e["wall"] else 1e9))
        for e in ents:
            wall = f"{e['wall']:.3g} s" if e["wall"] is not None else "–"
            setting = f"**{e['setting']}** (defaults)" if e.get("defaults") else e["setting"]
            md.append(f"| {e['engine']} | {setting} | {wall} | {fmt_err(e['err'])} | {e.get('note', '')} |")
        md.append("")
        plot(key, r, args.out)
    text = "\n".join(md)
    print(text)
    with open(os.path.join(args.out, "pareto.md"), "w") as f:
        f.write(text + "\n")
    with open(os.path.join(args.out, "pareto.json"), "w") as f:
        json.dump(results, f, indent=1, default=float)


def plot(key, r, out):
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    markers = {"implicitfast": "s", "RK4": "D"}
    for integ in ("implicitfast", "RK4"):
        pts = sorted([(e["wall"], e["err"], e["S"]) for e in r["entries"]
                      if e["engine"] == "MuJoCo" and e["integrator"] == integ and e["err"] is not None])
        if pts:
            ax.plot([p[0] for p in pts], [max(p[1], 1e-3) for p in pts], "-" + markers[integ], color="tab:gray",
                    mfc="white" if integ == "RK4" else "tab:gray", label=f"MuJoCo chain, {integ}")
            for w, e, S in pts:
                ax.annotate(f"{S}", (w, max(e, 1e-3)), textcoords="offset points", xytext=(4, 4), fontsize=7,
                            color="tab:gray")
    colors = {1: "tab:orange", 2: "tab:blue", 3: "tab:green"}
    fam = {"radau5": "o", "dopri5": "^", "generalized-alpha": "v", "hht-alpha": "<", "defaults": "*"}
    for e in r["entries"]:
        if e["engine"] != "flexkane" or e["wall"] is None or e["err"] is None or not np.isfinite(e["err"]):
            continue
        m = "*" if e["defaults"] else fam[e["label"].split()[0]]
        ax.plot(e["wall"], max(e["err"], 1e-3), m, color=colors.get(e["modes"], "k"),
                ms=14 if e["defaults"] else 7, mec="k" if e["defaults"] else None)
    from matplotlib.lines import Line2D

    handles, labels = ax.get_legend_handles_labels()
    for mo, c in colors.items():
        handles.append(Line2D([], [], ls="", marker="o", color=c))
        labels.append(f"flexkane, {mo} mode{'s' if mo > 1 else ''}/dir")
    for f, mk in fam.items():
        handles.append(Line2D([], [], ls="", marker=mk, color="k", mfc="none"))
        labels.append("flexkane defaults (no integrator options)" if f == "defaults" else f"flexkane {f}")
    ax.legend(handles, labels, fontsize=7, loc="best")
    for lvl in (1.0, 2.0):
        ax.axhline(lvl, color="tab:red", lw=0.8, ls="--" if lvl == 1 else ":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("wall time for 10 s simulated [s]")
    ax.set_ylabel("worst error of link 2's tip deflection [% of peak]")
    ax.set_title({"locked": "paper robot, brakes on, 10 s", "fall": f"paper robot fall, scored over [0, {r['horizon']:g}] s"}[key])
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(os.path.join(out, f"pareto_{key}.png"), dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    main()
