"""Bad input raises `flexkane.LoadError` (a ValueError) whose message is the CLI's diagnostics:
every problem with its file, line and column, as `flexkane check` prints them."""

import re

import pytest

import flexkane

from conftest import PAPER_URDF, ROBOTS

INVALID = ROBOTS / "invalid"


@pytest.mark.parametrize(
    "urdf,flex",
    [
        ("many_errors.urdf", None),
        ("malformed_xml.urdf", None),
        ("joint_unknown_type.urdf", None),
        ("yaml_many_errors.urdf", "yaml_many_errors.yaml"),
        ("stiffness_negative.urdf", "stiffness_negative.yaml"),
    ],
)
def test_load_error_is_the_cli_diagnostics(cli, urdf, flex):
    args = [INVALID / urdf] + (["--flex", INVALID / flex] if flex else [])
    p = cli("check", *args, check=False)
    assert p.returncode == 3
    with pytest.raises(flexkane.LoadError) as info:
        flexkane.load(INVALID / urdf, None if flex is None else INVALID / flex)
    e = info.value
    assert isinstance(e, ValueError)
    assert str(e).strip() == p.stderr.strip()
    errors = [d for d in e.diagnostics if d[5] == "error"]
    assert errors and len(errors) == len(re.findall(r": error: ", str(e)))
    assert re.search(r"\.(urdf|yaml):\d+:\d+: error: ", str(e)), str(e)


def test_many_errors_are_all_reported():
    with pytest.raises(flexkane.LoadError) as info:
        flexkane.load(INVALID / "many_errors.urdf")
    errors = [d for d in info.value.diagnostics if d[5] == "error"]
    assert len(errors) >= 2
    assert all(d[1] is not None and d[2] is not None for d in errors)


def test_scenario_errors_have_their_position(tmp_path, cli):
    bad = tmp_path / "bad.yaml"
    bad.write_text(f"robot: {PAPER_URDF}\nduration: 1.0\nintegrator:\n  method: radau5\n  colour: red\n")
    p = cli("simulate", bad, "--quiet", "--no-plots", check=False)
    assert p.returncode == 3
    with pytest.raises(flexkane.LoadError) as info:
        flexkane.simulate(bad)
    assert str(info.value).strip() == p.stderr.strip()
    assert re.search(r"bad\.yaml:\d+:\d+", str(info.value)), str(info.value)
    with pytest.raises(flexkane.LoadError, match="duration"):
        flexkane.simulate(ROBOTS / "paper" / "fall.yaml", t_end=-1.0)
    with pytest.raises(ValueError, match="unknown integrator"):
        flexkane.simulate(ROBOTS / "paper" / "fall.yaml", integrator="nope")
