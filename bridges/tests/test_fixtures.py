"""The protocol fixtures the Rust tests check decode here too, nested fields included, and hold
the values written below (independently of both codecs, from what
`protocol/examples/write_fixtures.rs` was asked to write); bad messages are refused naming what
is wrong."""

import json
from pathlib import Path
from typing import get_args

import pytest
from rearrange_bridges import protocol as P

FIXTURES = Path(__file__).resolve().parents[2] / "protocol" / "fixtures"
FIX = FIXTURES / f"v{P.VERSION}"

KIND = {
    "plan_request": "plan_request", "plan_reply_solved": "plan_reply",
    "plan_reply_error": "plan_reply", "plan_update": "plan_update",
    "plan_cancel": "plan_cancel", "plan_cancel_ack": "plan_cancel_ack",
    "planner_load": "planner_load",
    "action_goal_navigate": "action_goal", "action_goal_pick": "action_goal",
    "action_goal_place": "action_goal", "goal_ack": "goal_ack",
    "cancel_request": "cancel_request", "cancel_ack": "cancel_ack",
    "action_feedback": "action_feedback", "action_result_succeeded": "action_result",
    "action_result_failed": "action_result", "observe_request": "observe_request",
    "observation": "observation", "ground_truth_request": "ground_truth_request",
    "observe_request_looking": "observe_request", "observation_unseen": "observation",
    "robot_status_request": "robot_status_request", "robot_status": "robot_status",
    "heartbeat": "heartbeat",
    "ground_truth": "ground_truth", "operator_submit": "operator_command",
    "operator_pause": "operator_command", "operator_stop": "operator_command",
    "operator_reply": "operator_reply", "status": "status", "event": "event",
}


def map_at(stamp):
    return {"frame_id": "map", "stamp": stamp}


POSE = {"x": 1.6, "y": -0.35, "yaw": 1.25}
JOINTS = [0.2, 0.1, -0.4, 0.0, 1.0, 0.0, 0.9, 0.0]
Q2 = [0.2, 0.1, -0.3, 0.0, 1.1, 0.0, 0.8, 0.0]
Q3 = [0.2, 0.1, -0.2, 0.0, 1.2, 0.0, 0.7, 0.0]
NAMES = ["torso_lift_joint", "shoulder_pan_joint", "shoulder_lift_joint", "upperarm_roll_joint",
         "elbow_flex_joint", "forearm_roll_joint", "wrist_flex_joint", "wrist_roll_joint"]
ACTIONS = [
    {"object": 0, "pick": [100.0, 100.0], "place": [900.0, 600.0],
     "pick_from": {"x": 100.0, "y": -80.0, "yaw": 1.5}},
    {"object": 1, "pick": [300.0, 500.0], "place": [100.0, 100.0]},
]
STATUS = {
    "v": 2, "seq": 9, "header": map_at(10.0), "task_id": "task-1", "state": "executing",
    "current_action": {"plan_id": 2, "index": 0, "object": "cup", "pick": [1.6, 0.1],
                       "place": [1.9, 0.3]},
    "done": 0, "total": 1, "replans": 1, "faults_recovered": 1,
    "not_at_goal": [{"name": "cup", "position": [1.6, 0.1], "reason": "not yet moved"}],
    "message": "executing plan 2",
    "progress": {"goal_id": 12, "kind": "pick", "phase": "descend", "fraction": 0.25,
                 "robot": POSE},
    "metrics": {"elapsed_s": 9.5, "goals_sent": 4, "goals_failed": 1,
                "failed_by": {"pick.grasp_missed": 1}, "plan_cost": 2904.5,
                "first_plan_cost": 3010.0, "executed_cost": 1450.25, "plan_wait_s": 0.125,
                "step_s": {"observe": 2.5, "navigate": 1.75, "pick": 3.0}, "base_walk_m": 1.5,
                "counts": {"grasp.retry_turned_and_offset": 1}},
    "planner": "fallback trlb",
    "plan": {"plan_id": 2, "remaining_cost": 1454.25,
             "actions": [{"object": "cup", "pick": [1.6, 0.1], "place": [1.9, 0.3]}]},
    "believed": [{"name": "cup", "position": [1.6, 0.1]},
                 {"name": "bowl", "position": [1.75, 0.45]}],
}
OBJECTS = [{"name": "cup", "position": [1.6, 0.1]}, {"name": "bowl", "position": [1.8, 0.5]}]

