"""The Fetch timing figures: the arm rule, the gripper and the base profile."""

import math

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
    """The largest |velocity| and |acceleration| per joint of the cubics ``traj`` describes
    (from rest at ``q0``), by differencing dense samples: independent of ``cubic_peaks``."""
    prev_t, prev_q, prev_v = 0.0, list(q0), [0.0] * len(q0)
    vmax, amax = [0.0] * len(q0), [0.0] * len(q0)
    for p in traj:
        span = p.t - prev_t
        for j in range(len(q0)):
            a, b, va, vb = prev_q[j], p.positions[j], prev_v[j], p.velocities[j]

            def q(u, a=a, b=b, va=va, vb=vb, span=span):
                return ((2 * u**3 - 3 * u**2 + 1) * a + (u**3 - 2 * u**2 + u) * span * va
                        + (-2 * u**3 + 3 * u**2) * b + (u**3 - u**2) * span * vb)

            h = 1.0 / n
            for k in range(1, n):
                u = k * h
                v = (q(u + h) - q(u - h)) / (2 * h * span)
                acc = (q(u + h) - 2 * q(u) + q(u - h)) / (h * span) ** 2
                vmax[j] = max(vmax[j], abs(v))
                amax[j] = max(amax[j], abs(acc))
        prev_t, prev_q, prev_v = p.t, p.positions, p.velocities
    return vmax, amax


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
    rule = M.segment_times(q0, wps, J, scale)
    times = [b.t - a.t for a, b in zip([M.TimedPoint(0.0, q0, [0.0] * 8), *traj], traj,
                                       strict=False)]
    assert all(t >= r - 1e-9 for t, r in zip(times, rule, strict=True)), "never faster"
    vmax, amax = _sampled_peaks(q0, traj)
    for j, name in enumerate(J):
        assert vmax[j] <= scale * M.MOVEIT_VELOCITY[name] * 1.01, (name, vmax[j])
        assert amax[j] <= scale * M.MOVEIT_ACCELERATION[name] * 1.02, (name, amax[j])
    # Interior waypoints of the descent keep moving (the velocity is not dropped to 0).
    assert any(abs(v) > 0 for p in traj[1:-1] for v in p.velocities)


def test_the_largest_velocity_scale_is_the_shoulder_lifts():
    assert M.max_velocity_scale() == pytest.approx(1.0 / 1.454)
