"""The replay bridge: answers the executor from a recorded executor event log.

The log (JSON lines ``{"t", "dir", "key", "msg"}``, written by the executor) holds every
goal it sent with the bridge's ack and result, and every observation it received. Replaying
serves them back in order, with the new run's ``goal_id`` and ``request_id`` put in, so an
executor that behaves the same issues the same command sequence; a replay test compares the
two logs' commands.
"""

from __future__ import annotations

import json
import threading
import time
from pathlib import Path

import zenoh

from . import protocol as P

JSON = zenoh.Encoding.APPLICATION_JSON


def load(path: str | Path) -> tuple[list[tuple[dict, dict]], list[dict]]:
    """(goal, result) pairs and observations, in recorded order."""
    entries = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    goals: dict[int, dict] = {}
    order: list[int] = []
    results: dict[int, dict] = {}
    observations = []
    for e in entries:
        k, m = e["key"], e["msg"]
        if k.endswith("robot/action/goal") and e["dir"] == "out":
            goals[m["goal_id"]] = m
            order.append(m["goal_id"])
        elif k.endswith("robot/action/result") and e["dir"] == "in":
            results.setdefault(m["goal_id"], m)
        elif k.endswith("robot/observe") and e["dir"] == "in":
            observations.append(m)
    pairs = [(goals[g], results[g]) for g in order if g in results]
    return pairs, observations


def commands(path: str | Path) -> list[dict]:
    """The robot commands an executor log shows, in order."""
    entries = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    return [
        e["msg"]["command"]
        for e in entries
        if e["dir"] == "out" and e["key"].endswith("robot/action/goal")
    ]


class ReplayBridge:
    def __init__(self, log_path: str | Path, keys: P.Keys, connect: list[str] | None,
                 zenoh_file: str | None = None):
        self.pairs, self.observations = load(log_path)
        self.keys = keys
        self.connect = connect
        self.zenoh_file = zenoh_file
        self.seq = 0
        self.mismatches: list[str] = []
        self.stop = threading.Event()

    def run(self) -> None:
        s = zenoh.open(P.zenoh_config(connect=self.connect, file=self.zenoh_file))
        pub = P.reliable_publisher(s, self.keys.action_result)
        qg = s.declare_queryable(self.keys.action_goal)
        qo = s.declare_queryable(self.keys.observe)
        token = s.liveliness().declare_token(P.Keys.token(self.keys.robot_alive, s))
        pairs, obs = list(self.pairs), list(self.observations)
        while not self.stop.is_set():
            q = qg.try_recv()
            if q is not None:
                g = P.decode("action_goal", P.payload(q))
                if not pairs:
                    q.reply(q.key_expr, P.encode({"v": P.VERSION, "goal_id": g["goal_id"],
                                                  "accepted": False, "reason": "log exhausted"}),
                            encoding=JSON)
                    q.drop()
                    continue
                rec, res = pairs.pop(0)
                if rec["command"] != g["command"]:
                    self.mismatches.append(f"{g['command']} != recorded {rec['command']}")
                yes = {"v": P.VERSION, "goal_id": g["goal_id"], "accepted": True}
                q.reply(q.key_expr, P.encode(yes), encoding=JSON)
                q.drop()
                self.seq += 1
                pub.put(P.encode({**res, "goal_id": g["goal_id"], "seq": self.seq}))
                continue
            q = qo.try_recv()
            if q is not None:
                r = P.decode("observe_request", P.payload(q))
                if obs:
                    self.seq += 1
                    m = {**obs.pop(0), "request_id": r["request_id"], "seq": self.seq}
                    q.reply(q.key_expr, P.encode(m), encoding=JSON)
                q.drop()
                continue
            time.sleep(0.002)
        token.undeclare()
        s.close()
