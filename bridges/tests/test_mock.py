"""The mock Fetch over Zenoh, in-process: a router session on a private unix socket, the
bridge as its client. Scouting off; every wait bounded; readiness by liveliness."""

import json
import queue
import time

import pytest
import zenoh
from arm_motions import command, tip
from rearrange_bridges import protocol as P
from rearrange_bridges.faults import Faults
from rearrange_bridges.mock_fetch import MockFetch
from rearrange_bridges.world import Table, World, dist

T = 10.0
KEYS = P.Keys("pytest-bot")


@pytest.fixture
def rig(tmp_path):
    ep = f"unixsock-stream/{tmp_path / 'z.sock'}"
    router = zenoh.open(P.zenoh_config(listen=[ep], mode="router"))
    alive = router.liveliness().declare_subscriber(KEYS.robot_alive, history=True)
    results = router.declare_subscriber(KEYS.action_result)

    def make(faults=None, objects=None, time_scale=0.01, arrival=None):
        w = World(table=Table(), radius=0.04,
                  objects=objects or {"a": [0.3, 0.2], "b": [0.9, 0.2]},
                  robot={"x": 0.6, "y": -0.35, "yaw": 1.5707963}, seed=1)
        m = MockFetch(w, KEYS, [ep], Faults(faults or []), time_scale=time_scale,
                      **({} if arrival is None else {"arrival": arrival}))
        m.start()
        deadline = time.monotonic() + T
        s = None
        while s is None and time.monotonic() < deadline:
            s = alive.try_recv()
            time.sleep(0.005)
        assert s is not None and s.kind == zenoh.SampleKind.PUT, "bridge token in time"
        return m

    made = []

    def factory(**kw):
        m = make(**kw)
        made.append(m)
        return m

    yield router, results, factory
    for m in made:
        m.shutdown()
    router.close()


def ask(router, key, msg):
    replies = router.get(key, payload=P.encode(msg), timeout=T)
    for r in replies:
        if r.ok is not None:
            return json.loads(bytes(r.ok.payload.to_bytes()))
    return None


def result_for(results, gid):
    deadline = time.monotonic() + T
    while time.monotonic() < deadline:
        s = results.try_recv()
        if s is None:
            time.sleep(0.005)
            continue
        m = json.loads(bytes(s.payload.to_bytes()))
        if m["goal_id"] == gid:
            return m
    raise AssertionError(f"no result for goal {gid}")


def goal(gid, cmd, deadline_s=60.0):
    return {"v": P.VERSION, "goal_id": gid, "task_id": "t", "header": P.header(),
            "deadline_s": deadline_s, "command": cmd}


def pick(obj, pos, base=(0.3, -0.35)):
    return command("pick", obj, pos, base)


def place(obj, pos, base=(0.3, -0.35)):
    return command("place", obj, pos, base)


def nav(x, y, yaw=1.5707963):
    return {"kind": "navigate", "pose": {"x": x, "y": y, "yaw": yaw}}


def truth(router):
    return ask(router, KEYS.ground_truth, {"v": P.VERSION})


def test_pick_place_cycle_and_ground_truth(rig):
    router, results, make = rig
    # On the goal: the commands' joints are the executor's for the base there.
    make(arrival=(0.0, 0.0))
    assert ask(router, KEYS.action_goal, goal(1, nav(0.3, -0.35)))["accepted"]
    assert result_for(results, 1)["outcome"]["status"] == "succeeded"
    assert ask(router, KEYS.action_goal, goal(2, pick("a", [0.3, 0.2])))["accepted"]
    r = result_for(results, 2)
    assert r["outcome"]["status"] == "succeeded" and r["holding"] == "a"
    assert ask(router, KEYS.action_goal, goal(3, place("a", [0.4, 0.3])))["accepted"]
    assert result_for(results, 3)["outcome"]["status"] == "succeeded"
    t = truth(router)
    at = {o["name"]: o["position"] for o in t["objects"]}
    # a lands under the open fingers: where the executor's own kinematics put the gripper
    # for those joints (the fixture's tip, by the Rust side; the goal's yaw 1.5707963 is
    # 3e-8 rad off the fixture's pi/2), within a millimetre of the aim.
    assert at["b"] == [0.9, 0.2] and set(at) == {"a", "b"}
    assert dist(at["a"], tip("place", "a", [0.4, 0.3], (0.3, -0.35))) < 1e-7, at
    assert dist(at["a"], [0.4, 0.3]) < 1e-3, at
    assert t["holding"] is None
    # From (0.3, -0.35), b at (0.9, 0.2) lies at the edge of the view of the table's centre:
    # the look points the head at each object in turn.
    o = ask(router, KEYS.observe, {"v": P.VERSION, "request_id": "x",
                                   "look_at": [[0.4, 0.3], [0.9, 0.2]]})
    assert o["request_id"] == "x" and len(o["objects"]) == 2


