"""End to end over ROS 1: rosmaster, the simulated Fetch, the ROS bridge, the executor and the
planner service. Every object is judged at its goal from the simulator's ground truth."""

from __future__ import annotations

import json

import pytest
from actionlib_msgs.msg import GoalStatus
from conftest import RosStack
from harness import RADIUS, TABLE, assert_conserved, dist, events, generate, positions, wait_until
from rearrange_bridges import body as B
from rearrange_bridges import motion as M

#: How close to its goal the executor holds an object to be (its tolerances.at_goal, from
#: its [noise] defaults: a Fetch localised by AMCL and seeing tags, as this simulator
#: models one): the simulator's truth is judged by it. An object is placed where the robot
#: believes the goal is, so it lands off by the base estimate's error then (about 1 cm);
#: seen from any other stand within this, it is not moved again.
AT_GOAL = 0.030


def at_goals(truth: dict, goals: dict, tol: float = AT_GOAL) -> list[str]:
    """Objects more than ``tol`` from their goal in the simulator's truth."""
    pos = positions(truth)
    off = {n: dist(pos[n], g) for n, g in goals.items() if n in pos}
    print(f"at_goals: worst {max(off.values(), default=0.0):.4f} m of {tol} m")
    return [n for n, g in goals.items() if n not in pos or off[n] > tol]


def test_a_twelve_object_task_over_ros_ends_with_every_object_at_its_goal(tmp_path, master):
    """Every limit of the simulated robot on (the camera's frustum, occlusion and error, the
    detector's latency, move_base's tolerance): twelve objects, each at its goal."""
    with RosStack(tmp_path, master, n=12, seed=3) as st:
        t = st.task()
        st.submit(t)
        final = st.wait_done(t["task_id"], timeout=240)
        truth = st.truth()
    assert final["state"] == "succeeded", (final["message"], final)
    assert_conserved(truth, st.goals)
    assert truth["holding"] is None
    assert at_goals(truth, st.goals) == [], truth
    # The arm never touched the table (the stows kept clear of it), and some stow (to the
    # tuck's or the carry pose's arm joints: a look's keeps the torso where it is) needed
    # legs to do so.
    assert truth["collisions"] == [], truth["collisions"]
    assert any(len(tr.points) > 1 and close(list(tr.points[-1].positions)[1:], q[1:])
               for tr in arm_goals(st.bag) for q in (M.TUCK, M.CARRY))
    # Every arm goal carried velocities and accelerations (the controller follows quintics,
    # not linear steps or cubics with acceleration steps) and ended at rest.
    arm = arm_goals(st.bag)
    assert arm and all(len(p.velocities) == 8 and len(p.accelerations) == 8
                       for tr in arm for p in tr.points)
    assert all(list(tr.points[-1].velocities) == [0.0] * 8
               and list(tr.points[-1].accelerations) == [0.0] * 8 for tr in arm)
    assert any(a != 0 for tr in arm for p in tr.points[:-1] for a in p.accelerations)
    # Every grasp ended as robot_controllers' gripper ends one on an object: stalled, not at
    # the commanded gap, and at the effort asked for.
    grasps = bag_gripper_results(st.bag)
    held = [r for r in grasps if r.stalled]
    assert len(held) >= 12 and all(not r.reached_goal and r.effort == 60.0 for r in held), grasps
    # The robot believed itself where AMCL put it, not where it was.
    est, real = truth["estimate"], truth["robot"]
    assert 0 < dist([est["x"], est["y"]], [real["x"], real["y"]]) < 0.05, truth
    picks = [e for e in events(st.entries())
             if e["step"] == "pick" and e["phase"] == {"phase": "succeeded"}]
    assert len(picks) >= 12
    # The bag's move_base, arm and gripper goals are, in order, the executor's goals.
    expected = expected_ros_goals(st.entries())
    recorded = bag_goals(st.bag)
    assert len(recorded) == len(expected), (len(recorded), len(expected))
    for i, (r, e) in enumerate(zip(recorded, expected, strict=True)):
        got = r[1]
        if r[0] == "arm" and len(r[1]) > len(e[1]):
            # The way out of a stow pose: legs before the pre-grasp (body.clear_path: the
            # joint groups' stages, to the carry pose and on at most).
            legs, got = r[1][:-len(e[1])], r[1][-len(e[1]):]
            assert len(legs) < B.stow_max_legs(via=1), (i, legs)
        assert r[0] == e[0] and close(got, e[1]), (i, r, e)
    # Before each move the arm was stowed: tucked when empty, in the carry pose when holding;
    # and for each look the head was pointed at each point the executor asked for, in order
    # (at the table's height; the table centre when it asked for none).
    stows = bag_stows(st.bag)
    drives_holding, drives_empty = stowed_drives(st.entries())
    assert drives_holding >= 1
    assert stows.count("tuck") >= drives_empty and stows.count("carry") >= drives_holding, (
        stows, drives_holding, drives_empty)
    asks = [e["msg"] for e in st.entries()
            if e["key"].endswith("robot/observe") and e["dir"] == "out"]
    centre = [TABLE.x0 + TABLE.width / 2, TABLE.y0 + TABLE.depth / 2]
    wanted = [[*p, TABLE.height] for a in asks for p in (a.get("look_at") or [centre])]
    heads = bag_head_targets(st.bag)
    assert len(heads) == len(wanted) and all(
        close(h, w, 1e-9) for h, w in zip(heads, wanted, strict=True)), (heads, wanted)
    # The simulator saw with its camera's limits: the executor had to point it elsewhere
    # than the centre at least once.
    assert any(a.get("look_at") for a in asks), asks


