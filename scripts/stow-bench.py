"""How the bridge's stows and its ways out of them compare with straight joint moves.

    .venv/bin/python scripts/stow-bench.py [benchmarks/behaviour/stow-poses.json]

For every pick and place of a logged twelve-object run (the fixture: each one's pre-grasp
and retreat poses, and the base's pose), the moves the ROS bridge makes around it: the stow
after it (the retreat to the carry pose after a pick, to the tuck after a place) and the way
out of the stow before it (the tuck or the carry pose to the pre-grasp). Each is planned by
``body.clear_path`` exactly as the bridge does (its keep-out, via poses and timing law at
``velocity_scale`` 0.5), once with an empty path cache and once with the one the whole run
filled. Printed: how many straight moves would touch the table or the robot's base (by the
simulator's own contact check, sampled finely; the table first, then the base, then the
torso), how many planned paths do (expected 0), how
long planning took, and the motion time of the paths against the straight moves'.
"""

from __future__ import annotations

import json
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "bridges"))

from rearrange_bridges import body as B  # noqa: E402
from rearrange_bridges import motion as M  # noqa: E402
from rearrange_bridges.fk import Chain, planar  # noqa: E402
from rearrange_bridges.world import Table, World  # noqa: E402

SCALE = 0.5


def touches(chain: Chain, world: World, base, start, legs, samples: int = 200) -> str | None:
    """What the arm touches along the legs from ``start``, as the simulator judges it."""
    joints = list(M.JOINT_VELOCITY)
    at = list(start)
    for leg in legs:
        for k in range(samples + 1):
            q = dict(zip(joints, [a + (b - a) * k / samples for a, b in zip(at, leg,
                                                                          strict=True)],
                         strict=True))
            arm = chain.links_from("shoulder_pan_joint", q, base)
            if B.table_hit(world, arm) is not None:
                return "table"
            if chain.base_body and B.base_hit(chain.base_body, base, arm) is not None:
                return "base"
            if B.torso_hit(chain, q, base) is not None:
                return "torso"
        at = list(leg)
    return None


def main() -> None:
    fixture = Path(sys.argv[1]) if len(sys.argv) > 1 else \
        ROOT / "benchmarks" / "behaviour" / "stow-poses.json"
    data = json.loads(fixture.read_text())
    chain, joints = Chain.fetch(), list(data["joints"])
    table = Table()
    keep = B.KeepOut.of(chain, table)
    vias = B.stow_vias(joints, M.TUCK, M.CARRY)

    def took(a, b):
        return M.rest_to_rest_time(a, b, joints, SCALE)

    moves = []
    for m in data["moves"]:
        rest = M.CARRY if m["kind"] == "pick" else M.TUCK
        before = M.TUCK if m["kind"] == "pick" else M.CARRY
        moves.append((m["base"], m["retreat"], list(rest)))
        moves.append((m["base"], list(before), m["pregrasp"]))
    shared: B.Found = {}
    rows = []
    for cache in ("fresh", "shared"):
        for base_pose, here, rest in moves:
            base = planar(*base_pose)
            world = World(table=table, radius=0.04, objects={},
                          robot=dict(zip(("x", "y", "yaw"), base_pose, strict=True)))
            found = {} if cache == "fresh" else shared
            t0 = time.perf_counter()
            path = B.clear_path(chain, joints, here, rest, keep, base, via=vias, cost=took,
                                found=found)
            dt = time.perf_counter() - t0
            rows.append({
                "cache": cache, "search_s": dt, "found": path is not None,
                "legs": len(path) if path else 0,
                "straight_touches": touches(chain, world, base, here, [rest]),
                "path_touches": touches(chain, world, base, here, path) if path else None,
                "straight_s": M.timed_trajectory(here, [rest], joints, SCALE)[-1].t,
                # Passed at rest at every corner, as the bridge sends a stow path.
                "path_s": M.timed_trajectory(here, path, joints, SCALE,
                                             stops=len(path))[-1].t if path else None,
            })
    fresh = [r for r in rows if r["cache"] == "fresh"]
    print(f"{len(fresh)} moves from {fixture.name} (velocity scale {SCALE})")
    for what in ("table", "base", "torso"):
        print(f"  straight moves touching the {what}: "
              f"{sum(r['straight_touches'] == what for r in fresh)}")
    print(f"  paths found: {sum(r['found'] for r in fresh)}; touching anything: "
          f"{sum(r['path_touches'] is not None for r in fresh if r['found'])}")
    print("  legs per path: " + ", ".join(
        f"{n}: {sum(r['legs'] == n for r in fresh)}" for n in sorted({r["legs"] for r in fresh})))
    for cache in ("fresh", "shared"):
        ts = sorted(r["search_s"] for r in rows if r["cache"] == cache)
        print(f"  planning ({cache} cache): median {statistics.median(ts) * 1e3:.0f} ms, "
              f"max {ts[-1] * 1e3:.0f} ms, total {sum(ts):.2f} s")
    ok = [r for r in fresh if r["found"]]
    straight = sum(r["straight_s"] for r in ok)
    planned = sum(r["path_s"] for r in ok)
    worst = max(r["path_s"] / r["straight_s"] for r in ok)
    print(f"  motion: {planned:.0f} s planned against {straight:.0f} s straight "
          f"(x{planned / straight:.2f}; worst single move x{worst:.2f})")


if __name__ == "__main__":
    main()