def test_the_gripper_goes_where_the_joints_put_it_not_where_the_command_says(rig):
    """The mock has no reach test of its own: the fingers close where the commanded joints
    put the gripper. The joints that take a from (0.6, -0.35), sent from (0.3, -0.35), end
    0.3 m to the left of a, over nothing; from (0.6, -0.35) the same command takes a."""
    router, results, make = rig
    make(arrival=(0.0, 0.0))
    assert ask(router, KEYS.action_goal, goal(1, nav(0.3, -0.35)))["accepted"]
    assert result_for(results, 1)["outcome"]["status"] == "succeeded"
    wrong = pick("a", [0.3, 0.2], base=(0.6, -0.35))
    assert ask(router, KEYS.action_goal, goal(2, wrong))["accepted"]
    r = result_for(results, 2)
    assert r["outcome"]["reason"] == "grasp_missed" and r["holding"] is None, r
    assert "closed on nothing at (0.000, 0.200, 0.780)" in r["outcome"]["message"], r
    assert ask(router, KEYS.action_goal, goal(3, nav(0.6, -0.35)))["accepted"]
    assert result_for(results, 3)["outcome"]["status"] == "succeeded"
    assert ask(router, KEYS.action_goal, goal(4, wrong))["accepted"]
    assert result_for(results, 4)["holding"] == "a"


def test_stale_duplicate_busy_and_malformed_goals_are_refused(rig):
    router, results, make = rig
    make()
    assert ask(router, KEYS.action_goal, goal(5, nav(0.3, -0.35)))["accepted"]
    busy = ask(router, KEYS.action_goal, goal(6, nav(0.9, -0.35)))
    assert not busy["accepted"] and "busy" in busy["reason"]
    result_for(results, 5)
    dup = ask(router, KEYS.action_goal, goal(5, nav(0.3, -0.35)))
    assert not dup["accepted"] and "not newer" in dup["reason"]
    stale = ask(router, KEYS.action_goal, goal(4, nav(0.3, -0.35)))
    assert not stale["accepted"]
    bad = ask(router, KEYS.action_goal, {"v": P.VERSION, "goal_id": 9})
    assert not bad["accepted"] and "missing" in bad["reason"]
    old = ask(router, KEYS.action_goal, {**goal(9, nav(0.3, -0.35)), "v": 1})
    assert not old["accepted"]
    assert "protocol version 1, this bridge speaks 2" in old["reason"], old
    empty = pick("a", [0.3, 0.2])
    empty["arm"]["descend"] = []
    r = ask(router, KEYS.action_goal, goal(9, empty))
    assert not r["accepted"] and "`descend` has no waypoints" in r["reason"], r
    other_robot = pick("a", [0.3, 0.2])
    other_robot["arm"]["joints"] = [f"j{i}" for i in range(8)]
    r = ask(router, KEYS.action_goal, goal(9, other_robot))
    assert not r["accepted"] and "not a Fetch's" in r["reason"], r
    elsewhere = {**goal(9, nav(0.3, -0.35)), "header": P.header("odom")}
    r = ask(router, KEYS.action_goal, elsewhere)
    assert not r["accepted"] and "frame `odom`" in r["reason"], r
    # Still serving.
    assert ask(router, KEYS.action_goal, goal(10, nav(0.9, -0.35)))["accepted"]
    assert result_for(results, 10)["outcome"]["status"] == "succeeded"


def test_injected_faults_behave_as_specified(rig):
    router, results, make = rig
    make(faults=[{"kind": "grasp_miss", "object": "a", "attempt": 1},
                 {"kind": "drop", "object": "a"},
                 {"kind": "block_place", "object": "b"}], arrival=(0.0, 0.0))
    ask(router, KEYS.action_goal, goal(1, nav(0.3, -0.35)))
    result_for(results, 1)
    ask(router, KEYS.action_goal, goal(2, pick("a", [0.3, 0.2])))
    assert result_for(results, 2)["outcome"]["reason"] == "grasp_missed"
    ask(router, KEYS.action_goal, goal(3, pick("a", [0.3, 0.2])))
    assert result_for(results, 3)["holding"] == "a"
    ask(router, KEYS.action_goal, goal(4, place("a", [0.5, 0.2])))
    r = result_for(results, 4)
    assert r["outcome"]["reason"] == "nothing_held" and r["holding"] is None
    t = truth(router)
    landed = {o["name"]: o["position"] for o in t["objects"]}["a"]
    assert landed != [0.3, 0.2] and t["faults"] == ["grasp_miss", "drop"]
    ask(router, KEYS.action_goal, goal(5, nav(0.9, -0.35)))
    result_for(results, 5)
    ask(router, KEYS.action_goal, goal(6, pick("b", [0.9, 0.2], base=(0.9, -0.35))))
    assert result_for(results, 6)["holding"] == "b"
    ask(router, KEYS.action_goal, goal(7, place("b", [0.8, 0.3], base=(0.9, -0.35))))
    r = result_for(results, 7)
    assert r["outcome"]["reason"] == "placement_blocked" and r["holding"] == "b"


