#!/usr/bin/env bash
# The whole test suite: formatting and lints (Rust and Python, with mypy over the bridges),
# every Rust test, the bridges' pytest, the end-to-end tests that run the real binaries
# against the mock Fetch, and the same stack over ROS 1 (a rosmaster per test, the ROS-side
# Fetch simulator, the ROS bridge). Installs the Python side into .venv and .venv-ros first.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-python.sh
bash scripts/setup-ros.sh
cargo fmt --all -- --check
cargo clippy --workspace --all-targets -- -D warnings
.venv/bin/ruff check --config bridges/pyproject.toml bridges tests
.venv/bin/mypy --config-file bridges/pyproject.toml bridges/rearrange_bridges
cargo test --workspace --all-targets
# The end-to-end tests use the debug binaries that `cargo test` has just built.
cargo build --workspace --bins
(cd bridges && ../.venv/bin/python -m pytest -q tests)
(cd tests/e2e && ../../.venv/bin/python -m pytest -q .)
(cd tests/ros && ../../.venv-ros/bin/python -m pytest -q .)
