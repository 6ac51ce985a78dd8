#!/usr/bin/env bash
# Latency of operator commands on the motion in flight: 50 pause/resume trials against the
# mock Fetch on loopback (tests/e2e/bench_preemption.py). Reported in BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-python.sh >/dev/null
cargo build --workspace --bins
.venv/bin/python tests/e2e/bench_preemption.py --trials "${TRIALS:-50}" "$@"
