#!/usr/bin/env bash
# The Python package's tests: build and install python/ with maturin (and the
# packages its tests use), then run python/tests with pytest. The README's
# test command runs this after `cargo test`, whose binary some tests call.
set -euo pipefail
cd "$(dirname "$0")/.."
python3 -m pip install --quiet --disable-pip-version-check "./python[test]"
# From the repo root: inside python/ the source folder would shadow the installed module.
SWARMSIM_BIN="${CARGO_TARGET_DIR:-target}/release/swarmsim" python3 -m pytest -q python/tests
