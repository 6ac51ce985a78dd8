"""The replay bridge: answers the executor from a recorded executor event log.

The log (JSON lines ``{"t", "dir", "key", "msg"}``, written by the executor) holds every
goal it sent with the bridge's result, and every observation it received. Replaying serves
them back in order, with the new run's ``goal_id`` and ``request_id`` put in, so an executor
that behaves the same issues the same command sequence; a replay test compares the two
logs' commands. It is a :class:`~rearrange_bridges.robot_server.RobotServer` like every
bridge: goal acceptance, cancel, status, heartbeat, dead-man and liveliness are the
server's; only the robot is the recording (a goal ends at once with its recorded outcome,
the robot where the recording had it). A goal the recording does not have is refused
(``log exhausted``); one that differs from the recorded one is answered as recorded and
listed in :attr:`ReplayBridge.mismatches`.
"""

from __future__ import annotations

import json
from pathlib import Path

from . import protocol as P
from .robot_server import RobotServer, Scene


def load(path: str | Path) -> tuple[list[tuple[dict, dict]], list[dict]]:
    """(goal, result) pairs and observations, in recorded order."""
    entries = [json.loads(line) for line in Path(path).read_text().splitlines() if line.strip()]
    goals: dict[int, dict] = {}
    order: list[int] = []
    results: dict[int, dict] = {}
    observations = []
    for e in entries:
        k, m = e["key"], e["msg"]
        if m is None:  # kept as its size and hash, or a count of refusals
            continue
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
        if e["dir"] == "out" and e["key"].endswith("robot/action/goal") and e["msg"] is not None
    ]


class ReplayBridge(RobotServer):
    name = "replay-bridge"

    def __init__(self, log_path: str | Path, keys: P.Keys, connect: list[str] | None,
                 zenoh_file: str | None = None):
        super().__init__(keys, connect, zenoh_file=zenoh_file)
        self.pairs, self.observations = load(log_path)
        self.mismatches: list[str] = []
        self._pose: P.Pose2 = (self.observations[0]["robot"] if self.observations
                              else {"x": 0.0, "y": 0.0, "yaw": 0.0})
        self._holding: str | None = None

    def check_goal(self, g: P.ActionGoal) -> str | None:
        with self.lock:
            return None if self.pairs else "log exhausted"

    def run(self, gid: int, cmd: dict) -> P.Outcome | None:
        with self.lock:
            rec, res = self.pairs.pop(0)
            if rec["command"] != cmd:
                self.mismatches.append(f"{cmd} != recorded {rec['command']}")
            self._pose, self._holding = res["robot"], res.get("holding")
        return res["outcome"]

    def observation(self, ask: P.ObserveRequest) -> Scene | None:
        with self.lock:
            if not self.observations:
                return None  # no reply: the executor times out, as with no camera
            o = self.observations.pop(0)
            self._pose, self._holding = o["robot"], o.get("holding")
        return o["robot"], o["objects"], o.get("unseen")

    def pose(self) -> P.Pose2:
        with self.lock:
            return self._pose

    def holding(self) -> str | None:
        with self.lock:
            return self._holding
