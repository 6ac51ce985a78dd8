"""Operator commands act on the motion in flight, the bridge's dead-man stops the robot when
the executor goes, and every process exits promptly on SIGTERM: the real binaries and the
mock Fetch at real speed (time scale 1), each test checked against the mock's ground truth
and the executor's log."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time

import pytest
from harness import (
    BIN,
    Stack,
    assert_at_goals,
    assert_conserved,
    events,
    positions,
    wait_until,
)
from rearrange_bridges import protocol as P
from rearrange_bridges.world import dist

#: Two objects far apart on the table, each going to the other side: every navigation is
#: long enough (seconds at 1 m/s) to be caught in flight.
OBJECTS = {"a": [0.15, 0.15], "b": [1.05, 0.65]}
GOALS = {"a": [1.05, 0.15], "b": [0.15, 0.65]}


def slow_stack(tmp_path, **kw) -> Stack:
    s = Stack(tmp_path, n=2, seed=3, time_scale=1.0, noise=0.0, objects=OBJECTS, **kw)
    s.goals = GOALS
    return s


def wait_event(s: Stack, step: str, phase: str, timeout: float = 30, after: int = 0) -> int:
    """Index of the first event (from index `after`) of `step` in `phase` in the log."""
    def find():
        ev = events(s.entries())
        for i, e in enumerate(ev[after:], after):
            if e["step"] == step and e["phase"]["phase"] == phase:
                return i + 1  # 0 is falsy
        return None

    return wait_until(find, timeout, f"{step} {phase}") - 1


def wait_running(s: Stack, kind: str, timeout: float = 10) -> dict:
    """The bridge is running a `kind` goal. The executor logs a step's start before it sends
    the goal, so a command sent on the event alone can arrive before the goal exists; the
    machine then holds without a goal to cancel (seen in CI). A test that asserts a cancel
    sends its command once the bridge runs the goal."""
    return wait_until(lambda: (g := s.robot_status()["goal"]) is not None
                      and g["kind"] == kind and g, timeout, f"the bridge to run a {kind}")


def goal_commands(s: Stack) -> dict[int, dict]:
    return {e["msg"]["goal_id"]: e["msg"]["command"] for e in s.entries()
            if e["dir"] == "out" and e["key"].endswith("robot/action/goal")}


def results(s: Stack) -> dict[int, dict]:
    return {e["msg"]["goal_id"]: e["msg"] for e in s.entries()
            if e["dir"] == "in" and e["key"].endswith("robot/action/result")}


def cancels(s: Stack) -> list[int]:
    return [e["msg"]["goal_id"] for e in s.entries()
            if e["dir"] == "out" and e["key"].endswith("robot/action/cancel")]


def task(s: Stack) -> dict:
    s.task_no += 1
    return {"task_id": f"task-{s.task_no}",
            "goals": [{"name": k, "position": v} for k, v in sorted(GOALS.items())]}


def pose_of(truth: dict) -> tuple[float, float]:
    return (truth["robot"]["x"], truth["robot"]["y"])


def test_abort_during_a_navigation_stops_the_base_where_it_was(tmp_path):
    with slow_stack(tmp_path) as s:
        t = task(s)
        s.submit(t)
        wait_event(s, "navigate", "started")
        wait_running(s, "navigate")
        before = s.truth()
        s.command("abort")
        final = s.wait_done(t["task_id"], timeout=15)
        assert final["state"] == "aborted", final
        truth = s.truth()
        assert_conserved(truth, GOALS)
        assert truth["holding"] is None and positions(truth) == OBJECTS, "nothing moved"
        # The cancelled navigation never arrived: the base is where it was.
        assert pose_of(truth) == pose_of(before)
        cancelled = cancels(s)
        assert len(cancelled) == 1
        assert goal_commands(s)[cancelled[0]]["kind"] == "navigate"
        assert results(s)[cancelled[0]]["outcome"] == {"status": "cancelled"}


def test_pause_during_a_pick_holds_nothing_and_resume_finishes(tmp_path):
    with slow_stack(tmp_path) as s:
        t = task(s)
        s.submit(t)
        wait_event(s, "pick", "started")
        wait_running(s, "pick")
        s.command("pause")
        s.wait_status(lambda st: st["state"] == "paused", 10, "paused")
        truth = s.truth()
        # Caught in the pre-grasp or the descent: the fingers never closed.
        assert truth["holding"] is None and positions(truth) == OBJECTS
        cancelled = cancels(s)
        assert [goal_commands(s)[g]["kind"] for g in cancelled] == ["pick"]
        assert s.command("resume")["accepted"]
        final = s.wait_done(t["task_id"], timeout=60)
        assert final["state"] == "succeeded", (final["message"], final)
        assert_at_goals(s.truth(), GOALS)


def test_stop_while_carrying_holds_the_object_still_until_resume(tmp_path):
    with slow_stack(tmp_path) as s:
        t = task(s)
        s.submit(t)
        picked = wait_event(s, "pick", "succeeded")
        wait_event(s, "navigate", "started", after=picked)
        r = s.command("stop")
        assert r["accepted"], r
        s.wait_status(lambda st: st["state"] == "stopped", 10, "stopped")
        held = s.truth()
        assert held["holding"] is not None, "the object stays in the gripper"
        # Still: nothing moves while stopped.
        time.sleep(0.5)
        again = s.truth()
        assert pose_of(again) == pose_of(held) and again["holding"] == held["holding"]
        assert s.command("resume")["accepted"]
        final = s.wait_done(t["task_id"], timeout=60)
        assert final["state"] == "succeeded", (final["message"], final)
        truth = s.truth()
        assert_at_goals(truth, GOALS)
        ev = events(s.entries())
        assert not [e for e in ev if e["step"] == "put_down"], "placed where planned"


def test_replan_while_carrying_places_first_then_replans(tmp_path):
    with slow_stack(tmp_path) as s:
        t = task(s)
        s.submit(t)
        picked = wait_event(s, "pick", "succeeded")
        obj = events(s.entries())[picked]["object"]
        wait_event(s, "navigate", "started", after=picked)
        s.command("replan")
        final = s.wait_done(t["task_id"], timeout=60)
        assert final["state"] == "succeeded", (final["message"], final)
        assert final["replans"] >= 1
        assert_at_goals(s.truth(), GOALS)
        ev = events(s.entries())
        placed = next(i for i, e in enumerate(ev) if e["step"] == "place"
                      and e["phase"]["phase"] == "succeeded" and e["object"] == obj)
        replan = next(i for i, e in enumerate(ev) if e["step"] == "plan"
                      and e["detail"].startswith("replan"))
        assert placed < replan, "the carried object was placed before the replan"


def test_abort_during_a_place_puts_the_object_down_on_the_table(tmp_path):
    with slow_stack(tmp_path) as s:
        t = task(s)
        s.submit(t)
        wait_event(s, "place", "started")
        s.command("abort")
        final = s.wait_done(t["task_id"], timeout=30)
        assert final["state"] == "aborted", final
        truth = s.truth()
        assert_conserved(truth, GOALS)
        assert truth["holding"] is None, "put down, not carried off"
        for n in final["not_at_goal"]:
            assert dist(n["position"], positions(truth)[n["name"]]) < 0.006, n


def executor_pid(s: Stack) -> int:
    return s.procs["executor"].pid


def bridge_watches_executor(s: Stack) -> None:
    """The mock has seen the executor's heartbeats (its dead-man is armed)."""
    wait_until(lambda: "executor heartbeats seen" in (s.tmp / "bridge.log").read_text(), 10,
               "the bridge to see the executor's heartbeats")


