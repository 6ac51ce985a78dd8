"""The robot side of ``docs/PROTOCOL.md``, written once for every bridge.

A bridge is a :class:`RobotServer` with the robot filled in: the mock Fetch
(``mock_fetch``) moves a simulated world, the ROS bridge (``ros.bridge``) drives a Fetch's
action servers. What every robot side must do the same way lives here:

* ``robot/action/goal`` (queryable): a goal is accepted or refused at once (malformed, not in
  ``map``, busy, stale or duplicate ``goal_id``, or refused by the robot's own check); an
  accepted goal runs on the worker thread (:meth:`RobotServer.run`), which publishes
  ``robot/action/feedback`` and finally ``robot/action/result`` (reliable).
* ``robot/action/cancel`` and the dead-man both mark the goal in flight cancelled
  (:meth:`RobotServer.cancelled`) and tell the robot (:meth:`RobotServer.on_cancel`), so a
  goal blocked in a robot call stops too; the goal ends ``cancelled``.
* ``robot/status`` (queryable), ``robot/heartbeat`` (published every
  ``P.HEARTBEAT_PERIOD_S``), ``robot/observe`` (queryable: :meth:`RobotServer.observation`),
  and the liveliness token, declared only while :meth:`RobotServer.ready` says the robot can
  take goals (the ROS bridge: its master and every action server are up).

The dead-man: once the executor has been seen (its liveliness token or its heartbeats), the
goal in flight is cancelled, and the robot holds still, when its heartbeats stop for
``deadman_s``, or when its token goes and either its heartbeats stop coming (none within two
of its periods) or the token stays gone for ``deadman_s``. A token that flaps while the
heartbeats keep coming (a link re-established under a query flood) is not a lost executor;
a killed one is noticed within two heartbeat periods. A bridge that never saw an executor (a
test driving it directly) has no dead-man to trip.
"""

from __future__ import annotations

import queue
import sys
import threading
import time
from collections.abc import Callable, Mapping
from typing import Any, cast

import zenoh

from . import protocol as P

JSON = zenoh.Encoding.APPLICATION_JSON

#: How often a running goal looks for a cancel or its deadline, and the heartbeat thread
#: for the dead-man and readiness (s).
POLL_S = 0.02


def failed(reason: P.Failure, message: str) -> P.FailedOutcome:
    return {"status": "failed", "reason": reason, "message": message}


def hand_refuses(cmd: dict, holding: str | None) -> P.FailedOutcome | None:
    """The protocol's precondition on the gripper, the same for every robot: a pick needs
    an empty hand (else ``bad_command``), a place the very object it names
    (else ``nothing_held``). None when the command may go ahead."""
    if cmd["kind"] == "pick" and holding is not None:
        return failed("bad_command", f"already holding {holding}")
    if cmd["kind"] == "place" and holding != cmd["object"]:
        return failed("nothing_held", f"the gripper holds {holding}, not {cmd['object']}")
    return None


#: What one look answers: the robot pose, the objects seen, and why each expected object was
#: not seen (None: not modelled).
Scene = tuple[P.Pose2, list[P.ObservedObject], list[P.Unseen] | None]


