#!/usr/bin/env bash
# The reach model against closest-edge on the mock Fetch: the same seeded tasks under both
# (tests/e2e/bench_stands.py). Reported in BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-python.sh >/dev/null
cargo build --workspace --bins
.venv/bin/python tests/e2e/bench_stands.py "$@"
