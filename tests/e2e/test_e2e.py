"""End-to-end: the real `executor` and `planner serve` against the mock Fetch on a private
endpoint. Every test checks the mock's ground truth and the executor's own event log."""

from __future__ import annotations

import json
import math
import random
import re
import subprocess
import time
import uuid
from collections import Counter

import pytest
from harness import (
    BIN,
    PLACED_WITHIN,
    SCENARIOS,
    TABLE,
    Stack,
    assert_at_goals,
    assert_conserved,
    events,
    log_story,
    positions,
    wait_until,
)
from rearrange_bridges import faults as F
from rearrange_bridges import perception as V
from rearrange_bridges import protocol as P
from rearrange_bridges.replay import commands
from rearrange_bridges.world import dist, generate


def run_task(stack: Stack, timeout: float = 120) -> tuple[dict, dict]:
    task = stack.task()
    stack.submit(task)
    final = stack.wait_done(task["task_id"], timeout)
    return final, stack.truth()


def check_success(stack: Stack, final: dict, truth: dict, tol: float = PLACED_WITHIN) -> None:
    """Succeeded, every object once and at its goal (within ``tol``: where the arm puts
    it, unless the robot is not where it believes), and the executor's log agrees with the
    ground truth."""
    assert final["state"] == "succeeded", (final["message"], final)
    assert final["not_at_goal"] == []
    assert_conserved(truth, stack.goals)
    assert_at_goals(truth, stack.goals, tol)
    # The executor's log tells the same story: its last successful place of every object
    # is where the object truly is.
    story = log_story(stack.entries())
    pos = positions(truth)
    for name in stack.goals:
        assert dist(story[name], pos[name]) <= tol, name
    ev = events(stack.entries())
    assert ev[-1]["step"] == "task" and ev[-1]["phase"] == {"phase": "succeeded"}


def test_nominal_ten_objects(tmp_path):
    with Stack(tmp_path, n=10, seed=1, scenario="nominal") as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        assert truth["faults"] == []
        assert final["replans"] == 0


EXPECTED_EVENT = {
    "grasp_miss": ("pick", "grasp_missed"),
    "grasp_turn": ("pick", "grasp_missed"),
    "drop": ("place", "nothing_held"),
    "moved": ("observe", "object_moved"),
    "blocked": ("place", "placement_blocked"),
    "nav_fail": ("navigate", "navigation_failed"),
    "stand_blocked": ("navigate", "navigation_failed"),
    "crash": ("wait_for_robot", None),
    "perception_dropout": ("observe", "perception"),
    "grasp_offset": ("pick", "grasp_missed"),
    "missed_detection": ("observe", "object_missed"),
    "false_detection": ("observe", "unknown_object"),
    "arm_unreachable": ("navigate", "unreachable"),
}


@pytest.mark.parametrize("scenario", sorted(EXPECTED_EVENT))
def test_fault_scenario_is_recovered(tmp_path, scenario):
    with Stack(tmp_path, n=10, seed=2, scenario=scenario) as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        spec = F.load(SCENARIOS / f"{scenario}.json")
        want = sorted(f["kind"] for f in spec for _ in range(f.get("times", 1)))
        assert sorted(truth["faults"]) == want, "every injected fault fired"
        assert final["faults_recovered"] >= 1
        step, reason = EXPECTED_EVENT[scenario]
        ev = events(s.entries())
        hits = [e for e in ev if e["step"] == step and
                (reason is None or e["phase"] == {"phase": "failed", "reason": reason})]
        assert hits, f"no {step}/{reason} event in the executor log"
        # The failed goals by kind and cause: every failure the robot reported is there,
        # under its goal's kind and its reason, and they add up to the goals failed.
        m = final["metrics"]
        kinds = {e["msg"]["goal_id"]: e["msg"]["command"]["kind"] for e in s.entries()
                 if e["dir"] == "out" and e["key"].endswith("robot/action/goal")}
        reported = Counter(f"{kinds[e['msg']['goal_id']]}.{e['msg']['outcome']['reason']}"
                           for e in s.entries() if e["dir"] == "in"
                           and e["key"].endswith("robot/action/result")
                           and e["msg"]["outcome"]["status"] == "failed"
                           and e["msg"]["goal_id"] in kinds)
        by = Counter(m.get("failed_by", {}))
        assert not reported - by, (reported, by)
        assert sum(by.values()) == m["goals_failed"], m


