"""The soak: many tasks back to back on one stack (standalone router, executor, planner
service, mock Fetch) with random faults of every per-event kind in the mock and, between
and during tasks, kill -9 of the executor, the mock, the planner service or the router
(restarted after an outage). After every task it checks the ground truth: every object
exactly once (none lost, none duplicated), and at its goal when the task says succeeded.

    python tests/e2e/soak.py --tasks 100 --seed 1 --out soak.json

(``scripts/soak.sh`` runs it with the figures RELIABILITY.md reports.) Everything random
comes from ``--seed`` (the mock's faults, the goals, which process dies when); the seed is
printed with the figures. Not part of the test suite: it takes tens of minutes.
"""

from __future__ import annotations

import argparse
import json
import random
import shutil
import sys
import time
from collections import Counter
from pathlib import Path

from harness import PLACED_WITHIN, TABLE, Stack, positions, wait_until
from rearrange_bridges.world import dist, generate

VICTIMS = ("executor", "bridge", "planner", "router")
AT_GOAL = 0.030  # the executor's tolerances.at_goal (derived from its [noise] defaults)
NOISE = 0.001  # the mock's perception noise (sigma, the harness's default)


def back_up(s: Stack) -> None:
    for key in (s.keys.executor_alive, s.keys.robot_alive, s.keys.planner_alive):
        wait_until(lambda k=key: s._alive(k), 60, f"liveliness of {key}")


def objects_of(truth: dict) -> Counter:
    c = Counter(o["name"] for o in truth["objects"])
    if truth["holding"]:
        c[truth["holding"]] += 1
    return c


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--tasks", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--objects", type=int, default=6)
    ap.add_argument("--fault-rate", type=float, default=0.02,
                    help="per decision point, for each random fault kind in the mock")
    ap.add_argument("--kill-p", type=float, default=0.15,
                    help="chance per task of a kill -9 of one process during it")
    ap.add_argument("--time-scale", type=float, default=0.02)
    ap.add_argument("--out", type=Path, default=Path("soak.json"))
    ap.add_argument("--dir", type=Path, default=Path("soak-run"),
                    help="the run's files (logs, journal, wire log), emptied first and kept "
                    "for a post-mortem")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    names = [f"o{i}" for i in range(a.objects)]
    faults: Counter = Counter()
    kills: Counter = Counter()
    ended: Counter = Counter()
    failures: list[dict] = []
    lost = duplicated = wrong = recovered = inexact = replans = 0
    step_s: Counter[str] = Counter()
    rules: Counter[str] = Counter()
    failed_goals: Counter[str] = Counter()
    walk_m = 0.0
    seen_faults = 0
    order: list[str] = []
    t0 = time.monotonic()
    shutil.rmtree(a.dir, ignore_errors=True)
    with Stack(a.dir, n=a.objects, seed=a.seed, router=True, time_scale=a.time_scale,
               random_faults=a.fault_rate) as s:
        for k in range(a.tasks):
            goals = generate(a.objects, a.seed * 1000 + k, TABLE, 0.04)[1]
            task = {"task_id": f"soak-{k}",
                    "goals": [{"name": n, "position": list(p)} for n, p in sorted(goals.items())]}
            before = positions(s.truth())
            s.submit(task)
            if rng.random() < a.kill_p:
                # In turn, from a seeded shuffle, so every process is killed about as often.
                if not order:
                    order = rng.sample(VICTIMS, len(VICTIMS))
                victim = order.pop()
                time.sleep(rng.uniform(0.2, 2.0))  # when it dies: part of the fault
                s.kill(victim)
                time.sleep(rng.uniform(0.3, 1.5))  # the outage
                s.restart(victim)
                if victim == "router":
                    back_up(s)
                kills[victim] += 1
            try:
                final = s.wait_done(task["task_id"], 300)
            except TimeoutError:
                final = {"state": "timeout", "message": "no end within 300 s"}
                s.command("abort")
                s.wait_done(task["task_id"], 120)
            ended[final["state"]] += 1
            recovered += final.get("faults_recovered", 0)
            # The executor's own metrics (#35): where the time went, the base's walk, the
            # replans, each failed goal by kind and cause (what was retried or recovered
            # from) and each recovery and perception rule that fired.
            m = final.get("metrics") or {}
            for kind, sec in (m.get("step_s") or {}).items():
                step_s[kind] += sec
            step_s["plan_wait"] += m.get("plan_wait_s") or 0.0
            walk_m += m.get("base_walk_m") or 0.0
            replans += final.get("replans") or 0
            rules.update(m.get("counts") or {})
            failed_goals.update(m.get("failed_by") or {})
            truth = s.truth()
            fired = truth["faults"]
            # A restarted mock starts its record again.
            new = fired if len(fired) < seen_faults else fired[seen_faults:]
            faults.update(new)
            seen_faults = len(fired)
            have = objects_of(truth)
            lost += sum(1 for n in names if have[n] == 0)
            duplicated += sum(c - 1 for c in have.values() if c > 1)
            extra = sorted(set(have) - set(names))
            assert not extra, f"task {k}: objects nobody put there: {extra}"
            if final["state"] == "succeeded":
                pos = positions(truth)
                # At goal as the executor judges it: within tolerances.at_goal (3 cm) as
                # seen, so within 3 cm + 3 sigma of perception noise in truth. Objects the
                # executor placed are where the arm put them (PLACED_WITHIN); one left (or
                # dropped, or moved by a person) within the tolerance is counted apart.
                d = {n: dist(pos[n], g) if n in pos else float("inf") for n, g in goals.items()}
                off = [{"object": n, "at": pos.get(n), "goal": goals[n], "start": before.get(n)}
                       for n in goals if d[n] > AT_GOAL + 3 * NOISE]
                inexact += sum(1 for n in goals if PLACED_WITHIN < d[n] <= AT_GOAL + 3 * NOISE)
                if off or truth["holding"]:
                    wrong += 1
                    failures.append({"task": k, "state": "succeeded but not at goal",
                                     "objects": off, "holding": truth["holding"],
                                     "faults": new})
            else:
                failures.append({"task": k, "state": final["state"],
                                 "why": final.get("message", "")})
            print(f"task {k:3d}: {final['state']:<9} faults so far {sum(faults.values()):4d}, "
                  f"kills {sum(kills.values()):3d}, lost {lost}, duplicated {duplicated}",
                  flush=True)
    report = {
        "seed": a.seed, "tasks": a.tasks, "objects": a.objects, "fault_rate": a.fault_rate,
        "kill_p": a.kill_p, "minutes": round((time.monotonic() - t0) / 60, 1),
        "ended": dict(ended), "faults_injected": dict(sorted(faults.items())),
        "kills": dict(sorted(kills.items())), "faults_recovered": recovered,
        "failures": failures,
        "objects_lost": lost, "objects_duplicated": duplicated,
        "succeeded_not_at_goal": wrong,
        "at_goal_within_tolerance_not_exact": inexact,
        "seconds_by_step": {k: round(v, 1) for k, v in sorted(step_s.items())},
        "base_walk_m": round(walk_m, 2), "replans": replans,
        "rules_fired": dict(sorted(rules.items())),
        "goals_failed_by_cause": dict(sorted(failed_goals.items())),
    }
    a.out.write_text(json.dumps(report, indent=1) + "\n")
    print(json.dumps(report, indent=1))
    return 0 if lost == duplicated == wrong == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
