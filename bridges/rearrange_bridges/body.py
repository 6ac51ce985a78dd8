"""The Fetch's body as both simulators see it, written once: where the head points for a
target, what one image of the head camera takes in of the world, and where ``move_base``
stops for a goal.

The ROS-side simulator (``ros/sim.py``) and the mock Fetch (``mock_fetch.py``) are two
stand-ins for the same robot; a test that passes against one and would fail on the robot
because the other is kinder is the failure #29 is about. So the geometry they share lives
here: the camera's pose from forward kinematics of the URDF (``fk``) through the torso and
head joints to ``head_camera_rgb_optical_frame``; the arm's links as the capsules that hide
what lies behind them; the objects (and the held one) as upright cylinders; and move_base's
arrival anywhere inside its goal tolerance (``fetch_navigation/config/move_base.yaml``). What
the camera then sees of that view is ``perception``'s.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from . import perception as V
from .fk import Chain, Mat, compose, planar
from .world import Table, World, closest_edge, dist

OPTICAL_FRAME = "head_camera_rgb_optical_frame"
HEAD_JOINTS = ("head_pan_joint", "head_tilt_joint")
#: The head joints' limits (rad), the URDF's.
HEAD_PAN = (-1.57, 1.57)
HEAD_TILT = (-0.76, 1.45)
#: How long the head takes to turn to a new target (s, robot time).
POINT_HEAD_S = 0.3
#: The height (m) the head's pan/tilt solution assumes for the camera: the head's offset
#: from the base centre and the torso's travel are neglected in aiming (the image is then
#: taken from where forward kinematics puts the camera).
HEAD_AIM_HEIGHT = 1.1
#: The arm's links as capsules of this radius around the chain from the shoulder on (m).
ARM_RADIUS = 0.06
#: move_base's goal tolerance (fetch_navigation's move_base.yaml: xy_goal_tolerance,
#: yaw_goal_tolerance): it declares success anywhere inside it.
XY_GOAL_TOLERANCE = 0.1
YAW_GOAL_TOLERANCE = 0.1


def aim_head(robot: Mapping[str, float], point: Iterable[float]) -> list[float]:
    """The head's ``[pan, tilt]`` for a base at ``robot`` (x, y, yaw) looking at ``point``
    (x, y, z in ``map``), within the joints' limits."""
    x, y, z = point
    dx, dy = x - robot["x"], y - robot["y"]
    pan = math.remainder(math.atan2(dy, dx) - robot["yaw"], math.tau)
    tilt = math.atan2(HEAD_AIM_HEIGHT - z, math.hypot(dx, dy))
    return [min(max(pan, HEAD_PAN[0]), HEAD_PAN[1]), min(max(tilt, HEAD_TILT[0]), HEAD_TILT[1])]


@dataclass(frozen=True)
class View:
    """What one image takes in, all in ``map``: the camera, each visible tag's point (on top
    of its object), the bodies that can hide one (the objects and the held one), the arm's
    polyline from the shoulder to the gripper, and the optical frame's pose."""

    camera: V.CameraPose
    tags: dict[str, V.Vec3]
    bodies: list[V.Cylinder]
    arm: list[V.Vec3]
    optical: Mat


class Body:
    """The robot's kinematics for views: the arm chain (base to gripper) and the camera
    chain (base to the optical frame), both read from the URDF."""

    def __init__(self, chain: Chain | None = None, camera_chain: Chain | None = None):
        self.chain = chain or Chain.fetch()
        self.camera_chain = camera_chain or Chain.fetch(tip=OPTICAL_FRAME)

    def camera_in_base(self, q: Mapping[str, float], head: list[float]) -> Mat:
        """The optical frame in ``base_link`` for the torso and arm joints ``q`` and the
        head at ``head`` (pan, tilt)."""
        return self.camera_chain.tip({**q, HEAD_JOINTS[0]: head[0], HEAD_JOINTS[1]: head[1]})

    def view(self, world: World, q: Mapping[str, float], head: list[float],
             object_height: float, hidden: Iterable[str] = ()) -> View:
        """One image's view of ``world`` with the arm at ``q`` and the head at ``head``, each
        object ``object_height`` tall unless the world gives it a height of its own; objects
        in ``hidden`` carry no visible tag (a fault) but still hide others."""
        r = world.robot
        base = planar(r["x"], r["y"], r["yaw"])
        optical = compose(base, self.camera_in_base(q, head))
        z0 = world.table.height
        rad = world.radius
        gone = set(hidden)

        def top(n: str) -> float:
            return z0 + world.height_of(n, object_height)

        tags = {n: (p[0], p[1], top(n)) for n, p in world.objects.items() if n not in gone}
        bodies = [V.Cylinder(n, p[0], p[1], rad, z0, top(n)) for n, p in world.objects.items()]
        # The arm from the shoulder to the gripper (the torso below the camera cannot hide
        # the table from it).
        arm = self.chain.links_from("shoulder_pan_joint", q, base)
        if world.holding is not None:
            gx, gy, gz = arm[-1]
            h = world.height_of(world.holding, object_height)
            bodies.append(V.Cylinder(world.holding, gx, gy, rad, gz - h, gz))
        return View(V.CameraPose.of_optical_frame(optical), tags, bodies, arm, optical)


