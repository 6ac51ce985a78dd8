#!/usr/bin/env bash
# The main job, on a default that needs no hardware: builds, sets up the Python venv,
# starts the executor (Zenoh router on a private socket), the planner service and the mock
# Fetch, runs a 12-object mobile task with injected faults (a missed grasp, a drop in
# transport, an object moved by a person), shows progress live, and writes out/replay.html.
#
# `bash scripts/demo.sh --ros` runs the same task through ROS 1 instead: a rosmaster on a
# free port, the ROS-side Fetch simulator (move_base, the arm, gripper and head controllers,
# TF, /joint_states, /robot_state) with its own faults (tests/ros/scenarios/demo.json), and
# the ROS bridge between it and the executor; the output goes to out/ros/.
#
# The demo runs open: a unix socket private to this machine, no TLS, no access control. A
# deployment runs under the secure profile instead (config/secure/, docs/SECURITY.md).
set -euo pipefail
cd "$(dirname "$0")/.."
ROOT="$(pwd)"
MODE=mock
case "${1:-}" in
  "") ;;
  --ros) MODE=ros ;;
  *) echo "usage: bash scripts/demo.sh [--ros]" >&2; exit 2 ;;
esac
OUT="$ROOT/out"
[ "$MODE" = ros ] && OUT="$ROOT/out/ros"
mkdir -p "$OUT"
echo "== building (the demo runs open on a private socket; deployments: config/secure/)"
cargo build -q --bins
bash scripts/setup-python.sh
[ "$MODE" = ros ] && bash scripts/setup-ros.sh
PY="$ROOT/.venv/bin/python"
BIN="${CARGO_TARGET_DIR:-$ROOT/target}/debug"
EP="unixsock-stream/$OUT/demo.sock"
# A fresh scene each run: last run's log and journal (the log appends, the journal would
# resume an interrupted demo task) go.
rm -f "$OUT/demo.sock" "$OUT"/executor.jsonl* "$OUT"/journal.jsonl* "$OUT"/*.mcap

# A seeded 12-object scene and task on the 1.2 x 0.8 m table.
"$PY" - "$OUT" <<'PYEOF'
import json, math, sys
from rearrange_bridges.world import Table, generate
out = sys.argv[1]
start, goal = generate(12, 12, Table(), 0.04)
json.dump({"table": Table().__dict__, "radius": 0.04, "objects": start,
           "robot": {"x": 0.6, "y": -0.35, "yaw": math.pi / 2}}, open(f"{out}/scene.json", "w"))
json.dump({"task_id": "demo", "goals": [{"name": k, "position": v} for k, v in sorted(goal.items())]},
          open(f"{out}/task.json", "w"))
PYEOF

cat > "$OUT/executor.toml" <<TOML
robot_id = "fetch"
log = "$OUT/executor.jsonl"
recording = "$OUT"
journal = "$OUT/journal.jsonl"

[zenoh]
mode = "router"
listen = ["$EP"]

[planner]
algorithm = "strap"
timeout_s = 1.0
TOML

PIDS=()
cleanup() { for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null || true; done; wait 2>/dev/null || true; }
trap cleanup EXIT
"$BIN/executor" --config "$OUT/executor.toml" > "$OUT/executor.log" 2>&1 & PIDS+=($!)
"$BIN/planner" serve --robot-id fetch --connect "$EP" > "$OUT/planner.log" 2>&1 & PIDS+=($!)
if [ "$MODE" = mock ]; then
  "$PY" -m rearrange_bridges mock --scene "$OUT/scene.json" --scenario tests/scenarios/demo.json \
    --seed 12 --time-scale 0.1 --connect "$EP" > "$OUT/bridge.log" 2>&1 & PIDS+=($!)
  ROBOT="mock Fetch"
else
  RPY="$ROOT/.venv-ros/bin/python"
  PORT=$("$RPY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
  export ROS_MASTER_URI="http://127.0.0.1:$PORT" ROS_HOSTNAME=127.0.0.1 ROS_HOME="$OUT/ros-home"
  rosmaster --core -p "$PORT" > "$OUT/rosmaster.log" 2>&1 & PIDS+=($!)
  "$RPY" -m rearrange_bridges.ros wait-master --timeout 30
  "$RPY" - "$OUT" "$EP" <<'PYEOF'
import json, sys
out, ep = sys.argv[1], sys.argv[2]
names = sorted(json.load(open(f"{out}/scene.json"))["objects"])
# Tag ids as the simulator gives them when the scene names none: by sorted name.
objects = "\n".join(f"{n} = {i}" for i, n in enumerate(names))
open(f"{out}/bridge.toml", "w").write(
    f'robot_id = "fetch"\nconnect = ["{ep}"]\n\n[objects]\n{objects}\n')
PYEOF
  rm -f "$OUT/truth.json"
  "$RPY" -m rearrange_bridges.ros sim --scene "$OUT/scene.json" --faults tests/ros/scenarios/demo.json \
    --seed 12 --time-scale 0.1 --truth "$OUT/truth.json" > "$OUT/sim.log" 2>&1 & PIDS+=($!)
  "$RPY" -m rearrange_bridges.ros bridge --config "$OUT/bridge.toml" > "$OUT/bridge.log" 2>&1 & PIDS+=($!)
  ROBOT="ROS Fetch simulator and ROS bridge (master $ROS_MASTER_URI)"
fi
"$PY" -m rearrange_bridges wait --connect "$EP" --for executor,planner,robot --timeout 60
echo "== executor, planner service and $ROBOT are up; submitting the task"

set +e
"$BIN/operator" --connect "$EP" submit "$OUT/task.json" --follow | tee "$OUT/operator.log"
set -e
# The mock answers the ground truth over Zenoh; the ROS simulator keeps it in truth.json.
[ "$MODE" = mock ] && "$PY" -m rearrange_bridges truth --connect "$EP" > "$OUT/truth.json"
"$PY" -m rearrange_bridges.report "$OUT/executor.jsonl" --goals "$OUT/task.json" -o "$OUT/replay.html"
echo "== wrote ${OUT#"$ROOT"/}/replay.html (open it in a browser), logs in ${OUT#"$ROOT"/}/"
for f in "$OUT"/*.mcap; do
  [ -e "$f" ] && echo "== recorded ${f#"$ROOT"/}: open it in Foxglove (File > Open local file; \
a 3D panel in frame map draws /scene/... and /tf, the Log panel /events and /status, Raw Messages \
/wire/...)"
done
"$PY" - "$OUT" <<'PYEOF'
import json, math, sys
out = sys.argv[1]
truth = json.load(open(f"{out}/truth.json"))
goals = {g["name"]: g["position"] for g in json.load(open(f"{out}/task.json"))["goals"]}
pos = {o["name"]: o["position"] for o in truth["objects"]}
# Judged in the simulator's truth by the executor's at-goal tolerance (3 cm: derived from
# its [noise] defaults, a Fetch with AMCL and tags, docs/DEPLOYMENT.md "Tolerances").
off = {n: math.dist(pos[n], g) for n, g in goals.items() if n in pos}
k = sum(1 for d in off.values() if d <= 0.03)
worst = max(off.values(), default=0.0)
status = [json.loads(l) for l in open(f"{out}/operator.log") if l.startswith("{")][-1]
print(f"objects at goal: {k}/{len(goals)} (within 3 cm in truth; worst {1000 * worst:.0f} mm), "
      f"replans: {status['replans']}, faults recovered: {status['faults_recovered']}")
counts = (status.get("metrics") or {}).get("counts", {})
print("rules fired: " + (", ".join(f"{r} {n}" for r, n in sorted(counts.items())) or "none"))
PYEOF
