"""Shared fixtures: the repository's robots and the CLI binary the package is checked against.

The CLI is `target/release/flexkane` (what `cargo test --workspace --release` builds; `.ci/run`
builds it before pytest), or the binary named by `FLEXKANE_BIN`.
"""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ROBOTS = ROOT / "robots"
PAPER_URDF = ROBOTS / "paper" / "paper.urdf"
PAPER_FLEX = ROBOTS / "paper" / "paper_flex.yaml"
UR5_URDF = ROBOTS / "ur5_flex" / "ur5.urdf"
UR5_FLEX = ROBOTS / "ur5_flex" / "ur5_flex_links.yaml"


def cli_path() -> Path:
    env = os.environ.get("FLEXKANE_BIN")
    if env:
        return Path(env)
    target = Path(os.environ.get("CARGO_TARGET_DIR", ROOT / "target"))
    return target / "release" / "flexkane"


@pytest.fixture(scope="session")
def cli():
    """Run the CLI: cli(args...) -> CompletedProcess (text)."""
    exe = cli_path()
    if not exe.exists():
        pytest.fail(
            f"the CLI {exe} is not built: run `cargo build --release` (or set FLEXKANE_BIN)"
        )

    def run(*args, check=True):
        p = subprocess.run(
            [str(exe), *map(str, args)], capture_output=True, text=True, cwd=ROOT
        )
        if check and p.returncode != 0:
            raise AssertionError(
                f"flexkane {' '.join(map(str, args))} exited {p.returncode}:\n{p.stderr}"
            )
        return p

    return run


@pytest.fixture(scope="session")
def cli_json(cli):
    def run(*args):
        return json.loads(cli(*args).stdout)

    return run