def arrival(world: World, here: tuple[float, float], x: float, y: float, yaw: float,
            tolerance: tuple[float, float], rng: random.Random) -> dict[str, float]:
    """Where move_base stops for a goal at ``(x, y, yaw)`` from ``here``: anywhere inside
    its goal ``tolerance`` (xy m, yaw rad), not on the goal. Along the table's edge the error
    is either way; across it, only away from the table (the local planner keeps the
    inflated costmap's distance from it). A goal already within tolerance is a turn in
    place. ``(0, 0)`` arrives on the goal."""
    xy, yaw_tol = tolerance
    if dist(here, (x, y)) <= xy:
        x, y = here
    elif xy > 0:
        t = world.table
        edge, _, _ = closest_edge(t.width, t.depth, t.to_table((x, y)))
        tx, ty = {"bottom": (1, 0), "top": (1, 0), "left": (0, 1), "right": (0, 1)}[edge]
        nx, ny = {"bottom": (0, -1), "top": (0, 1), "left": (-1, 0), "right": (1, 0)}[edge]
        along = rng.uniform(-xy, xy)
        out = rng.uniform(0.0, xy / 3)
        k = min(1.0, xy / max(math.hypot(along, out), 1e-12))
        c, s_ = math.cos(t.yaw), math.sin(t.yaw)
        dx, dy = k * (along * tx + out * nx), k * (along * ty + out * ny)
        x, y = x + c * dx - s_ * dy, y + s_ * dx + c * dy
    yaw = math.remainder(yaw + rng.uniform(-yaw_tol, yaw_tol), math.tau)
    return {"x": x, "y": y, "yaw": yaw}


Pose2 = tuple[float, float, float]