def test_crash_drops_the_token_and_comes_back(rig):
    router, results, make = rig
    make(faults=[{"kind": "crash", "at_command": 1, "down_s": 0.3}])
    events = queue.Queue()
    sub = router.liveliness().declare_subscriber(
        KEYS.robot_alive, handler=lambda s: events.put(s.kind))
    ask(router, KEYS.action_goal, goal(1, nav(0.3, -0.35)))
    assert events.get(timeout=T) == zenoh.SampleKind.DELETE
    assert events.get(timeout=T) == zenoh.SampleKind.PUT
    sub.undeclare()
    # The abandoned goal never ends; the restarted bridge serves new goals.
    ok = None
    deadline = time.monotonic() + T
    while ok is None and time.monotonic() < deadline:
        ok = ask(router, KEYS.action_goal, goal(2, nav(0.9, -0.35)))
    assert ok and ok["accepted"]
    assert result_for(results, 2)["outcome"]["status"] == "succeeded"


def test_perception_dropout_leaves_queries_unanswered(rig):
    router, _, make = rig
    make(faults=[{"kind": "perception_dropout", "at_observation": 1}])
    replies = list(router.get(KEYS.observe, payload=P.encode({"v": P.VERSION, "request_id": "a"}),
                              timeout=1.0))
    assert [r for r in replies if r.ok is not None] == []
    assert ask(router, KEYS.observe, {"v": P.VERSION, "request_id": "b"})["request_id"] == "b"


def test_status_shows_the_goal_in_flight_and_serves_the_last_result_again(rig):
    router, results, make = rig
    # Real time (scale 1): the navigation below takes over a second, so the status query
    # right after its acceptance finds it running.
    make(time_scale=1.0)
    status = lambda rid: ask(router, KEYS.robot_status, {"v": P.VERSION, "request_id": rid})  # noqa: E731
    idle = P.check("robot_status", status("s0"))
    assert idle["request_id"] == "s0" and idle["goal"] is None and idle["last_result"] is None
    assert idle["bridge"].startswith("mock-fetch ")
    assert ask(router, KEYS.action_goal, goal(7, nav(1.9, 0.4)))["accepted"]
    running = status("s1")
    assert running["goal"] == {"goal_id": 7, "task_id": "t", "kind": "navigate",
                               "state": "running"}
    published = result_for(results, 7)
    after = P.check("robot_status", status("s2"))
    assert after["goal"] is None
    assert after["last_result"] == published, "the result is fetched again unchanged"


def test_heartbeats_come_every_period_with_a_growing_seq(rig):
    router, _, make = rig
    beats = router.declare_subscriber(KEYS.robot_heartbeat)
    make()
    got = []
    deadline = time.monotonic() + T
    while len(got) < 4 and time.monotonic() < deadline:
        s = beats.try_recv()
        if s is None:
            time.sleep(0.01)
            continue
        got.append((time.monotonic(), P.decode("heartbeat", bytes(s.payload.to_bytes()))))
    assert len(got) == 4, "four heartbeats in time"
    seqs = [hb["seq"] for _, hb in got]
    assert seqs == sorted(seqs) and len(set(seqs)) == 4
    assert all(hb["period_s"] == P.HEARTBEAT_PERIOD_S for _, hb in got)
    gaps = [b[0] - a[0] for a, b in zip(got, got[1:], strict=False)]
    assert max(gaps) < 5 * P.HEARTBEAT_PERIOD_S, gaps


def test_results_and_scenes_are_in_the_map_frame(rig):
    router, results, make = rig
    make()
    assert ask(router, KEYS.action_goal, goal(1, nav(0.3, -0.35)))["accepted"]
    r = P.check("action_result", result_for(results, 1))
    o = P.check("observation", ask(router, KEYS.observe, {"v": P.VERSION, "request_id": "x"}))
    assert r["header"]["frame_id"] == o["header"]["frame_id"] == P.MAP_FRAME
    assert o["header"]["stamp"] >= r["header"]["stamp"], "one clock, stamps in order"