# fixture -> (path, expected value) pairs, paths as tuples of keys and indices.
EXPECT: dict[str, list[tuple[tuple, object]]] = {
    "plan_request": [
        (("header", "frame_id"), "table"),
        (("problem", "table"), {"width": 1200.0, "height": 800.0}),
        (("problem", "radius"), 40.0),
        (("problem", "robot"), {"model": "mobile", "start": [600.0, 0.0]}),
        (("problem", "start", 1), [300.0, 500.0]),
        (("problem", "goal", 0), [900.0, 600.0]),
        (("timeout_s",), 2.0), (("seed",), 3), (("algorithm",), "strap"),
        (("warm_start", "actions"), ACTIONS), (("warm_start", "cost"), 2904.5),
    ],
    "plan_reply_solved": [
        (("header",), {"frame_id": "table", "stamp": 5.5}),
        (("result", "status"), "solved"), (("result", "plan", "actions"), ACTIONS),
        (("result", "plan", "cost"), 2904.5), (("result", "plan", "stats", "seed"), 3),
    ],
    "plan_reply_error": [
        (("result",), {"status": "error", "kind": "invalid_problem",
                       "message": "start object 2 overlaps start object 5"}),
    ],
    "plan_update": [(("actions",), ACTIONS), (("final",), False), (("seq",), 7),
                    (("header", "frame_id"), "table")],
    "plan_cancel": [(("request_id",), "task-1/plan-4")],
    "plan_cancel_ack": [(("request_id",), "task-1/plan-4"), (("cancelled",), True)],
    "planner_load": [(("service",), "plan-a"), (("session",), "6f2c9d41a0b3e857"),
                     (("running",), 2), (("waiting",), 1), (("capacity",), 2),
                     (("seq",), 12), (("period_s",), 1.0)],
    "action_goal_navigate": [(("command",), {"kind": "navigate", "pose": POSE}),
                             (("goal_id",), 11), (("task_id",), "task-1"),
                             (("header",), map_at(7.0)), (("deadline_s",), 60.0)],
    "action_goal_pick": [
        (("command", "kind"), "pick"), (("command", "position"), [1.6, 0.1]),
        (("command", "arm", "joints"), NAMES), (("command", "arm", "pregrasp"), [JOINTS]),
        (("command", "arm", "descend"), [Q2, Q3]), (("command", "arm", "retreat"), [Q2, JOINTS]),
        (("command", "arm", "gripper"), {"position": 0.0, "max_effort": 60.0}),
        (("deadline_s",), 30.0),
    ],
    "action_goal_place": [(("command", "kind"), "place"), (("command", "position"), [1.9, 0.3]),
                          (("command", "arm", "gripper", "position"), 0.1),
                          (("goal_id",), 13)],
    "goal_ack": [(("accepted",), False), (("reason",), "already running goal 11")],
    "cancel_request": [(("goal_id",), 12)],
    "cancel_ack": [(("cancelled",), True)],
    "action_feedback": [(("robot",), POSE), (("progress",), 0.5), (("phase",), "navigating"),
                        (("header",), map_at(7.5))],
    "action_result_succeeded": [(("outcome",), {"status": "succeeded"}), (("holding",), "cup"),
                                (("header",), map_at(8.5))],
    "action_result_failed": [
        (("outcome",), {"status": "failed", "reason": "grasp_missed",
                        "message": "gripper closed on nothing"}),
        (("robot",), POSE), (("holding",), None),
    ],
    "observe_request": [(("request_id",), "obs-4")],
    "observe_request_looking": [(("look_at",), [[1.2, 0.3], [1.6, 0.5]]),
                                (("expect", 0), {"name": "cup", "position": [1.6, 0.1]})],
    "robot_status_request": [(("request_id",), "status-1")],
    "heartbeat": [(("seq",), 17), (("sender",), "executor"), (("period_s",), 0.2)],
    "robot_status": [
        (("goal",), {"goal_id": 13, "task_id": "task-1", "kind": "place", "state": "cancelling"}),
        (("bridge",), "mock-fetch 0.1.0"), (("emergency_stop",), False), (("holding",), "cup"),
        (("last_result", "outcome"), {"status": "succeeded"}), (("last_result", "seq"), 41),
        (("clock_offset_s",), -0.012),
    ],
    "observation": [(("objects",), OBJECTS), (("robot", "yaw"), 1.25),
                    (("header",), map_at(12.5))],
    "observation_unseen": [(("objects",), OBJECTS[1:]),
                           (("unseen",), [{"name": "cup", "why": "out_of_view"},
                                          {"name": "plate", "why": "not_there"}])],
    "ground_truth_request": [(("v",), 2)],
    "ground_truth": [(("objects", 1, "name"), "bowl"), (("faults",), ["grasp_miss"]),
                     (("header",), map_at(13.0))],
    "operator_submit": [(("command", "task", "goals", 0),
                         {"name": "cup", "position": [1.9, 0.3]}),
                        (("command", "task", "header"), map_at(0.5))],
    "operator_pause": [(("command",), {"kind": "pause"}), (("command_id",), "op-2")],
    "operator_stop": [(("command",), {"kind": "stop"}), (("command_id",), "op-3")],
    "operator_reply": [(("status",), STATUS), (("accepted",), True)],
    "status": [(("current_action", "place"), [1.9, 0.3]), (("not_at_goal",),
                                                          STATUS["not_at_goal"]),
               (("progress",), STATUS["progress"]), (("metrics",), STATUS["metrics"])],
    "event": [(("phase",), {"phase": "failed", "reason": "grasp_missed"}), (("step",), "pick"),
              (("object",), "cup"), (("t",), 4.25), (("header",), map_at(4.25)),
              (("data",), {"goal_id": 12, "attempt": 1, "position": [1.6, 0.1]})],
}

