"""The mock Fetch: serves the robot side of ``docs/PROTOCOL.md`` over Zenoh.

* ``robot/action/goal`` (queryable): accepts or refuses a goal at once (busy, stale or
  duplicate ``goal_id``, malformed); an accepted goal runs on the worker thread, which
  publishes ``robot/action/feedback`` and finally ``robot/action/result``.
* ``robot/action/cancel`` (queryable), ``robot/observe`` (queryable, noisy positions),
  ``sim/ground_truth`` (queryable, tests only), ``robot/alive`` (liveliness token).

Motions take as long as a Fetch's (``motion``): navigation drives around the table's edge
with the base's speed profile (at most ``speed`` m/s, 0.35 m/s^2) and turns in place; each
arm phase is timed from its joint waypoints by the protocol's timing rule at the URDF
velocity limits (velocity scale ``arm_scale``), the gripper at its finger speed. All
durations are multiplied by ``time_scale`` so tests and the demo run fast. A goal that outlives its
``deadline_s`` is stopped and reported as ``timeout``; a cancelled goal stops within one
``POLL_S`` slice and publishes ``cancelled`` (well within the protocol's
``CANCEL_RESULT_WITHIN_S``). A crash fault closes the Zenoh session in the middle of a goal
(the token disappears, the goal never ends), waits, and opens a new session: the world,
including the object in the gripper, survives. Every pose goes out in the ``map`` frame,
stamped on the mock's monotonic clock.

The dead-man: once the executor has been seen (its liveliness token or its heartbeats), a
goal in flight is cancelled, and the robot holds still, when the executor's token goes or
its heartbeats stop for ``deadman_s`` (default 1 s); the goal ends ``cancelled``. A bridge
that never saw an executor (a test driving it directly) has no dead-man to trip.
"""

from __future__ import annotations

import json
import math
import os
import queue
import sys
import threading
import time
from collections.abc import Mapping
from typing import Any

import zenoh

from . import motion as M
from . import protocol as P
from .faults import Faults
from .world import World, dist

JSON = zenoh.Encoding.APPLICATION_JSON

#: The mock's version, reported in its robot status.
VERSION = "0.2.0"

#: How often a running goal looks for a cancel or its deadline (s).
POLL_S = 0.02


def log(msg: str) -> None:
    print(f"mock-fetch: {msg}", file=sys.stderr, flush=True)


