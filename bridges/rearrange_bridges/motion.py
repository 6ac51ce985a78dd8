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
from collections.abc import Callable, Mapping, Sequence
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

#: The torso's joint: a view-clearing stow leaves it where it is (``view_clearing``).
TORSO = "torso_lift_joint"


def view_clearing(rest: Sequence[float], here: Sequence[float],
                  joints: Sequence[str]) -> list[float]:
    """Where the arm goes to clear the head camera's view: the stow pose ``rest`` (tuck or
    carry) for the seven arm joints, the torso kept where it is (``here``). The Fetch's own
    tuck moves the arm's planning group only (``fetch_teleop/scripts/tuck_arm.py``,
    ``fetch_gazebo``'s demo: ``moveToJointPosition`` over the seven arm joints), and the head
    camera rides on the torso, so the folded arm is out of its view at any torso height;
    lowering the torso for a look and raising it for the next grasp cost ~3.4 s each way at
    the torso's 0.1 m/s. Driving is another matter: the stow before a drive is the whole pose,
    torso down, as the demo lowers it before moving."""
    out = list(rest)
    if TORSO in joints:
        k = list(joints).index(TORSO)
        out[k] = here[k]
    return out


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
    """One waypoint of a trajectory the controller interpolates as a quintic: time from the
    start (s), positions, velocities and accelerations."""

    t: float
    positions: list[float]
    velocities: list[float]
    accelerations: list[float]


def quintic(d: float, v0: float, v1: float, a0: float, a1: float,
            t: float) -> tuple[float, float, float, float, float, float]:
    """The coefficients ``c0..c5`` of the quintic that covers ``d`` in ``t`` from velocity
    ``v0`` and acceleration ``a0`` to ``v1`` and ``a1`` (position ``sum c_i tau^i``, from
    0): the spline robot_controllers' sampler follows between two points that carry
    accelerations (``trajectory_spline_sampler.h``, ``QuinticSpline``)."""
    t2, t3, t4, t5 = t * t, t ** 3, t ** 4, t ** 5
    return (0.0, v0, 0.5 * a0,
            (20 * d - 3 * a0 * t2 + a1 * t2 - 12 * v0 * t - 8 * v1 * t) / (2 * t3),
            (-30 * d + 3 * a0 * t2 - 2 * a1 * t2 + 16 * v0 * t + 14 * v1 * t) / (2 * t4),
            (12 * d - a0 * t2 + a1 * t2 - 6 * v0 * t - 6 * v1 * t) / (2 * t5))


def _roots_in(f: Callable[[float], float], cuts: list[float]) -> list[float]:
    """The roots of ``f`` on the pieces between consecutive ``cuts``, on each of which it is
    monotone (bisection, to float precision)."""
    out = []
    for lo, hi in zip(cuts, cuts[1:], strict=False):
        flo, fhi = f(lo), f(hi)
        if flo == 0:
            out.append(lo)
        if flo * fhi >= 0:
            continue
        for _ in range(80):
            mid = 0.5 * (lo + hi)
            if (f(mid) < 0) == (flo < 0):
                lo, flo = mid, f(mid)
            else:
                hi = mid
        out.append(0.5 * (lo + hi))
    return out


def quintic_peaks(d: float, v0: float, v1: float, a0: float, a1: float,
                  t: float) -> tuple[float, float]:
    """The largest |velocity| and |acceleration| of that quintic (``quintic``) over the
    segment, exactly: the acceleration peaks at an end or where the jerk (a quadratic) is
    zero; the velocity at an end or where the acceleration is zero, found on the pieces
    between the jerk's zeros, where the acceleration is monotone."""
    c = quintic(d, v0, v1, a0, a1, t)

    def vel(x: float) -> float:
        return c[1] + 2 * c[2] * x + 3 * c[3] * x * x + 4 * c[4] * x ** 3 + 5 * c[5] * x ** 4

    def acc(x: float) -> float:
        return 2 * c[2] + 6 * c[3] * x + 12 * c[4] * x * x + 20 * c[5] * x ** 3

    # Jerk 6 c3 + 24 c4 x + 60 c5 x^2: its zeros inside the segment.
    qa, qb, qc = 60 * c[5], 24 * c[4], 6 * c[3]
    zeros: list[float] = []
    if abs(qa) > 1e-12:
        disc = qb * qb - 4 * qa * qc
        if disc >= 0:
            r = math.sqrt(disc)
            zeros = [(-qb - r) / (2 * qa), (-qb + r) / (2 * qa)]
    elif abs(qb) > 1e-12:
        zeros = [-qc / qb]
    cuts = [0.0, *sorted(z for z in zeros if 0 < z < t), t]
    amax = max(abs(acc(x)) for x in cuts)
    vmax = max(abs(vel(x)) for x in [0.0, t, *_roots_in(acc, cuts)])
    return vmax, amax


