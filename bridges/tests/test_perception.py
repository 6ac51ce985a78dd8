"""The head camera model (``rearrange_bridges.perception``) against geometry worked out by
hand: field of view and range, tilt and heading, bodies and the arm in the way."""

import math

import pytest
from rearrange_bridges.perception import (
    CameraModel,
    CameraPose,
    Cylinder,
    head_camera,
    in_camera,
    in_frustum,
    look,
    segment_distance,
    segment_hits_cylinder,
)

CAM = CameraModel()
LEVEL = CameraPose.looking((0.0, 0.0, 1.1), heading=0.0, tilt=0.0)


@pytest.mark.parametrize("p, why", [
    ((1.0, 0.0, 1.1), None),
    ((1.0, math.tan(math.radians(28)), 1.1), None),
    ((1.0, math.tan(math.radians(30)), 1.1), "outside the horizontal field of view"),
    ((1.0, -math.tan(math.radians(30)), 1.1), "outside the horizontal field of view"),
    ((1.0, 0.0, 1.1 + math.tan(math.radians(22))), None),
    ((1.0, 0.0, 1.1 - math.tan(math.radians(23))), "outside the vertical field of view"),
    ((0.25, 0.0, 1.1), "nearer than 0.3 m along the axis"),
    ((2.6, 0.0, 1.1), "beyond 2.5 m"),
    ((-1.0, 0.0, 1.1), "behind the camera"),
])
def test_the_frustum_is_the_field_of_view_between_near_and_far(p, why):
    assert in_frustum(CAM, LEVEL, p) == why


def test_tilt_looks_down_and_heading_turns_the_axis():
    down = CameraPose.looking((0.0, 0.0, 1.1), heading=0.0, tilt=math.radians(45))
    z, x, y = in_camera(down, (1.0, 0.0, 0.1))  # 1 m ahead, 1 m below: on the axis
    assert z == pytest.approx(math.sqrt(2)) and x == pytest.approx(0) and y == pytest.approx(0)
    assert in_frustum(CAM, down, (1.0, 0.0, 0.1)) is None
    assert in_frustum(CAM, LEVEL, (1.0, 0.0, 0.1)) == "outside the vertical field of view"
    left = head_camera(0.0, 0.0, math.pi / 2, pan=0.0, tilt=0.0)
    z, x, y = in_camera(left, (0.0, 1.0, 1.1))
    assert (z, x, y) == pytest.approx((1.0, 0.0, 0.0))
    # Pan adds to the base's yaw.
    panned = head_camera(0.0, 0.0, math.pi / 4, pan=math.pi / 4, tilt=0.0)
    assert in_camera(panned, (0.0, 1.0, 1.1)) == pytest.approx((1.0, 0.0, 0.0))


def test_a_body_hides_what_is_behind_it_only_where_the_ray_passes_through_it():
    a, b = (0.0, 0.0, 1.0), (2.0, 0.0, 0.8)  # the ray is at z = 0.9 above x = 1
    low = Cylinder("low", 1.0, 0.0, 0.04, 0.70, 0.86)
    tall = Cylinder("tall", 1.0, 0.0, 0.04, 0.70, 0.95)
    beside = Cylinder("beside", 1.0, 0.05, 0.04, 0.70, 0.95)
    grazed = Cylinder("grazed", 1.0, 0.03, 0.04, 0.70, 0.95)
    behind = Cylinder("behind", 2.5, 0.0, 0.04, 0.0, 2.0)
    assert not segment_hits_cylinder(a, b, low)
    assert segment_hits_cylinder(a, b, tall)
    assert not segment_hits_cylinder(a, b, beside)
    assert segment_hits_cylinder(a, b, grazed)
    assert not segment_hits_cylinder(a, b, behind)
    # A vertical segment down the axis of a cylinder is inside it.
    assert segment_hits_cylinder((1.0, 0.0, 2.0), (1.0, 0.0, 0.0), tall)


@pytest.mark.parametrize("s1, s2, d", [
    (((0, 0, 0), (1, 0, 0)), ((0, 1, 0), (1, 1, 0)), 1.0),        # parallel
    (((0, 0, 0), (1, 0, 0)), ((0.5, -1, 1), (0.5, 1, 1)), 1.0),   # skew, crossing above
    (((0, 0, 0), (1, 0, 0)), ((2, 0, 0), (3, 0, 0)), 1.0),        # end to end
    (((0, 0, 0), (1, 0, 0)), ((0.5, 0, 0), (0.5, 0, 0)), 0.0),    # a point on the segment
    (((0, 0, 0), (0, 0, 0)), ((3, 4, 0), (3, 4, 0)), 5.0),        # two points
])
def test_segment_distance(s1, s2, d):
    assert segment_distance(*s1, *s2) == pytest.approx(d)
    assert segment_distance(*s2, *s1) == pytest.approx(d)