def test_dead_man_a_frozen_executor_stops_the_robot(tmp_path):
    # The base at 0.2 m/s: the first navigation takes seconds, longer than the dead-man.
    with slow_stack(tmp_path, router=True, speed=0.2) as s:
        bridge_watches_executor(s)
        t = task(s)
        s.submit(t)
        wait_event(s, "navigate", "started")
        # Frozen between the step's event and its goal, there is no goal to cancel.
        wait_running(s, "navigate")
        os.kill(executor_pid(s), signal.SIGSTOP)
        try:
            t0 = time.monotonic()
            st = wait_until(lambda: (b := s.robot_status())["goal"] is None and b, 5,
                            "the bridge to cancel its goal")
            took = time.monotonic() - t0
            assert st["last_result"]["outcome"] == {"status": "cancelled"}, st
            assert took < 3.0, f"the dead-man took {took:.2f} s (limit 1 s)"
            assert s.truth()["holding"] is None
        finally:
            os.kill(executor_pid(s), signal.SIGCONT)
        # Thawed, the executor sees the cancelled goal, re-observes and finishes.
        final = s.wait_done(t["task_id"], timeout=60)
        assert final["state"] == "succeeded", (final["message"], final)
        assert_at_goals(s.truth(), GOALS)


def kill_executor_until_cancelled(s: Stack) -> tuple[dict, float]:
    """Kills the executor and waits (5 s at most) for the bridge to end its goal: the
    bridge's status then, and how long it took."""
    s.procs["executor"].kill()
    s.procs["executor"].wait(timeout=5)
    t0 = time.monotonic()
    st = wait_until(lambda: (b := s.robot_status())["goal"] is None and b, 5,
                    "the bridge to cancel its goal")
    return st, time.monotonic() - t0


