#!/usr/bin/env bash
# The whole test suite: formatting and lints (Rust and Python, with mypy over the bridges;
# clippy runs inside the test build, below),
# every Rust test, the bridges' pytest, the end-to-end tests that run the real binaries
# against the mock Fetch, and the same stack over ROS 1 (a rosmaster per test, the ROS-side
# Fetch simulator, the ROS bridge). Installs the Python side into .venv and .venv-ros first.
#
# Every pytest suite runs with tests/pytest_guard.py (a reaper of the processes a test
# started, an exit that cannot hang) and a per-test timeout that names the test; the
# end-to-end suites run on pytest-xdist workers (REARRANGE_E2E_WORKERS, default 4: each test
# has its own socket, ports and robot id). Each stage's time is printed at the end, then the
# slowest tests of the pytest suites (their JUnit reports are in out/test-reports/) and the
# count of tests per suite, ending in one line: `total: P passed, F failed, S skipped`.
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"
REPORTS="$ROOT/out/test-reports"
rm -rf "$REPORTS"
mkdir -p "$REPORTS"
WORKERS="${REARRANGE_E2E_WORKERS:-4}"
# Where the harness finds the binaries (tests/e2e/harness.py BIN).
export REARRANGE_BIN_DIR="${CARGO_TARGET_DIR:-$ROOT/target}/debug"

STAGES=()
stage() {
  local name="$1"; shift
  local t0 rc=0
  t0=$(date +%s%N)
  echo "== $name"
  "$@" || rc=$?
  STAGES+=("$(printf '%-22s %7.1f s%s' "$name" "$((($(date +%s%N) - t0) / 1000000))e-3" \
    "$([ "$rc" -eq 0 ] || echo "  FAILED (exit $rc)")")")
  return "$rc"
}
report() {
  local rc=$?
  echo
  echo "== stage times"
  printf '%s\n' "${STAGES[@]}"
  echo
  local xml=()
  compgen -G "$REPORTS/*.xml" >/dev/null && xml=("$REPORTS"/*.xml)
  python3 scripts/summary.py --slowest 15 --cargo "$REPORTS/cargo-test.log" "${xml[@]}" || true
  exit "$rc"
}
trap report EXIT

# pytest for one suite: the guard plugin, a per-test bound, a JUnit report; extra args after.
pytest_suite() {
  local py="$1" dir="$2" name="$3"; shift 3
  (cd "$dir" && PYTHONPATH="$ROOT/tests${PYTHONPATH:+:$PYTHONPATH}" "$py" -m pytest -q \
    -p pytest_guard --timeout=420 --timeout-method=signal \
    --junitxml="$REPORTS/$name.xml" -o junit_suite_name="$name" "$@")
}

build_tests() {
  cargo test --workspace --all-targets --no-run --message-format=json-render-diagnostics \
    > "$REPORTS/cargo-build.jsonl"
  python3 scripts/e2e-binaries.py "$REPORTS/cargo-build.jsonl" "$REARRANGE_BIN_DIR"
}

# The message types build without zenoh (feature `session` off); the workspace build above
# turns it on for every crate, so this is the one place the other way is compiled.
protocol_without_session() {
  cargo check -p protocol --lib --quiet
  if cargo tree -p protocol -e normal --prefix none | grep -E '^(zenoh|tokio) '; then
    echo "protocol pulls in zenoh or tokio without the session feature" >&2
    return 1
  fi
}

cargo_test() {
  # pipefail: cargo's status, not tee's.
  cargo test --workspace --all-targets 2>&1 | tee "$REPORTS/cargo-test.log"
}

stage setup-python bash scripts/setup-python.sh
stage setup-ros bash scripts/setup-ros.sh
stage setup-browser bash scripts/setup-browser.sh
stage fmt cargo fmt --all -- --check
stage ruff .venv/bin/ruff check --config bridges/pyproject.toml bridges tests scripts
stage mypy .venv/bin/mypy --config-file bridges/pyproject.toml bridges/rearrange_bridges scripts/gen-python-messages.py
# The end-to-end suites run the debug binaries that cargo builds for the integration tests
# (CARGO_BIN_EXE_*, uplifted to target/debug/). A separate `cargo build --bins` would build
# every dependency again, without the dev-dependencies' features, for nothing; instead the
# build's own account must name each binary the suites need (scripts/e2e-binaries.py).
#
# Clippy lints the workspace inside that one build (scripts/clippy-build-env.sh says how);
# the test run keeps the same wrapper, or cargo would see other flags and build again.
source scripts/clippy-build-env.sh
stage cargo-build-tests+clippy build_tests
stage cargo-test cargo_test
stage protocol-without-session protocol_without_session

stage pytest-bridges pytest_suite "$ROOT/.venv/bin/python" bridges bridges tests
stage pytest-e2e pytest_suite "$ROOT/.venv/bin/python" tests/e2e e2e -n "$WORKERS" .
stage pytest-ros pytest_suite "$ROOT/.venv-ros/bin/python" tests/ros ros -n "$WORKERS" .
