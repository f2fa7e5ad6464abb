"""`flexkane.Simulator`: held torques, a Python controller in the loop, failures.

Invariants: a Python PD law and the same law in Rust (`flexkane.PD`) give bit-identical runs
(the controller is called at the same ticks with the same state, and its arithmetic is the
same); a PD loop on the paper robot without gravity drives the motors to their targets;
`advance_to` in small steps matches one long `advance_to` to the integration tolerance;
an exception or a NaN from the controller ends the run with `SimulationError`, the exception as
its cause and the rows so far as its result.
"""

import threading
import time

import numpy as np
import pytest

import flexkane

from conftest import PAPER_FLEX, PAPER_URDF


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

    sim = flexkane.Simulator(paper)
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
