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
#: The table's centre, on its top.
CENTRE = (0.6, 0.4, 0.72)
#: An arm stretched out over the table in front of the base, the gripper 0.6 m up.
REACHING = [0.3, 0.0, 0.6, 0.0, -0.6, 0.0, 1.2, 0.0]
TUCKED = dict(zip(M.JOINT_VELOCITY, M.TUCK, strict=True))


def _why(objects: dict, q: list[float] | None = None) -> dict:
    w = World(table=Table(), radius=0.04, objects=objects, robot=dict(FRONT))
    joints = dict(zip(M.JOINT_VELOCITY, q, strict=True)) if q is not None else TUCKED
    body = B.Body()
    v = body.view(w, joints, body.aim(FRONT, joints, CENTRE), object_height=0.06)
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


def test_the_arm_folded_at_a_raised_torso_hides_nothing_on_the_table():
    """A look clears the view by folding the arm and leaving the torso where the last grasp
    had it (``motion.view_clearing``): the head camera rides on the torso, so the folded arm
    is out of its view at the torso's top too, as it is tucked with the torso down."""
    grid = {f"o{i}{j}": [0.15 + 0.3 * i, 0.1 + 0.2 * j] for i in range(4) for j in range(4)}
    joints = list(M.JOINT_VELOCITY)
    raised = [0.38615] + M.TUCK[1:]
    for rest in (M.TUCK, M.CARRY):
        q = M.view_clearing(rest, raised, joints)
        assert q[0] == 0.38615 and q[1:] == rest[1:]
        why = _why(grid, q)
        assert not [n for n, w in why.items() if w is not None and "hidden" in w], why
        # What it does not see is out of the frustum, as with the torso down.
        assert {n for n, w in why.items() if w is None} >= {
            n for n, w in _why(grid, rest).items() if w is None}, why


def test_a_held_object_hides_what_lies_behind_it():
    """The object in the gripper is a body too, hanging below the gripper: an object on the
    table on the line from the camera through it is hidden by it."""
    # The arm raised over the table's far half, the gripper 0.9 m up.
    q = dict(zip(M.JOINT_VELOCITY, [0.3, 0.0, -0.3, 0.0, 0.3, 0.0, 1.2, 0.0], strict=True))
    probe = World(table=Table(), radius=0.04, objects={}, robot=dict(FRONT), holding="held")
    body = B.Body()
    at_centre = body.aim(FRONT, q, CENTRE)
    v = body.view(probe, q, at_centre, 0.06)
    (c, g) = v.camera.position, v.arm[-1]
    # Where the ray from the camera through the held object's middle meets the tags' height.
    mid = (g[0], g[1], g[2] - 0.03)
    t = (0.78 - c[2]) / (mid[2] - c[2])
    behind = [c[0] + t * (mid[0] - c[0]), c[1] + t * (mid[1] - c[1])]
    w = World(table=Table(), radius=0.04, objects={"behind": behind}, robot=dict(FRONT),
              holding="held")
    v = body.view(w, q, at_centre, 0.06)
    held = [b for b in v.bodies if b.name == "held"]
    assert len(held) == 1 and (held[0].x, held[0].y, held[0].z1) == pytest.approx(g)
    assert "held" not in v.tags  # it carries no tag the camera could report
    _, seen = V.detect(V.CameraModel(), V.Behaviour(noise=False), v.camera, v.tags, v.bodies,
                       v.arm, random.Random(0), B.ARM_RADIUS)
    assert [s.why for s in seen] == ["hidden by held"], (behind, seen)


def test_the_camera_frame_is_the_urdfs_optical_frame_looking_where_the_head_points():
    """The optical frame's z axis is the camera's axis: with the head pointed at a point, that
    point lies near the axis (the head controller points the tilt link, the camera sits a
    few centimetres off it), at the torso's bottom and at its top."""
    w = World(table=Table(), radius=0.04, objects={}, robot=dict(FRONT))
    body = B.Body()
    tilts = []
    for torso in (0.05, 0.38615):
        q = {**TUCKED, "torso_lift_joint": torso}
        for target in [CENTRE, (0.3, 0.2, 0.72), (1.0, 0.7, 0.72)]:
            aim = body.aim(FRONT, q, target)
            v = body.view(w, q, aim, 0.06)
            z, x, y = V.in_camera(v.camera, target)
            assert z > 0.5 and abs(math.degrees(math.atan2(x, z))) < 3, (torso, target)
            assert abs(math.degrees(math.atan2(y, z))) < 6, (torso, target)
            # The optical frame's own z axis (its third column) is the camera's forward axis.
            assert [v.optical[i][2] for i in range(3)] == pytest.approx(list(v.camera.forward))
        tilts.append(body.aim(FRONT, q, CENTRE)[1])
    # Raised, the head looks further down at the same point.
    assert tilts[1] > tilts[0] + 0.1