def test_operator_pause_resume_replan_abort(tmp_path):
    with Stack(tmp_path, n=10, seed=3, time_scale=0.05) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["state"] == "executing" and st["done"] >= 1, 60, "progress")
        assert s.command("pause")["accepted"]
        s.wait_status(lambda st: st["state"] == "paused", 30, "paused")
        t1 = s.truth()
        assert t1["holding"] is None, "paused with nothing held"
        # Nothing moves while paused. This needs time to pass: 0.5 s here is 10 s of mock
        # time at this time scale, in which an executing robot completes several motions.
        snapshot = positions(t1)
        commands_before = len(commands(s.log))
        time.sleep(0.5)
        t2 = s.truth()
        assert positions(t2) == snapshot, "an object moved while paused"
        assert t2["robot"] == t1["robot"], "the base moved while paused"
        assert len(commands(s.log)) == commands_before, "a command was sent while paused"
        assert s.command("resume")["accepted"]
        s.wait_status(lambda st: st["state"] == "executing", 30, "resumed")
        before = s.wait_status(lambda st: st["state"] == "executing", 30, "status")["replans"]
        assert s.command("replan")["accepted"]
        s.wait_status(lambda st: st["replans"] > before, 30, "a replan")
        s.wait_status(lambda st: st["state"] == "executing", 30, "executing again")
        assert s.command("abort")["accepted"]
        final = s.wait_done(task["task_id"], 60)
        assert final["state"] == "aborted"
        truth = s.truth()
        assert truth["holding"] is None, "a held object was put down first"
        assert_conserved(truth, s.goals)
        pos = positions(truth)
        # The status gives the executor's belief, its last sighting of each object, off the
        # truth by that sighting's perception error: the mock's camera model, sigma0 + k r^2
        # along the ray, r at most the base-to-object distance with the head 0.5 m above the
        # table. An object seen only from across the table is off by more than one seen
        # from its stand (1.5 m: 6 mm is 1 sigma).
        cam = V.CameraModel()
        seen_from: dict[str, tuple[float, float]] = {}
        for e in s.entries():
            if e["key"].endswith("robot/observe") and e["dir"] == "in":
                base = (e["msg"]["robot"]["x"], e["msg"]["robot"]["y"])
                for o in e["msg"]["objects"]:
                    seen_from[o["name"]] = base
        for n in final["not_at_goal"]:
            assert n["position"] is not None
            r = math.hypot(dist(pos[n["name"]], seen_from[n["name"]]), 0.5)
            assert dist(n["position"], pos[n["name"]]) < max(0.006, 3 * cam.sigma(r)), (n, r)
        # After abort, commands that need a task are refused.
        r = s.command("pause")
        assert not r["accepted"] and "no task" in r["reason"]


def test_bad_commands_are_refused_and_state_is_kept(tmp_path):
    with Stack(tmp_path, n=4, seed=4) as s:
        key = s.keys.operator_command
        r = s._ask(key, {"v": P.VERSION, "command_id": "x", "command": {"kind": "fly"}})
        assert not r["accepted"] and "fly" in r["reason"]
        r = s._ask(key, {"v": 1, "command_id": "w", "command": {"kind": "status"}})
        assert not r["accepted"]
        assert "protocol version 1, this build speaks 2" in r["reason"], r
        r = s._ask(key, {"v": 7, "command_id": "y", "command": {"kind": "status"}})
        assert not r["accepted"] and "version 7" in r["reason"]
        bad = s.task()
        bad["goals"][1]["position"] = bad["goals"][0]["position"]
        r = s.command("submit", task=bad)
        assert not r["accepted"] and "overlap" in r["reason"]
        ghost = s.task()
        ghost["goals"][0]["position"] = [float("nan"), 0.1]
        r = s._ask(s.keys.operator_command, {"v": P.VERSION, "command_id": "z",
                                              "command": {"kind": "submit",
                                                          "task": s.wire_task(ghost)}})
        assert not r["accepted"]
        # A repeated command id is answered again, not executed twice.
        task = s.task()
        msg = {"v": P.VERSION, "command_id": "same",
               "command": {"kind": "submit", "task": s.wire_task(task)}}
        first = s._ask(s.keys.operator_command, msg)
        again = s._ask(s.keys.operator_command, msg)
        assert first == again and first["accepted"]
        final = s.wait_done(task["task_id"])
        truth = s.truth()
        assert final["state"] == "succeeded"
        assert_at_goals(truth, s.goals)