def test_a_look_says_which_tags_are_seen_and_why_the_others_are_not():
    cam = head_camera(0.0, 0.0, 0.0, pan=0.0, tilt=math.radians(30))
    top = 0.8
    tags = {"near": (1.2, 0.0, top), "hidden": (1.8, 0.0, top), "aside": (1.2, 1.5, top),
            "far": (3.0, 0.0, top)}
    bodies = [Cylinder(n, p[0], p[1], 0.04, 0.7, top) for n, p in tags.items()]
    # The ray to "hidden" passes over "near" at x = 1.2: z = 1.1 - 0.3 * 1.2 / 1.8 = 0.9,
    # above its top; a taller body there hides it.
    bodies.append(Cylinder("box", 1.2, 0.0, 0.05, 0.7, 0.95))
    seen = {s.name: s.why for s in look(CAM, cam, tags, bodies)}
    assert seen == {"near": "hidden by box", "hidden": "hidden by box",
                    "aside": "outside the horizontal field of view", "far": "beyond 2.5 m"}
    clear = {s.name: s.why for s in look(CAM, cam, tags, bodies[:-1])}
    assert clear["near"] is None and clear["hidden"] is None
    # The arm held across the view, 0.9 m ahead at camera height minus 0.1: hides both.
    arm = [(0.9, -0.5, 1.0), (0.9, 0.5, 1.0)]
    armed = {s.name: s.why for s in look(CAM, cam, tags, bodies[:-1], arm=arm)}
    assert armed["near"] is None  # its ray is at z = 1.1 - 0.3 * 0.9 / 1.2 = 0.875 there
    high = [(0.9, -0.5, 0.9), (0.9, 0.5, 0.9)]
    armed = {s.name: s.why for s in look(CAM, cam, tags, bodies[:-1], arm=high)}
    assert armed["near"] == "hidden by the arm" and armed["hidden"] == "hidden by the arm"


def test_noise_grows_with_range():
    assert CAM.sigma(0.5) < CAM.sigma(1.0) < CAM.sigma(2.0)
    assert CAM.sigma(2.0) == pytest.approx(CAM.sigma0_m + CAM.sigma_k_per_m * 4.0)


def test_the_behaviour_switches_parse_and_refuse_what_is_wrong():
    from rearrange_bridges.perception import Behaviour

    assert Behaviour.parse({}) == Behaviour()
    b = Behaviour.parse({"frustum": False, "latency_s": [0.0, 0.05]})
    assert not b.frustum and b.occlusion and b.latency_s == (0.0, 0.05)
    off = Behaviour.parse({"omniscient": True})
    assert not (off.frustum or off.occlusion or off.arm or off.noise
                or off.blind_while_head_moves) and off.latency_s == (0.0, 0.0)
    for bad, says in [({"frustrum": True}, "unknown key frustrum"),
                      ({"noise": 1}, "noise must be true or false"),
                      ({"latency_s": [0.3, 0.1]}, "latency_s"),
                      ({"omniscient": True, "noise": True}, "omniscient takes no other key")]:
        with pytest.raises(ValueError, match=says):
            Behaviour.parse(bad)


def test_detect_applies_only_the_limits_switched_on():
    import random

    from rearrange_bridges.perception import Behaviour, detect

    cam = head_camera(0.0, 0.0, 0.0, pan=0.0, tilt=math.radians(30))
    top = 0.8
    tags = {"near": (1.2, 0.0, top), "aside": (1.2, 1.5, top), "far": (3.0, 0.0, top)}
    bodies = [Cylinder("box", 1.2, 0.0, 0.05, 0.7, 0.95)]
    rng = random.Random(3)
    exact = Behaviour(noise=False)
    seen, why = detect(CAM, exact, cam, tags, bodies, (), rng)
    assert seen == [] and {s.name: s.why for s in why}["near"] == "hidden by box"
    seen, _ = detect(CAM, Behaviour(occlusion=False, noise=False), cam, tags, bodies, (), rng)
    assert [d.name for d in seen] == ["near"] and seen[0].position == tags["near"]
    seen, _ = detect(CAM, Behaviour(frustum=False, occlusion=False, noise=False), cam, tags,
                     bodies, (), rng)
    assert sorted(d.name for d in seen) == ["aside", "far", "near"]
    # Noise: mostly along the ray, sigma(range) there and sigma0 across.
    errs = []
    for _ in range(2000):
        (d,), _ = detect(CAM, Behaviour(occlusion=False), cam, {"near": tags["near"]}, (), (),
                         rng)
        errs.append(tuple(a - b for a, b in zip(d.position, tags["near"], strict=True)))
    rng_m = math.dist(cam.position, tags["near"])
    ray = tuple((t - c) / rng_m for t, c in zip(tags["near"], cam.position, strict=True))
    along = [sum(e * r for e, r in zip(err, ray, strict=True)) for err in errs]
    sd = math.sqrt(sum(a * a for a in along) / len(along))
    assert sd == pytest.approx(CAM.sigma(rng_m), rel=0.1)


