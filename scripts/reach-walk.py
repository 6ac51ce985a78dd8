"""Base walk under the closest-edge rule against the reach model's stands (#32), for the same
plans: each planner's plan for an instance, solved with `planner solve` under the reach model,
carries `stats.closest_edge_cost` (what its order of actions costs by the closest-edge rule)
beside its cost with the cheapest stands for that order (`planner::stands`). So the ratio is
what choosing stands alone saves, before any planner searches with the reach in mind.

    python3 scripts/reach-walk.py [--bin target/debug/planner] [--reach 400]

Instances: the demo table (1200 x 800, disks of radius 40 at n = 12, 16, 20, seeds 1-5) and
the paper's 1000 x 1000 table (D = 0.2, n = 10, 20, reach 400: the first 5 seeds whose
instance has no object in the middle square no stand reaches). Each solve is
seeded (--seed 3) with an iteration cap, so the same command gives the same figures.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import subprocess
import tempfile
from pathlib import Path

ITERATIONS = {"trlb": 50, "strap": 2000, "mcts": 2000, "orla": 100000}


class Unreachable(Exception):
    """The instance has a start or goal no stand reaches (refused at load)."""


def solve(bin_: str, inst: dict, algorithm: str, tmp: Path) -> dict | None:
    """The plan, or None when the planner found none within its iteration cap (exit 3)."""
    src, out = tmp / "inst.json", tmp / "plan.json"
    src.write_text(json.dumps(inst))
    r = subprocess.run([bin_, "solve", str(src), "--algorithm", algorithm, "--timeout", "600",
                        "--iterations", str(ITERATIONS[algorithm]), "--seed", "3", "-o",
                        str(out)], capture_output=True, text=True)
    if r.returncode == 3:
        return None
    if r.returncode != 0 and "no stand on the table's perimeter" in r.stderr:
        raise Unreachable(r.stderr.strip())
    if r.returncode != 0:
        raise RuntimeError(f"planner solve {algorithm}: {r.stderr.strip()}")
    return json.loads(out.read_text())


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--bin", default="target/debug/planner")
    ap.add_argument("--reach", type=float, default=400.0)
    args = ap.parse_args()
    sets = [("demo 1200 x 800", 1200.0, 800.0, n, None) for n in (12, 16, 20)]
    sets += [("paper 1000 x 1000, D = 0.2", 1000.0, 1000.0, n, 0.2) for n in (10, 20)]
    print("| table | n | algorithm | plans within the cap "
          "| base walk, reach / closest-edge (mean, min-max) "
          "| plan cost, reach / closest-edge (mean) |")
    print("|---|---|---|---|---|---|")
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for label, w, h, n, density in sets:
            # Radius 40 on the demo table: the density that gives it.
            dens = density if density is not None else n * math.pi * 40.0**2 / (w * h)
            for algorithm in ITERATIONS:
                walks, costs = [], []
                tried = 0
                # The first 5 seeds whose instance loads: on the paper's
                # table a reach of 400 leaves the middle 200 x 200 out of reach, and an
                # instance with an object there is refused.
                for seed in range(1, 60):
                    if tried == 5:
                        break
                    out = tmp / "gen.json"
                    subprocess.run([args.bin, "generate", "--objects", str(n), "--density",
                                    str(dens), "--robot", "mobile", "--width", str(w),
                                    "--height", str(h), "--manipulation-cost", "100",
                                    "--seed", str(seed), "-o", str(out)],
                                   check=True, capture_output=True)
                    inst = json.loads(out.read_text())
                    inst["robot"]["reach"] = args.reach
                    try:
                        plan = solve(args.bin, inst, algorithm, tmp)
                    except Unreachable:
                        continue
                    tried += 1
                    if plan is None:
                        continue
                    fixed = 100.0 * len(plan["actions"])
                    edge = plan["stats"]["closest_edge_cost"]
                    walks.append((plan["cost"] - fixed) / max(edge - fixed, 1e-9))
                    costs.append(plan["cost"] / edge)
                if not walks:
                    print(f"| {label} | {n} | {algorithm} | 0 of {tried} | - | - |", flush=True)
                    continue
                print(f"| {label} | {n} | {algorithm} | {len(walks)} of {tried} "
                      f"| {statistics.mean(walks):.2f} ({min(walks):.2f}-{max(walks):.2f}) "
                      f"| {statistics.mean(costs):.2f} |", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