def random_scenario(rng: random.Random, names: list[str], n_faults: int) -> dict:
    faults = []
    for _ in range(n_faults):
        k = rng.choice(["grasp_miss", "drop", "move", "block_place", "nav_fail",
                        "perception_dropout"])
        o = rng.choice(names)
        at = rng.randint(3, 300)
        faults.append({
            "grasp_miss": {"kind": k, "object": o, "attempt": rng.randint(1, 4)},
            "drop": {"kind": k, "object": o},
            "move": {"kind": k, "object": o, "after_commands": at},
            "block_place": {"kind": k, "object": o},
            "nav_fail": {"kind": k, "at_command": at},
            "perception_dropout": {"kind": k, "at_observation": at},
        }[k])
    faults.append({"kind": "crash", "at_command": rng.randint(20, 200), "down_s": 1.0})
    return {"name": "random", "faults": faults}


# What the executor's log shows for each kind of fault the mock fires: a failed event of
# one of these (step, reason) pairs, one per firing.
RECOVERY = {
    "grasp_miss": {("pick", "grasp_missed")},
    "drop": {("place", "nothing_held"), ("put_down", "nothing_held")},
    "block_place": {("place", "placement_blocked"), ("put_down", "placement_blocked")},
    "nav_fail": {("navigate", "navigation_failed")},
    "perception_dropout": {("observe", "perception")},
}


def recoveries(ev: list[dict]) -> dict[str, int]:
    """Per fault kind, how many recoveries the executor's events show."""
    got = {k: 0 for k in [*RECOVERY, "crash", "move"]}
    for e in ev:
        ph = e["phase"]
        if ph.get("phase") == "failed":
            for kind, pairs in RECOVERY.items():
                if (e["step"], ph["reason"]) in pairs:
                    got[kind] += 1
        if e["step"] == "wait_for_robot" and ph == {"phase": "succeeded"}:
            got["crash"] += 1
        # A moved object is noticed before the next action, or when the plan ends with it
        # off its goal; either way the round ends in a replan that names it.
        if (e["step"], ph.get("phase")) == ("observe", "failed") and \
                ph["reason"] == "object_moved":
            got["move"] += 1
        if e["step"] == "plan" and "not at goal" in e["detail"]:
            got["move"] += 1
    return got


def test_twenty_tasks_back_to_back_with_random_faults(tmp_path):
    rng = random.Random(20)
    n = 6
    names = [f"o{i}" for i in range(n)]
    scen_file = tmp_path / "random_scenario.json"
    scen_file.write_text(json.dumps(random_scenario(rng, names, 14)))
    with Stack(tmp_path / "run", n=n, seed=5, time_scale=0.01, scenario=scen_file) as s:
        for k in range(20):
            _, s.goals = generate(n, 100 + k, TABLE)
            final, truth = run_task(s)
            assert final["state"] == "succeeded", (k, final)
            # Ground truth and the executor's log agree after every task, not just the last.
            check_success(s, final, truth)
        fired = {k: truth["faults"].count(k) for k in set(truth["faults"])}
        # 15 faults are scheduled (seed 20); some are due after the last command or on a
        # fourth pick that never comes. At least 10 must fire for the run to test much.
        assert len(truth["faults"]) >= 10, truth["faults"]
        got = recoveries(events(s.entries()))
        for kind, n in fired.items():
            if kind == "move":
                # Two moves can be absorbed by one replan; each move still ends a round.
                assert got["move"] >= 1, (kind, n, got)
            else:
                assert got[kind] >= n, f"{kind} fired {n} times, {got[kind]} recoveries logged"


