"""`flexkane.simulate` against `flexkane simulate`: the same rows, value for value.

Invariant: both run the library's one scenario pipeline with the same overrides, and
`states.csv` is written with the shortest digits that parse back to the same float, so every
cell of the CLI's file parses to exactly the value the package returns (equal "to the last
printed digit").
"""

import csv
import json
import threading
import time

import numpy as np
import pytest

import flexkane

from conftest import PAPER_FLEX, PAPER_URDF, ROBOTS, UR5_FLEX, UR5_URDF


def read_states(path):
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    return rows[0], np.array([[float(x) for x in r] for r in rows[1:]])


def assert_same_as_cli(cli, tmp_path, path, cli_args, **kwargs):
    out = tmp_path / "cli"
    p = cli("simulate", path, *cli_args, "--out", out, "--no-plots", "--quiet")
    header, rows = read_states(out / "states.csv")
    r = flexkane.simulate(path, **kwargs)
    assert r.columns == header
    assert r.values.shape == rows.shape
    # Exact equality of every cell (NaN never appears in a completed run).
    assert np.array_equal(r.values, rows), np.abs(r.values - rows).max()
    summary = json.loads((out / "summary.json").read_text())
    assert r.summary["stop"] == summary["stop"]
    assert r.summary["integrator"] == summary["integrator"]
    # The CLI run records its own output options (--out, and --no-plots as plots: false).
    assert r.summary["inputs"]["overrides"] == {
        k: v for k, v in summary["inputs"]["overrides"].items() if k not in ("out", "plots")
    }
    assert r.files == []
    return r, p


def test_scenario_run_equals_the_cli_states_csv(cli, tmp_path):
    r, _ = assert_same_as_cli(
        cli, tmp_path, ROBOTS / "paper" / "fall.yaml", ["--t-end", "0.5"], t_end=0.5
    )
    assert len(r) == 101 and r.t[-1] == 0.5  # fall.yaml samples every 5 ms
    assert r["joint2"].shape == (101,)
    assert r.summary["final_time"] == 0.5


def test_urdf_run_with_every_override_equals_the_cli(cli, tmp_path):
    args = [
        "--flex", UR5_FLEX, "--t-end", "0.2", "--integrator", "dopri5", "--rtol", "1e-7",
        "--atol", "1e-9", "--dt", "0.004", "--set", "shoulder_lift_joint=-0.4",
        "--tau", "elbow_joint=12.5", "--gravity", "0,-1,-9.81",
    ]
    assert_same_as_cli(
        cli, tmp_path, UR5_URDF, args, flex=UR5_FLEX, t_end=0.2, integrator="dopri5",
        rtol=1e-7, atol=1e-9, dt=0.004, set={"shoulder_lift_joint": -0.4},
        tau={"elbow_joint": 12.5}, gravity=(0, -1, -9.81),
    )


def test_atol_scaled_equals_the_cli_and_excludes_atol(cli, tmp_path):
    r, _ = assert_same_as_cli(
        cli, tmp_path, PAPER_URDF, ["--flex", PAPER_FLEX, "--t-end", "0.3", "--atol-scaled", "1e-5"],
        flex=PAPER_FLEX, t_end=0.3, atol_scaled=1e-5,
    )
    assert r.summary["inputs"]["overrides"]["atol"] == {"scaled": 1e-5}
    with pytest.raises(ValueError, match="not both"):
        flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.1, atol=1e-8, atol_scaled=1e-3)


def test_fixed_step_and_locked_motors_equal_the_cli(cli, tmp_path):
    assert_same_as_cli(
        cli, tmp_path, ROBOTS / "paper" / "fall.yaml",
        ["--t-end", "0.1", "--integrator", "rk4", "--step", "1e-4", "--motors-locked"],
        t_end=0.1, integrator="rk4", step=1e-4, motors_locked=True,
    )


def test_out_writes_the_cli_files(tmp_path):
    out = tmp_path / "py"
    r = flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.05, out=out, plots=False)
    header, rows = read_states(out / "states.csv")
    assert header == r.columns and np.array_equal(rows, r.values)
    assert (out / "summary.json").exists()
    assert sorted(map(str, r.files)) == sorted(str(out / f) for f in ("states.csv", "summary.json"))


def test_early_stop_raises_with_the_partial_rows(cli, tmp_path):
    # rk4 at 50 ms on 1.33e6 N·m/rad joints is far beyond its stability limit: the state blows up.
    args = ["--t-end", "2", "--integrator", "rk4", "--step", "0.05"]
    p = cli("simulate", ROBOTS / "paper" / "fall.yaml", *args, "--out", tmp_path / "cli",
            "--no-plots", "--quiet", check=False)
    assert p.returncode == 4
    with pytest.raises(flexkane.SimulationError) as info:
        flexkane.simulate(ROBOTS / "paper" / "fall.yaml", t_end=2, integrator="rk4", step=0.05)
    e = info.value
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert e.reason == summary["stop"] and e.reason["kind"] != "completed"
    _, rows = read_states(tmp_path / "cli" / "states.csv")
    assert isinstance(e.result, flexkane.Result) and len(e.result) == len(rows) > 0
    assert np.array_equal(e.result.values, rows, equal_nan=True)


def test_result_access():
    r = flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.02, dt=0.01)
    assert list(r.t) == [0.0, 0.01, 0.02]
    assert "energy.total" in r and "tip.link2.z" in r
    with pytest.raises(KeyError, match="no column"):
        r["nope"]


def test_to_pandas():
    pd = pytest.importorskip("pandas")
    r = flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.02, dt=0.01)
    df = r.to_pandas()
    assert isinstance(df, pd.DataFrame) and list(df.columns) == r.columns
    assert np.array_equal(df["joint2"].to_numpy(), r["joint2"])


def test_the_lock_is_released_during_simulate():
    """Another Python thread runs while simulate integrates (it could not if the lock were held)."""
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    th = threading.Thread(target=count)
    th.start()
    try:
        time.sleep(0.01)
        t0 = time.perf_counter()
        flexkane.simulate(ROBOTS / "paper" / "fall.yaml", t_end=6.0)
        t1 = time.perf_counter()
    finally:
        stop.set()
        th.join()
    inside = [t for t in ticks if t0 + 0.02 < t < t1 - 0.02]
    assert t1 - t0 > 0.06, "the run was too short to tell"
    assert len(inside) >= 5, (len(inside), t1 - t0)
