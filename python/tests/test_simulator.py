"""`flexkane.Simulator`: held torques, a Python controller in the loop, failures.

Invariants: a Python PD law and the same law in Rust (`flexkane.PD`) give bit-identical runs
(the controller is called at the same ticks with the same state, and its arithmetic is the
same); a PD loop on the paper robot without gravity drives the motors to their targets;
`advance_to` in small steps matches one long `advance_to` to the integration tolerance;
an exception or a NaN from the controller ends the run with `SimulationError`, the exception as
its cause and the rows so far as its result.

One integrator session runs across `advance_to` calls: a Python loop that calls the law and
`advance_to` once per tick is the very run of `track` with the same law (same steps, same
Jacobians, same numbers, bit for bit: a new tau is told to the integrator as a control tick is),
with far fewer Jacobians than ticks; `reset` starts a new session (the same loop again gives the
same numbers). Under constant torques, 1 ms advances give the trajectory of one `simulate` run
to the integration tolerance (the advances end a step on every millisecond, the run does not).

`track` with a tracking scenario file starts where `flexkane track` starts (static equilibrium
at the initial angles), takes the file's duration, rate and output interval unless given, and
reports the tracking metrics against the file's reference.
"""

import threading
import time

import numpy as np
import pytest

import flexkane

from conftest import PAPER_FLEX, PAPER_URDF, ROBOTS, UR5_FLEX, UR5_URDF


@pytest.fixture(scope="module")
def paper():
    return flexkane.load(PAPER_URDF, PAPER_FLEX)


def pd_law(model, kp, kd, target):
    idx = np.array(model.actuated)
    kp, kd, target = map(np.asarray, (kp, kd, target))

    def controller(t, q, v):
        return kp * (target - q[idx]) - kd * v[idx]

    return controller


GAINS = dict(kp=[4e5, 4e5, 1e5], kd=[3e5, 3e5, 4e4], target=[0.3, -0.2, 0.1])


def test_python_controller_equals_the_rust_pd_and_tracks(paper):
    runs = []
    for controller in (pd_law(paper, **GAINS), flexkane.PD(**GAINS)):
        sim = flexkane.Simulator(paper, gravity=(0, 0, 0))
        r = sim.track(4.0, controller, rate=1000.0, dt=0.01)
        runs.append((r, sim.q, sim.stats))
    (rp, qp, sp), (rr, qr, sr) = runs
    assert rp.columns == rr.columns
    assert np.array_equal(rp.values, rr.values)
    assert sp == sr and sp["ticks"] == 4000  # t = 0, 1 ms, ..., 3.999 s (a tick due at t_end runs in the next call)
    assert len(rp) == 401 and rp.t[-1] == pytest.approx(4.0)
    # Tracking: the motor angles reach their targets (no gravity, so no steady-state error; the
    # undamped links still ring a little through the joint springs).
    motors = qp[paper.actuated]
    np.testing.assert_allclose(motors, GAINS["target"], atol=5e-3)
    # The applied torque columns are the controller's law at the sample.
    tau1 = rp["tau.joint1"]
    assert np.all(np.isfinite(tau1)) and abs(tau1[0]) == pytest.approx(4e5 * 0.3)


def test_advance_to_holds_tau_and_matches_one_long_advance(paper):
    tau = {"joint1": 2e3}
    a = flexkane.Simulator(paper, integrator="dopri5", rtol=1e-9, atol=1e-11)
    b = flexkane.Simulator(paper, integrator="dopri5", rtol=1e-9, atol=1e-11)
    a.reset(q={"joint2": -0.3})
    b.reset(q={"joint2": -0.3})
    a.advance_to(0.2, tau)
    for k in range(1, 201):
        b.advance_to(k * 1e-3, np.array([2e3, 0.0, 0.0]))
    assert a.t == b.t == 0.2
    np.testing.assert_allclose(b.q, a.q, rtol=0, atol=1e-7)
    # The same as the CLI-equivalent scenario run (default sampling 0.01 s).
    r = flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.2, integrator="dopri5",
                          rtol=1e-9, atol=1e-11, set={"joint2": -0.3}, tau=tau)
    q_end = np.array([r[c][-1] for c in paper.coordinates])
    np.testing.assert_allclose(a.q, q_end, rtol=0, atol=1e-7)