def stowed_drives(entries) -> tuple[int, int]:
    """The drives that need a stow first, from the executor's events: (with an object in
    hand, empty once the arm has left the tuck pose). One carry stow is owed per drive
    holding (a place from the stand of its pick drives not at all, under the reach model)
    and one tuck per such empty drive; the arm starts tucked, so a drive before the first
    pick needs none, and a drive straight after another (no pick or place between them: a
    second stand after a look, a retried drive) finds the arm still stowed and needs none
    either (the bridge sends no stow to an arm already there)."""
    holding, moved, drives_holding, drives_empty = False, False, 0, 0
    for e in events(entries):
        if e["phase"] == {"phase": "succeeded"} and e["step"] in ("pick", "place"):
            holding, moved = e["step"] == "pick", True
        elif e["step"] == "navigate" and e["phase"] == {"phase": "started"} and moved:
            drives_holding += int(holding)
            drives_empty += int(not holding)
            moved = False
    return drives_holding, drives_empty


def test_the_arm_is_tucked_before_an_empty_drive_after_a_place(tmp_path, master):
    """Two objects at opposite ends of the table, each moved within reach of one stand and
    more than twice the reach (0.417 m) from the other: whatever the plan, the robot
    drives empty from one object's stand to the other's after a place, and the bridge
    tucks the arm first."""
    objects = {"o0": [0.08, 0.4], "o1": [1.12, 0.4]}
    st = RosStack(tmp_path, master, n=2, seed=4, objects=objects)
    st.goals = {"o0": [0.08, 0.25], "o1": [1.12, 0.55]}
    with st:
        run_ok(st)
        entries = st.entries()
    drives_holding, drives_empty = stowed_drives(entries)
    assert drives_empty >= 1, "the scene no longer drives empty after a place"
    # In the bag's order: every drive with the gripper open after it has been used follows
    # an arm goal that ended at the tuck pose (all joints, the torso too: a look's stow keeps
    # the torso where it is, and one that happened to end there leaves nothing to stow).
    tucked = tucked_before_empty_drives(st.bag)
    assert len(tucked) >= drives_empty and all(tucked), tucked
    stows = bag_stows(st.bag)
    assert stows.count("carry") >= drives_holding, (stows, drives_holding)


def tucked_before_empty_drives(bag_path) -> list[bool]:
    """For each move_base goal the bag holds with the gripper open after its first use (a
    command of at least 5 cm: the executor's place and the bridge's opens; a grasp closes
    to less), whether the last arm goal before it ended at the tuck pose."""
    import rosbag
    from rearrange_bridges.ros.config import Arm

    tuck = Arm().tuck
    used, empty, last_arm, out = False, True, None, []
    with rosbag.Bag(str(bag_path)) as bag:
        for topic, m, _ in bag.read_messages():
            if topic == "/move_base/goal" and used and empty:
                out.append(last_arm is not None and close(last_arm, tuck, 1e-6))
            elif topic.startswith("/arm_with_torso_controller/") and topic.endswith("/goal"):
                last_arm = list(m.goal.trajectory.points[-1].positions)
            elif topic.startswith("/gripper_controller/") and topic.endswith("/goal"):
                used, empty = True, m.goal.command.position >= 0.05
    return out