def test_the_head_is_aimed_within_its_joint_limits():
    body = B.Body()
    behind = body.aim(FRONT, TUCKED, (0.6, -2.0, 0.72))
    assert behind[0] in (B.HEAD_PAN[0], B.HEAD_PAN[1])
    below = body.aim(FRONT, TUCKED, (0.6, -0.30, 0.0))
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


def _first_contacts(start, legs, touch, samples=200):
    """The first contact ``touch(q)`` reports (a point, or None) along each straight
    joint-space leg from ``start``, sampled finely: independent of the keep-out's own check
    and margin."""
    joints = list(M.JOINT_VELOCITY)
    hits, at = [], list(start)
    for leg in legs:
        for k in range(samples + 1):
            q = dict(zip(joints, [a + (b - a) * k / samples for a, b in zip(at, leg,
                                                                          strict=True)],
                         strict=True))
            h = touch(q)
            if h is not None:
                hits.append(h)
                break
        at = list(leg)
    return hits


def _sweep_hits(world, base, legs, start):
    """Where the simulator's table contact (``table_hit``) fires along the legs."""
    from rearrange_bridges.fk import Chain

    chain = Chain.fetch()
    return _first_contacts(start, legs, lambda q: B.table_hit(
        world, chain.links_from("shoulder_pan_joint", q, base)))


def test_the_way_out_of_the_tuck_keeps_clear_of_the_table(monkeypatch):
    """From the tuck at the table's right edge, facing it, to a pre-grasp over it (a case a
    run logged): the straight joint move sweeps the forearm through the table's edge; the
    legs clear_path gives, staged or by way of the carry pose, do not touch it."""
    from rearrange_bridges.fk import Chain, planar

    world = World(table=Table(), radius=0.04, objects={}, robot={"x": 1.56, "y": 0.284,
                                                                 "yaw": -3.097})
    base = planar(1.56, 0.284, -3.097)
    pregrasp = [0.0, 0.423, -0.711, -2.192, 1.432, -2.33, -2.126, 1.941]
    assert _sweep_hits(world, base, [pregrasp], M.TUCK), "the straight move touches the table"
    keep = B.KeepOut(world.table)
    joints = list(M.JOINT_VELOCITY)
    # Staged: the shoulder lifted first, then the rest.
    legs = B.clear_path(Chain.fetch(), joints, list(M.TUCK), pregrasp, keep, base)
    assert legs is not None and legs[-1] == pregrasp and len(legs) > 1
    assert _sweep_hits(world, base, legs, M.TUCK) == []
    # With no staged path allowed, by way of the carry pose.
    monkeypatch.setattr(B, "STAGED_CHECKS", 0)
    legs = B.clear_path(Chain.fetch(), joints, list(M.TUCK), pregrasp, keep, base,
                        via=[M.CARRY])
    assert legs is not None and legs[-1] == pregrasp and M.CARRY in legs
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


def _base_hits(legs, start):
    """Where the simulator's own-base contact (``base_hit``, the links' capsules against
    the URDF's base cylinder) fires along the legs, the base at the origin."""
    from rearrange_bridges.fk import Chain, planar

    chain = Chain.fetch()
    assert chain.base_body is not None
    base = planar(0.0, 0.0, 0.0)
    return _first_contacts(start, legs, lambda q: B.base_hit(
        chain.base_body, base, chain.links_from("shoulder_pan_joint", q, base)))


def test_the_base_body_is_the_urdfs_collision_cylinder():
    from rearrange_bridges.fk import Chain, Cylinder

    body = Chain.fetch().base_body
    assert body == Cylinder(0.3, 0.0, 0.36)
    assert body.distance((0.0, 0.0, 0.46)) == pytest.approx(0.1)
    assert body.distance((0.4, 0.0, 0.1)) == pytest.approx(0.1)
    assert body.distance((0.0, 0.25, 0.2)) == pytest.approx(-0.05)
    assert body.distance((0.6, 0.0, 0.76)) == pytest.approx(0.5)


