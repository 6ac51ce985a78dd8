#!/usr/bin/env bash
# Records the plan of every algorithm, with iteration caps and fixed seeds, on a fixed set of
# generated instances (both robots, n = 5-50), so a restructuring can show that behaviour is
# unchanged: the plans must be byte-identical before and after.
#
#   bash scripts/record-plans.sh record [FILE]   # default benchmarks/behaviour/plans.jsonl
#   bash scripts/record-plans.sh check  [FILE]   # re-records to a temp file and diffs
#
# Wall-clock statistics (every stats key containing `time`) are dropped: they are the only
# part of a plan that a seed and an iteration cap do not fix. The generous --timeout exists
# only so that a hang cannot block forever; a run the deadline stopped would not be
# reproducible, so the script fails if any run reports `stopped_by: deadline`.
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-check}
file=${2:-benchmarks/behaviour/plans.jsonl}
cargo build --release -q --bin planner
bin=${CARGO_TARGET_DIR:-target}/release/planner
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# algorithm and its iteration cap (TRLB: tree attempts; STRAP, ORLA*: expansions; MCTS:
# iterations; iterative TRLB: TRLB runs).
runs=(
  "trlb 50" "strap 60" "itrlb 8" "mcts 60" "orla 10000" "orla-ga 200"
)
out="$work/plans.jsonl"
: >"$out"

# record ROBOT N LABEL INSTANCE EXTRA_JSON SOLVE_ARGS...: solves and appends one record
# (EXTRA_JSON: fields the record carries besides robot, n, algorithm, exit and the plan).
record() {
  local robot=$1 n=$2 label=$3 inst=$4 extra=$5
  shift 5
  local plan="$work/plan.json" code=0
  rm -f "$plan"
  "$bin" solve "$inst" "$@" --seed 3 --timeout 600 -o "$plan" 2>"$work/err" || code=$?
  python3 - "$robot" "$n" "$label" "$code" "$plan" "$work/err" "$extra" >>"$out" <<'EOF'
import json, os, sys
robot, n, label, code, plan_path, err_path, extra = sys.argv[1:]
rec = {"robot": robot, "n": int(n), "algorithm": label, "exit": int(code), **json.loads(extra)}
if os.path.exists(plan_path):
    plan = json.load(open(plan_path))
    plan["stats"] = {k: v for k, v in plan.get("stats", {}).items() if "time" not in k}
    if plan["stats"].get("stopped_by") == "deadline":
        sys.exit(f"{robot} n={n} {label}: stopped by the deadline; raise --timeout")
    rec["plan"] = plan
else:
    rec["message"] = open(err_path).read().strip()
print(json.dumps(rec, sort_keys=True))
EOF
}

for robot in stationary mobile; do
  for n in 5 8 12 20 35 50; do
    inst="$work/$robot-$n.json"
    "$bin" generate --objects "$n" --density 0.3 --robot "$robot" --seed "$n" -o "$inst"
    sha=$(sha256sum "$inst" | cut -d' ' -f1)
    for r in "${runs[@]}"; do
      set -- $r
      record "$robot" "$n" "$1" "$inst" "{\"iterations\": $2, \"instance_sha256\": \"$sha\"}" \
        --algorithm "$1" --iterations "$2"
    done
  done
  # STRAP's ablations on one size.
  for flag in --no-goal-attempting --no-refinement --no-robot-in-state "--buffer-samples 3" \
      --paper; do
    # shellcheck disable=SC2086
    record "$robot" 12 "strap $flag" "$work/$robot-12.json" "{}" \
      --algorithm strap $flag --iterations 60
  done
done

case "$mode" in
  record)
    mkdir -p "$(dirname "$file")"
    cp "$out" "$file"
    echo "record-plans: $(wc -l <"$file") runs written to $file"
    ;;
  check)
    # The plans (algorithm, cost, actions, or the no-plan message) must be byte-identical;
    # statistics may gain keys on purpose, so those differences are listed, not fatal.
    python3 - "$file" "$out" <<'EOF'
import json, sys
old = [json.loads(l) for l in open(sys.argv[1])]
new = [json.loads(l) for l in open(sys.argv[2])]
if len(old) != len(new):
    sys.exit(f"record-plans: {len(old)} recorded runs, {len(new)} now")
bad, stat_changes = 0, {}
for a, b in zip(old, new):
    name = f"{a['robot']} n={a['n']} {a['algorithm']}"
    pa = {k: v for k, v in a.get("plan", {}).items() if k != "stats"}
    pb = {k: v for k, v in b.get("plan", {}).items() if k != "stats"}
    ka = {k: v for k, v in a.items() if k != "plan"}
    kb = {k: v for k, v in b.items() if k != "plan"}
    if json.dumps(pa, sort_keys=True) != json.dumps(pb, sort_keys=True) or ka != kb:
        bad += 1
        print(f"DIFFERENT: {name}\n  was {json.dumps(ka)} {json.dumps(pa)[:300]}\n  now {json.dumps(kb)} {json.dumps(pb)[:300]}")
    sa, sb = a.get("plan", {}).get("stats", {}), b.get("plan", {}).get("stats", {})
    for k in sorted(set(sa) | set(sb)):
        if sa.get(k) != sb.get(k):
            what = "added" if k not in sa else "removed" if k not in sb else "changed"
            key = (a["algorithm"].split()[0], k, what)
            stat_changes[key] = stat_changes.get(key, 0) + 1
for (alg, k, what), c in sorted(stat_changes.items()):
    print(f"stats: {alg}: `{k}` {what} in {c} runs")
if bad:
    sys.exit(f"record-plans: {bad} of {len(old)} plans differ from {sys.argv[1]}")
print(f"record-plans: {len(old)} runs, every plan byte-identical to {sys.argv[1]}")
EOF
    ;;
  *) echo "usage: $0 record|check [FILE]" >&2; exit 2 ;;
esac