def bag_stows(bag_path) -> list[str]:
    """The bridge's own arm goals, in order: "tuck" or "carry"."""
    import rosbag
    from rearrange_bridges.ros.config import Arm

    named = {"tuck": Arm().tuck, "carry": Arm().carry}
    out = []
    with rosbag.Bag(str(bag_path)) as bag:
        for _, m, _ in bag.read_messages(topics=["/arm_with_torso_controller/"
                                                 "follow_joint_trajectory/goal"]):
            # A stow ends at its pose (its legs, when it needs some to keep clear of the
            # table, come before); no executor motion ends exactly there.
            pts = [list(pt.positions) for pt in m.goal.trajectory.points]
            out += [n for n, q in named.items() if close(pts[-1], q)]
    return out


def bag_head_targets(bag_path) -> list[list[float]]:
    import rosbag

    with rosbag.Bag(str(bag_path)) as bag:
        return [[m.goal.target.point.x, m.goal.target.point.y, m.goal.target.point.z]
                for _, m, _ in bag.read_messages(topics=["/head_controller/point_head/goal"])]


def close(a, b, tol: float = 1e-9) -> bool:
    if isinstance(a, list | tuple):
        return len(a) == len(b) and all(close(x, y, tol) for x, y in zip(a, b, strict=True))
    return abs(a - b) <= tol


def expected_ros_goals(entries: list[dict]) -> list[tuple[str, object]]:
    """What the bridge must send the robot for each goal the executor sent it: navigate is a
    move_base goal at the pose; pick and place are the pre-grasp, descent, gripper, retreat;
    a pick that closed on nothing (its result ``grasp_missed``: the camera's error put the
    grasp off the object) opens the gripper again after the retreat."""
    from rearrange_bridges.ros.config import Gripper

    missed = {e["msg"]["goal_id"] for e in entries
              if e["dir"] == "in" and e["key"].endswith("robot/action/result")
              and e["msg"]["outcome"].get("reason") == "grasp_missed"}
    out: list[tuple[str, object]] = []
    for e in entries:
        if not (e["dir"] == "out" and e["key"].endswith("robot/action/goal")):
            continue
        c = e["msg"]["command"]
        if c["kind"] == "navigate":
            out.append(("move_base", [c["pose"]["x"], c["pose"]["y"]]))
        else:
            a = c["arm"]
            out += [("arm", a["pregrasp"]), ("arm", a["descend"]),
                    ("gripper", a["gripper"]["position"]), ("arm", a["retreat"])]
            if e["msg"]["goal_id"] in missed:
                out.append(("gripper", Gripper().open_position))
    return out


def arm_goals(bag_path) -> list:
    """The arm controller's goals' trajectories in the bag, in order."""
    import rosbag

    with rosbag.Bag(str(bag_path)) as bag:
        return [m.goal.trajectory for topic, m, _ in bag.read_messages()
                if topic.startswith("/arm_with_torso_controller/") and topic.endswith("/goal")]


def bag_gripper_results(bag_path) -> list:
    """The gripper controller's results in the bag, in order."""
    import rosbag

    with rosbag.Bag(str(bag_path)) as bag:
        return [m.result for topic, m, _ in bag.read_messages()
                if topic.startswith("/gripper_controller/") and topic.endswith("/result")]


def bag_goals(bag_path) -> list[tuple[str, object]]:
    """The goals in the bag, in order, without the bridge's own arm stows (to the tuck's or
    the carry pose's arm joints, the torso anywhere: a look's stow keeps it)."""
    import rosbag
    from rearrange_bridges.ros.config import Arm

    stows = [Arm().tuck, Arm().carry]
    out: list[tuple[str, object]] = []
    with rosbag.Bag(str(bag_path)) as bag:
        for topic, m, _ in bag.read_messages():
            if topic == "/move_base/goal":
                p = m.goal.target_pose.pose.position
                out.append(("move_base", [p.x, p.y]))
            elif topic.startswith("/arm_with_torso_controller/") and topic.endswith("/goal"):
                pts = [list(pt.positions) for pt in m.goal.trajectory.points]
                if any(close(pts[-1][1:], q[1:]) for q in stows):
                    continue
                out.append(("arm", pts))
            elif topic.startswith("/gripper_controller/") and topic.endswith("/goal"):
                out.append(("gripper", m.goal.command.position))
    return out


