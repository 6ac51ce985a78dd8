"""The body both simulators share (``rearrange_bridges.body``): what one image takes in for
the head's and the arm's actual joints, and where move_base stops."""

import math
import random

import pytest
from rearrange_bridges import body as B
from rearrange_bridges import motion as M
from rearrange_bridges import perception as V
from rearrange_bridges.world import Table, World

#: The base at the middle of the front edge, facing the table.
FRONT = {"x": 0.6, "y": -0.35, "yaw": math.pi / 2}
#: The head pointed at the table centre from there.
AT_CENTRE = [0.0, math.atan2(1.1 - 0.72, 0.75)]
#: An arm stretched out over the table in front of the base, the gripper 0.6 m up.
REACHING = [0.3, 0.0, 0.6, 0.0, -0.6, 0.0, 1.2, 0.0]
TUCKED = dict(zip(M.JOINT_VELOCITY, M.TUCK, strict=True))


def _why(objects: dict, q: list[float] | None = None) -> dict:
    w = World(table=Table(), radius=0.04, objects=objects, robot=dict(FRONT))
    joints = dict(zip(M.JOINT_VELOCITY, q, strict=True)) if q is not None else TUCKED
    v = B.Body().view(w, joints, AT_CENTRE, object_height=0.06)
    _, seen = V.detect(V.CameraModel(), V.Behaviour(noise=False), v.camera, v.tags, v.bodies,
                       v.arm, random.Random(0), B.ARM_RADIUS)
    return {s.name: s.why for s in seen}


def test_the_camera_sees_past_a_tucked_arm_not_past_one_over_the_table():
    objects = {"ahead": [0.6, 0.5], "left": [0.3, 0.6], "corner": [0.05, 0.05]}
    tucked = _why(objects)
    assert tucked["ahead"] is None and tucked["left"] is None
    assert tucked["corner"] == "outside the horizontal field of view"
    reaching = _why(objects, REACHING)
    assert reaching["ahead"] == "hidden by the arm", reaching
    assert reaching["left"] is None


def test_a_held_object_hides_what_lies_behind_it():
    """The object in the gripper is a body too, hanging below the gripper: an object on the
    table on the line from the camera through it is hidden by it."""
    # The arm raised over the table's far half, the gripper 0.9 m up.
    q = dict(zip(M.JOINT_VELOCITY, [0.3, 0.0, -0.3, 0.0, 0.3, 0.0, 1.2, 0.0], strict=True))
    probe = World(table=Table(), radius=0.04, objects={}, robot=dict(FRONT), holding="held")
    v = B.Body().view(probe, q, AT_CENTRE, 0.06)
    (c, g) = v.camera.position, v.arm[-1]
    # Where the ray from the camera through the held object's middle meets the tags' height.
    mid = (g[0], g[1], g[2] - 0.03)
    t = (0.78 - c[2]) / (mid[2] - c[2])
    behind = [c[0] + t * (mid[0] - c[0]), c[1] + t * (mid[1] - c[1])]
    w = World(table=Table(), radius=0.04, objects={"behind": behind}, robot=dict(FRONT),
              holding="held")
    v = B.Body().view(w, q, AT_CENTRE, 0.06)
    held = [b for b in v.bodies if b.name == "held"]
    assert len(held) == 1 and (held[0].x, held[0].y, held[0].z1) == pytest.approx(g)
    assert "held" not in v.tags  # it carries no tag the camera could report
    _, seen = V.detect(V.CameraModel(), V.Behaviour(noise=False), v.camera, v.tags, v.bodies,
                       v.arm, random.Random(0), B.ARM_RADIUS)
    assert [s.why for s in seen] == ["hidden by held"], (behind, seen)


