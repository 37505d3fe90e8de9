#!/usr/bin/env bash
# The Python package: built into a fresh virtual environment (with
# numpy, SciPy for the parity tests, and pytest), then its tests.
# CI builds it with the dev profile, which reuses what `cargo test
# --workspace` built (same features: python/Cargo.toml's `either`); its
# lints ran with `cargo clippy --workspace` in .ci/run. Users install it
# with `pip install ./python` (release).
set -euo pipefail
cd "$(dirname "$0")/.."
venv=target/python-ci
rm -rf "$venv"
python3 -m venv "$venv"
"$venv/bin/pip" install -q numpy scipy pytest
MATURIN_PEP517_ARGS="--profile dev" "$venv/bin/pip" install -q ./python
"$venv/bin/python" -m pytest -q python/tests