def free_spot(n: int, seed: int, clearance: float = 0.12) -> list[float]:
    """A table point at least ``clearance`` from every start and goal of the harness's scene
    (the moved-object fault must not land on anything)."""
    start, goal = generate(n, seed, TABLE, RADIUS)
    taken = [*start.values(), *goal.values()]
    for i in range(1, 12):
        for j in range(1, 8):
            p = [TABLE.x0 + TABLE.width * i / 12, TABLE.y0 + TABLE.depth * j / 8]
            if all(dist(p, q) >= clearance for q in taken):
                return p
    raise AssertionError("no free spot on the table")


def run_ok(st, timeout: float = 240) -> tuple[dict, dict]:
    t = st.task()
    st.submit(t)
    final = st.wait_done(t["task_id"], timeout=timeout)
    truth = st.truth()
    assert final["state"] == "succeeded", (final["message"], final)
    assert_conserved(truth, st.start_objects)
    assert at_goals(truth, st.goals) == [], truth
    assert truth["collisions"] == [], "the arm touched the table"
    return final, truth


def failures(st, step: str) -> list[str]:
    return [e["phase"].get("reason") for e in events(st.entries())
            if e["step"] == step and e["phase"]["phase"] == "failed"]


def test_move_base_aborting_is_recovered_from_another_stand(tmp_path, master):
    with RosStack(tmp_path, master, n=6, seed=4,
                  faults=[{"kind": "move_base_aborts", "nth": 2}]) as st:
        _, truth = run_ok(st)
    assert truth["faults"] == ["move_base_aborts"]
    assert "navigation_failed" in failures(st, "navigate")


def test_move_base_aborting_three_goals_in_ten_is_recovered(tmp_path, master):
    """Each navigation goal aborted with probability 0.3 (seeded): retried, or worked around
    from another stand, and the task finishes."""
    with RosStack(tmp_path, master, n=6, seed=5,
                  faults=[{"kind": "move_base_aborts", "rate": 0.3}]) as st:
        _, truth = run_ok(st)
    assert "move_base_aborts" in truth["faults"], truth["faults"]
    assert "navigation_failed" in failures(st, "navigate")


def test_arm_goals_ending_outside_their_tolerance_are_retried_from_where_the_arm_is(
        tmp_path, master):
    """Each arm goal, with probability 0.2 (seeded), ends outside its goal tolerance and is
    ABORTED with GOAL_TOLERANCE_VIOLATED after robot_controllers' 0.6 s: the bridge sends it
    again from the arm's actual joints, and the task finishes."""
    with RosStack(tmp_path, master, n=6, seed=6,
                  faults=[{"kind": "tolerance_aborts", "rate": 0.2}]) as st:
        _, truth = run_ok(st)
    assert "tolerance_aborts" in truth["faults"], truth["faults"]
    log = (tmp_path / "bridge.log").read_text()
    assert "the arm ended outside its goal tolerance; again from where it is" in log
    # Every goal named the tolerance it was held to.
    import rosbag

    with rosbag.Bag(str(st.bag)) as bag:
        tols = [[t.position for t in m.goal.goal_tolerance] for topic, m, _ in
                bag.read_messages() if topic.startswith("/arm_with_torso_controller/")
                and topic.endswith("/goal")]
    assert tols and all(t == [0.02] * 8 for t in tols), tols[:3]


def test_a_gripper_closing_on_nothing_is_a_missed_grasp_retried(tmp_path, master):
    with RosStack(tmp_path, master, n=6, seed=4,
                  faults=[{"kind": "gripper_misses", "nth": 1}]) as st:
        _, truth = run_ok(st)
    assert truth["faults"] == ["gripper_misses"]
    assert failures(st, "pick")[:1] == ["grasp_missed"]


def test_a_controller_rejecting_a_goal_is_a_controller_failure_replanned(tmp_path, master):
    with RosStack(tmp_path, master, n=6, seed=4,
                  faults=[{"kind": "controller_rejects", "nth": 3}]) as st:
        final, truth = run_ok(st)
    assert truth["faults"] == ["controller_rejects"]
    assert "controller_failed" in failures(st, "pick") + failures(st, "place")


