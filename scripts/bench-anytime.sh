#!/usr/bin/env bash
# Anytime against wait execution on the mock Fetch: the same seeded tasks in both modes
# (tests/e2e/bench_anytime.py). Reported in BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-python.sh >/dev/null
cargo build --workspace --bins
.venv/bin/python tests/e2e/bench_anytime.py "$@"