def test_why_unseen_tells_out_of_view_from_hidden_from_not_there():
    from rearrange_bridges.perception import why_unseen

    cam = head_camera(0.0, 0.0, 0.0, pan=0.0, tilt=math.radians(30))
    views = [(cam, [])]
    z, h, r = 0.72, 0.08, 0.04
    # In view, nothing in the way: it would have been seen.
    assert why_unseen(CAM, views, "a", (1.2, 0.0), {}, z, h, r) == "not_there"
    # Beside the view.
    assert why_unseen(CAM, views, "a", (1.2, 1.5), {}, z, h, r) == "out_of_view"
    # Objects of one height never hide each other's tags on top: a neighbour is no excuse.
    assert why_unseen(CAM, views, "a", (1.2, 0.0), {"n": (1.1, 0.0)}, z, h, r) == "not_there"
    # Behind the arm held across the ray.
    armed = [(cam, [(0.9, -0.5, 0.9), (0.9, 0.5, 0.9)])]
    assert why_unseen(CAM, armed, "a", (1.2, 0.0), {}, z, h, r) == "hidden"
    # One clear image of its place among several decides.
    assert why_unseen(CAM, [*armed, *views], "a", (1.2, 0.0), {}, z, h, r) == "not_there"


def test_the_clock_offset_is_the_largest_stamp_lead_and_refused_beyond_its_bound():
    from rearrange_bridges.ros.clock import ClockOffset

    c = ClockOffset(window=4)
    assert c.offset() is None and c.beyond(0.5) is None
    # The robot 0.4 s ahead; each message 5-40 ms on its way.
    for t, lat in [(10.0, 0.02), (10.1, 0.005), (10.2, 0.04)]:
        c.add(t + 0.4, t + lat)
    assert c.offset() == pytest.approx(0.395)
    assert c.beyond(0.5) is None
    behind = ClockOffset()
    for t in (1.0, 2.0):
        behind.add(t - 2.0, t + 0.01)
    assert behind.offset() == pytest.approx(-2.01)
    why = behind.beyond(0.5)
    assert why is not None and "2.01 s behind" in why and "0.5 s" in why
    # The window forgets: an old outlier goes once four newer messages came.
    for t in (3.0, 4.0, 5.0, 6.0):
        c.add(t, t)
    assert c.offset() == pytest.approx(0.0)


def test_a_detections_error_is_seeded_and_grows_with_range():
    """Same seed, same detections; the error's spread follows ``CameraModel.sigma``: about
    1 mm + 2 mm/m^2 x r^2 along the ray, 1 mm across it."""
    import random

    from rearrange_bridges.perception import Behaviour, detect

    near, far = (0.6, 0.0, 1.1), (2.2, 0.0, 1.1)
    tags = {"near": near, "far": far}

    def errors(seed: int) -> dict[str, list[float]]:
        rng = random.Random(seed)
        out: dict[str, list[float]] = {"near": [], "far": []}
        for _ in range(400):
            dets, _ = detect(CAM, Behaviour(), LEVEL, tags, [], [], rng)
            for d in dets:
                out[d.name].append(d.position[0] - tags[d.name][0])
        return out

    a, b = errors(5), errors(5)
    assert a == b
    spread = {n: (sum(e * e for e in v) / len(v)) ** 0.5 for n, v in a.items()}
    assert spread["near"] == pytest.approx(CAM.sigma(0.6), rel=0.2)
    assert spread["far"] == pytest.approx(CAM.sigma(2.2), rel=0.2)
    assert spread["far"] > 3 * spread["near"]
