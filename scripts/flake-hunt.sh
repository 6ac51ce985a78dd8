#!/usr/bin/env bash
# Runs the end-to-end suites (mock and ROS 1) N times over the same build and reports every
# failure with its test name, its message and where its logs are:
#   bash scripts/flake-hunt.sh [N]        (default 5; REARRANGE_E2E_WORKERS as in test.sh)
# Each run keeps its tests' temp dirs (every process's log, the executor's event log, the
# bag) under out/flake-hunt/run-K/<suite>/, and its JUnit reports beside them. Exits non-zero
# if any test failed in any run. Expects scripts/test.sh's set-up (.venv, .venv-ros, ROS 1);
# builds the binaries as test.sh does (the test build, which makes them).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"
N="${1:-5}"
WORKERS="${REARRANGE_E2E_WORKERS:-4}"
OUT="$ROOT/out/flake-hunt"
rm -rf "$OUT"
mkdir -p "$OUT"
export REARRANGE_BIN_DIR="${CARGO_TARGET_DIR:-$ROOT/target}/debug"
# The same build as test.sh's (its clippy wrapper included), so one follows the other free.
source scripts/clippy-build-env.sh
cargo test -q --workspace --all-targets --no-run --message-format=json-render-diagnostics \
  > "$OUT/cargo-build.jsonl"
python3 scripts/e2e-binaries.py "$OUT/cargo-build.jsonl" "$REARRANGE_BIN_DIR"
suite() {
  local py="$1" dir="$2" name="$3" k="$4" t0
  t0=$SECONDS
  (cd "$dir" && PYTHONPATH="$ROOT/tests" "$py" -m pytest -q -p pytest_guard \
    --timeout=420 --timeout-method=signal -n "$WORKERS" -p no:cacheprovider \
    --basetemp="$OUT/run-$k/$name" --junitxml="$OUT/run-$k/$name.xml" \
    -o junit_suite_name="$name" -o tmp_path_retention_policy=failed .) \
    >"$OUT/run-$k/$name.out" 2>&1 || true
  echo "run $k $name: $(tail -n 1 "$OUT/run-$k/$name.out") ($((SECONDS - t0)) s)"
}
for k in $(seq 1 "$N"); do
  mkdir -p "$OUT/run-$k"
  suite "$ROOT/.venv/bin/python" tests/e2e e2e "$k"
  suite "$ROOT/.venv-ros/bin/python" tests/ros ros "$k"
done
python3 - "$OUT" "$N" <<'PY'
import re
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

out, n = Path(sys.argv[1]), int(sys.argv[2])
fails, total = [], 0
for xml in sorted(out.glob("run-*/*.xml")):
    run, suite = xml.parent.name, xml.stem
    for case in ET.parse(xml).getroot().iter("testcase"):
        total += 1
        for bad in [*case.iter("failure"), *case.iter("error")]:
            msg = (bad.get("message") or "").splitlines()[0][:200] if bad.get("message") else ""
            name = case.get("name", "")
            # pytest names a test's temp dir after the test, sanitised and cut at 30.
            stem = re.sub(r"[\W]", "_", name)[:30]
            logs = sorted((out / run / suite).rglob(f"{stem}*"))
            fails.append((run, suite, f"{case.get('classname')}::{name}", msg,
                          str(logs[0]) if logs else str(out / run / suite)))
missing = [f"run-{k}" for k in range(1, n + 1) if not list(out.glob(f"run-{k}/*.xml"))]
print(f"== flake hunt: {n} runs, {total} test runs, {len(fails)} failures")
for run, suite, case, msg, logs in fails:
    print(f"{run} {suite} {case}\n    {msg}\n    logs: {logs}")
for m in missing:
    print(f"{m}: no report (the suite did not finish)")
sys.exit(1 if fails or missing else 0)
PY
