"""The HTML replay renders a log into an animated SVG with the events listed."""

import xml.etree.ElementTree as ET

from rearrange_bridges.report import render
from rearrange_bridges.world import Table


def entries():
    obs = lambda t, a: {"t": t, "dir": "in", "key": "rearrange/f/robot/observe", "msg": {  # noqa: E731
        "v": 2, "request_id": "r", "seq": 1, "header": {"frame_id": "map", "stamp": t},
        "holding": None,
        "robot": {"x": 0.6, "y": -0.35, "yaw": 1.57},
        "objects": [{"name": "a", "position": a}, {"name": "b", "position": [0.9, 0.2]}]}}
    q = [0.0] * 8
    return [
        obs(0.1, [0.3, 0.2]),
        {"t": 0.2, "dir": "out", "key": "rearrange/f/robot/action/goal", "msg": {
            "v": 2, "goal_id": 1, "task_id": "t", "header": {"frame_id": "map", "stamp": 0.2},
            "deadline_s": 60.0, "command": {
                "kind": "pick", "object": "a", "position": [0.3, 0.2], "yaw": 0,
                "arm": {"joints": ["j"] * 8, "pregrasp": [q], "descend": [q],
                        "gripper": {"position": 0.0, "max_effort": 60.0}, "retreat": [q]}}}},
        {"t": 0.3, "dir": "out", "key": "rearrange/f/executor/events", "msg": {
            "v": 2, "seq": 1, "t": 0.3, "header": {"frame_id": "map", "stamp": 0.3},
            "task_id": "t", "step": "pick", "object": "a",
            "phase": {"phase": "failed", "reason": "grasp_missed"}, "detail": "attempt 1 <x>"}},
        obs(0.5, [0.5, 0.4]),
    ]


def test_replay_is_self_contained_and_animated():
    page = render(entries(), Table(), {"a": [0.5, 0.4]})
    assert page.startswith("<!doctype html>") and "<script" not in page
    svg = page[page.index("<svg"): page.index("</svg>") + 6]
    root = ET.fromstring(svg)
    ns = "{http://www.w3.org/2000/svg}"
    anims = root.findall(f".//{ns}animate")
    assert len(anims) >= 2 * 3  # cx and cy for two objects and the base at least
    assert "grasp_missed" in page and "attempt 1 &lt;x&gt;" in page, "events listed, escaped"
