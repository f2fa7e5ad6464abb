"""Deterministic cost of a flexkane run: instructions executed (valgrind's callgrind), with the
run's error against the converged reference and its integrator counts (issue 12).

Wall time on a shared machine moves by 10-40 % from one run to the next, so a change of a few
per cent cannot be seen in `scripts/pareto.py` or in criterion. The number of instructions a run
executes does not move (the runs are deterministic), so it can: use it to A/B a change, then
confirm in wall time (interleaved, best of N) before quoting a speed.

For each case of scripts/pareto.py (the paper robot with the brakes on, and the fall; the same
generated scenario and flexibility overlay, flexkane's defaults) and each binary and option set
given, one `flexkane simulate` under callgrind. Printed per run: millions of instructions
(the whole process: loading, the run, writing the CSV), the score of pareto.py (worst deviation
of link 2's tip deflection from tests/fixtures/reference/<case>.csv, % of the peak), accepted +
rejected steps, f (forward-dynamics) and residual evaluations.

Valgrind 3.19 cannot decode the AVX build of .cargo/config.toml (README, "Building"), so count a
baseline build, which executes the same floating-point operations:
     RUSTFLAGS="-C target-cpu=x86-64" CARGO_TARGET_DIR=target/baseline cargo build --release
     python3 scripts/instructions.py --flexkane target/baseline/release/flexkane

Run: apt-get install valgrind; pip install numpy pyyaml; (the build above);
     python3 scripts/instructions.py [--flexkane A[,B...]] [--modes 3] [--cases locked,fall]
                                     [--opts "--rtol 3e-3" --opts ""]
Each --opts is one option set passed to `flexkane simulate` (default: none, the plain run).
A callgrind run takes about 60x the run's wall time (5 s for the fall).

Per call of `kane::forward_dynamics` instead (examples/forward_calls.rs, the models of
benches/dynamics.rs): `cargo build --release --example forward_calls;
python3 scripts/instructions.py --per-call paper,paper_files [--example PATH[,PATH]]`. Each model
runs at 1000 and at 3000 calls; the difference over 2000 is the cost of one call, without the
loading.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import pareto  # noqa: E402


def run(exe, scen, opts, out):
    """(instructions in millions, summary.json, states.csv columns) of one callgrind run
    (pareto.py's run, under valgrind)."""
    counts = os.path.join(out, "callgrind.out")
    os.makedirs(out, exist_ok=True)
    prefix = ["valgrind", "--tool=callgrind", f"--callgrind-out-file={counts}"]
    _, t, series, note, _ = pareto.run_flexkane(exe, scen, opts, out, prefix)
    if t is None or note:
        raise SystemExit(f"{exe} simulate {scen} under valgrind failed: {note}")
    with open(counts) as f:
        m = re.search(r"^(?:summary|totals): (\d+)", f.read(), re.M)
    with open(os.path.join(out, "summary.json")) as f:
        summary = json.load(f)
    return int(m.group(1)) / 1e6, summary, series


def per_call(exes, models):
    """Instructions per forward-dynamics call of each model, for each example binary."""
    print(f"{'model':28s} {'binary':40s} {'instructions per call':>22s}")
    for model in models:
        for exe in exes:
            counts = []
            for calls in (1000, 3000):
                cmd = ["valgrind", "--tool=callgrind", "--callgrind-out-file=/dev/null", exe, model, str(calls)]
                p = subprocess.run(cmd, capture_output=True, text=True, cwd=pareto.ROOT)
                m = re.search(r"Collected : (\d+)", p.stderr)
                if p.returncode != 0 or m is None:
                    raise SystemExit(f"{' '.join(cmd)} failed:\n{p.stderr[-2000:]}")
                counts.append(int(m.group(1)))
            print(f"{model:28s} {exe[-40:]:40s} {(counts[1] - counts[0]) / 2000:22.0f}", flush=True)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--flexkane", default=os.path.join(pareto.ROOT, "target", "release", "flexkane"),
                    help="one binary, or several separated by commas (A/B)")
    ap.add_argument("--modes", type=int, default=3, help="modes per bending direction")
    ap.add_argument("--cases", default="locked,fall")
    ap.add_argument("--opts", action="append", help="an option set for `flexkane simulate` (repeatable)")
    ap.add_argument("--per-call", metavar="MODELS",
                    help="instead of runs: instructions per kane::forward_dynamics call of these models "
                         "(comma-separated; see examples/forward_calls.rs)")
    ap.add_argument("--example", default=os.path.join(pareto.ROOT, "target", "release", "examples", "forward_calls"),
                    help="the forward_calls example binary, or several separated by commas (A/B)")
    args = ap.parse_args(argv)
    if shutil.which("valgrind") is None:
        raise SystemExit("valgrind is not installed (apt-get install valgrind)")
    if args.per_call:
        per_call(args.example.split(","), args.per_call.split(","))
        return
    exes = args.flexkane.split(",")
    optss = args.opts or [""]
    tmp = tempfile.mkdtemp(prefix="flexkane_instr_")
    try:
        print(f"{'case':7s} {'binary':24s} {'options':28s} {'M instr':>9s} {'error':>8s}  counts")
        for case in args.cases.split(","):
            key = pareto.CASES[case]
            ref, horizon, _ = pareto.load_reference(key)
            scen = pareto.scenario(tmp, key, args.modes)
            for exe in exes:
                for opts in optss:
                    ir, s, series = run(exe, scen, shlex.split(opts), os.path.join(tmp, "out"))
                    err = pareto.score(ref, horizon, series["t"], series)
                    st = s["integrator"]
                    label = os.path.basename(exe) if len(exes) == 1 else exe[-24:]
                    print(f"{case:7s} {label:24s} {opts or '(defaults)':28s} {ir:9.1f} {err:7.3f} %  "
                          f"steps {st['accepted_steps']}+{st['rejected_steps']}, f {st['f_evals']}, "
                          f"residuals {st.get('residual_evals', 0)}", flush=True)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
