"""Anytime against wait execution on the mock Fetch (scripts/bench-anytime.sh; the figures
are in BENCHMARKS.md). The same seeded tasks for both modes: per object count, one stack
per mode runs TASKS tasks back to back (task k's goals from seed 100 + k, as the fault test
does). Per task, from the executor's own events and final status: the time from the submit
and from the round's first `plan` event to the first motion, the time the robot stood
waiting for plans, the task time, the first plan's and the executed cost (planner units).

    python tests/e2e/bench_anytime.py --tasks 7 --objects 10 15 20 --time-scale 0.05

Every stack's logs (executor wire log, mock, planner) are kept under ``--logs`` (default
``out/bench-anytime/``), one directory per mode and object count, so a task that failed can
be read afterwards; ``--modes wait`` runs one mode only (the same tasks, to reproduce one).
"""

from __future__ import annotations

import argparse
import statistics
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from harness import Stack, compare, events, seeded_tasks  # noqa: E402


def task_figures(stack: Stack, task_id: str, final: dict) -> dict:
    ev = [e for e in events(stack.entries()) if e.get("task_id") == task_id]
    start = next(e["t"] for e in ev if e["step"] == "task" and e["phase"]["phase"] == "started")
    plan = next(e["t"] for e in ev if e["step"] == "plan" and e["phase"]["phase"] == "started")
    motion = next(e["t"] for e in ev if e["step"] == "navigate"
                  and e["phase"]["phase"] == "started")
    m = final["metrics"]
    return {
        "submit_to_motion_s": motion - start,
        "plan_to_motion_s": motion - plan,
        "plan_wait_s": m.get("plan_wait_s", 0.0),
        "task_s": m["elapsed_s"],
        "first_plan_cost": m.get("first_plan_cost"),
        "executed_cost": m.get("executed_cost"),
        "switched": m.get("counts", {}).get("plan.switched", 0),
        "replans": final.get("replans"),
        "state": final["state"],
        # Why a task that failed failed (the status's message), beside its figures.
        "message": final.get("message"),
    }


def run_mode(mode: str, n: int, tasks: int, args, tmp: Path) -> list[dict]:
    with Stack(tmp / f"{mode}-{n}", n=n, seed=n, time_scale=args.time_scale,
               planner_timeout=args.budget, planning_mode=mode, noise=0.001) as s:
        return seeded_tasks(s, tasks, args.task_timeout, {"mode": mode, "objects": n},
                            task_figures)


def summary(rows: list[dict]) -> str:
    lines = ["| mode | tasks | succeeded | plan -> motion p50 / max (ms) "
             "| submit -> motion p50 (ms) | waiting for plans (% of task time) "
             "| task time mean (s) | executed cost mean | first-plan cost mean "
             "| switches / task |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for mode in ("wait", "anytime"):
        r = [x for x in rows if x["mode"] == mode]
        if not r:
            continue
        ok = [x for x in r if x["state"] == "succeeded"]
        p2m = [1000 * x["plan_to_motion_s"] for x in r]
        s2m = [1000 * x["submit_to_motion_s"] for x in r]
        wait = 100 * sum(x["plan_wait_s"] for x in r) / sum(x["task_s"] for x in r)
        lines.append(
            f"| {mode} | {len(r)} | {len(ok)} | {statistics.median(p2m):.0f} / {max(p2m):.0f} "
            f"| {statistics.median(s2m):.0f} | {wait:.1f} "
            f"| {statistics.mean(x['task_s'] for x in r):.1f} "
            f"| {statistics.mean(x['executed_cost'] for x in ok):.0f} "
            f"| {statistics.mean(x['first_plan_cost'] for x in ok):.0f} "
            f"| {statistics.mean(x['switched'] for x in r):.1f} |")
    return "\n".join(lines)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=7, help="tasks per object count and mode")
    ap.add_argument("--objects", type=int, nargs="+", default=[10, 15, 20])
    ap.add_argument("--time-scale", type=float, default=0.05,
                    help="the mock's motion durations as a fraction of a Fetch's")
    ap.add_argument("--budget", type=float, default=1.0, help="planner.timeout_s (s)")
    ap.add_argument("--task-timeout", type=float, default=600.0)
    ap.add_argument("--out", type=Path, default=Path("out/bench-anytime.jsonl"))
    ap.add_argument("--logs", type=Path, default=Path("out/bench-anytime"),
                    help="where each stack's logs are kept (emptied first)")
    ap.add_argument("--modes", nargs="+", default=["wait", "anytime"],
                    choices=["wait", "anytime"])
    args = ap.parse_args()
    rows = compare(args.modes, args.objects, args.logs, args.out,
                   lambda v, n, logs: run_mode(v, n, args.tasks, args, logs))
    print(summary(rows))
    return 0


if __name__ == "__main__":
    sys.exit(main())
