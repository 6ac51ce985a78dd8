"""The HTML replay: a log becomes one self-contained page whose data the page's script
draws; here the data it carries (the browser test, ``tests/e2e/test_replay_page.py``,
drives the page itself)."""

import json

import pytest
from rearrange_bridges.report import main, render
from rearrange_bridges.world import Table


def entries():
    obs = lambda t, a: {"t": t, "dir": "in", "key": "rearrange/f/robot/observe", "msg": {  # noqa: E731
        "v": 2, "request_id": "r", "seq": 1, "header": {"frame_id": "map", "stamp": t},
        "holding": None,
        "robot": {"x": 0.6, "y": -0.35, "yaw": 1.57},
        "objects": [{"name": "a", "position": a}, {"name": "b", "position": [0.9, 0.2]}]}}
    status = lambda t, plan: {"t": t, "dir": "out", "key": "rearrange/f/executor/status",  # noqa: E731
                              "msg": {"state": "executing", "plan": plan}}
    plan = {"plan_id": 1, "remaining_cost": 1234.5,
            "actions": [{"object": "a", "pick": [0.3, 0.2], "place": [0.5, 0.4]}]}
    q = [0.0] * 8
    return [
        obs(10.1, [0.3, 0.2]),
        status(10.15, plan),
        status(10.16, plan),  # the same plan again: not a new entry
        {"t": 10.2, "dir": "out", "key": "rearrange/f/robot/action/goal", "msg": {
            "v": 2, "goal_id": 7, "task_id": "t", "header": {"frame_id": "map", "stamp": 0.2},
            "deadline_s": 60.0, "command": {
                "kind": "pick", "object": "a", "position": [0.3, 0.2], "yaw": 0,
                "arm": {"joints": ["j"] * 8, "pregrasp": [q], "descend": [q],
                        "gripper": {"position": 0.0, "max_effort": 60.0}, "retreat": [q]}}}},
        {"t": 10.3, "dir": "out", "key": "rearrange/f/executor/events", "msg": {
            "v": 2, "seq": 1, "t": 0.3, "header": {"frame_id": "map", "stamp": 0.3},
            "task_id": "t", "step": "pick", "object": "a",
            "phase": {"phase": "failed", "reason": "grasp_missed"},
            "detail": "attempt 1 <x></script>"}},
        {"t": 10.4, "dir": "in", "key": "rearrange/f/robot/action/result",
         "msg": {"goal_id": 7, "outcome": {"status": "succeeded"}}},
        {"t": 10.45, "dir": "in", "key": "rearrange/f/robot/observe", "msg": None},
        status(10.45, None),
        obs(10.5, [0.5, 0.4]),
    ]


def data(page: str) -> dict:
    tag = "<script type='application/json' id='data'>"
    start = page.index(tag) + len(tag)
    return json.loads(page[start: page.index("</script>", start)])


def test_the_page_carries_the_run_as_streams_from_the_log_s_first_line():
    d = data(render(entries(), Table(), {"a": [0.5, 0.4]}))
    assert d["end"] == 0.4 and d["names"] == ["a", "b"]
    assert [look["t"] for look in d["looks"]] == [0.0, 0.4]
    assert d["looks"][1]["objects"]["a"]["at"] == [0.5, 0.4]
    assert [(b["t"], b["x"]) for b in d["bases"]] == [(0.0, 0.6), (0.4, 0.6)]
    # The arm's target from its goal to its result.
    (arm,) = d["arms"]
    assert (arm["t"], arm["end"], arm["object"], arm["at"]) == (0.1, 0.3, "a", [0.3, 0.2])
    # A plan when it changes, and its end.
    assert [(p["t"], p["plan"] and p["plan"]["cost"]) for p in d["plans"]] == \
        [(0.05, 1234.5), (0.35, None)]
    assert d["goals"]["a"]["at"] == [0.5, 0.4]


def test_the_page_is_one_file_and_escapes_what_the_log_says():
    page = render(entries(), Table(), None)
    assert page.startswith("<!doctype html>")
    assert " src=" not in page and " href=" not in page and "<link" not in page
    # Text from the wire cannot end the data block or inject markup.
    assert "attempt 1 &lt;x&gt;&lt;/script&gt;" in page
    assert page.count("</script>") == 2
    assert data(page)["events"][0]["detail"] == "attempt 1 <x></script>"
    # With no goals given, the log's own submit would name them; here there is none.
    assert data(page)["goals"] == {}


def test_a_log_that_is_not_the_executor_s_is_refused_with_the_line_named(tmp_path):
    bad = tmp_path / "bad.jsonl"
    out = str(tmp_path / "page.html")
    bad.write_text('{"t": 0.0, "dir": "in", "key": "k", "msg": null}\nnot json\n')
    with pytest.raises(SystemExit, match=r"bad.jsonl:2: not a wire-log line"):
        main([str(bad), "-o", out])
    # A line of the right shape whose message is not what its key carries.
    bad.write_text(json.dumps({"t": 0.0, "dir": "in", "key": "rearrange/f/robot/observe",
                               "msg": {"robot": {"x": 0.0}}}) + "\n")
    with pytest.raises(SystemExit, match=r"line 1 \(rearrange/f/robot/observe\).*KeyError"):
        main([str(bad), "-o", out])