def test_controller_exception_is_the_cause(paper):
    def broken(t, q, v):
        if t > 0.05:
            raise RuntimeError("sensor lost")
        return np.zeros(3)

    sim = flexkane.Simulator(paper)
    with pytest.raises(flexkane.SimulationError) as info:
        sim.track(1.0, broken, rate=1000.0)
    e = info.value
    assert e.reason["kind"] == "controller_failure"
    assert isinstance(e.__cause__, RuntimeError) and "sensor lost" in str(e.__cause__)
    assert isinstance(e.result, flexkane.Result) and 0 < len(e.result)
    assert e.result.t[-1] <= 0.052 and sim.t == pytest.approx(0.051, abs=1e-9)


def test_nan_or_wrong_length_from_the_controller_fails_cleanly(paper):
    sim = flexkane.Simulator(paper)
    with pytest.raises(flexkane.SimulationError, match="non-finite") as info:
        sim.track(0.1, lambda t, q, v: np.full(3, np.nan))
    assert info.value.reason["kind"] == "controller_failure"
    sim.reset()
    with pytest.raises(flexkane.SimulationError) as info:
        sim.track(0.1, lambda t, q, v: np.zeros(2))
    assert "length 2" in str(info.value.__cause__)


def test_integrator_failure_carries_the_state_reached(paper):
    sim = flexkane.Simulator(paper, integrator="rk4", step=0.05)
    sim.reset(q={"joint2": -0.3})
    with pytest.raises(flexkane.SimulationError) as info:
        sim.advance_to(5.0)
    e = info.value
    assert e.reason["kind"] in ("non_finite", "integrator_failure")
    assert set(e.result) == {"t", "q", "v"} and e.result["t"] < 5.0


def test_arguments_are_checked(paper):
    with pytest.raises(ValueError, match="unknown integrator"):
        flexkane.Simulator(paper, integrator="euler9")
    sim = flexkane.Simulator(paper)
    sim.advance_to(0.01)
    with pytest.raises(ValueError, match="before the current time"):
        sim.advance_to(0.0)
    with pytest.raises(TypeError, match="callable"):
        sim.track(0.1, 42)
    with pytest.raises(ValueError, match="gains"):
        sim.track(0.1, flexkane.PD([1.0], [1.0], [0.0]))


def test_the_lock_is_released_during_advance_to(paper):
    ticks = []
    stop = threading.Event()

    def count():
        while not stop.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    # Tight tolerances: a run long enough (about 0.2 s) to see the other thread tick.
    sim = flexkane.Simulator(paper, rtol=1e-6, atol=1e-8)
    sim.reset(q={"joint2": -0.3})
    th = threading.Thread(target=count)
    th.start()
    try:
        time.sleep(0.01)
        t0 = time.perf_counter()
        sim.advance_to(6.0)
        t1 = time.perf_counter()
    finally:
        stop.set()
        th.join()
    inside = [t for t in ticks if t0 + 0.02 < t < t1 - 0.02]
    assert t1 - t0 > 0.06 and len(inside) >= 5, (len(inside), t1 - t0)


def pd_loop(sim, law, t_end, rate=1000.0):
    """The control loop written in Python: the law, then `advance_to` the next tick."""
    period = 1.0 / rate
    q, v = sim.q, sim.v
    for k in range(int(round(t_end * rate))):
        sim.advance_to((k + 1) * period, law(k * period, q, v))
        q, v = sim.q, sim.v
    return q, v


COUNTERS = ("accepted_steps", "rejected_steps", "f_evals", "jacobian_evals", "factorizations",
            "newton_iterations", "mass_evals", "newton_failures", "residual_evals")


