#!/usr/bin/env python3
"""Compares two `planner bench` results files of one config run by two builds, run by run:
per robot and n, how many each solved, on how many runs the second is cheaper or dearer,
its mean cost over the first's (runs both solved) and both mean total times.

    python3 scripts/compare-runs.py OLD.jsonl NEW.jsonl
"""

import json
import statistics
import sys
from collections import defaultdict


def load(path: str) -> dict[str, dict]:
    with open(path) as f:
        return {r["id"]: r for r in map(json.loads, f)}


def main(old_path: str, new_path: str) -> None:
    old, new = load(old_path), load(new_path)
    missing = sorted(set(old) ^ set(new))
    if missing:
        sys.exit(f"the files hold different runs, e.g. {missing[0]}")
    groups: dict[tuple[str, int], list[tuple[dict, dict]]] = defaultdict(list)
    for run_id, a in old.items():
        groups[(a["robot"], a["n"])].append((a, new[run_id]))
    print("| robot | n | solved before | solved after | cheaper after | dearer after "
          "| mean cost after / before | mean s before | mean s after |")
    print("|---|---|---|---|---|---|---|---|---|")
    for (robot, n), runs in sorted(groups.items()):
        both = [(a, b) for a, b in runs if a["success"] and b["success"]]
        cheaper = sum(b["cost"] < a["cost"] - 1e-6 for a, b in both)
        dearer = sum(b["cost"] > a["cost"] + 1e-6 for a, b in both)
        ratio = statistics.mean(b["cost"] / a["cost"] for a, b in both) if both else float("nan")
        t_old = statistics.mean(a["total_s"] for a, _ in runs)
        t_new = statistics.mean(b["total_s"] for _, b in runs)
        solved_old = sum(a["success"] for a, _ in runs)
        solved_new = sum(b["success"] for _, b in runs)
        print(f"| {robot} | {n} | {solved_old}/{len(runs)} | {solved_new}/{len(runs)} "
              f"| {cheaper} | {dearer} | {ratio:.4f} | {t_old:.3f} | {t_new:.3f} |")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
