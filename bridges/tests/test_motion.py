"""The Fetch timing figures: the arm rule, the gripper and the base profile."""

import math
import random

import pytest
from rearrange_bridges import motion as M

J = list(M.JOINT_VELOCITY)


def test_each_segment_takes_its_slowest_joint_and_at_least_the_minimum():
    q0 = [0.0] * 8
    # The torso moving 5 cm at 0.1 m/s is the slowest: 0.5 s; then a tiny move: the minimum.
    wps = [[0.05, 0.5, 0, 0, 0, 0, 0, 0], [0.05, 0.5, 0, 0, 0, 0, 0, 0.001]]
    t = M.segment_times(q0, wps, J)
    assert t == pytest.approx([0.5, M.MIN_SEGMENT_S])
    # At half speed every segment above the minimum takes twice as long.
    assert M.segment_times(q0, wps, J, scale=0.5)[0] == pytest.approx(1.0)
    with pytest.raises(ValueError, match="no velocity limit"):
        M.segment_times(q0, wps, J[:-1] + ["tail_joint"])
    with pytest.raises(ValueError, match="scale"):
        M.segment_times(q0, wps, J, scale=0.0)


def test_the_gripper_and_the_base_follow_the_published_figures():
    assert M.gripper_time(0.10, 0.0) == pytest.approx(1.0)
    # Long drive: accelerate to 1 m/s in 2.86 s and back down; 5 m takes 5 + 2.86 s.
    assert M.base_time(5.0, 0.0) == pytest.approx(5.0 + 1 / 0.35)
    # Short drive, no cruise: a triangle profile.
    assert M.base_time(1.0, 0.0) == pytest.approx(2 * math.sqrt(1 / 0.35))
    assert M.base_time(0.0, math.pi) == pytest.approx(math.pi / 1.5)


def _sampled_peaks(q0, traj, n=400):
    """The largest |velocity| and |acceleration| per joint of the quintics ``traj``
    describes (from rest at ``q0``), written in the quintic Hermite basis and differenced
    over dense samples: independent of ``quintic`` and ``quintic_peaks``."""
    prev_t, prev_q = 0.0, list(q0)
    prev_v, prev_a = [0.0] * len(q0), [0.0] * len(q0)
    vmax, amax = [0.0] * len(q0), [0.0] * len(q0)
    for p in traj:
        span = p.t - prev_t
        for j in range(len(q0)):
            a, b = prev_q[j], p.positions[j]
            va, vb, aa, ab = prev_v[j], p.velocities[j], prev_a[j], p.accelerations[j]

            def q(u, a=a, b=b, va=va, vb=vb, aa=aa, ab=ab, span=span):
                return ((1 - 10 * u**3 + 15 * u**4 - 6 * u**5) * a
                        + (u - 6 * u**3 + 8 * u**4 - 3 * u**5) * span * va
                        + (u**2 - 3 * u**3 + 3 * u**4 - u**5) / 2 * span**2 * aa
                        + (u**3 - 2 * u**4 + u**5) / 2 * span**2 * ab
                        + (-4 * u**3 + 7 * u**4 - 3 * u**5) * span * vb
                        + (10 * u**3 - 15 * u**4 + 6 * u**5) * b)

            h = 1.0 / n
            for k in range(1, n):
                u = k * h
                v = (q(u + h) - q(u - h)) / (2 * h * span)
                acc = (q(u + h) - 2 * q(u) + q(u - h)) / (h * span) ** 2
                vmax[j] = max(vmax[j], abs(v))
                amax[j] = max(amax[j], abs(acc))
        prev_t, prev_q, prev_v, prev_a = p.t, p.positions, p.velocities, p.accelerations
    return vmax, amax


def test_the_quintics_peaks_are_exact():
    """``quintic_peaks`` against dense sampling of the same segments (seeded): never below
    the sampled peak, and within sampling error of it."""
    rng = random.Random(7)
    for _ in range(200):
        d, t = rng.uniform(-2, 2), rng.uniform(0.2, 3)
        v0, v1, a0, a1 = (rng.uniform(-1, 1) for _ in range(4))
        c = M.quintic(d, v0, v1, a0, a1, t)
        xs = [t * k / 4000 for k in range(4001)]
        vs = [abs(sum(i * c[i] * x ** (i - 1) for i in range(1, 6))) for x in xs]
        acs = [abs(sum(i * (i - 1) * c[i] * x ** (i - 2) for i in range(2, 6))) for x in xs]
        vp, ap = M.quintic_peaks(d, v0, v1, a0, a1, t)
        assert max(vs) - 1e-9 <= vp <= max(vs) * (1 + 1e-4) + 1e-9, (d, v0, v1, a0, a1, t)
        assert max(acs) - 1e-9 <= ap <= max(acs) * (1 + 1e-4) + 1e-9, (d, v0, v1, a0, a1, t)
        # The ends are what the segment was asked for.
        assert c[0] == 0 and sum(c[i] * t**i for i in range(6)) == pytest.approx(d)
        assert vs[0] == pytest.approx(abs(v0)) and vs[-1] == pytest.approx(abs(v1))
        assert acs[0] == pytest.approx(abs(a0)) and acs[-1] == pytest.approx(abs(a1))


