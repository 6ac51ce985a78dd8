#!/usr/bin/env bash
# Creates .venv (if needed) and installs the bridges package with its pinned dependencies
# (eclipse-zenoh 1.10.2, pytest, ruff, mypy). Idempotent; used by the demo and the test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  "$PY" -m venv .venv
fi
.venv/bin/python -m pip install -q --upgrade pip >/dev/null
.venv/bin/python -m pip install -q -e "bridges[dev]"