#: v1 fixture -> its message kind (as it was in v1), for the refusal test.
#: Fixtures of messages (or forms) version 1 did not have.
NEW_IN_V2 = {"plan_cancel", "plan_cancel_ack", "operator_stop", "observe_request_looking",
             "observation_unseen", "planner_load"}
V1_KIND = {k: v for k, v in KIND.items() if k not in NEW_IN_V2}


def _at(msg: object, path: tuple) -> object:
    for k in path:
        msg = msg[k]  # type: ignore[index]
    return msg


def test_every_fixture_decodes_and_holds_the_expected_values():
    files = sorted(FIX.glob("*.json"))
    assert {f.stem for f in files} == set(KIND) == set(EXPECT), "fixtures and tables disagree"
    for f in files:
        msg = P.decode(KIND[f.stem], f.read_bytes())
        for path, want in EXPECT[f.stem]:
            assert _at(msg, path) == want, (f.stem, path)


def test_nested_fields_are_checked():
    good = json.loads((FIX / "action_result_failed.json").read_text())
    bad_pose = {**good, "robot": {"x": 1.0, "y": 2.0}}
    missing_yaw = r"action_result\.robot: missing field\(s\) \['yaw'\]"
    with pytest.raises(P.ProtocolError, match=missing_yaw):
        P.check("action_result", bad_pose)
    # An unknown failure reason is kept (as the Rust side keeps it), a non-string is refused.
    unknown = {**good, "outcome": {**good["outcome"], "reason": "sneezed"}}
    assert P.check("action_result", unknown)["outcome"]["reason"] == "sneezed"
    bad_reason = {**good, "outcome": {**good["outcome"], "reason": 7}}
    with pytest.raises(P.ProtocolError, match=r"outcome\.reason"):
        P.check("action_result", bad_reason)
    obs = json.loads((FIX / "observation.json").read_text())
    obs["objects"][1]["position"] = [1.8, "half"]
    with pytest.raises(P.ProtocolError, match=r"objects\[1\]\.position\[1\]"):
        P.check("observation", obs)
    goal = json.loads((FIX / "action_goal_pick.json").read_text())
    goal["command"]["colour"] = "red"
    with pytest.raises(P.ProtocolError, match="unknown field"):
        P.check("action_goal", goal)
    req = json.loads((FIX / "plan_request.json").read_text())
    req["problem"]["provenance"] = {"seed": 1}
    P.check("plan_request", req)  # the instance allows extra fields, as in Rust