class MockFetch:
    def __init__(self, world: World, keys: P.Keys, connect: list[str], faults: Faults | None = None,
                 time_scale: float = 1.0, speed: float = M.BASE_SPEED, arm_scale: float = 1.0,
                 deadman_s: float = 1.0, state_file: str | None = None):
        self.world = world
        self.keys = keys
        self.connect = connect
        self.faults = faults or Faults()
        self.time_scale = time_scale
        self.speed = speed
        self.arm_scale = arm_scale
        # The world is written here at every change, so a mock killed and started again
        # has the same world (``__main__`` restores it).
        self.state_file = state_file
        # The arm's joint state (it starts tucked) and the finger gap, for timing motions.
        self.arm_q: list[float] = list(M.TUCK)
        self.gripper_width = 0.10
        self.deadman_s = deadman_s
        self.lock = threading.RLock()
        # What the dead-man knows of the executor: its token (None: never seen) and the
        # monotonic time of its last heartbeat (None: never seen).
        self.executor_alive: bool | None = None
        self.executor_tokens: set[str] = set()
        self.executor_beat: float | None = None
        self.deadman_trips = 0
        self.goals: queue.Queue = queue.Queue()
        self.running_goal: int | None = None
        self.last_goal = 0
        self.cancel_goal: int | None = None
        self.deadline: float = float("inf")  # monotonic time the running goal must end by
        self.running_task: tuple[str, P.CommandKind] | None = None  # (task id, kind)
        self.last_result: P.ActionResult | None = None
        self.commands = 0
        self.observations = 0
        self.seq = 0
        self.session: zenoh.Session | None = None
        self.stop_server = threading.Event()
        self.server: threading.Thread | None = None
        self.beat: threading.Thread | None = None
        self.closed = threading.Event()
        self.commands_log: list[dict] = []
        self.worker = threading.Thread(target=self._work, daemon=True)

    # -- session lifecycle -----------------------------------------------------------------

    def start(self) -> None:
        self._open()
        self.worker.start()

    def _open(self) -> None:
        with self.lock:
            self.seq = 0  # a new session starts its sequence again
            # ...and learns of the executor afresh: what an old session saw is stale.
            self.executor_alive = None
            self.executor_tokens = set()
            self.executor_beat = None
        s = zenoh.open(P.zenoh_config(connect=self.connect))
        self.session = s
        self.pub_feedback = s.declare_publisher(self.keys.action_feedback, encoding=JSON)
        self.pub_result = P.reliable_publisher(s, self.keys.action_result)
        self.queryables = {
            "goal": s.declare_queryable(self.keys.action_goal),
            "cancel": s.declare_queryable(self.keys.action_cancel),
            "observe": s.declare_queryable(self.keys.observe),
            "status": s.declare_queryable(self.keys.robot_status),
            "truth": s.declare_queryable(self.keys.ground_truth),
        }
        # The dead-man's followers before the token: a bridge that is seen is watching.
        self.sub_executor = s.liveliness().declare_subscriber(
            self.keys.executor_alive, history=True, handler=self._on_executor_token)
        self.sub_executor_beat = s.declare_subscriber(
            self.keys.executor_heartbeat, handler=self._on_executor_beat)
        self.token = s.liveliness().declare_token(P.Keys.token(self.keys.robot_alive, s))
        self.pub_heartbeat = s.declare_publisher(self.keys.robot_heartbeat, encoding=JSON)
        self.stop_server.clear()
        self.server = threading.Thread(target=self._serve, daemon=True)
        self.server.start()
        self.beat = threading.Thread(target=self._beat, daemon=True)
        self.beat.start()
        log(f"up on {self.connect}")

    def _close(self) -> None:
        self.stop_server.set()
        if self.server:
            self.server.join(timeout=5)
        if self.beat:
            self.beat.join(timeout=5)
        try:
            self.token.undeclare()
            if self.session is not None:
                self.session.close()
        except Exception as e:  # closing a session that is already gone
            log(f"close: {e}")

    def crash(self, down_s: float) -> None:
        log(f"crash: down for {down_s} s")
        self._close()
        time.sleep(down_s)
        self._open()

    def shutdown(self) -> None:
        """Cancels the goal in flight (its result goes out if the session still can), then
        closes. Callers that must exit promptly bound this with a timeout."""
        with self.lock:
            gid = self.running_goal
            if gid is not None:
                self.cancel_goal = gid
        deadline = time.monotonic() + 0.5
        while gid is not None and time.monotonic() < deadline:
            with self.lock:
                if self.running_goal != gid:
                    break
            time.sleep(POLL_S)
        self.closed.set()
        self.goals.put(None)
        self._close()

    def _beat(self) -> None:
        """Publishes a heartbeat every period while the session is up (a new session starts
        its sequence again), and looks after the dead-man every ``POLL_S``."""
        seq = 0
        next_beat = 0.0
        while not self.stop_server.wait(POLL_S if seq else 0.0):
            now = time.monotonic()
            if now >= next_beat:
                seq += 1
                next_beat = now + P.HEARTBEAT_PERIOD_S
                hb: P.Heartbeat = {"v": P.VERSION, "seq": seq,
                                   "sender": f"mock-fetch {VERSION}",
                                   "period_s": P.HEARTBEAT_PERIOD_S}
                self._publish(self.pub_heartbeat, hb)
            self._deadman(now)

    # -- the dead-man --------------------------------------------------------------------------

    def _on_executor_token(self, sample) -> None:
        # One key per executor session: a restarted executor's token may come before the
        # old one's delete, so the executor is up while any instance is.
        key = str(sample.key_expr)
        with self.lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self.executor_tokens.add(key)
            else:
                self.executor_tokens.discard(key)
            alive = bool(self.executor_tokens)
            self.executor_alive = alive
        log(f"executor {'up' if alive else 'gone'} ({key} {sample.kind})")

    def _on_executor_beat(self, sample) -> None:
        try:
            P.decode("heartbeat", bytes(sample.payload.to_bytes()))
        except P.ProtocolError as e:
            log(f"ignoring an executor heartbeat: {e}")
            return
        with self.lock:
            if self.executor_beat is None:
                log("executor heartbeats seen")
            self.executor_beat = time.monotonic()

    def executor_lost(self, now: float) -> str | None:
        """Why the executor counts as gone, if it does (never, before it was seen)."""
        with self.lock:
            if self.executor_alive is False:
                return "the executor's liveliness token is gone"
            if self.executor_beat is not None and now - self.executor_beat > self.deadman_s:
                return f"no executor heartbeat for {now - self.executor_beat:.2f} s"
        return None

    def _deadman(self, now: float) -> None:
        why = self.executor_lost(now)
        if why is None:
            return
        with self.lock:
            gid = self.running_goal
            if gid is None or self.cancel_goal == gid:
                return
            self.cancel_goal = gid
            self.deadman_trips += 1
        log(f"dead-man: {why}; cancelling goal {gid} and holding still")

    # -- serving queries ---------------------------------------------------------------------

    def _serve(self) -> None:
        handlers = {
            "goal": self._on_goal,
            "cancel": self._on_cancel,
            "observe": self._on_observe,
            "status": self._on_status,
            "truth": self._on_truth,
        }
        qs = self.queryables
        while not self.stop_server.is_set():
            idle = True
            for name, q in qs.items():
                try:
                    query = q.try_recv()
                except Exception:
                    return
                if query is None:
                    continue
                idle = False
                try:
                    handlers[name](query)
                except Exception as e:  # a bad query must not kill the bridge
                    log(f"{name} query failed: {e}")
                finally:
                    query.drop()
            if idle:
                time.sleep(0.002)

    def _pose(self) -> P.Pose:
        r = self.world.robot
        return {"x": r["x"], "y": r["y"], "yaw": r["yaw"]}

    def _reply(self, query, msg: Mapping[str, Any]) -> None:
        query.reply(query.key_expr, P.encode(msg), encoding=JSON)

    def _on_goal(self, query) -> None:
        try:
            g = P.decode("action_goal", P.payload(query))
        except P.ProtocolError as e:
            log(f"refusing a goal: {e}")
            refused: P.GoalAck = {"v": P.VERSION, "goal_id": 0, "accepted": False,
                                  "reason": str(e)}
            self._reply(query, refused)
            return
        gid = g["goal_id"]
        cmd = g["command"]
        problem = None
        if g["header"]["frame_id"] != P.MAP_FRAME:
            problem = f"the goal is in frame `{g['header']['frame_id']}`, expected `map`"
        elif not g["deadline_s"] > 0:
            problem = f"deadline_s must be positive, got {g['deadline_s']}"
        elif cmd["kind"] != "navigate":
            problem = P.arm_problem(cmd["arm"])
            unknown = [j for j in cmd["arm"]["joints"] if j not in M.JOINT_VELOCITY]
            if problem is None and unknown:
                problem = f"joints {unknown} are not a Fetch's"
        reason: str | None
        with self.lock:
            if problem is not None:
                reason = f"malformed goal: {problem}"
            elif gid <= self.last_goal:
                reason = f"goal {gid} is not newer than goal {self.last_goal} (stale or duplicate)"
            elif self.running_goal is not None:
                reason = f"busy with goal {self.running_goal}"
            else:
                reason = None
                self.last_goal = gid
                self.running_goal = gid
                self.running_task = (g["task_id"], g["command"]["kind"])
                self.deadline = time.monotonic() + g["deadline_s"]
        if reason:
            log(f"refusing goal {gid}: {reason}")
            no: P.GoalAck = {"v": P.VERSION, "goal_id": gid, "accepted": False, "reason": reason}
            self._reply(query, no)
            return
        yes: P.GoalAck = {"v": P.VERSION, "goal_id": gid, "accepted": True}
        self._reply(query, yes)
        self.goals.put(g)

    def _on_cancel(self, query) -> None:
        c = P.decode("cancel_request", P.payload(query))
        at = time.monotonic()
        with self.lock:
            ok = self.running_goal == c["goal_id"]
            if ok:
                self.cancel_goal = c["goal_id"]
        # The benchmark of command-to-cancel latency reads this line (monotonic clock).
        log(f"cancel of goal {c['goal_id']} received at {at:.6f} (running: {ok})")
        ack: P.CancelAck = {"v": P.VERSION, "goal_id": c["goal_id"], "cancelled": ok}
        self._reply(query, ack)

    def _on_status(self, query) -> None:
        r = P.decode("robot_status_request", P.payload(query))
        with self.lock:
            goal: P.GoalInFlight | None = None
            if self.running_goal is not None and self.running_task is not None:
                task_id, kind = self.running_task
                state: P.GoalState = (
                    "cancelling" if self.cancel_goal == self.running_goal else "running"
                )
                goal = {"goal_id": self.running_goal, "task_id": task_id, "kind": kind,
                        "state": state}
            msg: P.RobotStatus = {
                "v": P.VERSION, "request_id": r["request_id"], "bridge": f"mock-fetch {VERSION}",
                "goal": goal, "holding": self.world.holding, "emergency_stop": False,
                "last_result": self.last_result,
            }
        self._reply(query, msg)

    def _on_observe(self, query) -> None:
        r = P.decode("observe_request", P.payload(query))
        with self.lock:
            self.observations += 1
            if self.faults.dropout(self.observations):
                log(f"perception dropout on observation {self.observations}")
                return  # no reply: the asker times out
            n = self.observations
            missed = self.faults.missed(n, self.world.objects.keys())
            objects = self.world.observed(hide=missed, bias=self.faults.biases())
            if missed:
                log(f"observation {n} misses {sorted(missed)}")
            if (g := self.faults.ghost(n)) is not None:
                at = g.get("position") or self.world.random_free_spot()
                objects.append({"name": g.get("name", "ghost"), "position": list(at)})
                log(f"observation {n} sees {g.get('name', 'ghost')} at {at}, which is not there")
            self.seq += 1
            msg: P.Observation = {
                "v": P.VERSION, "request_id": r["request_id"], "seq": self.seq,
                "header": P.header(), "robot": self._pose(),
                "objects": objects, "holding": self.world.holding,
            }
        self._reply(query, msg)

    def _on_truth(self, query) -> None:
        P.decode("ground_truth_request", P.payload(query))
        with self.lock:
            r = self.world.robot
            e = self.world.base_error
            msg: P.GroundTruth = {
                "v": P.VERSION, "header": P.header(),
                "robot": {"x": r["x"] + e[0], "y": r["y"] + e[1], "yaw": r["yaw"]},
                "objects": self.world.truth(), "holding": self.world.holding,
                "faults": list(self.faults.fired),
            }
        self._reply(query, msg)

    # -- executing goals ---------------------------------------------------------------------

    def _save(self) -> None:
        """Writes the world to the state file (if any), atomically: a kill leaves the old
        file or the new one, never half of one. Called with the lock held."""
        if self.state_file is None:
            return
        tmp = f"{self.state_file}.tmp"
        with open(tmp, "w") as f:
            json.dump(self.world.state(), f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, self.state_file)

    def _publish(self, pub, msg: Mapping[str, Any]) -> None:
        try:
            pub.put(P.encode(msg))
        except Exception as e:  # session closing under us
            log(f"publish failed: {e}")

    def _feedback(self, gid: int, phase: str, progress: float) -> None:
        with self.lock:
            self.seq += 1
            msg: P.ActionFeedback = {"v": P.VERSION, "seq": self.seq, "goal_id": gid,
                                     "header": P.header(), "phase": phase,
                                     "progress": progress, "robot": self._pose()}
        self._publish(self.pub_feedback, msg)

    def _result(self, gid: int, outcome: P.Outcome) -> None:
        with self.lock:
            self.seq += 1
            msg: P.ActionResult = {"v": P.VERSION, "seq": self.seq, "goal_id": gid,
                                   "header": P.header(), "outcome": outcome, "robot": self._pose(),
                                   "holding": self.world.holding}
            self.running_goal = None
            self.running_task = None
            self.cancel_goal = None
            self.deadline = float("inf")
            self.last_result = msg
        self._publish(self.pub_result, msg)

    def _sleep(self, seconds: float, gid: int) -> P.Outcome | None:
        """Sleeps scaled time in slices of ``POLL_S``; the outcome that ends the goal early
        (cancelled, or past its deadline), or None."""
        until = time.monotonic() + max(0.0, seconds * self.time_scale)
        while True:
            with self.lock:
                if self.cancel_goal == gid:
                    return {"status": "cancelled"}
                if time.monotonic() > self.deadline:
                    return failed("timeout", "the goal ran past its deadline")
            left = until - time.monotonic()
            if left <= 0:
                return None
            time.sleep(min(left, POLL_S))

    def _work(self) -> None:
        while not self.closed.is_set():
            g = self.goals.get()
            if g is None:
                return
            gid, cmd = g["goal_id"], g["command"]
            with self.lock:
                self.commands += 1
                n = self.commands
                self.commands_log.append(cmd)
                for f in self.faults.moves_due(n, self.world.objects.keys()):
                    to = f.get("to") or self.world.random_free_spot()
                    if f["object"] in self.world.objects:
                        self.world.objects[f["object"]] = list(to)
                        log(f"a person moved {f['object']} to {to}")
                        self._save()
                crash = self.faults.crash_at(n)
            if crash is not None:
                self._feedback(gid, "starting", 0.0)
                self.crash(crash)
                with self.lock:
                    self.running_goal = None
                continue
            try:
                outcome = getattr(self, "_" + cmd["kind"])(gid, cmd)
            except Exception as e:
                outcome = failed("bad_command", str(e))
            self._result(gid, outcome)

    def _navigate(self, gid: int, cmd: dict) -> P.Outcome:
        pose = cmd["pose"]
        with self.lock:
            here = (self.world.robot["x"], self.world.robot["y"])
            fails = self.faults.nav_fails(self.commands)
            blocked = self.faults.stand_blocked(self.commands, (pose["x"], pose["y"]))
        if blocked:
            return failed("navigation_failed", "the stand is blocked (injected)")
        length = self.world.table.walk(here, (pose["x"], pose["y"])) + 0.2
        turn = math.remainder(pose["yaw"] - self.world.robot["yaw"], math.tau)
        took = M.base_time(length, turn, speed=self.speed)
        steps = 4
        for k in range(steps):
            if (early := self._sleep(took / steps, gid)) is not None:
                return early
            if fails and k == 1:
                return failed("navigation_failed", "the path is blocked")
            self._feedback(gid, "navigating", (k + 1) / steps)
        with self.lock:
            self.world.robot = {"x": pose["x"], "y": pose["y"], "yaw": pose["yaw"]}
            if (m := self.faults.localisation_error()) > 0:
                # Uniform in the disk of radius m: the base is off, and does not know it.
                rho, phi = m * math.sqrt(self.world.rng.random()), self.world.rng.uniform(
                    -math.pi, math.pi)
                self.world.base_error = (rho * math.cos(phi), rho * math.sin(phi))
            self._save()
        return {"status": "succeeded"}

    def _arm(self, gid: int, cmd: dict, phases: list[str]) -> P.Outcome | None:
        """Runs arm phases of ``cmd``'s motion, each as long as a Fetch takes (module docs);
        the outcome that ended them early, or None. ``close``/``open`` move the gripper to
        the motion's gripper goal; ``lift``/``retreat`` run the ``retreat`` waypoints."""
        arm = cmd["arm"]
        for k, ph in enumerate(phases):
            self._feedback(gid, ph, k / len(phases))
            if ph in ("close", "open"):
                to = float(arm["gripper"]["position"])
                if (early := self._sleep(M.gripper_time(self.gripper_width, to), gid)) is not None:
                    return early
                self.gripper_width = to
                continue
            wps = arm["retreat" if ph == "lift" else ph]
            times = M.segment_times(self.arm_q, wps, arm["joints"], self.arm_scale)
            for q, t in zip(wps, times, strict=True):
                if (early := self._sleep(t, gid)) is not None:
                    return early
                self.arm_q = list(q)
        return None

    def _pick(self, gid: int, cmd: dict) -> P.Outcome:
        obj, p = cmd["object"], cmd["position"]
        with self.lock:
            if self.world.holding is not None:
                return failed("bad_command", f"already holding {self.world.holding}")
            if not self.world.reachable(p) or self.faults.arm_unreachable(self.commands):
                return failed("unreachable", f"{p} is out of reach from {self.world.robot}")
        if (early := self._arm(gid, cmd, ["pregrasp", "descend"])) is not None:
            return early
        with self.lock:
            if self.faults.grasp_misses(obj):
                return failed("grasp_missed", "the gripper closed on nothing (injected)")
            if self.faults.needs_turn(obj, cmd["yaw"]):
                return failed("grasp_missed", "the fingers slid off at this yaw (injected)")
            if self.faults.needs_offset(obj, (p[0], p[1])):
                return failed("grasp_missed", "a finger landed on the rim (injected)")
            hit = self.world.finger_hits(self.world.true_point(p), cmd["yaw"], ignore=obj)
            if hit is not None:
                return failed("collision", f"a finger came down on {hit}")
            at = self.world.objects.get(obj)
            if at is None or dist(at, self.world.true_point(p)) > 0.015:
                return failed("grasp_missed", f"no {obj} at {p}")
            del self.world.objects[obj]
            self.world.holding = obj
            self._save()
        # The object is held once the fingers close: the lift runs to its end, and the goal
        # succeeds, whatever arrives meanwhile.
        self._arm(gid, cmd, ["close", "lift"])
        return {"status": "succeeded"}

    def _place(self, gid: int, cmd: dict) -> P.Outcome:
        obj, p = cmd["object"], cmd["position"]
        with self.lock:
            if self.world.holding != obj:
                return failed("nothing_held", f"the gripper holds {self.world.holding}, not {obj}")
            if self.faults.drops(obj):
                spot = self.world.random_free_spot()
                self.world.objects[obj] = spot
                self.world.holding = None
                self._save()
                log(f"{obj} fell during transport, landed at {spot}")
                return failed("nothing_held", "the object fell during transport (injected)")
            if not self.world.reachable(p) or self.faults.arm_unreachable(self.commands):
                return failed("unreachable", f"{p} is out of reach from {self.world.robot}")
        if (early := self._arm(gid, cmd, ["pregrasp", "descend"])) is not None:
            return early
        with self.lock:
            if self.faults.blocks(obj):
                return failed("placement_blocked", "something is in the way (injected)")
            lands = self.world.true_point(p)
            hit = self.world.finger_hits(lands, cmd["yaw"], ignore=obj)
            if hit is not None:
                return failed("collision", f"a finger came down on {hit}")
            if not self.world.free(lands):
                return failed("placement_blocked", f"{p} overlaps another object")
            self.world.objects[obj] = lands
            self.world.holding = None
            self._save()
        self._arm(gid, cmd, ["open", "retreat"])
        return {"status": "succeeded"}


def failed(reason: P.Failure, message: str) -> P.Failed:
    return {"status": "failed", "reason": reason, "message": message}