def test_the_stow_after_a_place_keeps_out_of_the_robots_own_base():
    """From a run's retreat pose after a place (the arm over the table, turned to the left)
    the straight joint move to the tuck drives the wrist ~10 cm into the top of the base;
    the path clear_path gives, timed by the bridge's law, touches neither the base nor the
    table and is not much slower than the straight move."""
    from rearrange_bridges.fk import Chain, planar

    chain, joints = Chain.fetch(), list(M.JOINT_VELOCITY)
    retreat = [0.386, 0.805, -0.465, 1.827, -2.219, -1.821, 1.102, -1.379]
    assert _base_hits([M.TUCK], retreat), "the straight stow touches the base"
    # The table is far away: only the base is in the way.
    keep = B.KeepOut(Table(x0=50.0, y0=50.0), body=chain.base_body)
    base = planar(0.0, 0.0, 0.0)

    def took(a, b):
        return M.timed_trajectory(a, [b], joints, 0.5)[-1].t

    legs = B.clear_path(chain, joints, retreat, list(M.TUCK), keep, base, cost=took)
    assert legs is not None and legs[-1] == M.TUCK and 1 < len(legs) <= B.stow_max_legs()
    assert _base_hits(legs, retreat) == []
    straight = took(retreat, M.TUCK)
    staged = M.timed_trajectory(retreat, legs, joints, 0.5)[-1].t
    assert straight < staged < 1.5 * straight, (straight, staged)
    # Without the base in the keep-out the straight move is taken, as before.
    assert B.clear_path(chain, joints, retreat, list(M.TUCK), B.KeepOut(Table(x0=50.0,
                                                                                y0=50.0)),
                        base) == [M.TUCK]


def test_the_staged_path_is_the_cheapest_of_its_kind_against_an_exhaustive_search():
    """For random sets of forbidden legs (seeded; the straight move always among them, as
    clear_path asks only then), staged_path's answer costs what the cheapest clear path of
    stages costs by an exhaustive dynamic programme over every leg of the stage lattice,
    and is None exactly when there is none."""
    import itertools

    joints = ["torso_lift_joint", "shoulder_pan_joint", "shoulder_lift_joint", "elbow_flex_joint"]
    here, rest = [0.4, 0.0, -0.5, 1.0], [0.05, 1.3, 1.4, -1.0]
    # The groups these joints fall in (STOW_GROUPS' order) and their stages.
    index = {j: i for i, j in enumerate(joints)}
    named = {j for g, _ in B.STOW_GROUPS for j in g}
    groups = []
    for names, n in B.STOW_GROUPS:
        ks = [index[j] for j in names if j in index] if names else \
            [i for j, i in index.items() if j not in named]
        if ks:
            groups.append((ks, n))
    goal = tuple(n for _, n in groups)

    def pose(node):
        q = list(here)
        for (ks, n), s in zip(groups, node, strict=True):
            for k in ks:
                q[k] = here[k] + (rest[k] - here[k]) * s / n if s < n else rest[k]
        return q

    nodes = sorted(itertools.product(*(range(n + 1) for n in goal)), key=sum)
    straight = (tuple(here), tuple(rest))
    results = []
    for seed in range(40):
        rng = random.Random(seed)
        verdict: dict = {}

        def clear(a, b, verdict=verdict, rng=rng):
            key = (tuple(a), tuple(b))
            if key not in verdict:
                verdict[key] = key != straight and rng.random() >= 0.9
            return verdict[key]

        got = B.staged_path(joints, here, rest, clear)
        # Every node's cheapest cost from the start, over every clear leg (a DAG: a leg
        # only raises stage counts).
        best = {nodes[0]: 0.0}
        for node in nodes[1:]:
            for prev in nodes:
                if prev in best and prev != node and all(
                        p <= c for p, c in zip(prev, node, strict=True)) \
                        and clear(pose(prev), pose(node)):
                    c = best[prev] + B.joint_distance(pose(prev), pose(node))
                    best[node] = min(best.get(node, math.inf), c)
        results.append(got is not None)
        if goal not in best:
            assert got is None, seed
            continue
        assert got is not None and got[-1] == rest, seed
        legs = [here, *got]
        assert all(clear(a, b) for a, b in zip(legs, legs[1:], strict=False)), seed
        cost = sum(B.joint_distance(a, b) for a, b in zip(legs, legs[1:], strict=False))
        assert cost == pytest.approx(best[goal]), (seed, cost, best[goal])
    assert any(results) and not all(results), results