def test_an_object_moved_while_unseen_is_replanned_around(tmp_path, master):
    """The object jumps while the base drives to its first stand (the first navigation goal,
    before anything is picked: at a later one it may be in the gripper, where the fault does
    nothing, as the plan decides), after the executor has planned from a look that saw it
    where it was."""
    to, name = free_spot(6, 4), "o5"
    with RosStack(tmp_path, master, n=6, seed=4,
                  faults=[{"kind": "object_moved", "nth": 1, "object": name, "to": to}]) as st:
        final, truth = run_ok(st)
    assert truth["faults"] == ["object_moved"]
    # The executor saw it where it jumped to, and planned from there.
    seen = [o["position"] for e in st.entries() if e["key"].endswith("robot/observe")
            and e["dir"] == "in" for o in e["msg"]["objects"] if o["name"] == name]
    assert any(dist(p, to) < 0.01 for p in seen), (to, seen[:5])
    assert final["replans"] >= 1


def test_an_object_out_of_view_goes_stale_and_is_not_reported(tmp_path, master):
    name = "o0"
    with RosStack(tmp_path, master, n=6, seed=4,
                  faults=[{"kind": "out_of_view", "nth": 1, "object": name,
                           "for_s": 1.5}]) as st:
        run_ok(st)
    looks = [e["msg"] for e in st.entries() if e["key"].endswith("robot/observe")
             and e["dir"] == "in"]
    missing = [m for m in looks if name not in {o["name"] for o in m["objects"]}
               and m["holding"] != name]
    assert missing, "a stale detection frame was reported as seen"


def move_base_has_a_goal(st) -> bool:
    """The simulator's move_base has taken a goal (its ground truth counts them)."""
    return st.truth().get("goals", {}).get("navigate", 0) >= 1


def test_abort_reaches_move_base_as_a_cancel_and_it_ends_preempted(tmp_path, master):
    import rosbag

    # Slow enough that a navigation is still under way when the abort arrives.
    with RosStack(tmp_path, master, n=4, seed=4, sim_time_scale=0.5) as st:
        t = st.task()
        st.submit(t)
        # The drive itself, not just the protocol goal: an abort that reaches the bridge
        # before it has given move_base the goal ends it with no move_base goal to cancel
        # (right, and the race that made this test flaky).
        wait_until(lambda: move_base_has_a_goal(st), 30, "move_base to have the first goal")
        assert st.command("abort")["accepted"]
        final = st.wait_done(t["task_id"], timeout=60)
    assert final["state"] == "aborted", final
    cancelled = [e["msg"]["goal_id"] for e in st.entries()
                 if e["dir"] == "in" and e["key"].endswith("robot/action/result")
                 and e["msg"]["outcome"]["status"] == "cancelled"]
    assert cancelled, "the goal in flight ended cancelled"
    with rosbag.Bag(str(st.bag)) as bag:
        nav = [(m.status.status, m.status.goal_id.id) for topic, m, _ in bag.read_messages()
               if topic == "/move_base/result"]
        asked = [m.id for topic, m, _ in bag.read_messages()
                 if topic == "/move_base/cancel" and m.id]  # "" = the start-up sweep
    assert asked, "no cancel reached move_base"
    assert (GoalStatus.PREEMPTED, asked[0]) in nav, nav


@pytest.mark.parametrize("kind, says", [("runstop", "run-stop is pressed"),
                                        # Its topic or its breakers, whichever came first.
                                        ("software_runstop", "software run-stop")])
