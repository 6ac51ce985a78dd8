#!/usr/bin/env bash
# Plan-reply latency of the planner service against concurrent clients and services
# (tests/e2e/bench_planner_load.py). Reported in BENCHMARKS.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup-python.sh >/dev/null
# The binaries and the executor's planning clients (executor/examples/plan_clients.rs).
cargo build --workspace --bins --example plan_clients
.venv/bin/python tests/e2e/bench_planner_load.py "$@"