def test_replay_issues_the_same_commands(tmp_path):
    rec = tmp_path / "rec"
    with Stack(rec, n=6, seed=6, scenario="grasp_miss", planner_timeout=30,
               planner_iterations=60) as s:
        final, truth = run_task(s)
        assert final["state"] == "succeeded"
    recorded = commands(rec / "executor.jsonl")
    assert len(recorded) >= 18
    rep = tmp_path / "replay"
    with Stack(rep, n=6, seed=6, planner_timeout=30, planner_iterations=60,
               replay_log=rec / "executor.jsonl") as r:
        task = r.task()
        r.submit(task)
        final = r.wait_done(task["task_id"])
        assert final["state"] == "succeeded"
    assert commands(rep / "executor.jsonl") == recorded


def test_operator_cli_submits_and_follows(tmp_path):
    with Stack(tmp_path, n=4, seed=8) as s:
        task_file = tmp_path / "task.json"
        task_file.write_text(json.dumps(s.task()))
        p = subprocess.run([str(BIN / "operator"), "--robot-id", s.robot_id, "--connect",
                            s.endpoint, "submit", str(task_file), "--follow"],
                           capture_output=True, text=True, timeout=120)
        assert p.returncode == 0, p.stdout + p.stderr
        assert "event" in p.stdout and '"state":"succeeded"' in p.stdout
        # The bridge's feedback, shown as progress (which phases are caught depends on timing).
        shown = re.findall(r"^progress goal \d+ (\w+) +(\w+)", p.stdout, re.M)
        phases = {"stowing", "navigating", "pregrasp", "descend", "close", "lift", "open",
                  "retreat"}
        assert shown and all(k in {"navigate", "pick", "place"} and ph in phases
                             for k, ph in shown), p.stdout
        wait_until(lambda: s.truth()["holding"] is None, 5, "hands free")
        assert_at_goals(s.truth(), s.goals)
        p = subprocess.run([str(BIN / "operator"), "--robot-id", s.robot_id, "--connect",
                            s.endpoint, "resume"], capture_output=True, text=True, timeout=30)
        assert p.returncode == 1 and "refused" in p.stderr
        # The finished task's metrics, as text for a person beside the JSON.
        p = subprocess.run([str(BIN / "operator"), "--robot-id", s.robot_id, "--connect",
                            s.endpoint, "status", "--metrics"], capture_output=True, text=True,
                           timeout=30)
        assert p.returncode == 0, p.stdout + p.stderr
        reply = json.loads(p.stdout.splitlines()[0])
        m = reply["status"]["metrics"]
        assert {"observe", "navigate", "pick", "place"} <= set(m["step_s"]), m
        text = p.stdout.splitlines()[1:]
        assert text[0].startswith(f"task {reply['status']['task_id']} (Succeeded)"), text
        assert f"observe {m['step_s']['observe']:.1f} s" in text[1], text
        assert f"base walk: {m['base_walk_m']:.2f} m" in p.stdout, text


@pytest.mark.parametrize("mode", ["unknown_object", "overlap", "off_table", "other_problem",
                                  "nan", "endless", "no_plan"])
def test_a_rogue_planner_cannot_crash_the_executor_and_the_fallback_finishes(tmp_path, mode):
    """Any process may answer planner/request. A rogue one's plans are refused with the
    violation named, nothing of them reaches the robot, the executor lives on, and the task
    succeeds with the in-process fallback."""
    with Stack(tmp_path, n=4, seed=5, planner=f"rogue:{mode}") as s:
        task = s.task()
        s.submit(task)
        final = s.wait_done(task["task_id"], timeout=120)
        assert s.procs["executor"].poll() is None, "the executor is still running"
        assert final["state"] == "succeeded", (final["message"], final)
        assert final["planner"] == "fallback trlb", final
        truth = s.truth()
        assert_conserved(truth, s.goals)
        assert_at_goals(truth, s.goals)
        failed = [e for e in events(s.entries())
                  if e["step"] == "plan" and e["phase"]["phase"] == "failed"]
        assert failed, "the rogue's answer was refused"
        if mode not in ("nan", "no_plan"):
            assert any(e["phase"]["reason"] == "invalid_plan" for e in failed), failed