def test_a_goal_past_its_deadline_ends_as_timeout(rig):
    router, results, make = rig
    make(time_scale=1.0)  # the navigation takes over a second; its deadline is 0.2 s
    assert ask(router, KEYS.action_goal, goal(1, nav(1.9, 0.4), deadline_s=0.2))["accepted"]
    t0 = time.monotonic()
    r = result_for(results, 1)
    assert r["outcome"]["status"] == "failed" and r["outcome"]["reason"] == "timeout", r
    assert time.monotonic() - t0 < 1.0, "stopped at its deadline, not at the end"


def test_a_cancel_ends_in_a_cancelled_result_within_the_stated_time(rig):
    router, results, make = rig
    make(time_scale=1.0)
    assert ask(router, KEYS.action_goal, goal(1, nav(1.9, 0.4)))["accepted"]
    ack = P.check("cancel_ack", ask(router, KEYS.action_cancel, {"v": P.VERSION, "goal_id": 1}))
    assert ack["cancelled"]
    t0 = time.monotonic()
    r = result_for(results, 1)
    assert r["outcome"] == {"status": "cancelled"}
    assert time.monotonic() - t0 < P.CANCEL_RESULT_WITHIN_S
    again = ask(router, KEYS.action_cancel, {"v": P.VERSION, "goal_id": 1})
    assert not again["cancelled"], "nothing is running now"


def test_the_dead_man_counts_executor_token_instances():
    """A restarted executor's token (a key of its own) can come before the old one's
    delete: the executor stays up, and goes only when the last instance does."""
    w = World(table=Table(), radius=0.04, objects={"a": [0.3, 0.2]},
              robot={"x": 0.6, "y": -0.35, "yaw": 1.5707963})
    m = MockFetch(w, KEYS, [], Faults())

    class Sample:
        def __init__(self, key, kind):
            self.key_expr, self.kind = key, kind

    old, new = KEYS.executor_alive[:-2] + "old", KEYS.executor_alive[:-2] + "new"
    m._on_executor_token(Sample(old, zenoh.SampleKind.PUT))
    m._on_executor_token(Sample(new, zenoh.SampleKind.PUT))
    m._on_executor_token(Sample(old, zenoh.SampleKind.DELETE))
    assert m.executor_lost(time.monotonic()) is None, "the new instance is still up"
    m._on_executor_token(Sample(new, zenoh.SampleKind.DELETE))
    assert m.executor_lost(time.monotonic()) == "the executor's liveliness token is gone"


def test_the_dead_man_waits_out_a_token_gap_while_heartbeats_come():
    """A token that goes while the executor's heartbeats keep coming (a link re-established
    under a flood) is not a lost executor until it has been gone ``deadman_s``; one that goes
    with the heartbeats (a killed executor) is lost once two periods pass without a beat."""
    w = World(table=Table(), radius=0.04, objects={"a": [0.3, 0.2]},
              robot={"x": 0.6, "y": -0.35, "yaw": 1.5707963})
    m = MockFetch(w, KEYS, [], Faults(), deadman_s=1.0)

    class Sample:
        def __init__(self, key, kind):
            self.key_expr, self.kind = key, kind

    key = KEYS.executor_alive[:-2] + "one"
    m._on_executor_token(Sample(key, zenoh.SampleKind.PUT))
    t0 = time.monotonic()
    m.executor_beat, m.executor_period = t0, 0.2
    m._on_executor_token(Sample(key, zenoh.SampleKind.DELETE))
    gone = m.executor_gone_at
    assert gone is not None and gone >= t0
    # Beats keep coming: waited out for the dead-man's window, then lost.
    for dt in (0.1, 0.5, 0.9):
        m.executor_beat = gone + dt - 0.05
        assert m.executor_lost(gone + dt) is None, dt
    m.executor_beat = gone + 1.05
    why = m.executor_lost(gone + 1.1)
    assert why is not None and "gone for 1.10 s though its heartbeats come" in why, why
    # Back within the window: up again, nothing lost.
    m._on_executor_token(Sample(key, zenoh.SampleKind.PUT))
    assert m.executor_gone_at is None and m.executor_lost(gone + 1.1) is None
    # Gone with its heartbeats: lost as soon as two periods pass without one.
    m.executor_beat = gone + 2.0
    m._on_executor_token(Sample(key, zenoh.SampleKind.DELETE))
    m.executor_gone_at = gone + 2.0  # as if the delete came with the last beat
    assert m.executor_lost(gone + 2.3) is None
    assert m.executor_lost(gone + 2.41) == "the executor's liveliness token is gone"


