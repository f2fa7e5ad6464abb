#!/usr/bin/env bash
# The test command: the Rust suite, then the Python package's suite (python/test.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --workspace --release
bash python/test.sh
