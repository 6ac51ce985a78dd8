"""The world simulator and the fault scripts, without Zenoh."""

import math

import pytest
from rearrange_bridges import faults as F
from rearrange_bridges.world import Table, World, dist, generate

TABLE = Table(x0=0.5, y0=-0.2, yaw=0.3, width=1.2, depth=0.8, height=0.72)


def test_generate_is_seeded_on_the_table_and_apart():
    a = generate(12, 5, TABLE)
    assert a == generate(12, 5, TABLE)
    assert a != generate(12, 6, TABLE)
    for arr in a:
        w = World(table=TABLE, radius=0.04, objects=arr, robot={"x": 0, "y": 0, "yaw": 0})
        names = sorted(arr)
        for i, n in enumerate(names):
            assert w.on_table(arr[n], margin=0.05 - 1e-9)
            for m in names[i + 1:]:
                assert dist(arr[n], arr[m]) >= 0.09 - 1e-9


def test_world_refuses_overlaps_and_off_table_objects():
    with pytest.raises(ValueError, match="overlap"):
        World(table=TABLE, radius=0.04, objects={"a": TABLE.to_world((0.3, 0.3)),
                                                 "b": TABLE.to_world((0.33, 0.3))},
              robot={"x": 0, "y": 0, "yaw": 0})
    with pytest.raises(ValueError, match="not on the table"):
        World(table=TABLE, radius=0.04, objects={"a": TABLE.to_world((1.19, 0.3))},
              robot={"x": 0, "y": 0, "yaw": 0})


def test_free_spots_are_free_and_walks_go_round_the_edge():
    objs, _ = generate(10, 2, TABLE)
    w = World(table=TABLE, radius=0.04, objects=dict(objs), robot={"x": 0, "y": 0, "yaw": 0})
    for _ in range(20):
        p = w.random_free_spot()
        assert w.free(p, clearance=0.09)
    t = Table()
    assert math.isclose(t.walk((0.6, -0.35), (0.6, -0.35)), 0.0, abs_tol=1e-9)
    # Bottom middle to top middle: half the perimeter either way.
    assert math.isclose(t.walk((0.6, -0.35), (0.6, 1.15)), 0.6 + 0.8 + 0.6)
    assert math.isclose(t.walk((0.6, -0.35), (1.55, 0.4)), 0.6 + 0.4)


def test_scenarios_parse_strictly():
    with pytest.raises(F.ScenarioError, match="unknown kind"):
        F.parse({"faults": [{"kind": "meteor"}]})
    with pytest.raises(F.ScenarioError, match="missing"):
        F.parse({"faults": [{"kind": "grasp_miss", "object": "o1"}]})
    with pytest.raises(F.ScenarioError, match="unknown field"):
        F.parse({"faults": [{"kind": "drop", "object": "o1", "when": 3}]})
    with pytest.raises(F.ScenarioError, match="unknown scenario field"):
        F.parse({"faults": [], "colour": "red"})


def test_faults_fire_once_at_their_moment():
    f = F.Faults(F.parse({"faults": [
        {"kind": "grasp_miss", "object": "o1", "attempt": 2},
        {"kind": "nav_fail", "at_command": 3, "times": 2},
        {"kind": "perception_dropout", "at_observation": 2},
        {"kind": "crash", "at_command": 5, "down_s": 0.5},
    ]}))
    assert not f.grasp_misses("o1")
    assert f.grasp_misses("o1")
    assert not f.grasp_misses("o1")
    assert not f.nav_fails(2)
    assert f.nav_fails(3) and f.nav_fails(4) and not f.nav_fails(5)
    assert not f.dropout(1) and f.dropout(2) and not f.dropout(3)
    assert f.crash_at(4) is None and f.crash_at(5) == 0.5 and f.crash_at(6) is None
    assert f.fired == ["grasp_miss", "nav_fail", "nav_fail", "perception_dropout", "crash"]


def test_every_committed_scenario_parses():
    from pathlib import Path

    d = Path(__file__).resolve().parents[2] / "tests" / "scenarios"
    files = sorted(d.glob("*.json"))
    assert len(files) >= 7
    kinds = set()
    for p in files:
        kinds |= {f["kind"] for f in F.load(p)}
    assert kinds >= set(F.SPEC), f"a fault kind has no scenario: {set(F.SPEC) - kinds}"


def test_grasp_needs_turn_misses_until_the_fingers_turn():
    f = F.Faults(F.parse({"faults": [{"kind": "grasp_needs_turn", "object": "a"}]}))
    assert f.needs_turn("a", 0.5), "the first pick misses"
    assert f.needs_turn("a", 0.5 + math.pi), "turned by pi is the same grasp"
    assert f.needs_turn("a", 0.6) and f.fired == []
    assert not f.needs_turn("a", 0.5 + math.pi / 2), "turned a quarter: it holds"
    assert f.fired == ["grasp_needs_turn"]
    assert not f.needs_turn("a", 0.5), "spent"
    assert not f.needs_turn("b", 0.0), "other objects are not affected"


