#!/usr/bin/env bash
# Every test: the Rust workspace's, then the Python package's, built from
# python/ with maturin and installed with the packages its tests use.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo test --release --workspace
python3 -m pip install --quiet --disable-pip-version-check "./python[test]"
# From the repo root: inside python/ the source folder would shadow the installed module.
SWARMSIM_BIN="${CARGO_TARGET_DIR:-target}/release/swarmsim" python3 -m pytest -q python/tests
