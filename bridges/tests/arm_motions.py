"""The executor's own pick and place commands for the mock's tests, written by
``cargo run -p executor --example write_arm_fixtures`` (``executor/src/fixtures.rs`` lists
the cases; ``executor/tests/arm_fixtures.rs`` keeps the file current). The mock grasps
where a command's joints put the gripper, so a test that picks sends joints the Fetch's arm
really takes from that base pose."""

from __future__ import annotations

import copy
import json
from pathlib import Path

DOC = json.loads((Path(__file__).parent / "fixtures" / "arm_motions.json").read_text())
WRITE = "`cargo run -p executor --example write_arm_fixtures`"


def motion(kind: str, obj: str, at: list[float], base: tuple[float, float]) -> dict:
    """The fixture entry for the executor's ``kind`` command for ``obj`` at ``at`` with the
    base at ``base`` (x, y; facing the table's bottom edge)."""
    for m in DOC["motions"]:
        c = m["command"]
        if (c["kind"], c["object"], c["position"]) == (kind, obj, at) and (
                m["base"]["x"], m["base"]["y"]) == tuple(base):
            return m
    raise AssertionError(f"no {kind} of {obj} at {at} from {base} in the arm fixtures: add "
                         f"the case to executor/src/fixtures.rs and run {WRITE}")


def command(kind: str, obj: str, at: list[float], base: tuple[float, float]) -> dict:
    """That command, a copy the caller may change."""
    return copy.deepcopy(motion(kind, obj, at, base)["command"])


def tip(kind: str, obj: str, at: list[float], base: tuple[float, float]) -> list[float]:
    """Where the Rust side's kinematics put the gripper (world x, y) at that command's
    descent's end."""
    return motion(kind, obj, at, base)["tip"][:2]