#: A quintic from rest to rest (accelerations 0 at both ends) covering ``d`` in ``t`` peaks
#: at these multiples of ``d / t`` in velocity and of ``d / t**2`` in acceleration.
REST_TO_REST_VELOCITY = 1.875
REST_TO_REST_ACCELERATION = 10 / math.sqrt(3)


def rest_to_rest_time(a: Sequence[float], b: Sequence[float], joints: Sequence[str],
                      scale: float, timing: Mapping[str, float] = JOINT_VELOCITY,
                      velocity: Mapping[str, float] = MOVEIT_VELOCITY,
                      acceleration: Mapping[str, float] = MOVEIT_ACCELERATION) -> float:
    """How long ``timed_trajectory`` takes from rest at ``a`` to rest at ``b`` (one
    segment), in closed form: the timing rule's time, or the quintic's time at the
    slowest joint's velocity or acceleration limit if longer. A straight move never takes
    longer than the same move split in two, as ``body.clear_path`` needs of a cost."""
    t = segment_times(a, [b], joints, scale, timing)[0]
    try:
        need = max(max(REST_TO_REST_VELOCITY * abs(y - x) / (scale * velocity[j]),
                       math.sqrt(REST_TO_REST_ACCELERATION * abs(y - x)
                                 / (scale * acceleration[j])))
                   for x, y, j in zip(a, b, joints, strict=True))
    except KeyError as e:
        raise ValueError(f"no MoveIt limit for joint {e.args[0]!r}") from None
    # (timed_trajectory lengthens a segment by 0.1 % beyond the limit it meets.)
    return max(t, need * 1.001) if need > t * (1 + 1e-9) else t


def timed_trajectory(q0: Sequence[float], waypoints: Sequence[Sequence[float]],
                     joints: Sequence[str], scale: float,
                     timing: Mapping[str, float] = JOINT_VELOCITY,
                     velocity: Mapping[str, float] = MOVEIT_VELOCITY,
                     acceleration: Mapping[str, float] = MOVEIT_ACCELERATION,
                     stops: int = 0) -> list[TimedPoint]:
    """The waypoints as a trajectory with velocities and accelerations, from rest at ``q0``
    to rest at the last, that the controller follows as quintics (continuous acceleration)
    within ``scale`` of the MoveIt limits (``velocity``, ``acceleration``). Each segment
    starts at the protocol's timing rule (``segment_times`` at ``timing``); the velocity at
    an interior waypoint is the mean of its two segments' where they agree in sign, else 0
    (no overshoot), and its acceleration the change of velocity across it where it keeps
    moving, else 0; a segment whose quintic would exceed a limit (``quintic_peaks``) is
    lengthened until none does. The result is never faster than the timing rule.

    The first ``stops`` waypoints are passed at rest (velocity and acceleration 0): a
    quintic from rest to rest moves every joint on one profile, so the arm keeps to the
    straight joint-space line between them, as a path checked leg by leg for clearance
    (``body.clear_path``) needs; through a moving waypoint it would cut the corner."""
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
                v.append((a + b) / 2 if a * b > 0 and k > stops else 0.0)
            out.append(v)
        out.append([0.0] * len(joints))
        return out

    def accelerations(vs: list[list[float]]) -> list[list[float]]:
        out = [[0.0] * len(joints)]
        for k in range(1, n):
            span = times[k - 1] + times[k]
            out.append([(vs[k + 1][j] - vs[k - 1][j]) / span if vs[k][j] != 0 else 0.0
                        for j in range(len(joints))])
        out.append([0.0] * len(joints))
        return out

    for _ in range(100):
        vs = velocities()
        accs = accelerations(vs)
        stretched = False
        for k in range(n):
            worst = 1.0
            for j in range(len(joints)):
                d = pts[k + 1][j] - pts[k][j]
                vp, ap = quintic_peaks(d, vs[k][j], vs[k + 1][j], accs[k][j], accs[k + 1][j],
                                       times[k])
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
        out.append(TimedPoint(t, pts[k + 1], vs[k + 1], accs[k + 1]))
    return out
