"""Where the base stands, on the mock Fetch: the reach model (`[planning] stands = "reach"`,
several picks and places from one stand) against the paper's closest-edge model, on the same
seeded tasks (issue #32; scripts/bench-stands.sh, figures in BENCHMARKS.md). Per object
count and model one stack runs TASKS tasks back to back (task k: the stack's start from seed
n, goals from seed 100 + k, as the anytime bench does). Per task, from the executor's events
and final status: the task time, the drives (navigation goals sent) per object, the base's
walk along the table's perimeter by the plans' model (the executed cost less the manipulations':
the executor's problems cost each one `planning.manipulation_cost_m`, 6 m by default, in
planner units of 1 mm), whether every
object ended at its goal (the mock's ground truth), the replans, and where the time went
(the executor's metrics: seconds per step kind, standing for a plan, the base's walk).

    python tests/e2e/bench_stands.py --tasks 5 --objects 12 16 20 --time-scale 0.05

The mock's motion durations are a Fetch's (its arm at `velocity_scale`, move_base's speeds)
times ``--time-scale``; planning and looking are not scaled, so the task-time ratio at a
small scale understates what the robot would save at its own speed. Logs under ``--logs``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness import Stack, compare, events, seeded_tasks  # noqa: E402

MODELS = ("closest_edge", "reach")
#: The executor's default `planning.manipulation_cost_m` (6 m) in its planner units (1 mm).
MANIPULATION_COST = 6000.0
#: Its default `planning.stop_cost_m` (2 m), charged under the reach model for each drive to
#: another stand (each drive of a run without navigation retries, as these are).
STOP_COST = 2000.0


def task_figures(stack: Stack, task_id: str, final: dict) -> dict:
    n = stack.n
    ev = [e for e in events(stack.entries()) if e.get("task_id") == task_id]
    drives = sum(1 for e in ev if e["step"] == "navigate" and e["phase"]["phase"] == "started")
    picks = sum(1 for e in ev if e["step"] == "pick" and e["phase"]["phase"] == "succeeded")
    m = final["metrics"]
    executed = m.get("executed_cost")
    stops = drives * STOP_COST if stack.stands == "reach" else 0.0
    truth = stack.truth()
    at_goal = sum(1 for o in truth["objects"]
                  if o["name"] in stack.goals
                  and ((o["position"][0] - stack.goals[o["name"]][0]) ** 2
                       + (o["position"][1] - stack.goals[o["name"]][1]) ** 2) ** 0.5 < 0.03)
    return {
        "task_s": m["elapsed_s"],
        "drives": drives,
        "drives_per_object": drives / n,
        "picks": picks,
        # One manipulation cost per action carried out and (reach) a stop cost per drive,
        # the rest the walk (planner units, mm).
        "walk": None if executed is None else executed - picks * MANIPULATION_COST - stops,
        "at_goal": at_goal,
        "replans": final.get("replans"),
        # Where the time went (the executor's metrics): seconds per step kind and standing
        # for a plan, and the base's walk by the executor's own count (m).
        "step_s": m.get("step_s", {}),
        "plan_wait_s": m.get("plan_wait_s"),
        "base_walk_m": m.get("base_walk_m"),
        "state": final["state"],
        "message": final.get("message"),
    }


def run_model(model: str, n: int, tasks: int, args, tmp: Path) -> list[dict]:
    with Stack(tmp / f"{model}-{n}", n=n, seed=n, time_scale=args.time_scale,
               planner_timeout=args.budget, stands=model, noise=0.001) as s:
        return seeded_tasks(s, tasks, args.task_timeout, {"model": model, "objects": n},
                            task_figures)


def summary(rows: list[dict]) -> str:
    lines = ["| n | model | tasks | succeeded | objects at goal | task time mean (s) "
             "| drives per object | walk mean (mm) | replans / task |",
             "|---|---|---|---|---|---|---|---|---|"]
    for n in sorted({r["objects"] for r in rows}):
        for model in MODELS:
            r = [x for x in rows if x["model"] == model and x["objects"] == n]
            if not r:
                continue
            ok = [x for x in r if x["state"] == "succeeded"]
            walks = [x["walk"] for x in r if x["walk"] is not None]
            lines.append(
                f"| {n} | {model} | {len(r)} | {len(ok)} "
                f"| {sum(x['at_goal'] for x in r)} of {n * len(r)} "
                f"| {statistics.mean(x['task_s'] for x in r):.1f} "
                f"| {statistics.mean(x['drives_per_object'] for x in r):.2f} "
                f"| {statistics.mean(walks):.0f} "
                f"| {statistics.mean(x['replans'] or 0 for x in r):.1f} |")
    lines += ["", "| n | model | observe (s) | navigate (s) | pick (s) | place (s) "
              "| plan wait (s) | base walk (m) |", "|---|---|---|---|---|---|---|---|"]
    for n in sorted({r["objects"] for r in rows}):
        for model in MODELS:
            r = [x for x in rows if x["model"] == model and x["objects"] == n
                 and x.get("step_s")]
            if not r:
                continue
            kinds = [statistics.mean(x["step_s"].get(k, 0.0) for x in r)
                     for k in ("observe", "navigate", "pick", "place")]
            wait = statistics.mean(x["plan_wait_s"] or 0.0 for x in r)
            walk = statistics.mean(x["base_walk_m"] or 0.0 for x in r)
            lines.append(f"| {n} | {model} | " + " | ".join(f"{k:.1f}" for k in kinds)
                         + f" | {wait:.1f} | {walk:.2f} |")
    for n in sorted({r["objects"] for r in rows}):
        by = {m: [x for x in rows if x["model"] == m and x["objects"] == n] for m in MODELS}
        if all(by.values()):
            t = [statistics.mean(x["task_s"] for x in by[m]) for m in MODELS]
            lines.append(f"\nn = {n}: reach task time / closest-edge = {t[1] / t[0]:.2f}")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=5, help="tasks per object count and model")
    ap.add_argument("--objects", type=int, nargs="+", default=[12, 16, 20])
    ap.add_argument("--time-scale", type=float, default=0.05,
                    help="the mock's motion durations as a fraction of a Fetch's")
    ap.add_argument("--budget", type=float, default=1.0, help="planner.timeout_s (s)")
    ap.add_argument("--task-timeout", type=float, default=900.0)
    ap.add_argument("--out", type=Path, default=Path("out/bench-stands.jsonl"))
    ap.add_argument("--logs", type=Path, default=Path("out/bench-stands"),
                    help="where each stack's logs are kept (emptied first)")
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    args = ap.parse_args()
    rows = compare(args.models, args.objects, args.logs, args.out,
                   lambda v, n, logs: run_model(v, n, args.tasks, args, logs))
    print(summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