def test_the_camera_frame_is_the_urdfs_optical_frame_looking_where_the_head_points():
    """The optical frame's z axis is the camera's axis: with the head pointed at a point, that
    point lies near the axis (the head's pan and tilt are solved from the base centre, the
    camera sits a few centimetres off it)."""
    w = World(table=Table(), radius=0.04, objects={}, robot=dict(FRONT))
    aim = B.aim_head(FRONT, (0.6, 0.4, 0.72))
    assert aim == pytest.approx(AT_CENTRE)
    v = B.Body().view(w, TUCKED, aim, 0.06)
    z, x, y = V.in_camera(v.camera, (0.6, 0.4, 0.72))
    assert z > 0.5 and abs(math.degrees(math.atan2(x, z))) < 3
    assert abs(math.degrees(math.atan2(y, z))) < 6
    # The optical frame's own z axis (its third column) is the camera's forward axis.
    assert [v.optical[i][2] for i in range(3)] == pytest.approx(list(v.camera.forward))


def test_the_head_is_aimed_within_its_joint_limits():
    behind = B.aim_head(FRONT, (0.6, -2.0, 0.72))
    assert behind[0] in (B.HEAD_PAN[0], B.HEAD_PAN[1])
    below = B.aim_head(FRONT, (0.6, -0.30, 0.0))
    assert below[1] == B.HEAD_TILT[1]


def test_move_base_stops_inside_its_tolerance_never_nearer_the_table():
    """fetch_navigation's xy_goal_tolerance 0.1 m and yaw_goal_tolerance 0.1 rad: the base
    stops anywhere inside them, along the edge either way, across it only outward."""
    w = World(table=Table(), radius=0.04, objects={}, robot=dict(FRONT))
    rng = random.Random(7)
    tol = (B.XY_GOAL_TOLERANCE, B.YAW_GOAL_TOLERANCE)
    goal = (0.6, -0.35, math.pi / 2)  # the middle of the front edge, facing the table
    offs = []
    for _ in range(400):
        a = B.arrival(w, (1.8, -0.35), *goal, tol, rng)
        d = math.hypot(a["x"] - goal[0], a["y"] - goal[1])
        assert d <= 0.1 + 1e-9 and abs(math.remainder(a["yaw"] - goal[2], math.tau)) <= 0.1
        assert a["y"] <= goal[1] + 1e-12, "nearer the table than the goal"
        offs.append(a["x"] - goal[0])
    assert min(offs) < -0.05 and max(offs) > 0.05, "either way along the edge"
    # Already within tolerance: a turn in place.
    a = B.arrival(w, (0.65, -0.35), *goal, tol, rng)
    assert (a["x"], a["y"]) == (0.65, -0.35)
    assert B.arrival(w, (1.8, -0.35), *goal, (0.0, 0.0), rng) == {
        "x": 0.6, "y": -0.35, "yaw": goal[2]}


def test_the_localiser_jumps_map_to_odom_only_when_amcl_updates():
    """Odometry drifts with every drive; AMCL's update (after 0.1 m or 0.25 rad) puts the
    estimate back within its error of the truth by a jump of ``map -> odom``; at rest nothing
    changes. With every figure zero the estimate is the truth."""
    rng = random.Random(3)
    loc = B.Localiser()
    a = {"x": 0.6, "y": -0.35, "yaw": math.pi / 2}
    loc.start(a)
    assert loc.estimate() == pytest.approx((0.6, -0.35, math.pi / 2))
    errors = []
    here = a
    for k in range(200):
        there = {"x": 0.6 + 0.5 * math.cos(k), "y": -0.35, "yaw": math.pi / 2}
        before = loc.map_odom
        assert loc.moved(here, there, abs(there["x"] - here["x"]) + 0.2, rng)
        assert loc.map_odom != before, "the correction is a jump in map -> odom"
        e = loc.estimate()
        errors.append((e[0] - there["x"], e[1] - there["y"], e[2] - there["yaw"]))
        here = there
    sd = [(sum(x[i] ** 2 for x in errors) / len(errors)) ** 0.5 for i in range(3)]
    assert sd[0] == pytest.approx(loc.sigma_xy, rel=0.25)
    assert sd[1] == pytest.approx(loc.sigma_xy, rel=0.25)
    assert sd[2] == pytest.approx(loc.sigma_yaw, rel=0.25)
    # A move too short for an update: no jump, the estimate drifts with the odometry only.
    before, est = loc.map_odom, loc.estimate()
    nudge = {**here, "x": here["x"] + 0.05}
    assert not loc.moved(here, nudge, 0.05, rng)
    assert loc.map_odom == before
    moved = loc.estimate()[0] - est[0]
    assert moved == pytest.approx(0.05, abs=0.005) and moved != 0.05, "5 cm, give or take drift"
    # At rest nothing changes.
    still = loc.estimate()
    assert not loc.moved(nudge, nudge, 0.0, rng) and loc.estimate() == still
    exact = B.Localiser(0.0, 0.0, 0.0, 0.0, 0.0)
    exact.start(a)
    exact.moved(a, {"x": 1.5, "y": 0.4, "yaw": math.pi}, 1.4, rng)
    assert exact.estimate() == pytest.approx((1.5, 0.4, math.pi))