class RobotServer:
    """Serves one robot over Zenoh. Subclasses supply the robot: :meth:`run` a goal,
    :meth:`observation`, :meth:`pose`, :meth:`holding`, and optionally :meth:`check_goal`,
    :meth:`on_cancel`, :meth:`ready`, :meth:`emergency_stop`, :meth:`extra_queryables`."""

    #: Prefix of this bridge's log lines, and its name in the robot status.
    name = "robot-bridge"
    version = "0.0.0"

    def __init__(self, keys: P.Keys, connect: list[str] | None, deadman_s: float = 1.0,
                 zenoh_file: str | None = None):
        self.keys = keys
        self.connect = connect  # None: the defaults' or the zenoh config file's
        self.zenoh_file = zenoh_file
        self.deadman_s = deadman_s
        self.lock = threading.RLock()
        # What the dead-man knows of the executor: its tokens (alive: None = never seen) and
        # the monotonic time of its last heartbeat (None: never seen).
        self.executor_alive: bool | None = None
        self.executor_tokens: set[str] = set()
        self.executor_beat: float | None = None
        #: When the executor's last token went (monotonic; None while one is up) and the
        #: period its heartbeats say they come at.
        self.executor_gone_at: float | None = None
        self.executor_period = P.HEARTBEAT_PERIOD_S
        self.deadman_trips = 0
        self.goals: queue.Queue = queue.Queue()
        #: This session's (queryable name, query), as zenoh's callbacks hand them over; None
        #: ends its server. A queue per session, so a late server cannot take another's end.
        self.queries: queue.Queue = queue.Queue()
        self.running_goal: int | None = None
        self.last_goal = 0
        self.cancel_goal: int | None = None
        self.deadline: float = float("inf")  # monotonic time the running goal must end by
        self.running_task: tuple[str, str] | None = None  # (task id, kind)
        self.last_result: P.ActionResult | None = None
        self.seq = 0
        self.session: zenoh.Session | None = None
        self.token: Any = None
        self.stop_server = threading.Event()
        self.server: threading.Thread | None = None
        self.beat: threading.Thread | None = None
        self.closed = threading.Event()
        self.worker = threading.Thread(target=self._work, daemon=True)

    # -- what a robot supplies ---------------------------------------------------------------

    def run(self, gid: int, cmd: dict) -> P.Outcome | None:
        """Carries out an accepted command on the worker thread; its outcome, or None when
        no result may go out (the mock's crash fault)."""
        raise NotImplementedError

    def observation(self, ask: P.ObserveRequest) -> Scene | None:
        """The robot pose, the objects seen now, and why each object of ``ask["expect"]``
        that is not among them was not seen (None: this bridge does not model its camera);
        None to leave the query unanswered."""
        raise NotImplementedError

    def pose(self) -> P.Pose2:
        raise NotImplementedError

    def clock_offset(self) -> float | None:
        """The robot's clock minus this computer's (s), if the bridge measures it."""
        return None

    def settled_pose(self) -> P.Pose2:
        """The pose a result reports, where the robot is once the goal has ended (the
        executor solves the next grasp from it); may wait briefly, never under the lock."""
        return self.pose()

    def holding(self) -> str | None:
        raise NotImplementedError

    def check_goal(self, g: P.ActionGoal) -> str | None:
        """Why this robot cannot take goal ``g`` (beyond the protocol's own checks), or None."""
        return None

    def on_cancel(self, gid: int) -> None:
        """The goal in flight is to stop: the robot is told (called with the lock held)."""

    def ready(self) -> str | None:
        """Why the robot cannot take goals now (no liveliness token while so), or None."""
        return None

    def emergency_stop(self) -> bool:
        return False

    def extra_queryables(self) -> dict[str, tuple[str, Callable[[Any], None]]]:
        """More queryables: name -> (key, handler)."""
        return {}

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
            self.executor_gone_at = None
        s = zenoh.open(P.zenoh_config(connect=self.connect, file=self.zenoh_file))
        self.session = s
        self.pub_feedback = s.declare_publisher(self.keys.action_feedback, encoding=JSON)
        self.pub_result = P.reliable_publisher(s, self.keys.action_result)
        self.handlers: dict[str, Callable[[Any], None]] = {
            "goal": self._on_goal,
            "cancel": self._on_cancel,
            "observe": self._on_observe,
            "status": self._on_status,
        }
        keys = {"goal": self.keys.action_goal, "cancel": self.keys.action_cancel,
                "observe": self.keys.observe, "status": self.keys.robot_status}
        for name, (key, handler) in self.extra_queryables().items():
            keys[name] = key
            self.handlers[name] = handler
        # Each query is handed by zenoh's callback to the one serving thread, in arrival
        # order: handlers may block (a look waits for the camera) without holding up zenoh.
        self.queries = queue.Queue()
        self.queryables = {name: s.declare_queryable(key, self._queue_for(name, self.queries))
                           for name, key in keys.items()}
        # The dead-man's followers before the token: a bridge that is seen is watching.
        self.sub_executor = s.liveliness().declare_subscriber(
            self.keys.executor_alive, history=True, handler=self._on_executor_token)
        self.sub_executor_beat = s.declare_subscriber(
            self.keys.executor_heartbeat, handler=self._on_executor_beat)
        self._update_token()
        self.pub_heartbeat = s.declare_publisher(self.keys.robot_heartbeat, encoding=JSON)
        self.stop_server.clear()
        self.server = threading.Thread(target=self._serve, args=(self.queries,), daemon=True)
        self.server.start()
        self.beat = threading.Thread(target=self._beat, daemon=True)
        self.beat.start()
        where = self.connect or (self.zenoh_file and f"the endpoints of {self.zenoh_file}")
        self.log(f"up on {where or P.DEFAULT_ENDPOINT}")

    def _update_token(self) -> None:
        """Declares the liveliness token while the robot is ready, undeclares it while not."""
        why = self.ready()
        if why is None and self.token is None and self.session is not None:
            self.token = self.session.liveliness().declare_token(
                P.Keys.token(self.keys.robot_alive, self.session))
            self.log("ready: liveliness token declared")
        elif why is not None and self.token is not None:
            self.log(f"not ready ({why}): liveliness token withdrawn")
            self._undeclare_token()

    def _undeclare_token(self) -> None:
        t, self.token = self.token, None
        if t is not None:
            try:
                t.undeclare()
            except Exception as e:  # the session is already gone
                self.log(f"undeclare: {e}")

    def _close(self) -> None:
        self.stop_server.set()
        self.queries.put(None)
        if self.server:
            self.server.join(timeout=5)
        if self.beat:
            self.beat.join(timeout=5)
        self._undeclare_token()
        try:
            if self.session is not None:
                self.session.close()
        except Exception as e:  # closing a session that is already gone
            self.log(f"close: {e}")

    def shutdown(self) -> None:
        """Cancels the goal in flight (its result goes out if the session still can), then
        closes. Callers that must exit promptly bound this with a timeout."""
        with self.lock:
            gid = self.running_goal
            if gid is not None:
                self.cancel_goal = gid
                self.on_cancel(gid)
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
        its sequence again), and looks after the dead-man and readiness every ``POLL_S``."""
        seq = 0
        next_beat = 0.0
        while not self.stop_server.wait(POLL_S if seq else 0.0):
            now = time.monotonic()
            if now >= next_beat:
                seq += 1
                next_beat = now + P.HEARTBEAT_PERIOD_S
                hb: P.Heartbeat = {"v": P.VERSION, "seq": seq,
                                   "sender": f"{self.name} {self.version}",
                                   "period_s": P.HEARTBEAT_PERIOD_S}
                self.publish(self.pub_heartbeat, hb)
            self._deadman(now)
            self._update_token()

    def log(self, msg: str) -> None:
        print(f"{self.name}: {msg}", file=sys.stderr, flush=True)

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
            if not alive and self.executor_alive is not False:
                self.executor_gone_at = time.monotonic()
            elif alive:
                self.executor_gone_at = None
            self.executor_alive = alive
        self.log(f"executor {'up' if alive else 'gone'} ({key} {sample.kind})")

    def _on_executor_beat(self, sample) -> None:
        try:
            hb = P.decode("heartbeat", bytes(sample.payload.to_bytes()))
        except P.ProtocolError as e:
            self.log(f"ignoring an executor heartbeat: {e}")
            return
        with self.lock:
            if self.executor_beat is None:
                self.log("executor heartbeats seen")
            self.executor_beat = time.monotonic()
            if hb["period_s"] > 0:
                self.executor_period = hb["period_s"]

    def executor_lost(self, now: float) -> str | None:
        """Why the executor counts as gone, if it does (never, before it was seen)."""
        with self.lock:
            beat = self.executor_beat
            if beat is not None and now - beat > self.deadman_s:
                return f"no executor heartbeat for {now - beat:.2f} s"
            if self.executor_alive is False:
                gone = now - (self.executor_gone_at if self.executor_gone_at is not None else now)
                beating = beat is not None and now - beat <= min(2 * self.executor_period,
                                                                  self.deadman_s)
                if not beating:
                    return "the executor's liveliness token is gone"
                if gone > self.deadman_s:
                    return (f"the executor's liveliness token is gone for {gone:.2f} s "
                            "though its heartbeats come")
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
            self.on_cancel(gid)
        self.log(f"dead-man: {why}; cancelling goal {gid} and holding still")

    # -- serving queries ---------------------------------------------------------------------

    @staticmethod
    def _queue_for(name: str, queries: queue.Queue) -> Callable[[Any], None]:
        def on_query(query) -> None:
            queries.put((name, query))
        return on_query

    def _serve(self, queries: queue.Queue) -> None:
        """Answers the queries in arrival order; a blocking receive, ended by ``None``."""
        while (item := queries.get()) is not None:
            name, query = item
            try:
                self.handlers[name](query)
            except Exception as e:  # a bad query must not kill the bridge
                self.log(f"{name} query failed: {e}")
            finally:
                query.drop()

    def reply(self, query, msg: Mapping[str, Any]) -> None:
        query.reply(query.key_expr, P.encode(msg), encoding=JSON)

    def _on_goal(self, query) -> None:
        try:
            g = P.decode("action_goal", P.payload(query))
        except P.ProtocolError as e:
            self.log(f"refusing a goal: {e}")
            refused: P.GoalAck = {"v": P.VERSION, "goal_id": 0, "accepted": False,
                                  "reason": str(e)}
            self.reply(query, refused)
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
        if problem is None:
            problem = self.check_goal(g)  # type: ignore[arg-type]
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
            self.log(f"refusing goal {gid}: {reason}")
            no: P.GoalAck = {"v": P.VERSION, "goal_id": gid, "accepted": False, "reason": reason}
            self.reply(query, no)
            return
        yes: P.GoalAck = {"v": P.VERSION, "goal_id": gid, "accepted": True}
        self.reply(query, yes)
        self.goals.put(g)

    def _on_cancel(self, query) -> None:
        c = P.decode("cancel_request", P.payload(query))
        at = time.monotonic()
        with self.lock:
            ok = self.running_goal == c["goal_id"]
            if ok and self.cancel_goal != c["goal_id"]:
                self.cancel_goal = c["goal_id"]
                self.on_cancel(c["goal_id"])
        # The benchmark of command-to-cancel latency reads this line (monotonic clock).
        self.log(f"cancel of goal {c['goal_id']} received at {at:.6f} (running: {ok})")
        ack: P.CancelAck = {"v": P.VERSION, "goal_id": c["goal_id"], "cancelled": ok}
        self.reply(query, ack)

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
                "v": P.VERSION, "request_id": r["request_id"],
                "bridge": f"{self.name} {self.version}", "goal": goal,
                "holding": self.holding(), "emergency_stop": self.emergency_stop(),
                "last_result": self.last_result,
            }
            if (off := self.clock_offset()) is not None:
                msg["clock_offset_s"] = off
        self.reply(query, msg)

    def _on_observe(self, query) -> None:
        # Checked against ObserveRequest's fields and types by decode.
        r = cast(P.ObserveRequest, P.decode("observe_request", P.payload(query)))
        seen = self.observation(r)
        if seen is None:
            return  # no reply: the asker times out
        robot, objects, unseen = seen
        with self.lock:
            self.seq += 1
            msg: P.Observation = {
                "v": P.VERSION, "request_id": r["request_id"], "seq": self.seq,
                "header": P.header(), "robot": robot,
                "objects": objects, "holding": self.holding(),
            }
            if unseen is not None:
                msg["unseen"] = unseen
        self.reply(query, msg)

    # -- running goals ---------------------------------------------------------------------

    def publish(self, pub, msg: Mapping[str, Any]) -> None:
        try:
            pub.put(P.encode(msg))
        except Exception as e:  # session closing under us
            self.log(f"publish failed: {e}")

    def feedback(self, gid: int, phase: str, progress: float) -> None:
        with self.lock:
            self.seq += 1
            msg: P.ActionFeedback = {"v": P.VERSION, "seq": self.seq, "goal_id": gid,
                                     "header": P.header(), "phase": phase,
                                     "progress": progress, "robot": self.pose()}
        self.publish(self.pub_feedback, msg)

    def _result(self, gid: int, outcome: P.Outcome) -> None:
        robot = self.settled_pose()
        with self.lock:
            self.seq += 1
            msg: P.ActionResult = {"v": P.VERSION, "seq": self.seq, "goal_id": gid,
                                   "header": P.header(), "outcome": outcome,
                                   "robot": robot, "holding": self.holding()}
            self.running_goal = None
            self.running_task = None
            self.cancel_goal = None
            self.deadline = float("inf")
            self.last_result = msg
        self.publish(self.pub_result, msg)

    def cancelled(self, gid: int) -> P.Outcome | None:
        """The outcome that ends goal ``gid`` early now (cancelled, or past its deadline),
        or None to carry on."""
        with self.lock:
            if self.cancel_goal == gid:
                return {"status": "cancelled"}
            if time.monotonic() > self.deadline:
                return failed("timeout", "the goal ran past its deadline")
        return None

    def _work(self) -> None:
        while not self.closed.is_set():
            g = self.goals.get()
            if g is None:
                return
            gid, cmd = g["goal_id"], g["command"]
            try:
                outcome = self.run(gid, cmd)
            except Exception as e:
                outcome = failed("bad_command", str(e))
            if outcome is None:
                with self.lock:
                    self.running_goal = None
                continue
            self._result(gid, outcome)
