"""Crashes: ``kill -9`` of the executor in the middle of a task, then a restart with the same
configuration and no resubmission. The standalone router keeps the network up meanwhile; the
bridge's dead-man stops the robot when the executor goes. Each test checks the ground truth
(every object at its goal, none lost or duplicated) and the executor's own log (both runs
append to it)."""

from __future__ import annotations

import json

import pytest
from harness import Stack, assert_conserved, events, positions
from test_e2e import check_success

# Where the executor dies: the goal kind and feedback phase seen in its status.
MOMENTS = {
    "mid_navigation": ("navigate", "navigating"),
    # The fingers have closed: the object is in the gripper.
    "mid_pick_holding": ("pick", "lift"),
    "mid_place": ("place", "descend"),
}


@pytest.mark.parametrize("moment", sorted(MOMENTS))
def test_a_killed_executor_resumes_its_task_after_a_restart(tmp_path, moment):
    kind, phase = MOMENTS[moment]
    with Stack(tmp_path, n=8, seed=21, router=True, time_scale=0.2) as s:
        task = s.task()
        s.submit(task)

        def there(st):
            p = st.get("progress") or {}
            return st["done"] >= 2 and p.get("kind") == kind and p.get("phase") == phase

        s.wait_status(there, 120, f"{kind}/{phase} after two placements")
        s.kill("executor")
        # The dead-man stops the goal the executor left; the world keeps what it has.
        mid = s.truth()
        assert_conserved(mid, s.goals)
        if moment == "mid_pick_holding":
            assert mid["holding"] is not None, "killed with the object in the gripper"
        s.restart("executor")
        final = s.wait_done(task["task_id"], 120)
        truth = s.truth()
        check_success(s, final, truth)
        assert (final["metrics"]["counts"]).get("task.resumed") == 1, final
        assert any("resumed" in st["message"] for st in s.history), "the status said resumed"
        ev = events(s.entries())
        resumed = [e for e in ev if e["step"] == "resume"]
        assert len(resumed) == 1, resumed
        # The log holds both runs: the first run's placements and the second's start.
        starts = [e for e in ev if e["step"] == "task" and e["phase"] == {"phase": "started"}]
        assert len(starts) == 2, "one start per executor run"
        # The journal told the new executor what the dead one had in flight.
        assert f"`{kind}" in resumed[0]["detail"] and "was in flight" in resumed[0]["detail"], \
            resumed[0]["detail"]


def test_a_killed_executor_that_finished_resumes_nothing(tmp_path):
    with Stack(tmp_path, n=3, seed=22, router=True) as s:
        task = s.task()
        s.submit(task)
        s.wait_done(task["task_id"], 60)
        s.kill("executor")
        s.restart("executor")
        # Idle, and ready for the next task.
        r = s.command("status")
        assert r["accepted"] and r["status"]["state"] == "idle", r
        t2 = s.task()
        s.submit(t2)
        assert s.wait_done(t2["task_id"], 60)["state"] == "succeeded"


def test_a_killed_mock_comes_back_with_the_same_world_and_the_task_finishes(tmp_path):
    with Stack(tmp_path, n=8, seed=23, router=True, time_scale=0.2) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 2 and
                      (st.get("progress") or {}).get("phase") == "lift", 120,
                      "a lift after two placements")
        s.kill("bridge")
        # The world as the dead mock last wrote it: the object it had just lifted is held.
        state = json.loads((tmp_path / "mock-state.json").read_text())
        assert state["holding"] is not None
        s.restart("bridge")
        back = s.truth()
        assert positions(back) == state["objects"] and back["holding"] == state["holding"]
        final = s.wait_done(task["task_id"], 120)
        check_success(s, final, s.truth())
        ev = events(s.entries())
        assert any(e["step"] == "wait_for_robot" for e in ev), "the executor waited for it"
        assert "restored the world" in (tmp_path / "bridge.log").read_text()