def _sweep_hits(world, base, legs, start, samples=200):
    """Where the simulator's table contact (``table_hit``) fires along straight joint-space
    legs from ``start``, sampled finely: independent of the keep-out's own check."""
    from rearrange_bridges.fk import Chain

    chain = Chain.fetch()
    joints = list(M.JOINT_VELOCITY)
    hits, at = [], list(start)
    for leg in legs:
        for k in range(samples + 1):
            q = dict(zip(joints, [a + (b - a) * k / samples for a, b in zip(at, leg,
                                                                          strict=True)],
                         strict=True))
            h = B.table_hit(world, chain.links_from("shoulder_pan_joint", q, base))
            if h is not None:
                hits.append(h)
                break
        at = list(leg)
    return hits


def test_the_way_out_of_the_tuck_keeps_clear_of_the_table():
    """From the tuck at the table's right edge, facing it, to a pre-grasp over it (a case a
    run logged): the straight joint move sweeps the forearm through the table's edge; the
    legs clear_path gives (by way of the carry pose) do not touch it."""
    from rearrange_bridges.fk import Chain, planar

    world = World(table=Table(), radius=0.04, objects={}, robot={"x": 1.56, "y": 0.284,
                                                                 "yaw": -3.097})
    base = planar(1.56, 0.284, -3.097)
    pregrasp = [0.0, 0.423, -0.711, -2.192, 1.432, -2.33, -2.126, 1.941]
    assert _sweep_hits(world, base, [pregrasp], M.TUCK), "the straight move touches the table"
    keep = B.KeepOut(world.table)
    joints = list(M.JOINT_VELOCITY)
    assert B.clear_path(Chain.fetch(), joints, list(M.TUCK), pregrasp, keep, base) is None
    legs = B.clear_path(Chain.fetch(), joints, list(M.TUCK), pregrasp, keep, base,
                        via=[M.CARRY])
    assert legs is not None and legs[-1] == pregrasp and len(legs) > 1
    assert _sweep_hits(world, base, legs, M.TUCK) == []


def test_a_clear_straight_move_stays_one_leg_and_a_stow_from_over_the_table_gets_legs():
    from rearrange_bridges.fk import Chain, planar

    chain, joints = Chain.fetch(), list(M.JOINT_VELOCITY)
    keep = B.KeepOut(Table())
    front = planar(0.6, -0.35, math.pi / 2)
    assert B.clear_path(chain, joints, list(M.TUCK), list(M.CARRY), keep, front) == [M.CARRY]
    # After a place at the front edge the arm is over the table (a run's retreat pose):
    # whatever legs it takes to the tuck, none touches the table.
    over = [0.39, 0.19, -0.89, 0.02, 1.83, -0.02, 0.63, 0.03]
    legs = B.clear_path(chain, joints, over, list(M.TUCK), keep, front, via=[M.CARRY])
    assert legs is not None and legs[-1] == M.TUCK
    world = World(table=Table(), radius=0.04, objects={}, robot={"x": 0.6, "y": -0.35,
                                                                 "yaw": math.pi / 2})
    assert _sweep_hits(world, front, legs, over) == []