def compose2(a: Pose2, b: Pose2) -> Pose2:
    """Pose ``b`` (given in frame ``a``) in ``a``'s parent."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return (a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1],
            math.remainder(a[2] + b[2], math.tau))


def inverse2(a: Pose2) -> Pose2:
    c, s = math.cos(a[2]), math.sin(a[2])
    return (-c * a[0] - s * a[1], s * a[0] - c * a[1], -a[2])


@dataclass
class Localiser:
    """Where the robot believes its base is, as a Fetch's navigation stack makes it: the
    base driver integrates wheel odometry into ``odom -> base_link`` (it drifts with every
    drive), and AMCL (``fetch_navigation/config/amcl.yaml``) corrects ``map -> odom`` in a
    jump whenever the base has moved ``update_min_d`` (0.1 m) or turned ``update_min_a``
    (0.25 rad) since its last update, to within its own error of the truth. So the estimate
    ``map -> base_link`` is the truth plus an error of centimetres that changes only when
    the base moves: at rest, nothing moves it.

    The error figures are this simulator's (``docs/SIMULATOR.md``): the odometry's drift per
    metre and per radian, and AMCL's error after an update (1 sigma, per axis and in yaw).
    All zero: the estimate is the truth."""

    sigma_xy: float = 0.005
    sigma_yaw: float = 0.005
    drift_per_m: float = 0.01
    yaw_drift_per_rad: float = 0.01
    yaw_drift_per_m: float = 0.005
    update_min_d: float = 0.1
    update_min_a: float = 0.25

    def __post_init__(self) -> None:
        self.map_odom: Pose2 = (0.0, 0.0, 0.0)
        self.odom: Pose2 | None = None  # odom -> base_link, from the first pose on

    def start(self, truth: Mapping[str, float]) -> None:
        self.odom = (truth["x"], truth["y"], truth["yaw"])
        self.map_odom = (0.0, 0.0, 0.0)

    def estimate(self) -> Pose2:
        assert self.odom is not None, "start() first"
        return compose2(self.map_odom, self.odom)

    def moved(self, old: Mapping[str, float], new: Mapping[str, float], walked_m: float,
              rng: random.Random, turned_rad: float = 0.0) -> bool:
        """The base went from ``old`` to ``new`` (true poses) along a path of ``walked_m``,
        turning ``turned_rad`` in all (at least the net change of heading); True when AMCL
        corrected ``map -> odom`` on the way (a jump)."""
        assert self.odom is not None, "start() first"
        a = (old["x"], old["y"], old["yaw"])
        b = (new["x"], new["y"], new["yaw"])
        step = compose2(inverse2(a), b)  # the true motion, in the old base frame
        turned = max(abs(step[2]), turned_rad)
        # The wheels' measure of that motion, off by a few per cent of it.
        k = 1.0 + rng.gauss(0.0, self.drift_per_m)
        dyaw = rng.gauss(0.0, self.yaw_drift_per_rad * turned + self.yaw_drift_per_m * walked_m)
        self.odom = compose2(self.odom, (step[0] * k, step[1] * k, step[2] + dyaw))
        if walked_m < self.update_min_d and turned < self.update_min_a:
            return False
        # AMCL's update: the estimate lands within its error of the truth; the jump is in
        # map -> odom (odom -> base_link stays continuous, as the base driver's is).
        err = (rng.gauss(0.0, self.sigma_xy), rng.gauss(0.0, self.sigma_xy),
               rng.gauss(0.0, self.sigma_yaw))
        believed = (b[0] + err[0], b[1] + err[1], math.remainder(b[2] + err[2], math.tau))
        self.map_odom = compose2(believed, inverse2(self.odom))
        return True


@dataclass(frozen=True)
class KeepOut:
    """Where the arm must not go while it stows, or leaves a stow pose for a motion over the
    table: the table (``map``) from its top down to the floor, grown by ``margin_m`` (the
    links' thickness and the base pose estimate's error). The Fetch's own tuck
    (``fetch_teleop/scripts/tuck_arm.py``) plans around a keep-out box for the same
    reason."""

    table: Table
    margin_m: float = 0.06

    def hit(self, points: list[tuple[float, float, float]]) -> tuple[float, float, float] | None:
        """The first point of the polyline ``points`` (``map``, sampled every 2 cm along it)
        inside the keep-out, or None."""
        m, t = self.margin_m, self.table
        for p in along(points):
            x, y = t.to_table((p[0], p[1]))
            if -m <= x <= t.width + m and -m <= y <= t.depth + m and p[2] <= t.height + m:
                return p
        return None


#: The joint groups a stow may move one after another (torso, pan, lift, the rest), in the
#: Fetch's arm order.
STOW_GROUPS = (("torso_lift_joint",), ("shoulder_pan_joint",), ("shoulder_lift_joint",),
               ("upperarm_roll_joint", "elbow_flex_joint", "forearm_roll_joint",
                "wrist_flex_joint", "wrist_roll_joint"))


def clear_path(chain: Chain, joints: list[str], here: list[float], rest: list[float],
               keep_out: KeepOut, base: Mat, samples: int = 40,
               via: Sequence[Sequence[float]] = ()) -> list[list[float]] | None:
    """Waypoints from ``here`` to ``rest`` whose straight joint-space legs keep every link
    out of ``keep_out`` (each leg sampled ``samples`` times), for a base at ``base`` (its
    pose in ``map``): the direct move when it is
    clear, else the joint groups (``STOW_GROUPS``) moved one after another in the first
    order that is clear; else by way of the first pose of ``via`` (such as the carry pose,
    the arm high and folded) that both halves reach so. None when none does. Used for the
    stows (to the tuck or carry pose) and for the way out of them to a motion's first
    waypoint over the table."""
    import itertools

    def clear(a: list[float], b: list[float]) -> bool:
        for k in range(samples + 1):
            u = k / samples
            q = dict(zip(joints, [x + (y - x) * u for x, y in zip(a, b, strict=True)],
                         strict=True))
            if keep_out.hit(chain.links_from("shoulder_pan_joint", q, base)) is not None:
                return False
        return True

    if clear(here, rest):
        return [list(rest)]
    index = {j: i for i, j in enumerate(joints)}
    groups = [g for g in STOW_GROUPS if all(j in index for j in g)]
    for order in itertools.permutations(groups):
        path, at = [], list(here)
        for g in order:
            nxt = list(at)
            for j in g:
                nxt[index[j]] = rest[index[j]]
            if nxt != at:
                if not clear(at, nxt):
                    break
                path.append(nxt)
                at = nxt
        else:
            if at == list(rest):
                return path
    for v in via:
        first = clear_path(chain, joints, here, list(v), keep_out, base, samples)
        second = first and clear_path(chain, joints, list(v), rest, keep_out, base, samples)
        if first and second:
            return [*first, *second]
    return None


#: The table's top slab (m): what a link passing through it would hit.
TABLE_TOP_THICKNESS = 0.03
#: The arm's links as capsules of this radius for contact with the table (m).
LINK_RADIUS = 0.04


def table_hit(world: World, points: list[tuple[float, float, float]]
              ) -> tuple[float, float, float] | None:
    """The first point of the arm's polyline ``points`` (``map``, sampled every 2 cm) whose
    link capsule (``LINK_RADIUS``) touches the table's top slab, or None."""
    t = world.table
    r = LINK_RADIUS
    for p in along(points):
        x, y = t.to_table((p[0], p[1]))
        if (-r <= x <= t.width + r and -r <= y <= t.depth + r
                and t.height - TABLE_TOP_THICKNESS - r <= p[2] <= t.height + r):
            return p
    return None


def along(points: Sequence[tuple[float, float, float]],
          step: float = 0.02) -> Iterable[tuple[float, float, float]]:
    """Points along the polyline ``points``, at most ``step`` apart, its corners included."""
    for a, b in zip(points, points[1:], strict=False):
        n = max(1, int(math.dist(a, b) / step))
        for k in range(n + 1):
            u = k / n
            yield (a[0] + (b[0] - a[0]) * u, a[1] + (b[1] - a[1]) * u,
                   a[2] + (b[2] - a[2]) * u)
