"""Latency of operator commands on the motion in flight (BENCHMARKS.md, "Preemption").

Runs the real binaries and the mock Fetch on a private socket (executor hosting the router,
loopback), and repeats: wait until a navigation goal is accepted by the bridge, send `pause`,
then `resume`. For each trial it measures, on the one monotonic clock of this machine:

* command -> cancel: from sending the operator command to the mock receiving the cancel
  (the mock logs the time it received it);
* command -> state: from sending the command to this process receiving the executor's
  status in state `paused`.

`python tests/e2e/bench_preemption.py [--trials 50] [--seed 3]`; prints a JSON summary.
Not a test: a benchmark, outside the test command.
"""

from __future__ import annotations

import argparse
import json
import re
import statistics
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from harness import Stack, wait_until  # noqa: E402
from rearrange_bridges import protocol as P  # noqa: E402

OBJECTS = {"a": [0.15, 0.15], "b": [1.05, 0.65]}
GOALS = {"a": [1.05, 0.15], "b": [0.15, 0.65]}


def pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(round(q * (len(xs) - 1))))]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--trials", type=int, default=50)
    ap.add_argument("--seed", type=int, default=3)
    a = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-preemption-"))
    s = Stack(tmp, n=2, seed=a.seed, time_scale=1.0, noise=0.0, objects=OBJECTS, speed=0.1,
              max_replans=10 * a.trials)
    s.goals = GOALS
    s.start()
    # The harness's own status queue is not read here: undeclared, so it cannot fill and
    # hold up the session's delivery. Ours is pulled, not a callback: the receive time is
    # when this process sees it (polled every millisecond).
    s.status_sub.undeclare()
    sub = s.session.declare_subscriber(s.keys.status)

    def paused_since(t0: float) -> float | None:
        while (sample := sub.try_recv()) is not None:
            if json.loads(bytes(sample.payload.to_bytes()))["state"] == "paused":
                return time.monotonic()
        return None

    to_cancel: list[float] = []
    to_state: list[float] = []
    missed = 0
    try:
        goals = [{"name": k, "position": v} for k, v in sorted(GOALS.items())]
        s.submit({"task_id": "bench", "goals": goals})
        seen_goals: set[int] = set()
        cancel_line = re.compile(r"cancel of goal (\d+) received at ([0-9.]+) \(running: True\)")
        while len(to_cancel) < a.trials:
            def accepted_navigation() -> int | None:
                cmds = {}
                for e in s.entries():
                    m, k = e["msg"], e["key"]
                    if k.endswith("robot/action/goal") and e["dir"] == "out":
                        cmds[m["goal_id"]] = m["command"]["kind"]
                    elif (k.endswith("robot/action/goal") and e["dir"] == "in"
                          and m.get("accepted") and cmds.get(m["goal_id"]) == "navigate"
                          and m["goal_id"] not in seen_goals):
                        return m["goal_id"]
                return None

            gid = wait_until(accepted_navigation, 60, "a navigation in flight", step=0.005)
            seen_goals.add(gid)
            while sub.try_recv() is not None:
                pass
            t0 = time.monotonic()
            r = s.command("pause")
            assert r["accepted"], r
            st = wait_until(lambda t0=t0: paused_since(t0), 10, "paused", step=0.001)
            try:
                got = wait_until(lambda gid=gid: [float(t) for g, t in cancel_line.findall(
                    (tmp / "bridge.log").read_text()) if int(g) == gid] or None, 2,
                    "the cancel", step=0.005)
            except TimeoutError:
                got = None  # the goal was not running when its cancel came
            if got:
                to_cancel.append(got[0] - t0)
                to_state.append(st - t0)
            else:
                missed += 1
            assert s.command("resume")["accepted"]
    finally:
        sub.undeclare()
        s.stop()

    def summary(xs: list[float]) -> dict:
        ms = [1000 * x for x in xs]
        return {"n": len(ms), "median_ms": round(statistics.median(ms), 1),
                "p95_ms": round(pct(ms, 0.95), 1), "max_ms": round(max(ms), 1)}

    print(json.dumps({"trials": len(to_cancel), "missed": missed, "seed": a.seed,
                      "command_to_cancel": summary(to_cancel),
                      "command_to_state": summary(to_state),
                      "protocol": P.VERSION}, indent=1))


if __name__ == "__main__":
    main()