@pytest.mark.parametrize("scale", [0.3, 0.5, M.max_velocity_scale()])
def test_the_timing_law_keeps_within_moveits_limits_from_rest_to_rest(scale):
    # Tuck to carry, then a descent of ten 1 cm steps on the shoulder lift: one long move
    # and the short ones the rule would run at velocity steps.
    q0 = list(M.TUCK)
    wps = [list(M.CARRY)] + [[0.3, 0.0, 0.6 + 0.01 * k, 0.0, -0.6, 0.0, 1.2, 0.0]
                             for k in range(10)]
    traj = M.timed_trajectory(q0, wps, J, scale)
    assert [p.positions for p in traj] == wps
    assert traj[-1].velocities == [0.0] * 8, "ends at rest"
    assert traj[-1].accelerations == [0.0] * 8 and all(len(p.accelerations) == 8
                                                       for p in traj)
    rule = M.segment_times(q0, wps, J, scale)
    times = [b.t - a.t for a, b in zip([M.TimedPoint(0.0, q0, [0.0] * 8, [0.0] * 8), *traj], traj,
                                       strict=False)]
    assert all(t >= r - 1e-9 for t, r in zip(times, rule, strict=True)), "never faster"
    vmax, amax = _sampled_peaks(q0, traj)
    for j, name in enumerate(J):
        assert vmax[j] <= scale * M.MOVEIT_VELOCITY[name] * 1.01, (name, vmax[j])
        assert amax[j] <= scale * M.MOVEIT_ACCELERATION[name] * 1.02, (name, amax[j])
    # Interior waypoints of the descent keep moving (the velocity is not dropped to 0), and
    # some change speed through them (an acceleration that is not 0).
    assert any(abs(v) > 0 for p in traj[1:-1] for v in p.velocities)
    assert any(abs(a) > 0 for p in traj[1:-1] for a in p.accelerations)


def test_the_largest_velocity_scale_is_the_shoulder_lifts():
    assert M.max_velocity_scale() == pytest.approx(1.0 / 1.454)


def test_the_rest_to_rest_time_is_the_timing_laws_for_one_segment():
    """Seeded moves, short (acceleration-bound), long (velocity-bound) and tiny (the rule's
    minimum): the closed form is what timed_trajectory gives."""
    rng = random.Random(3)
    for _ in range(100):
        size = rng.choice([0.01, 0.2, 2.0])
        a = [rng.uniform(-1, 1) for _ in J]
        b = [x + rng.uniform(-size, size) for x in a]
        for scale in (0.3, 0.5):
            want = M.timed_trajectory(a, [b], J, scale)[-1].t
            assert M.rest_to_rest_time(a, b, J, scale) == pytest.approx(want, rel=1e-6)


def _off_the_legs(q0, traj, n=200):
    """How far (largest joint-space distance) the quintics ``traj`` describes stray from
    the straight legs between their waypoints, sampled in the quintic Hermite basis."""
    worst = 0.0
    prev_t, prev_q = 0.0, list(q0)
    prev_v, prev_a = [0.0] * len(q0), [0.0] * len(q0)
    for p in traj:
        span = p.t - prev_t
        d = [b - a for a, b in zip(prev_q, p.positions, strict=True)]
        dd = sum(x * x for x in d) or 1.0
        for k in range(1, n):
            u = k / n
            q = [((1 - 10 * u**3 + 15 * u**4 - 6 * u**5) * a
                  + (u - 6 * u**3 + 8 * u**4 - 3 * u**5) * span * va
                  + (u**2 - 3 * u**3 + 3 * u**4 - u**5) / 2 * span**2 * aa
                  + (u**3 - 2 * u**4 + u**5) / 2 * span**2 * ab
                  + (-4 * u**3 + 7 * u**4 - 3 * u**5) * span * vb
                  + (10 * u**3 - 15 * u**4 + 6 * u**5) * b)
                 for a, b, va, vb, aa, ab in zip(prev_q, p.positions, prev_v, p.velocities,
                                                 prev_a, p.accelerations, strict=True)]
            # Distance from the leg's line through prev_q along d.
            r = [x - a for x, a in zip(q, prev_q, strict=True)]
            s = sum(x * y for x, y in zip(r, d, strict=True)) / dd
            worst = max(worst, math.dist(r, [s * x for x in d]))
        prev_t, prev_q, prev_v, prev_a = p.t, p.positions, p.velocities, p.accelerations
    return worst


def test_waypoints_passed_at_rest_keep_the_arm_on_the_straight_legs():
    """A stow path's corners (the torso down, then the arm folded: legs that agree in the
    torso's sign): passed moving, the quintics cut the corner; passed at rest (``stops``),
    every joint follows one profile and the arm stays on the legs a clearance check saw."""
    q0 = [0.386, 0.8, -0.46, 1.8, -2.2, -1.8, 1.1, -1.4]
    corner = [0.2, 0.8, -0.46, 1.8, -2.2, -1.8, 1.1, -1.4]
    wps = [corner, list(M.TUCK)]
    moving = M.timed_trajectory(q0, wps, J, 0.5)
    assert any(v != 0 for v in moving[0].velocities)
    assert _off_the_legs(q0, moving) > 0.01
    still = M.timed_trajectory(q0, wps, J, 0.5, stops=2)
    assert still[0].velocities == [0.0] * 8 and still[0].accelerations == [0.0] * 8
    assert _off_the_legs(q0, still) < 1e-9
    assert [p.positions for p in still] == wps