def test_bad_messages_are_refused_by_name():
    good = json.loads((FIX / "action_goal_pick.json").read_text())
    with pytest.raises(P.ProtocolError, match="malformed JSON"):
        P.decode("action_goal", b"{nope")
    with pytest.raises(P.ProtocolError, match="version 3"):
        P.check("action_goal", {**good, "v": 3})
    with pytest.raises(P.ProtocolError, match="unknown field"):
        P.check("action_goal", {**good, "extra": 1})
    with pytest.raises(P.ProtocolError, match="missing"):
        P.check("action_goal", {k: v for k, v in good.items() if k != "goal_id"})
    with pytest.raises(P.ProtocolError, match="unknown kind .dance."):
        P.check("action_goal", {**good, "command": {"kind": "dance"}})


def test_keys_match_the_rust_module():
    k = P.Keys("fetch-1")
    assert k.action_goal == "rearrange/fetch-1/robot/action/goal"
    assert k.plan_request == "rearrange/fetch-1/planner/request"
    assert k.executor_alive == "rearrange/fetch-1/executor/alive/**"
    assert k.robot_alive == "rearrange/fetch-1/robot/alive/**"

    class Session:  # what Keys.token reads of a zenoh session
        class info:  # noqa: N801
            @staticmethod
            def zid():
                return "a1b2"

    assert P.Keys.token(k.robot_alive, Session) == "rearrange/fetch-1/robot/alive/a1b2"
    assert k.robot_status == "rearrange/fetch-1/robot/status"
    assert k.operator_command == "rearrange/fetch-1/executor/command"
    assert k.status_view == "rearrange/fetch-1/executor/view"
    with pytest.raises(ValueError):
        P.Keys("a/b")


def test_every_version_1_message_is_refused_naming_both_versions():
    """Golden: the v1 fixtures, as v1 peers sent them, are refused before any field is
    looked at, with a message naming both versions."""
    old = sorted((FIXTURES / "v1").glob("*.json"))
    assert {f.stem for f in old} == set(V1_KIND)
    for f in old:
        with pytest.raises(P.ProtocolError) as e:
            P.decode(V1_KIND[f.stem], f.read_bytes())
        assert "protocol version 1, this bridge speaks 2" in str(e.value), f.stem


REASONS = ["grasp_missed", "nothing_held", "placement_blocked", "navigation_failed",
           "unreachable", "bad_command", "emergency_stop", "controller_failed",
           "motion_planning_failed", "collision", "timeout", "perception_failed"]


def test_every_failure_reason_survives_a_round_trip_unknown_ones_too():
    good = json.loads((FIX / "action_result_failed.json").read_text())
    assert sorted(REASONS) == sorted(get_args(P.Failure)), "a test name per known reason"
    for reason in [*REASONS, "gripper_on_fire"]:
        msg = {**good, "outcome": {**good["outcome"], "reason": reason}}
        back = P.decode("action_result", P.encode(msg))
        assert back["outcome"]["reason"] == reason


def test_arm_motions_that_cannot_run_are_named():
    goal = json.loads((FIX / "action_goal_pick.json").read_text())
    arm = goal["command"]["arm"]
    assert P.arm_problem(arm) is None
    assert P.arm_problem({**arm, "descend": []}) == "phase `descend` has no waypoints"
    assert "not finite" in str(P.arm_problem({**arm, "retreat": [[float("nan")] * 8]}))
    assert "7 joint names" in str(P.arm_problem({**arm, "joints": arm["joints"][:7]}))
    assert "has 3 joints" in str(P.arm_problem({**arm, "pregrasp": [[0.0, 0.0, 0.0]]}))


def test_what_both_decoders_refuse_is_refused_here_in_the_same_words():
    """As ``fixtures.rs``'s test of the same name: each case of ``refusals.json`` (its
    words written there by hand) refused by the decoder with its reason."""
    cases = json.loads((FIXTURES / "refusals.json").read_text())["cases"]
    assert len(cases) >= 10
    for c in cases:
        text = (FIX / f"{c['fixture']}.json").read_text()
        old, new = c["replace"]
        assert old in text, c
        P.decode(c["kind"], text.encode())
        with pytest.raises(P.ProtocolError) as e:
            P.decode(c["kind"], text.replace(old, new, 1).encode())
        assert c["reason"] in str(e.value), (c, str(e.value))