def test_a_look_sees_what_the_head_camera_sees_and_says_why_not(rig):
    """The mock has the robot's camera (``body``, ``perception``): from the middle of the
    front edge, looking at the table's centre, an object in the near corner is outside the
    field of view and said so; pointed at, it is seen."""
    router, results, make = rig
    objects = {"a": [0.45, 0.4], "b": [0.75, 0.4], "corner": [0.06, 0.06]}
    m = make(objects=objects)
    expect = [{"name": n, "position": p} for n, p in objects.items()]
    o = P.check("observation", ask(router, KEYS.observe,
                                   {"v": P.VERSION, "request_id": "x", "expect": expect}))
    assert sorted(x["name"] for x in o["objects"]) == ["a", "b"]
    assert o["unseen"] == [{"name": "corner", "why": "out_of_view"}]
    for x in o["objects"]:
        assert abs(x["position"][0] - objects[x["name"]][0]) < 0.01
    o = P.check("observation", ask(router, KEYS.observe, {
        "v": P.VERSION, "request_id": "y", "expect": expect, "look_at": [[0.06, 0.06]]}))
    assert "corner" in [x["name"] for x in o["objects"]], o
    assert m.head[0] > 0.5, "the head turned towards the corner (to the base's left)"


def test_before_a_look_the_arm_leaves_the_cameras_view(rig):
    """After a pick the arm ends over the table (the goal's retreat); a look with no goal
    running first takes the arm to the carry pose (an object held), the torso left where the
    pick had it, as the ROS bridge does; a drive then stows the whole pose, torso and all."""
    from rearrange_bridges.motion import CARRY

    router, results, make = rig
    m = make(objects={"a": [0.3, 0.2], "b": [0.6, 0.5]})
    raised = [0.2, 0.0, 0.6, 0.0, -0.6, 0.0, 1.2, 0.0]
    reach = pick("a", [0.3, 0.2], base=(0.6, -0.35))
    reach["arm"] = {**reach["arm"], "retreat": [raised, raised]}
    assert ask(router, KEYS.action_goal, goal(1, reach))["accepted"]
    assert result_for(results, 1)["outcome"]["status"] == "succeeded"
    assert list(m.q.values()) == raised
    o = P.check("observation", ask(router, KEYS.observe, {"v": P.VERSION, "request_id": "x"}))
    assert list(m.q.values()) == [0.2, *CARRY[1:]]
    assert [x["name"] for x in o["objects"]] == ["b"] and o["holding"] == "a"
    assert ask(router, KEYS.action_goal, goal(2, nav(0.9, -0.35)))["accepted"]
    assert result_for(results, 2)["outcome"]["status"] == "succeeded"
    assert list(m.q.values()) == CARRY


def test_the_base_stops_inside_move_bases_tolerance_not_on_the_goal(rig):
    router, results, make = rig
    make()
    ends = []
    for gid, x in enumerate([0.3, 0.9, 0.3, 0.9], start=1):
        assert ask(router, KEYS.action_goal, goal(gid, nav(x, -0.35)))["accepted"]
        r = result_for(results, gid)
        assert r["outcome"]["status"] == "succeeded"
        p = truth(router)["robot"]
        d = ((p["x"] - x) ** 2 + (p["y"] + 0.35) ** 2) ** 0.5
        assert d <= 0.1 + 1e-9 and abs(p["yaw"] - 1.5707963) <= 0.1 + 1e-9, p
        assert p["y"] <= -0.35 + 1e-12, "never nearer the table than the goal"
        ends.append(d)
    assert max(ends) > 1e-3, ends


def test_the_hand_precondition_is_the_protocols():
    from rearrange_bridges.robot_server import hand_refuses

    pick, place = {"kind": "pick", "object": "a"}, {"kind": "place", "object": "a"}
    assert hand_refuses(pick, None) is None
    assert hand_refuses(place, "a") is None
    assert hand_refuses({"kind": "navigate"}, "b") is None
    refused = hand_refuses(pick, "b")
    assert refused is not None and refused["reason"] == "bad_command" and "b" in refused["message"]
    for holding in (None, "b"):
        refused = hand_refuses(place, holding)
        assert refused is not None and refused["reason"] == "nothing_held"
        assert f"holds {holding}, not a" in refused["message"]
