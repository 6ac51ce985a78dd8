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
