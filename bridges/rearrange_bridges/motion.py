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
