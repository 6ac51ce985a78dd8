"""The protocol fixtures the Rust tests round-trip decode here too, and re-encode to the
same JSON; bad messages are refused naming what is wrong."""

import json
from pathlib import Path

import pytest
from rearrange_bridges import protocol as P

FIX = Path(__file__).resolve().parents[2] / "protocol" / "fixtures"

KIND = {
    "plan_request": "plan_request", "plan_reply_solved": "plan_reply",
    "plan_reply_error": "plan_reply", "plan_update": "plan_update",
    "action_goal_navigate": "action_goal", "action_goal_pick": "action_goal",
    "action_goal_place": "action_goal", "goal_ack": "goal_ack",
    "cancel_request": "cancel_request", "cancel_ack": "cancel_ack",
    "action_feedback": "action_feedback", "action_result_succeeded": "action_result",
    "action_result_failed": "action_result", "observe_request": "observe_request",
    "observation": "observation", "ground_truth_request": "ground_truth_request",
    "ground_truth": "ground_truth", "operator_submit": "operator_command",
    "operator_pause": "operator_command", "operator_reply": "operator_reply",
    "status": "status", "event": "event",
}


def test_every_fixture_round_trips():
    files = sorted(FIX.glob("*.json"))
    assert {f.stem for f in files} == set(KIND), "fixtures and this table disagree"
    for f in files:
        raw = f.read_bytes()
        msg = P.decode(KIND[f.stem], raw)
        assert json.loads(P.encode(msg)) == json.loads(raw), f.stem


def test_bad_messages_are_refused_by_name():
    good = json.loads((FIX / "action_goal_pick.json").read_text())
    with pytest.raises(P.ProtocolError, match="malformed JSON"):
        P.decode("action_goal", b"{nope")
    with pytest.raises(P.ProtocolError, match="version 2"):
        P.check("action_goal", {**good, "v": 2})
    with pytest.raises(P.ProtocolError, match="unknown field"):
        P.check("action_goal", {**good, "extra": 1})
    with pytest.raises(P.ProtocolError, match="missing"):
        P.check("action_goal", {k: v for k, v in good.items() if k != "goal_id"})
    with pytest.raises(P.ProtocolError, match="unknown command"):
        P.check("action_goal", {**good, "command": {"kind": "dance"}})


def test_keys_match_the_rust_module():
    k = P.Keys("fetch-1")
    assert k.action_goal == "rearrange/fetch-1/robot/action/goal"
    assert k.plan_request == "rearrange/fetch-1/planner/request"
    assert k.executor_alive == "rearrange/fetch-1/executor/alive"
    with pytest.raises(ValueError):
        P.Keys("a/b")