def test_the_keep_outs_segment_test_agrees_with_dense_sampling():
    """Seeded segments about the table and the base: KeepOut.hit (exact per segment) finds
    an entry whenever some densely sampled point of the segment is inside, no later than
    the first such point, and every entry it gives is inside (to rounding)."""
    from rearrange_bridges.fk import Chain, apply, inverse, planar

    body = Chain.fetch().base_body
    m = 0.05
    table = Table(x0=0.3, y0=-0.4, yaw=0.3)
    base = planar(-0.2, 0.1, 0.7)
    into = inverse(base)

    def in_table(p, eps=0.0):
        x, y = table.to_table((p[0], p[1]))
        return (-m - eps <= x <= table.width + m + eps and -m - eps <= y <= table.depth + m + eps
                and p[2] <= table.height + m + eps)

    def in_base(p, eps=0.0):
        q = apply(into, p)
        return math.hypot(q[0], q[1]) <= body.radius + m + eps and q[2] <= body.top + m + eps

    rng = random.Random(11)
    entered = {"table": 0, "base": 0}
    for _ in range(400):
        a = (rng.uniform(-1, 1.5), rng.uniform(-1, 1), rng.uniform(0.1, 1.2))
        b = (rng.uniform(-1, 1.5), rng.uniform(-1, 1), rng.uniform(0.1, 1.2))
        n = 1000
        samples = [tuple(a[k] + (b[k] - a[k]) * i / n for k in range(3)) for i in range(n + 1)]
        for name, keep, inside in (
                ("table", B.KeepOut(table, margin_m=m), in_table),
                ("base", B.KeepOut(Table(x0=50.0, y0=50.0), margin_m=m, body=body), in_base)):
            got = keep.hit([a, b], base)
            first = next((i for i, p in enumerate(samples) if inside(p)), None)
            if got is not None:
                assert inside(got, 1e-9), (name, a, b, got)
            if first is None:
                continue
            entered[name] += 1
            assert got is not None, (name, a, b)
            u = math.dist(a, got) / math.dist(a, b)
            assert u <= first / n + 1e-9, (name, a, b, got, first)
    assert min(entered.values()) > 30, entered


def test_the_way_out_of_the_tuck_keeps_clear_of_the_robots_torso():
    """From the tuck to a run's first pre-grasp (the arm straight out over the table): the
    straight joint move swings the forearm through the torso's front (the simulator's
    torso contact, the URDF's collision box), the path clear_path gives touches neither it
    nor anything else."""
    from rearrange_bridges.fk import Box, Chain, planar

    chain, joints = Chain.fetch(), list(M.JOINT_VELOCITY)
    assert chain.boxes["torso_lift_joint"] == Box((-0.18, -0.16, -0.3),
                                                  (0.08, 0.16, pytest.approx(0.4)))
    pose = (-0.3837, 0.4017, -0.0855)
    base = planar(*pose)
    pregrasp = [0.3861, 0.0125, -0.8268, 0.0015, 1.6992, -0.0016, 0.6984, 0.0022]

    def torso_hits(start, legs):
        return _first_contacts(start, legs, lambda q: B.torso_hit(chain, q, base))

    assert torso_hits(M.TUCK, [pregrasp]), "the straight move touches the torso"
    keep = B.KeepOut.of(chain, Table())
    assert keep.torso is not None and keep.body is not None
    legs = B.clear_path(chain, joints, list(M.TUCK), pregrasp, keep, base,
                        via=B.stow_vias(joints, M.TUCK, M.CARRY))
    assert legs is not None and legs[-1] == pregrasp and len(legs) > 1
    assert torso_hits(M.TUCK, legs) == []
    world = World(table=Table(), radius=0.04, objects={},
                  robot=dict(zip(("x", "y", "yaw"), pose, strict=True)))
    assert _sweep_hits(world, base, legs, M.TUCK) == []
    # The tuck itself is clear of the torso by more than the links' thickness.
    assert B.torso_hit(chain, dict(zip(joints, M.TUCK, strict=True)), base) is None


def test_the_path_cache_keeps_only_the_latest_paths(monkeypatch):
    """clear_path's cache of found paths is bounded: past FOUND_KEPT entries the oldest go,
    and a path still kept is reused (its legs revalidated) rather than searched again."""
    from rearrange_bridges.fk import Chain, planar

    chain, joints = Chain.fetch(), list(M.JOINT_VELOCITY)
    keep = B.KeepOut(Table(x0=50.0, y0=50.0), body=chain.base_body)
    base = planar(0.0, 0.0, 0.0)
    retreat = [0.386, 0.805, -0.465, 1.827, -2.219, -1.821, 1.102, -1.379]
    monkeypatch.setattr(B, "FOUND_KEPT", 2)
    found: B.Found = {}
    starts = [[*retreat[:1], retreat[1] + 0.01 * k, *retreat[2:]] for k in range(3)]
    for s in starts:
        assert B.clear_path(chain, joints, s, list(M.TUCK), keep, base, found=found)
    assert list(found) == [(tuple(s), tuple(M.TUCK)) for s in starts[1:]]
    searched = []
    monkeypatch.setattr(B, "staged_path", lambda *a, **k: searched.append(a) or None)
    again = B.clear_path(chain, joints, starts[2], list(M.TUCK), keep, base, found=found)
    assert again == found[(tuple(starts[2]), tuple(M.TUCK))] and searched == []