def test_a_python_loop_over_advance_to_is_one_session_equal_to_track(paper):
    law = pd_law(paper, **GAINS)
    loop = flexkane.Simulator(paper)
    q, v = pd_loop(loop, law, 0.5)
    tracked = flexkane.Simulator(paper)
    tracked.track(0.5, flexkane.PD(**GAINS), rate=1000.0)
    assert loop.t == tracked.t == 0.5
    assert np.array_equal(q, tracked.q) and np.array_equal(v, tracked.v)
    a, b = loop.stats, tracked.stats
    assert {k: a[k] for k in COUNTERS} == {k: b[k] for k in COUNTERS}
    # 500 calls: one Jacobian per call before the session was kept (a fresh integrator each
    # time), far fewer now.
    assert a["jacobian_evals"] < 500 / 4, a
    # reset: a new session, the same numbers again.
    loop.reset()
    assert loop.stats["accepted_steps"] == 0
    q2, v2 = pd_loop(loop, law, 0.5)
    assert np.array_equal(q2, q) and np.array_equal(v2, v)
    assert loop.stats == a


def test_constant_tau_advances_give_the_simulate_trajectory(paper):
    tau = {"joint1": 2e3}
    per_joint = np.array([2e3, 0.0, 0.0])
    cols = paper.coordinates + [c + "_dot" for c in paper.coordinates]
    for settings, tol in ((dict(rtol=1e-6, atol=1e-8), 2e-5), (dict(rtol=1e-12, atol=1e-14), 2e-9)):
        r = flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.2, dt=1e-3, set={"joint2": -0.3},
                              tau=tau, **settings)
        ref = np.column_stack([r[c] for c in cols])
        sim = flexkane.Simulator(paper, **settings)
        sim.reset(q={"joint2": -0.3})
        rows = [np.concatenate([sim.q, sim.v])]
        for k in range(1, 201):
            sim.advance_to(k * 1e-3, per_joint)
            rows.append(np.concatenate([sim.q, sim.v]))
        got = np.array(rows)
        # Relative to each column's largest value: 4.8e-6 at rtol 1e-6 (the tolerance), 7.6e-10
        # at rtol 1e-12.
        rel = (np.abs(got - ref) / np.abs(ref).max(axis=0)).max()
        assert rel < tol, (settings, rel)
        # The integrator was not restarted at every call.
        assert sim.stats["jacobian_evals"] < 200, sim.stats


def quintic(t, q0, q1, start, duration):
    s = np.clip((t - start) / duration, 0.0, 1.0)
    return q0 + (q1 - q0) * (10 * s**3 - 15 * s**4 + 6 * s**5)


def gravity_pd(model):
    """PD on the motors along track.yaml's reference, plus the rigid model's gravity torque."""
    rigid = model.rigid_counterpart()
    data = rigid.create_data()
    zero = np.zeros(rigid.nq)
    idx = np.array(model.actuated)
    to = np.array([0.0, 0.4, -0.3])
    kp, kd = np.array([1e6, 1e6, 2e5]), np.array([5e5, 5e5, 5e4])

    def controller(t, q, v):
        qm, vm = q[idx], v[idx]
        ref = quintic(t, np.zeros(3), to, 0.5, 2.0)
        return kp * (ref - qm) - kd * vm + flexkane.inverse_dynamics(rigid, data, qm, zero, zero)

    return controller


