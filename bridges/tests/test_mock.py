"""The mock Fetch over Zenoh, in-process: a router session on a private unix socket, the
bridge as its client. Scouting off; every wait bounded; readiness by liveliness."""

import json
import queue
import time

import pytest
import zenoh
from rearrange_bridges import protocol as P
from rearrange_bridges.faults import Faults
from rearrange_bridges.mock_fetch import MockFetch
from rearrange_bridges.world import Table, World

T = 10.0
KEYS = P.Keys("pytest-bot")


@pytest.fixture
def rig(tmp_path):
    ep = f"unixsock-stream/{tmp_path / 'z.sock'}"
    router = zenoh.open(P.zenoh_config(listen=[ep], mode="router"))
    alive = router.liveliness().declare_subscriber(KEYS.robot_alive, history=True)
    results = router.declare_subscriber(KEYS.action_result)

    def make(faults=None, objects=None, time_scale=0.01):
        w = World(table=Table(), radius=0.04,
                  objects=objects or {"a": [0.3, 0.2], "b": [0.9, 0.2]},
                  robot={"x": 0.6, "y": -0.35, "yaw": 1.5707963}, seed=1, noise=0.0)
        m = MockFetch(w, KEYS, [ep], Faults(faults or []), time_scale=time_scale)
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


def goal(gid, cmd):
    return {"v": 1, "goal_id": gid, "task_id": "t", "command": cmd}


def pick(obj, pos):
    q = [0.0] * 8
    return {"kind": "pick", "object": obj, "position": pos, "yaw": 0.0, "pregrasp": q, "grasp": q}


def place(obj, pos):
    return {**pick(obj, pos), "kind": "place"}


def nav(x, y, yaw=1.5707963):
    return {"kind": "navigate", "pose": {"x": x, "y": y, "yaw": yaw}}


def truth(router):
    return ask(router, KEYS.ground_truth, {"v": 1})


def test_pick_place_cycle_and_ground_truth(rig):
    router, results, make = rig
    make()
    assert ask(router, KEYS.action_goal, goal(1, nav(0.3, -0.35)))["accepted"]
    assert result_for(results, 1)["outcome"]["status"] == "succeeded"
    assert ask(router, KEYS.action_goal, goal(2, pick("a", [0.3, 0.2])))["accepted"]
    r = result_for(results, 2)
    assert r["outcome"]["status"] == "succeeded" and r["holding"] == "a"
    assert ask(router, KEYS.action_goal, goal(3, place("a", [0.4, 0.3])))["accepted"]
    assert result_for(results, 3)["outcome"]["status"] == "succeeded"
    t = truth(router)
    assert {o["name"]: o["position"] for o in t["objects"]} == {"a": [0.4, 0.3], "b": [0.9, 0.2]}
    assert t["holding"] is None
    o = ask(router, KEYS.observe, {"v": 1, "request_id": "x"})
    assert o["request_id"] == "x" and len(o["objects"]) == 2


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
    bad = ask(router, KEYS.action_goal, {"v": 1, "goal_id": 9})
    assert not bad["accepted"] and "missing" in bad["reason"]
    # Still serving.
    assert ask(router, KEYS.action_goal, goal(10, nav(0.9, -0.35)))["accepted"]
    assert result_for(results, 10)["outcome"]["status"] == "succeeded"


def test_injected_faults_behave_as_specified(rig):
    router, results, make = rig
    make(faults=[{"kind": "grasp_miss", "object": "a", "attempt": 1},
                 {"kind": "drop", "object": "a"},
                 {"kind": "block_place", "object": "b"}])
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
    ask(router, KEYS.action_goal, goal(6, pick("b", [0.9, 0.2])))
    result_for(results, 6)
    ask(router, KEYS.action_goal, goal(7, place("b", [0.8, 0.3])))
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
    replies = list(router.get(KEYS.observe, payload=P.encode({"v": 1, "request_id": "a"}),
                              timeout=1.0))
    assert [r for r in replies if r.ok is not None] == []
    assert ask(router, KEYS.observe, {"v": 1, "request_id": "b"})["request_id"] == "b"


def test_status_shows_the_goal_in_flight_and_serves_the_last_result_again(rig):
    router, results, make = rig
    # Real time (scale 1): the navigation below takes over a second, so the status query
    # right after its acceptance finds it running.
    make(time_scale=1.0)
    idle = P.check("robot_status", ask(router, KEYS.robot_status, {"v": 1, "request_id": "s0"}))
    assert idle["request_id"] == "s0" and idle["goal"] is None and idle["last_result"] is None
    assert idle["bridge"].startswith("mock-fetch ")
    assert ask(router, KEYS.action_goal, goal(7, nav(1.9, 0.4)))["accepted"]
    running = ask(router, KEYS.robot_status, {"v": 1, "request_id": "s1"})
    assert running["goal"] == {"goal_id": 7, "task_id": "t", "kind": "navigate",
                               "state": "running"}
    published = result_for(results, 7)
    after = P.check("robot_status", ask(router, KEYS.robot_status, {"v": 1, "request_id": "s2"}))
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