def test_planner_down_waits_then_the_fallback_finishes(tmp_path):
    with Stack(tmp_path, n=4, seed=6, planner=None) as s:
        task = s.task()
        s.submit(task)
        final = s.wait_done(task["task_id"], timeout=120)
        assert final["state"] == "succeeded", (final["message"], final)
        assert final["planner"] == "fallback trlb", final
        assert_at_goals(s.truth(), s.goals)
        ev = events(s.entries())
        assert [e["phase"]["phase"] for e in ev if e["step"] == "wait_for_planner"][:1] == \
            ["started"]
        states = [e["msg"]["state"] for e in s.entries() if e["key"].endswith("executor/status")]
        assert "waiting_for_planner" in states


def counts(status: dict) -> dict:
    return (status.get("metrics") or {}).get("counts", {})


@pytest.mark.parametrize("scenario", ["missed_detection", "false_detection"])
def test_a_flickering_detection_costs_no_replan(tmp_path, scenario):
    """Missed and false detections are absorbed by the executor's filter: the task finishes
    without a replan, nothing is planned around a ghost, no command names one."""
    with Stack(tmp_path, n=10, seed=2, scenario=scenario) as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        assert final["replans"] == 0, final
        c = counts(final)
        if scenario == "missed_detection":
            assert c.get("perception.held_over", 0) >= 3, c
        else:
            assert c.get("perception.ignored", 0) == 2 and "perception.confirmed" not in c, c
            assert all("ghost" not in json.dumps(cmd) for cmd in commands(s.log))


def test_a_perception_bias_below_tolerance_is_worked_through(tmp_path):
    with Stack(tmp_path, n=8, seed=5, scenario="perception_bias") as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        assert truth["faults"] == ["perception_bias"]
        # The executor saw the objects off by the bias: its last look disagrees with the
        # truth by the bias on average, while the truth is exact. Per object the detection
        # noise (up to about 5 mm along the ray at the far side) can hide much of 7 mm, so
        # the mean over the look's objects is checked, along the bias.
        seen = [e["msg"] for e in s.entries() if e["key"].endswith("robot/observe")
                and e["dir"] == "in"][-1]
        pos = positions(truth)
        off = [(o["position"][0] - pos[o["name"]][0], o["position"][1] - pos[o["name"]][1])
               for o in seen["objects"]]
        assert len(off) >= 3, seen
        bias = F.load(SCENARIOS / "perception_bias.json")[0]["offset"]
        b = math.hypot(*bias)
        along = sum(dx * bias[0] + dy * bias[1] for dx, dy in off) / (len(off) * b)
        assert 0.5 * b < along < 1.5 * b, (along, off)


def test_localisation_error_lands_objects_within_it(tmp_path):
    max_m = F.load(SCENARIOS / "localisation_error.json")[0]["max_m"]
    with Stack(tmp_path, n=8, seed=6, scenario="localisation_error") as s:
        final, truth = run_task(s)
        # Objects land where the true base aims, off by the base's error (at most max_m) each
        # time; none of this scene's starts is within tolerances.at_goal of its goal, so
        # every one was placed, and none was seen far enough off to be placed again.
        check_success(s, final, truth, tol=0.01 + 2 * max_m)
        assert truth["faults"] == ["localisation_error"]
        pos = positions(truth)
        off = [dist(pos[n], g) for n, g in s.goals.items()]
        assert max(off) > 1e-6, "the error was really there"


def crowd(seed: int, gap: float) -> tuple[dict, str, str]:
    """A generated start scene with `o1` moved to `gap` from `o0` (centre to centre), on the
    table and clear of the others."""
    start, _ = generate(6, seed, TABLE, 0.04)
    a = start["o0"]
    for k in range(16):
        th = 2 * math.pi * k / 16
        p = [a[0] + gap * math.cos(th), a[1] + gap * math.sin(th)]
        t = TABLE.to_table(p)
        if not (0.05 <= t[0] <= TABLE.width - 0.05 and 0.05 <= t[1] <= TABLE.depth - 0.05):
            continue
        if all(dist(p, q) >= 0.09 for n, q in start.items() if n not in ("o0", "o1")):
            start["o1"] = p
            return start, "o0", "o1"
    raise AssertionError("no room beside o0")


