#!/usr/bin/env bash
# The soak (RELIABILITY.md): 100 tasks back to back with random faults of every per-event
# kind and kill -9 of the executor, the mock, the planner service and the router. Builds the
# binaries and the Python venv first; writes out/soak.json. Exit 0 only if no object was
# lost or duplicated and every succeeded task left every object at its goal.
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build -q --workspace --bins
# The binaries just built, wherever cargo put them.
export REARRANGE_BIN_DIR="${REARRANGE_BIN_DIR:-${CARGO_TARGET_DIR:-$PWD/target}/debug}"
bash scripts/setup-python.sh
mkdir -p out
cd tests/e2e
exec ../../.venv/bin/python soak.py --tasks "${TASKS:-100}" --seed "${SEED:-1}" \
  --out ../../out/soak.json --dir ../../out/soak-run "$@"
