"""Key expressions, the protocol version and the JSON codec (mirrors the Rust ``protocol``
crate; the fixtures in ``protocol/fixtures`` are round-tripped by both)."""

from __future__ import annotations

import json
import re
from typing import Any

VERSION = 1

# Required fields per message kind, as the Rust types declare them (extra fields are
# refused there, so they are refused here too).
FIELDS: dict[str, tuple[set[str], set[str]]] = {
    # kind: (required, optional)
    "action_goal": ({"v", "goal_id", "task_id", "command"}, set()),
    "goal_ack": ({"v", "goal_id", "accepted"}, {"reason"}),
    "cancel_request": ({"v", "goal_id"}, set()),
    "cancel_ack": ({"v", "goal_id", "cancelled"}, set()),
    "action_feedback": ({"v", "seq", "goal_id", "phase", "progress", "robot"}, set()),
    "action_result": ({"v", "seq", "goal_id", "outcome", "robot"}, {"holding"}),
    "observe_request": ({"v", "request_id"}, set()),
    "observation": ({"v", "request_id", "seq", "stamp", "robot", "objects", "holding"}, set()),
    "ground_truth_request": ({"v"}, set()),
    "ground_truth": ({"v", "robot", "objects", "holding", "faults"}, set()),
    "operator_command": ({"v", "command_id", "command"}, set()),
    "operator_reply": ({"v", "command_id", "accepted", "status"}, {"reason"}),
    "status": (
        {
            "v", "seq", "task_id", "state", "current_action", "done", "total", "replans",
            "faults_recovered", "not_at_goal", "message",
        },
        set(),
    ),
    "event": ({"v", "seq", "t", "task_id", "step", "phase", "detail"}, {"object"}),
    "plan_request": (
        {"v", "request_id", "problem", "algorithm", "timeout_s", "seed"}, {"iterations"},
    ),
    "plan_reply": ({"v", "request_id", "result"}, set()),
    "plan_update": ({"v", "seq", "request_id", "cost", "elapsed_s", "final", "actions"}, set()),
}

COMMANDS = {
    "navigate": {"kind", "pose"},
    "pick": {"kind", "object", "position", "yaw", "pregrasp", "grasp"},
    "place": {"kind", "object", "position", "yaw", "pregrasp", "grasp"},
}


class ProtocolError(ValueError):
    """A message that does not decode: names what is wrong."""


def check(kind: str, msg: Any) -> dict:
    """Checks a decoded message's version and fields; returns it."""
    if not isinstance(msg, dict):
        raise ProtocolError(f"{kind}: expected a JSON object, got {type(msg).__name__}")
    if msg.get("v") != VERSION:
        raise ProtocolError(f"{kind}: protocol version {msg.get('v')!r}, expected {VERSION}")
    required, optional = FIELDS[kind]
    missing = required - msg.keys()
    if missing:
        raise ProtocolError(f"{kind}: missing field(s) {sorted(missing)}")
    extra = msg.keys() - required - optional
    if extra:
        raise ProtocolError(f"{kind}: unknown field(s) {sorted(extra)}")
    if kind == "action_goal":
        cmd = msg["command"]
        if not isinstance(cmd, dict) or cmd.get("kind") not in COMMANDS:
            raise ProtocolError(f"action_goal: unknown command {cmd!r}")
        if set(cmd) != COMMANDS[cmd["kind"]]:
            raise ProtocolError(f"action_goal: {cmd['kind']} needs fields {COMMANDS[cmd['kind']]}")
    return msg


def decode(kind: str, data: bytes) -> dict:
    try:
        msg = json.loads(data)
    except (ValueError, UnicodeDecodeError) as e:
        raise ProtocolError(f"{kind}: malformed JSON: {e}") from e
    return check(kind, msg)


def encode(msg: dict) -> bytes:
    return json.dumps(msg, separators=(",", ":")).encode()


_ID = re.compile(r"^[A-Za-z0-9_-]+$")


class Keys:
    """Every key expression, prefixed by the robot id (as ``protocol::keys::Keys``)."""

    def __init__(self, robot: str):
        if not _ID.match(robot):
            raise ValueError(f"robot id {robot!r} must be ASCII letters, digits, - or _")
        self.robot = robot

    def _k(self, tail: str) -> str:
        return f"rearrange/{self.robot}/{tail}"

    plan_request = property(lambda s: s._k("planner/request"))
    plan_updates = property(lambda s: s._k("planner/plans"))
    planner_alive = property(lambda s: s._k("planner/alive"))
    action_goal = property(lambda s: s._k("robot/action/goal"))
    action_cancel = property(lambda s: s._k("robot/action/cancel"))
    action_feedback = property(lambda s: s._k("robot/action/feedback"))
    action_result = property(lambda s: s._k("robot/action/result"))
    observe = property(lambda s: s._k("robot/observe"))
    robot_alive = property(lambda s: s._k("robot/alive"))
    ground_truth = property(lambda s: s._k("sim/ground_truth"))
    operator_command = property(lambda s: s._k("executor/command"))
    status = property(lambda s: s._k("executor/status"))
    events = property(lambda s: s._k("executor/events"))
    executor_alive = property(lambda s: s._k("executor/alive"))


def zenoh_config(connect: list[str] | None = None, listen: list[str] | None = None,
                 mode: str = "client"):
    """A zenoh config with scouting off and explicit endpoints, like the Rust side's."""
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", json.dumps(mode))
    c.insert_json5("connect/endpoints", json.dumps(connect or []))
    c.insert_json5("listen/endpoints", json.dumps(listen or []))
    c.insert_json5("scouting/multicast/enabled", "false")
    c.insert_json5("scouting/gossip/enabled", "false")
    c.insert_json5("connect/timeout_ms", "10000")
    c.insert_json5(
        "connect/retry", "{period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2}"
    )
    return c