def test_dead_man_a_killed_executor_stops_the_robot_at_once(tmp_path):
    with slow_stack(tmp_path, router=True, speed=0.2) as s:
        bridge_watches_executor(s)
        t = task(s)
        s.submit(t)
        wait_event(s, "navigate", "started")
        wait_running(s, "navigate")
        st, _ = kill_executor_until_cancelled(s)
        assert st["last_result"]["outcome"] == {"status": "cancelled"}, st
        log = (s.tmp / "bridge.log").read_text()
        assert "dead-man" in log, log


def exit_time(p: subprocess.Popen, sig: int = signal.SIGTERM) -> float:
    t0 = time.monotonic()
    p.send_signal(sig)
    p.wait(timeout=10)
    return time.monotonic() - t0


def follow(s: Stack) -> subprocess.Popen:
    return subprocess.Popen([str(BIN / "operator"), "--robot-id", s.robot_id, "--connect",
                             s.endpoint, "follow"], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)


def test_every_process_exits_promptly_mid_task(tmp_path):
    with slow_stack(tmp_path, router=True, speed=0.2) as s:
        op = follow(s)
        t = task(s)
        s.submit(t)
        wait_event(s, "navigate", "started")
        times = {"operator follow": exit_time(op)}
        # The executor first: it cancels its goal on the way out.
        times["executor"] = exit_time(s.procs["executor"])
        st = wait_until(lambda: (b := s.robot_status())["goal"] is None and b, 5, "cancelled")
        assert st["last_result"]["outcome"] == {"status": "cancelled"}
        for name in ("bridge", "planner", "router"):
            times[name] = exit_time(s.procs[name])
        assert all(v < 2.0 for v in times.values()), times


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_every_process_exits_promptly_when_its_router_is_gone(tmp_path, sig):
    with slow_stack(tmp_path, router=True) as s:
        op = follow(s)
        log = tmp_path / "replay-log.jsonl"
        log.write_text("")
        replay = subprocess.Popen([sys.executable, "-m", "rearrange_bridges", "replay", "--log",
                                   str(log), "--robot-id", s.robot_id + "-r", "--connect",
                                   s.endpoint], stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL)
        # Everyone is up (the replay bridge's token is seen), then the router dies.
        wait_until(lambda: s._alive(P.Keys(s.robot_id + "-r").robot_alive), 20, "replay up")
        s.procs["router"].kill()
        s.procs["router"].wait(timeout=5)
        times = {"operator follow": exit_time(op, sig), "replay": exit_time(replay, sig)}
        for name in ("executor", "planner", "bridge"):
            times[name] = exit_time(s.procs[name], sig)
        assert all(v < 2.0 for v in times.values()), times


