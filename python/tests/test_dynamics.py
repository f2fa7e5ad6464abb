"""The dynamics functions against the CLI's `flexkane dynamics` / `modes` JSON at random states.

Invariant: the package and the CLI are two front ends of one library, so at any state the
coordinates, the mass matrix, the forward-dynamics accelerations, the inverse-dynamics torques
and the energy agree to 1e-12 relative (the JSON carries shortest round-trip digits, so in
practice they are equal). Checked on the paper robot (14 coordinates) and the flexible UR5 (20).
"""

import json

import numpy as np
import pytest

import flexkane

from conftest import PAPER_FLEX, PAPER_URDF, UR5_FLEX, UR5_URDF

ROBOTS = [(PAPER_URDF, PAPER_FLEX), (UR5_URDF, UR5_FLEX)]


def close(a, b, rtol=1e-12):
    a, b = np.asarray(a, float), np.asarray(b, float)
    assert a.shape == b.shape
    scale = max(np.abs(b).max(), 1e-300)
    np.testing.assert_allclose(a, b, rtol=rtol, atol=rtol * scale)


def random_state(model, rng):
    q = rng.normal(scale=0.2, size=model.nq)
    v = rng.normal(scale=0.5, size=model.nq)
    for i, name in enumerate(model.coordinates):
        if "." in name and not name.endswith(".motor"):
            q[i] *= 0.05  # modal coordinates: small deflections [m]
    return q, v


@pytest.mark.parametrize("urdf,flex", ROBOTS, ids=["paper", "ur5_flex"])
def test_coordinates_equal_the_cli(cli_json, tmp_path, urdf, flex):
    model = flexkane.load(urdf, flex)
    check = cli_json("check", urdf, "--flex", flex, "--json")
    assert model.coordinates == check["coordinates"]
    assert model.nq == check["dof"] == len(model.coordinates)
    assert model.joints == [j["name"] for j in check["joints"]]
    assert model.links == [b["name"] for b in check["links"]]
    assert model.flexible_links == [b["name"] for b in check["flexible_links"]]
    assert [model.coordinates[c] for c in model.joint_coordinates] == model.joints
    state = tmp_path / "s.json"
    state.write_text(json.dumps({"q": {}, "v": {}}))
    out = cli_json("dynamics", urdf, "--flex", flex, "--state", state)
    assert model.coordinates == out["coordinates"]


@pytest.mark.parametrize("urdf,flex", ROBOTS, ids=["paper", "ur5_flex"])
def test_dynamics_at_random_states_equal_the_cli(cli_json, tmp_path, urdf, flex):
    model = flexkane.load(urdf, flex)
    data = model.create_data()
    rng = np.random.default_rng(14)
    for k in range(3):
        q, v = random_state(model, rng)
        tau_joints = {j: float(x) for j, x in zip(model.joints, rng.normal(scale=50, size=len(model.joints)))}
        accel = rng.normal(size=model.nq)
        names = model.coordinates
        (tmp_path / "s.json").write_text(
            json.dumps({"q": dict(zip(names, q.tolist())), "v": dict(zip(names, v.tolist()))})
        )
        (tmp_path / "t.json").write_text(json.dumps(tau_joints))
        (tmp_path / "a.json").write_text(json.dumps(dict(zip(names, accel.tolist()))))
        out = cli_json(
            "dynamics", urdf, "--flex", flex, "--state", tmp_path / "s.json",
            "--tau", tmp_path / "t.json", "--accel", tmp_path / "a.json",
        )
        tau = model.generalized_forces(tau_joints)
        a = flexkane.forward_dynamics(model, data, q, v, tau)
        close(a, out["accel"])
        close(flexkane.mass_matrix(model, data, q), out["mass_matrix"])
        close(flexkane.inverse_dynamics(model, data, q, v, accel), out["tau"])
        e = flexkane.energy(model, data, q, v)
        for part, value in out["energy"].items():
            close(e[part], value)
        # Consistency inside the package: M·a = tau − bias, inverse ∘ forward = identity.
        m = flexkane.mass_matrix(model, data, q)
        np.testing.assert_allclose(m, m.T, rtol=0, atol=1e-12 * np.abs(m).max())
        # (to round-off of the largest term: the elastic and inertial forces cancel)
        residual = flexkane.inverse_dynamics(model, data, q, v, a) - tau
        assert np.abs(residual).max() <= 1e-9 * np.abs(m @ a).max()


def test_natural_modes_equal_the_cli(cli_json):
    model = flexkane.load(PAPER_URDF, PAPER_FLEX)
    freqs, shapes = flexkane.natural_modes(model)
    out = cli_json("modes", PAPER_URDF, "--flex", PAPER_FLEX, "--json")
    close(freqs, out["frequencies_hz"])
    assert shapes.shape == (model.nq, len(freqs))
    for k, mode in enumerate(out["modes"]):
        close(shapes[:, k], [mode["shape"][n] for n in model.coordinates])
    # The README's 0.49 Hz first locked-motor mode.
    assert abs(freqs[0] - 0.49) < 0.005
    free, _ = flexkane.natural_modes(model, motors="free")
    assert len(free) > len(freqs)


def test_tip_deflections_are_the_states_csv_columns():
    model = flexkane.load(PAPER_URDF, PAPER_FLEX)
    data = model.create_data()
    r = flexkane.simulate(PAPER_URDF, flex=PAPER_FLEX, t_end=0.3, dt=0.1)
    row = r.values[-1]
    q = np.array([row[r.columns.index(c)] for c in model.coordinates])
    tips = flexkane.tip_deflections(model, data, q)
    assert sorted(tips) == model.flexible_links
    for link, yz in tips.items():
        close(yz, [row[r.columns.index(f"tip.{link}.y")], row[r.columns.index(f"tip.{link}.z")]])


def test_inputs_are_checked():
    model = flexkane.load(PAPER_URDF, PAPER_FLEX)
    other = flexkane.load(UR5_URDF, UR5_FLEX)
    data = model.create_data()
    z = np.zeros(model.nq)
    with pytest.raises(ValueError, match="another Model"):
        flexkane.mass_matrix(model, other.create_data(), z)
    with pytest.raises(ValueError, match="length 3"):
        flexkane.forward_dynamics(model, data, z, z, np.zeros(3))
    with pytest.raises(KeyError, match="joint9"):
        model.generalized_forces({"joint9": 1.0})
    # Lists are accepted and converted.
    a = flexkane.forward_dynamics(model, data, z.tolist(), z, z)
    assert a.shape == (model.nq,) and a.dtype == np.float64