def test_track_with_a_scenario_file(paper, cli, tmp_path):
    scenario = ROBOTS / "paper" / "track.yaml"
    sim = flexkane.Simulator(paper)
    sim.advance_to(0.3)  # the scenario starts the run again at t = 0
    r = sim.track(scenario, gravity_pd(paper))
    # track.yaml: 4 s, controller.rate 1000 Hz, output.dt 0.005 s.
    assert len(r) == 801 and r.t[0] == 0.0 and r.t[-1] == pytest.approx(4.0)
    assert sim.t == 4.0 and r.summary["ticks"] == 4000 and sim.stats["ticks"] == 4000
    assert r.summary["rate"] == 1000.0 and r.summary["scenario"] == str(scenario)
    # The start is the CLI's: at rest in static equilibrium at the initial angles.
    out = tmp_path / "cli"
    cli("track", scenario, "--t-end", "0.01", "--out", out, "--no-plots", "--quiet")
    header = (out / "states.csv").read_text().splitlines()[:2]
    names, first = header[0].split(","), np.array([float(x) for x in header[1].split(",")])
    start = {n: first[names.index(n)] for n in paper.coordinates}
    np.testing.assert_allclose([r[c][0] for c in paper.coordinates], list(start.values()),
                               rtol=1e-12, atol=1e-15)
    assert start["joint2.motor"] != 0.0
    # Metrics against the file's reference, thresholds from the file (none exceeded here).
    m = r.summary["tracking"]
    assert m["joints"] == paper.joints and m["ticks"] == 4000 and m["qp_failures"] == 0
    assert max(m["max_error"]) < 0.2 and m["motion_end"] == 2.5
    assert r.summary["thresholds_exceeded"] == []
    # Arguments override the file.
    r2 = sim.track(scenario, gravity_pd(paper), t_end=0.5, rate=500.0, dt=0.01)
    assert len(r2) == 51 and r2.summary["ticks"] == 250 and r2.summary["rate"] == 500.0
    np.testing.assert_array_equal(r2.values[0], r.values[0])
    # A scenario without tracking blocks: its start and duration, 1000 Hz by default.
    r3 = sim.track(ROBOTS / "paper" / "fall.yaml", flexkane.PD(**GAINS), t_end=0.05)
    assert r3.summary["ticks"] == 50 and "tracking" not in r3.summary


def test_track_keeps_t_end_and_checks_its_arguments(paper, tmp_path):
    sim = flexkane.Simulator(paper, gravity=(0, 0, 0))
    a = sim.track(controller=flexkane.PD(**GAINS), t_end=0.05, rate=1000.0)
    sim.reset()
    b = sim.track(0.05, flexkane.PD(**GAINS))
    assert np.array_equal(a.values, b.values) and len(a) == 51
    with pytest.raises(TypeError, match="t_end given twice"):
        sim.track(0.1, flexkane.PD(**GAINS), t_end=0.2)
    with pytest.raises(TypeError, match="scenario file or t_end"):
        sim.track(controller=flexkane.PD(**GAINS))
    with pytest.raises(TypeError, match="controller is required"):
        sim.track(0.1)
    # The scenario's robot (coordinates) and its explicit gravity must be the Simulator's.
    track_yaml = ROBOTS / "paper" / "track.yaml"
    ur5 = flexkane.Simulator(flexkane.load(UR5_URDF, UR5_FLEX))
    with pytest.raises(ValueError, match="coordinates"):
        ur5.track(track_yaml, lambda t, q, v: np.zeros(6))
    text = track_yaml.read_text().replace("robot: paper.urdf", f"robot: {PAPER_URDF}")
    text = text.replace("flexibility: paper_flex.yaml", f"flexibility: {PAPER_FLEX}")
    with_gravity = tmp_path / "gravity.yaml"
    with_gravity.write_text(text + "gravity: [0, 0, -9.81]\n")
    with pytest.raises(ValueError, match="gravity=") as info:
        sim.track(with_gravity, flexkane.PD(**GAINS))
    assert "gravity.yaml" in str(info.value)
    assert flexkane.Simulator(paper).track(with_gravity, flexkane.PD(**GAINS), t_end=0.01)
    # Blocks `flexkane track` does not run are rejected, not dropped.
    locked = tmp_path / "locked.yaml"
    locked.write_text(text + "inputs: { motors: locked }\n")
    with pytest.raises(flexkane.LoadError, match="inputs.motors: locked"):
        flexkane.Simulator(paper).track(locked, flexkane.PD(**GAINS))
    continuous = tmp_path / "continuous.yaml"
    continuous.write_text(text.replace("  rate: 1000.0\n", ""))
    with pytest.raises(ValueError, match="continuous.yaml: controller.rate"):
        flexkane.Simulator(paper).track(continuous, flexkane.PD(**GAINS))
    r = flexkane.Simulator(paper).track(continuous, flexkane.PD(**GAINS), t_end=0.01, rate=200.0)
    assert r.summary["ticks"] == 2
