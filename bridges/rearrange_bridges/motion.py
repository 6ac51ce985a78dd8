"""How long a Fetch takes to move, from its published figures, for bridges that time motions.

* Arm: the timing rule of docs/PROTOCOL.md ("Arm motions"): segment k of a phase (waypoint
  k-1 to k, the first from the arm's current joint state) lasts
  ``max_j |q_k[j] - q_(k-1)[j]| / (scale * v_j)``, at least ``MIN_SEGMENT_S``, with ``v_j``
  the joint's URDF velocity limit (``JOINT_VELOCITY``, the Fetch's).
* Gripper: each finger travels at its URDF limit (0.05 m/s), so a full 10 cm open or close
  takes 1 s.
* Base: a trapezoidal speed profile at the Fetch's typical limits (1.0 m/s, 0.35 m/s^2),
  plus turning in place at 1.5 rad/s for the heading change.

The real bridge uses the arm rule for ``time_from_start``; the mock sleeps these durations
(times its time scale).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

#: URDF velocity limits of the Fetch's torso and arm joints (m/s or rad/s).
JOINT_VELOCITY = {
    "torso_lift_joint": 0.1,
    "shoulder_pan_joint": 1.256,
    "shoulder_lift_joint": 1.454,
    "upperarm_roll_joint": 1.571,
    "elbow_flex_joint": 1.521,
    "forearm_roll_joint": 1.571,
    "wrist_flex_joint": 2.268,
    "wrist_roll_joint": 2.268,
}

#: The Fetch's tuck pose for [torso, 7 arm joints]: where the arm starts and rests.
TUCK = [0.05, 1.32, 1.40, -0.2, 1.72, 0.0, 1.66, 0.0]
#: Where the arm is carried with an object in the gripper: out of the head camera's view
#: of the table, the object held high and close.
CARRY = [0.30, 1.32, 0.70, 0.0, -2.0, 0.0, -0.57, 0.0]

MIN_SEGMENT_S = 0.1
FINGER_VELOCITY = 0.05  # m/s per finger
BASE_SPEED = 1.0  # m/s
BASE_ACCEL = 0.35  # m/s^2
BASE_TURN = 1.5  # rad/s


def segment_times(q0: Sequence[float], waypoints: Sequence[Sequence[float]],
                  joints: Sequence[str], scale: float = 1.0,
                  limits: Mapping[str, float] = JOINT_VELOCITY) -> list[float]:
    """The duration of each segment of one phase, by the timing rule, at ``limits`` (the
    Fetch's by default; the ROS bridge passes the ones its URDF gives). Unknown joint names
    are refused (a motion for another robot)."""
    if not 0 < scale <= 1:
        raise ValueError(f"velocity scale must be in (0, 1], got {scale}")
    try:
        v = [limits[j] for j in joints]
    except KeyError as e:
        raise ValueError(f"no velocity limit for joint {e.args[0]!r}") from None
    out = []
    prev = list(q0)
    for q in waypoints:
        d = max(abs(a - b) / (scale * vj) for a, b, vj in zip(q, prev, v, strict=True))
        out.append(max(d, MIN_SEGMENT_S))
        prev = list(q)
    return out


def gripper_time(from_width: float, to_width: float) -> float:
    """Seconds for the fingers to go from one gap to another (each finger moves half)."""
    return max(abs(to_width - from_width) / 2 / FINGER_VELOCITY, MIN_SEGMENT_S)


def base_time(length: float, turn: float, speed: float = BASE_SPEED,
              accel: float = BASE_ACCEL, turn_rate: float = BASE_TURN) -> float:
    """Seconds to drive ``length`` m (from rest to rest) and turn ``turn`` rad."""
    length, turn = abs(length), abs(turn)
    if length * accel >= speed * speed:  # reaches full speed
        drive = length / speed + speed / accel
    else:
        drive = 2 * math.sqrt(length / accel)
    return drive + turn / turn_rate


#: MoveIt's joint limits for the Fetch (``fetch_moveit_config/config/joint_limits.yaml``):
#: what a trajectory the robot is sent keeps within. Lower than the URDF's velocity limits
#: for the shoulder lift (1.0 against 1.454) and the elbow (1.5 against 1.521).
MOVEIT_VELOCITY = {
    "torso_lift_joint": 0.1,
    "shoulder_pan_joint": 1.256,
    "shoulder_lift_joint": 1.0,
    "upperarm_roll_joint": 1.57,
    "elbow_flex_joint": 1.5,
    "forearm_roll_joint": 1.57,
    "wrist_flex_joint": 2.26,
    "wrist_roll_joint": 2.26,
}
MOVEIT_ACCELERATION = {
    "torso_lift_joint": 0.5,
    "shoulder_pan_joint": 1.5,
    "shoulder_lift_joint": 1.0,
    "upperarm_roll_joint": 1.5,
    "elbow_flex_joint": 1.5,
    "forearm_roll_joint": 1.5,
    "wrist_flex_joint": 2.5,
    "wrist_roll_joint": 2.5,
}


def max_velocity_scale(timing: Mapping[str, float] = JOINT_VELOCITY,
                       limits: Mapping[str, float] = MOVEIT_VELOCITY) -> float:
    """The largest velocity scale at which the timing rule (at ``timing``'s velocities)
    keeps every joint within ``limits``: the smallest ratio of the two."""
    return min(limits[j] / timing[j] for j in timing if j in limits)


@dataclass(frozen=True)
class TimedPoint:
    """One waypoint of a trajectory the controller interpolates as a cubic: time from the
    start (s), positions and velocities."""

    t: float
    positions: list[float]
    velocities: list[float]


def cubic_peaks(d: float, v0: float, v1: float, t: float) -> tuple[float, float]:
    """The largest |velocity| and |acceleration| of the cubic that covers ``d`` in ``t``
    from velocity ``v0`` to ``v1``: the acceleration is linear in time (largest at an end),
    the velocity quadratic (largest at an end or at its vertex)."""
    a0 = (6 * d - t * (4 * v0 + 2 * v1)) / (t * t)
    a1 = (-6 * d + t * (2 * v0 + 4 * v1)) / (t * t)
    jerk = (a1 - a0) / t
    vmax = max(abs(v0), abs(v1))
    if jerk != 0:
        tv = -a0 / jerk
        if 0 < tv < t:
            vmax = max(vmax, abs(v0 + a0 * tv + 0.5 * jerk * tv * tv))
    return vmax, max(abs(a0), abs(a1))


def timed_trajectory(q0: Sequence[float], waypoints: Sequence[Sequence[float]],
                     joints: Sequence[str], scale: float,
                     timing: Mapping[str, float] = JOINT_VELOCITY,
                     velocity: Mapping[str, float] = MOVEIT_VELOCITY,
                     acceleration: Mapping[str, float] = MOVEIT_ACCELERATION
                     ) -> list[TimedPoint]:
    """The waypoints as a trajectory with velocities, from rest at ``q0`` to rest at the
    last, that the controller follows as cubics within ``scale`` of the MoveIt limits
    (``velocity``, ``acceleration``). Each segment starts at the protocol's timing rule
    (``segment_times`` at ``timing``); the velocity at an interior waypoint is the mean of
    its two segments' where they agree in sign, else 0 (no overshoot); a segment whose cubic
    would exceed a limit is lengthened until none does. The result is never faster than
    the timing rule."""
    base = segment_times(q0, waypoints, joints, scale, timing)
    try:
        vlim = [scale * velocity[j] for j in joints]
        alim = [scale * acceleration[j] for j in joints]
    except KeyError as e:
        raise ValueError(f"no MoveIt limit for joint {e.args[0]!r}") from None
    pts = [list(q0), *[list(q) for q in waypoints]]
    times = list(base)
    n = len(times)

    def velocities() -> list[list[float]]:
        out = [[0.0] * len(joints)]
        for k in range(1, n):
            v = []
            for j in range(len(joints)):
                a = (pts[k][j] - pts[k - 1][j]) / times[k - 1]
                b = (pts[k + 1][j] - pts[k][j]) / times[k]
                v.append((a + b) / 2 if a * b > 0 else 0.0)
            out.append(v)
        out.append([0.0] * len(joints))
        return out

    for _ in range(100):
        vs = velocities()
        stretched = False
        for k in range(n):
            worst = 1.0
            for j in range(len(joints)):
                d = pts[k + 1][j] - pts[k][j]
                vp, ap = cubic_peaks(d, vs[k][j], vs[k + 1][j], times[k])
                worst = max(worst, vp / vlim[j], math.sqrt(ap / alim[j]))
            if worst > 1.0 + 1e-9:
                times[k] *= worst * 1.001
                stretched = True
        if not stretched:
            break
    else:
        raise ValueError("the timing law did not settle within the joint limits")
    out, t = [], 0.0
    for k in range(n):
        t += times[k]
        out.append(TimedPoint(t, pts[k + 1], vs[k + 1]))
    return out