def test_objects_seen_overlapping_are_pushed_apart_and_the_task_runs(tmp_path):
    # o1 truly 2R + 2 mm from o0, seen 6 mm nearer: the disks seem to overlap by 4 mm, below
    # tolerances.overlap_noise (0.01), in every look.
    start, a, b = crowd(3, 0.082)
    u = [(start[a][i] - start[b][i]) / 0.082 for i in range(2)]
    spec = {"name": "overlap", "description": "o1 seen 6 mm towards o0",
            "faults": [{"kind": "perception_bias", "object": b,
                        "offset": [0.006 * u[0], 0.006 * u[1]]}]}
    scenario = tmp_path / "overlap.json"
    scenario.write_text(json.dumps(spec))
    with Stack(tmp_path, n=6, seed=3, objects=start, scenario=scenario) as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        ev = events(s.entries())
        refused = [e for e in ev if e["step"] == "observe"
                   and e["phase"] == {"phase": "failed", "reason": "unplannable"}]
        assert len(refused) == 2, "looked again retries.unplannable times"
        assert any(e["step"] == "observe" and "pushed apart" in e["detail"] for e in ev)


def test_the_put_down_drives_back_when_caught_away_from_the_table(tmp_path):
    # The robot starts far from the table with o0 in the gripper: no free spot is in reach,
    # so the put-down drives back first, then the task runs.
    start, goals = generate(6, 4, TABLE, 0.04)
    start.pop("o0")
    with Stack(tmp_path, n=6, seed=4, objects=start, holding="o0",
               robot={"x": 3.0, "y": 2.5, "yaw": 0.0}) as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        ev = events(s.entries())
        back = [i for i, e in enumerate(ev)
                if e["step"] == "put_down" and "driving back" in e["detail"]]
        assert back, "drove back"
        assert ev[back[0] + 1]["step"] == "navigate"
        assert any(e["step"] == "put_down" and e["phase"] == {"phase": "succeeded"}
                   for e in ev[back[0]:])


def test_the_fingers_turn_to_clear_a_neighbour_the_mock_would_hit(tmp_path):
    # o0 and o1 9 cm apart along the table's front: from the front the bearing yaw opens
    # the fingers along the front, onto the other one (the mock fails such a grasp with
    # `collision`). The executor must turn the fingers instead. From the front: the
    # closest-edge model's stands (the reach model may come at them from the side, where
    # the bearing yaw clears).
    start, _ = generate(6, 7, TABLE, 0.04)
    start["o0"], start["o1"] = [0.6, 0.12], [0.69, 0.12]
    others = [p for n, p in start.items() if n not in ("o0", "o1")]
    assert all(dist(p, q) >= 0.09 for p in others for q in (start["o0"], start["o1"]))
    with Stack(tmp_path, n=6, seed=7, objects=start, stands="closest_edge") as s:
        final, truth = run_task(s)
        check_success(s, final, truth)
        c = counts(final)
        assert c.get("grasp.clearance_refused", 0) >= 1, c
        ev = events(s.entries())
        refused = [e for e in ev if e["phase"] == {"phase": "failed", "reason": "clearance"}]
        assert refused and any("`o0`" in e["detail"] or "`o1`" in e["detail"]
                               for e in refused), refused
        hits = [e for e in ev if e["phase"] == {"phase": "failed", "reason": "collision"}]
        assert hits == [], "no grasp came down on a neighbour"


def test_a_flood_of_operator_commands_is_rate_limited_and_named(tmp_path):
    """200 commands at once: the burst is answered, the rest refused `rate limited`, and
    the executor answers normally once the flood is over."""
    def status_command() -> bytes:
        return P.encode({"v": P.VERSION, "command_id": uuid.uuid4().hex,
                         "command": {"kind": "status"}})

    with Stack(tmp_path, n=2, seed=1) as s:
        pending = [s.session.get(s.keys.operator_command, payload=status_command(), timeout=10)
                   for _ in range(200)]
        replies = [json.loads(bytes(r.ok.payload.to_bytes()))
                   for h in pending for r in h if r.ok is not None]
        assert len(replies) == 200
        refused = [r for r in replies if not r["accepted"]]
        assert len(replies) - len(refused) >= 40, "the burst is answered"
        assert refused and all("rate limited" in r["reason"] for r in refused), refused[:1]
        assert wait_until(lambda: s.command("status")["accepted"], 10, "an accepted command")