def test_the_run_stop_halts_the_task_and_release_plus_resume_finishes_it(tmp_path, master,
                                                                        kind, says):
    """Both run-stops (the hardware one, and the software one that only disables breakers),
    pressed during an arm goal: the controller's preemption reaches the bridge before the robot
    state that says why (the simulator's order), and is still an emergency stop, never a
    controller failure; the task holds, and release plus resume finishes it."""
    import json as _json

    with RosStack(tmp_path, master, n=4, seed=4,
                  faults=[{"kind": kind, "nth": 2, "release_after_s": 2.0}]) as st:
        t = st.task()
        st.submit(t)
        held = st.wait_status(lambda s: s["state"] == "stopped", 60, "the run-stop to hold")
        assert "run-stop" in held["message"], held
        # What the bridge answered: an emergency stop naming which run-stop, and no
        # controller failure (the controller's preemption came first).
        outcomes = [e["msg"]["outcome"] for e in st.entries()
                    if e["dir"] == "in" and e["key"].endswith("robot/action/result")]
        assert not [o for o in outcomes if o.get("reason") == "controller_failed"], outcomes
        stops = [o["message"] for o in outcomes if o.get("reason") == "emergency_stop"]
        assert stops and says in stops[0], outcomes

        assert st.robot_status()["emergency_stop"] is True
        wait_until(lambda: st.robot_status()["emergency_stop"] is False, 30, "the release")
        # Held still the whole time: no goal went out between the failure and now.
        n_goals = sum(1 for e in st.entries() if e["dir"] == "out"
                      and e["key"].endswith("robot/action/goal"))
        entries = st.entries()
        stop_at = next(i for i, e in enumerate(entries) if e["dir"] == "in"
                       and e["key"].endswith("robot/action/result")
                       and e["msg"]["outcome"].get("reason") == "emergency_stop")
        assert not [e for e in entries[stop_at:] if e["dir"] == "out"
                    and e["key"].endswith("robot/action/goal")], "a goal went out while stopped"
        assert st.command("resume")["accepted"]
        final = st.wait_done(t["task_id"], timeout=120)
        truth = st.truth()
    assert final["state"] == "succeeded", (final["message"], final)
    assert at_goals(truth, st.goals) == [], _json.dumps(truth)
    assert truth["faults"] == [kind]
    assert n_goals < sum(1 for e in st.entries() if e["dir"] == "out"
                         and e["key"].endswith("robot/action/goal"))


def test_the_bridge_is_alive_only_while_its_action_servers_are(tmp_path, master):
    with RosStack(tmp_path, master, n=3, seed=4, record=False) as st:
        st.kill("sim")  # kill -9: the action servers go without a word
        wait_until(lambda: not st._alive(st.keys.robot_alive), 20,
                   "the bridge's token to go with its action servers")
        st.restart("sim")
        wait_until(lambda: st._alive(st.keys.robot_alive), 30, "the token back")
        run_ok(st, timeout=120)
        master.proc.kill()  # the ROS master gone: nothing new can connect, the token goes
        wait_until(lambda: not st._alive(st.keys.robot_alive), 20,
                   "the bridge's token to go with the master")


def test_the_dead_man_cancels_move_base_when_the_executor_dies(tmp_path, master):
    import rosbag

    with RosStack(tmp_path, master, n=4, seed=4, sim_time_scale=0.5, router=True) as st:
        t = st.task()
        st.submit(t)
        wait_until(lambda: move_base_has_a_goal(st), 30, "move_base to have the first goal")
        st.kill("executor")
        wait_until(lambda: "dead-man" in (tmp_path / "bridge.log").read_text(), 20,
                   "the bridge's dead-man")
        # The recorder keeps writing until the stack stops; give move_base's result the
        # time a cancel takes to come back.
        wait_until(lambda: "move_base PREEMPTED" in (tmp_path / "bridge.log").read_text(), 20,
                   "move_base to end preempted")
    with rosbag.Bag(str(st.bag)) as bag:
        asked = [m.id for topic, m, _ in bag.read_messages()
                 if topic == "/move_base/cancel" and m.id]  # "" = the start-up sweep
        ended = [(m.status.status, m.status.goal_id.id) for topic, m, _ in bag.read_messages()
                 if topic == "/move_base/result"]
    assert asked and (GoalStatus.PREEMPTED, asked[0]) in ended, (asked, ended)


def test_a_bridge_killed_while_holding_comes_back_knowing_what_it_holds(tmp_path, master):
    with RosStack(tmp_path, master, n=3, seed=4, sim_time_scale=0.3, router=True) as st:
        t = st.task()
        st.submit(t)

        def holding_and_moving():
            goals = [e["msg"]["command"]["kind"] for e in st.entries()
                     if e["dir"] == "out" and e["key"].endswith("robot/action/goal")]
            return goals and goals[-1] == "navigate" and st.truth()["holding"] is not None

        wait_until(holding_and_moving, 60, "an object carried")
        held = st.truth()["holding"]
        st.kill("bridge")
        st.restart("bridge")
        final = st.wait_done(t["task_id"], timeout=180)
        truth = st.truth()
    assert final["state"] == "succeeded", (final["message"], final)
    assert_conserved(truth, st.goals)
    assert at_goals(truth, st.goals) == [], (held, truth)
    assert "restored from" in (tmp_path / "bridge.log").read_text()


