#!/usr/bin/env bash
# The Python suite: build the package into a virtual environment and run pytest against the
# library and the CLI. Needs the Rust toolchain and CPython >= 3.9 with pip (venv module).
#   bash python/test.sh            # venv in target/pyenv (reused), or the active $VIRTUAL_ENV
# The extension shares target/ with the Rust build (CARGO_TARGET_DIR), so a tree already built
# by `cargo test --workspace --release` compiles only what the binding adds.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT=$PWD
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$ROOT/target}"
PY="${PYTHON:-python3}"
if [ -n "${VIRTUAL_ENV:-}" ]; then
    VENV=$VIRTUAL_ENV
else
    VENV=$CARGO_TARGET_DIR/pyenv
    [ -x "$VENV/bin/python" ] || "$PY" -m venv "$VENV"
fi
export PATH="$VENV/bin:$PATH"   # the build backend runs the venv's maturin
"$VENV/bin/python" --version
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check "maturin>=1.5,<2" numpy pytest
# The package, built as a user does (`pip install .`; the build backend is already installed).
"$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-build-isolation "$ROOT"
# The CLI the tests compare against (already built by `cargo test --workspace --release`).
cargo build --release --quiet --bin flexkane
cd "$ROOT"
"$VENV/bin/python" -m pytest -q -p no:cacheprovider "$ROOT/python/tests"