def test_a_blocked_stand_stays_blocked_and_others_are_free():
    f = F.Faults(F.parse({"faults": [{"kind": "stand_blocked", "at_command": 3}]}))
    assert not f.stand_blocked(1, (0.5, -0.35)), "not yet"
    assert f.stand_blocked(3, (0.3, -0.35)), "the first navigation from command 3 is blocked"
    assert f.stand_blocked(4, (0.33, -0.34)), "so is anywhere within 5 cm of it"
    assert f.fired == []
    assert not f.stand_blocked(5, (0.45, -0.35)), "15 cm along the edge is free"
    assert f.fired == ["stand_blocked"]
    assert f.stand_blocked(9, (0.3, -0.35)), "blocked for good"


def test_grasp_needs_offset_misses_until_the_aim_moves():
    f = F.Faults(F.parse({"faults": [{"kind": "grasp_needs_offset", "object": "a"}]}))
    assert f.needs_offset("a", (0.5, 0.5)), "the first pick misses"
    assert f.needs_offset("a", (0.503, 0.5)) and f.fired == [], "3 mm is the same aim"
    assert not f.needs_offset("a", (0.508, 0.5)), "8 mm off: it holds"
    assert f.fired == ["grasp_needs_offset"]
    assert not f.needs_offset("a", (0.5, 0.5)), "spent"


def test_missed_and_false_detections_fire_in_a_row_from_their_observation():
    f = F.Faults(F.parse({"faults": [
        {"kind": "missed_detection", "object": "a", "at_observation": 2, "times": 2},
        {"kind": "false_detection", "at_observation": 3, "name": "g", "position": [0.1, 0.2]}]}))
    assert f.missed(1, ["a", "b"]) == set()
    assert f.missed(2, ["a", "b"]) == {"a"}
    assert f.missed(3, ["a", "b"]) == {"a"}
    assert f.missed(4, ["a", "b"]) == set(), "two in a row, then seen"
    assert f.ghost(2) is None
    g = f.ghost(3)
    assert g is not None and g["name"] == "g" and g["position"] == [0.1, 0.2]
    assert f.ghost(4) is None
    assert sorted(f.fired) == ["false_detection", "missed_detection", "missed_detection"]


def test_bias_and_localisation_error_hold_for_good_and_fire_once():
    f = F.Faults(F.parse({"faults": [{"kind": "perception_bias", "offset": [0.01, -0.02]},
                                     {"kind": "localisation_error", "max_m": 0.004}]}))
    assert f.biases() == {None: (0.01, -0.02)} and f.biases() == {None: (0.01, -0.02)}
    assert f.localisation_error() == 0.004 and f.localisation_error() == 0.004
    assert sorted(f.fired) == ["localisation_error", "perception_bias"]
    none = F.Faults()
    assert none.biases() == {} and none.localisation_error() == 0.0


def test_aiming_at_what_the_base_believes_reaches_the_true_object():
    w = World(table=TABLE, radius=0.04, objects={"a": [1.0, 0.3]},
              robot={"x": 0, "y": 0, "yaw": 0})
    w.base_error = (0.003, -0.002)
    seen = [1.0 - 0.003, 0.3 + 0.002]
    assert w.true_point(seen) == pytest.approx([1.0, 0.3])


def test_a_finger_comes_down_on_a_neighbour_on_the_finger_line_only():
    t = Table()
    w = World(table=t, radius=0.04, objects={"a": [0.6, 0.4], "b": [0.6, 0.49]},
              robot={"x": 0, "y": 0, "yaw": 0})
    # yaw 0: the fingers open along y, where b stands 9 cm away.
    assert w.finger_hits([0.6, 0.4], 0.0, ignore="a") == "b"
    assert w.finger_hits([0.6, 0.4], math.pi, ignore="a") == "b", "the same line"
    assert w.finger_hits([0.6, 0.4], math.pi / 2, ignore="a") is None
    # Without ignoring the target, a finger 1.5 cm off its centre lands on it.
    assert w.finger_hits([0.6, 0.415], math.pi / 2 + math.pi / 2, ignore="b") == "a"
    assert w.finger_hits([0.6, 0.4], math.pi / 2, ignore="b") is None


def test_the_world_round_trips_through_its_state_and_bad_states_are_refused():
    t = Table()
    w = World(table=t, radius=0.04, objects={"a": [0.3, 0.3], "b": [0.6, 0.4]},
              robot={"x": 0.6, "y": -0.35, "yaw": 1.57})
    w.holding = None
    del w.objects["a"]
    w.holding = "a"
    w.base_error = (0.001, -0.002)
    fresh = World(table=t, radius=0.04, objects={"a": [0.3, 0.3], "b": [0.6, 0.4]},
                  robot={"x": 0, "y": 0, "yaw": 0})
    fresh.restore(w.state())
    assert fresh.state() == w.state()
    with pytest.raises(ValueError, match="holding"):
        fresh.restore({**w.state(), "holding": "b"})
    with pytest.raises(ValueError, match="not on the table"):
        fresh.restore({**w.state(), "objects": {"b": [5.0, 5.0]}})