def test_a_task_file_with_a_header_is_refused_by_name(tmp_path):
    """The task file stays {task_id, goals}; anything else is named."""
    with slow_stack(tmp_path) as s:
        f = tmp_path / "task.json"
        f.write_text(json.dumps({**task(s), "header": {"frame_id": "map", "stamp": 0}}))
        p = subprocess.run([str(BIN / "operator"), "--robot-id", s.robot_id, "--connect",
                            s.endpoint, "submit", str(f)], capture_output=True, text=True,
                           timeout=30)
        assert p.returncode == 2 and "unknown field `header`" in p.stderr, p.stderr


# -- every command during every kind of motion ------------------------------------------------

#: Where the motion is caught: the event that starts it, and whether the object is in the
#: gripper while it runs (the navigation is the first, to the pick).
MOTIONS = {"navigate": False, "pick": False, "place": True}


@pytest.mark.parametrize("motion", list(MOTIONS))
@pytest.mark.parametrize("command", ["abort", "pause", "replan", "stop"])
def test_each_command_during_each_motion(tmp_path, command, motion):
    """The command cancels the motion in flight (a cancel for that goal, answered
    `cancelled`); nothing is lost or duplicated; the gripper holds what the rule says; and the
    task ends as the command says (aborted, or finished after resume / the replan)."""
    with slow_stack(tmp_path) as s:
        t = task(s)
        s.submit(t)
        wait_event(s, motion, "started")
        wait_running(s, motion)
        before = s.truth()
        assert s.command(command)["accepted"]
        if command == "abort":
            final = s.wait_done(t["task_id"], timeout=30)
            assert final["state"] == "aborted", final
            truth = s.truth()
            assert truth["holding"] is None, "a held object is put down"
        elif command in ("pause", "stop"):
            state = "paused" if command == "pause" else "stopped"
            s.wait_status(lambda st, state=state: st["state"] == state, 10, state)
            truth = s.truth()
            # Caught before the fingers moved: as it was when the motion started.
            assert truth["holding"] == before["holding"], (truth, before)
            assert (truth["holding"] is not None) == MOTIONS[motion]
            if motion == "navigate":
                assert pose_of(truth) == pose_of(before), "the base stopped where it was"
            assert s.command("resume")["accepted"]
            final = s.wait_done(t["task_id"], timeout=60)
            assert final["state"] == "succeeded", (final["message"], final)
            assert_at_goals(s.truth(), GOALS)
        else:
            final = s.wait_done(t["task_id"], timeout=60)
            assert final["state"] == "succeeded", (final["message"], final)
            assert final["replans"] >= 1
            assert_at_goals(s.truth(), GOALS)
        assert_conserved(s.truth(), GOALS)
        cancelled = cancels(s)
        assert cancelled, "a cancel was sent"
        kinds = goal_commands(s)
        assert kinds[cancelled[0]]["kind"] == motion, (kinds[cancelled[0]], motion)
        assert results(s)[cancelled[0]]["outcome"] == {"status": "cancelled"}


def test_every_process_exits_promptly_when_idle(tmp_path):
    with slow_stack(tmp_path, router=True) as s:
        op = follow(s)
        times = {"operator follow": exit_time(op)}
        for name in ("bridge", "executor", "planner", "router"):
            times[name] = exit_time(s.procs[name])
        assert all(v < 2.0 for v in times.values()), times