def test_the_bridges_start_up_leaves_other_clients_goals_alone(tmp_path, master):
    """The start-up sweep cancels what a previous bridge left, not a goal another client
    (a teleop) has on ``move_base`` when the bridge comes up: that one runs to its end."""
    import subprocess
    import sys
    from pathlib import Path

    class Foreign(RosStack):
        def before_bridge(self) -> None:
            self.teleop = subprocess.Popen(
                [sys.executable, str(Path(__file__).with_name("foreign_client.py")), "1.5", "0.9"],
                env=self.env, stdout=subprocess.PIPE, text=True,
                stderr=open(self.tmp / "teleop.log", "w"))
            assert self.teleop.stdout is not None
            assert self.teleop.stdout.readline().strip() == "sent"

    # Slow (sim time scale 3): the teleop's drive outlasts the bridge's start-up.
    with Foreign(tmp_path, master, n=3, seed=4, record=False, planner=None,
                 sim_time_scale=3.0) as st:
        wait_until(lambda: "goal(s) a previous bridge left" in (tmp_path / "bridge.log")
                   .read_text(), 30, "the bridge's start-up sweep")
        assert "cancelled 0 goal(s)" in (tmp_path / "bridge.log").read_text()
        assert st.teleop.poll() is None, "the teleop's goal ended before the sweep: no test"
        try:
            out, _ = st.teleop.communicate(timeout=60)
        finally:
            if st.teleop.poll() is None:
                st.teleop.kill()
    assert out.strip() == "SUCCEEDED", out


@pytest.mark.parametrize("offset", [0.4, -0.4])
def test_a_task_finishes_with_the_robots_clock_off_by(tmp_path, master, offset):
    """The robot's stamps 0.4 s ahead of or behind the bridge's clock: every pose is read at
    its data's stamp, so grasps close on their objects (the old reading "at now" put them
    27-29 cm off with the robot 0.4 s ahead), and the robot status says the offset."""
    with RosStack(tmp_path, master, n=6, seed=8, clock_offset_s=offset) as st:
        status = st.robot_status()
        final, truth = run_ok(st)
    assert status["clock_offset_s"] == pytest.approx(offset, abs=0.05), status
    assert "grasp_missed" not in failures(st, "pick") or final["replans"] <= 2, final


def test_a_robot_clock_beyond_the_bound_is_refused_naming_the_offset(tmp_path, master):
    """2 s apart (the bound is 0.5 s): the bridge does not come up for the executor, and
    says why; nothing reaches the robot."""
    st = RosStack(tmp_path, master, n=3, seed=8, clock_offset_s=2.0)
    st.wait_for_robot = False
    with st:
        import re

        log = tmp_path / "bridge.log"
        said = re.compile(r"readiness: the robot's clock is (\d+\.\d+) s ahead of this "
                          r"computer's")
        m = wait_until(lambda: said.search(log.read_text()), 30,
                       "the bridge to say why it waits")
        text = log.read_text()
        # Measured from the stamps: the offset less the smallest latency seen (never more,
        # and under 0.1 s less on a loaded machine).
        assert 1.9 <= float(m.group(1)) <= 2.0, m.group(0)
        assert "clock.max_offset_s" in text, text
        assert not st._alive(st.keys.robot_alive), "a bridge off by 2 s is serving"
        st.submit_to_no_robot()
        truth = json.loads((tmp_path / "truth.json").read_text())
        assert truth["goals"] == {"navigate": 0, "arm": 0, "close": 0}, truth


def test_the_arm_controller_runs_one_goal_and_aborts_wrong_joints_as_a_fetch_does(tmp_path,
                                                                                  master):
    """robot_controllers' FollowJointTrajectoryController (a SimpleActionServer): a goal
    whose joints are not the controller's is accepted and ABORTED with INVALID_JOINTS (never
    REJECTED); a new goal preempts the one running."""
    import subprocess
    import sys
    from pathlib import Path

    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps({"table": TABLE.__dict__, "radius": RADIUS,
                                 "objects": {"o0": [0.6, 0.4]},
                                 "robot": {"x": 0.6, "y": -0.35, "yaw": 1.5708}}))
    sim = subprocess.Popen([sys.executable, "-m", "rearrange_bridges.ros", "sim", "--scene",
                            str(scene), "--time-scale", "0.05"], env=master.env,
                           stdout=open(tmp_path / "sim.log", "w"), stderr=subprocess.STDOUT)
    try:
        r = subprocess.run([sys.executable, str(Path(__file__).with_name("arm_client.py"))],
                           env=master.env, capture_output=True, text=True, timeout=120)
    finally:
        sim.terminate()
        sim.wait(timeout=20)
    lines = {ln.split(" ", 1)[0]: ln.split(" ", 3)[1:] for ln in r.stdout.splitlines()}
    assert r.returncode == 0, (r.stdout, r.stderr)
    assert lines["wrong_names"] == ["ABORTED", "-2",
                                    "Trajectory goal does not match controlled joints"], lines
    assert lines["too_few"] == ["ABORTED", "-2",
                                "Trajectory goal size does not match controlled joints size."]
    assert lines["preempt-first"][0] == "PREEMPTED", lines
    assert lines["preempt-first"][2] == "Trajectory preempted", lines
    assert lines["preempt-second"] == ["SUCCEEDED", "0", "Trajectory succeeded."], lines