def test_a_move_of_a_held_object_waits_until_it_is_back_on_the_table():
    # A person cannot move what the robot holds: the move is neither done nor recorded
    # as fired until the object is on the table again.
    f = F.Faults(F.parse({"faults": [{"kind": "move", "object": "a", "after_commands": 2}]}))
    assert f.moves_due(1, ["a", "b"]) == []
    assert f.moves_due(2, ["b"]) == [] and f.fired == [], "a is in the gripper"
    assert f.moves_due(3, ["b"]) == []
    due = f.moves_due(4, ["a", "b"])
    assert [m["object"] for m in due] == ["a"] and f.fired == ["move"]
    assert f.moves_due(5, ["a", "b"]) == [], "once"


def test_random_faults_are_seeded_recorded_and_of_the_random_kinds():
    def run(seed):
        f = F.Faults(random_rate=0.3, seed=seed)
        for k in range(200):
            f.grasp_misses("a")
            f.nav_fails(k)
            f.drops("a")
            f.blocks("a")
            f.dropout(k)
            f.missed(k, ["a", "b"])
            f.ghost(k)
            f.moves_due(k, ["a", "b"])
            f.arm_unreachable(k)
            f.crash_at(k)
        return f.fired

    a = run(1)
    assert a == run(1), "same seed, same faults"
    assert a != run(2)
    assert set(a) == set(F.RANDOM_KINDS), "every random kind fires"
    assert 0.2 * 2000 < len(a) < 0.4 * 2000
    assert F.Faults().fired == [] and not F.Faults().nav_fails(5)
    with pytest.raises(F.ScenarioError):
        F.Faults(random_rate=1.5)


def test_partway_along_a_walk_keeps_the_stand_off_and_faces_the_table():
    t = Table()
    a, b = (0.3, -0.35), (1.55, 0.4)  # the front edge to the right edge, round the corner
    assert t.partway(a, b, 0.0) == pytest.approx({"x": 0.3, "y": -0.35, "yaw": math.pi / 2})
    mid = t.partway(a, b, 0.5)
    # Walk: 0.9 along the front, 0.4 up the right side: half is 0.65 along the front.
    assert t.walk(a, b) == pytest.approx(1.3)
    assert mid == pytest.approx({"x": 0.95, "y": -0.35, "yaw": math.pi / 2})
    end = t.partway(a, b, 1.0)
    assert (end["x"], end["y"]) == pytest.approx((1.55, 0.4))
    assert abs(math.remainder(end["yaw"] - math.pi, math.tau)) < 1e-9, "facing the table"
    # The shorter way round (0.5 m, not 3.5): 0.1 m left to the corner, 0.15 m up the left
    # side, facing the table.
    left = t.partway((0.1, -0.35), (-0.35, 0.4), 0.5)
    assert left == pytest.approx({"x": -0.35, "y": 0.15, "yaw": 0.0})


def test_scene_heights_are_checked_by_name():
    from rearrange_bridges.world import scene_heights

    scene = {"objects": {"a": [0.3, 0.3], "b": [0.6, 0.3]}}
    assert scene_heights({**scene, "heights": {"b": 0.3}}) == {"b": 0.3}
    assert scene_heights(scene) == {}
    with pytest.raises(ValueError, match="ghost is no object"):
        scene_heights({**scene, "heights": {"ghost": 0.3}})
    with pytest.raises(ValueError, match="a's height must be a positive number"):
        scene_heights({**scene, "heights": {"a": 0}})


def test_the_mocks_arm_takes_an_object_wherever_the_planners_reach_sends_it():
    """A stand the planner thinks reaches is one the mock's arm reaches. The mock grasps where
    the commanded joints put the gripper; for picks from stands at the planner's reach (the
    reach disk less its margin, on the disk's rim every 15 degrees, from the middle of an
    edge and from two corners) the executor's joints put the gripper, by this side's own
    forward kinematics, where the Rust side's put it, and the fingers close on an object
    there, and on none 2 cm off."""
    from arm_motions import DOC
    from rearrange_bridges.body import gripper_in_world
    from rearrange_bridges.fk import Chain

    assert 0.3 < DOC["reach"] < 0.6, DOC["reach"]
    chain = Chain.fetch()
    stands = DOC["stands"]
    assert len(stands) >= 15 and len({(m["base"]["x"], m["base"]["y"]) for m in stands}) == 3
    for m in stands:
        c = m["command"]
        q = dict(zip(c["arm"]["joints"], c["arm"]["descend"][-1], strict=True))
        tip = gripper_in_world(chain, q, m["base"])
        assert math.dist(tip, m["tip"]) < 1e-6, (tip, m["tip"])
        w = World(table=Table(), radius=0.04, objects={"s": c["position"]},
                  robot=dict(m["base"]))
        assert w.grasped(tip, 0.06) == "s", (tip, c["position"])
        w.objects = {"s": [c["position"][0] + 0.02, c["position"][1]]}
        assert w.grasped(tip, 0.06) is None