@pytest.mark.parametrize("bottle_m", [0.30, 0.06])
def test_a_task_object_hidden_behind_a_taller_one_is_found_from_another_view(
        tmp_path, master, bottle_m):
    """A bottle (0.30 m tall, not in the task) stands between the robot's first stand and
    o0, so no head angle from there sees o0's tag: the executor, with no position for o0,
    scans the table, then looks from the other sides of the table, finds o0 from one of
    them, and finishes the task. As short as the others (0.06 m), it hides nothing: o0 is
    seen in the first look and nobody searches."""
    objects = {"o0": [0.6, 0.62], "o1": [1.0, 0.2], "bottle": [0.6, 0.30]}
    st = RosStack(tmp_path, master, n=2, seed=5, objects=objects)
    st.heights = {"bottle": bottle_m}
    st.goals = {"o0": [0.25, 0.2], "o1": [0.95, 0.6]}
    with st:
        final, truth = run_ok(st)
        entries = st.entries()
    assert positions(truth)["bottle"] == objects["bottle"], "the bottle was left where it was"
    searched = final["metrics"]["counts"].get("perception.search", 0)
    looks = [e["msg"] for e in entries
             if e["key"].endswith("robot/observe") and e["dir"] == "in"]
    first = next(i for i, o in enumerate(looks) if any(x["name"] == "o0" for x in o["objects"]))
    if bottle_m == 0.06:
        assert first == 0 and searched == 0, (first, final["metrics"])
        return
    assert searched >= 1 and first >= 1, (first, final["metrics"])
    start = st.robot
    seen_from = looks[first]["robot"]
    assert dist([seen_from["x"], seen_from["y"]], [start["x"], start["y"]]) > 0.3, seen_from


def test_a_task_at_the_robots_own_speed(tmp_path, master):
    """The simulator at time scale 1 (every motion, latency and stall as long as a Fetch's):
    one object moved across the table with every behaviour on, as on the robot."""
    with RosStack(tmp_path, master, n=1, seed=2, sim_time_scale=1.0) as st:
        run_ok(st, timeout=400)


@pytest.mark.parametrize("moved", [False, True])
def test_a_detector_of_unnamed_objects_is_named_by_tracking(tmp_path, master, moved):
    """The head camera's detector reports boxes, not names (vision_msgs/Detection3DArray):
    the bridge names them by tracking from where each object stood at start, and moves the
    tracks with its own picks and places; the task finishes. With an object moved by a
    person while the robot drives, the one box no track claims, where the one missing
    object's place was in view, is that object."""
    # At the first drive, when nothing is in the gripper yet: a person cannot move what the
    # robot holds (the simulator leaves a held object alone), and which later drive still
    # finds o3 on the table depends on the plan.
    faults = [{"kind": "object_moved", "nth": 1, "object": "o3", "to": free_spot(6, 8)}] \
        if moved else []
    st = RosStack(tmp_path, master, n=6, seed=8, faults=faults)
    st.detector = "unnamed"
    with st:
        final, truth = run_ok(st)
        entries = st.entries()
    looks = [e["msg"]["objects"] for e in entries
             if e["key"].endswith("robot/observe") and e["dir"] == "in"]
    names = {o["name"] for objs in looks for o in objs}
    assert {f"o{i}" for i in range(6)} <= names, names
    if moved:
        assert "object_moved" in truth["faults"], truth["faults"]
        to = faults[0]["to"]
        # Named o3 at its new place (by elimination: at once, or after it was first seen
        # there as a new object, as the looks' order decides).
        near = [o["name"] for objs in looks for o in objs if dist(o["position"], to) < 0.03]
        assert "o3" in near, near
