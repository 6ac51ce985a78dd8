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

import heapq
import itertools
import math
import random
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

from . import perception as V
from .fk import Box, Chain, Cylinder, Mat, apply, compose, inverse, planar
from .world import Table, World, closest_edge, dist

OPTICAL_FRAME = "head_camera_rgb_optical_frame"
HEAD_JOINTS = ("head_pan_joint", "head_tilt_joint")
#: The head joints' limits (rad), the URDF's.
HEAD_PAN = (-1.57, 1.57)
HEAD_TILT = (-0.76, 1.45)
#: How long the head takes to turn to a new target (s, robot time).
POINT_HEAD_S = 0.3
#: The arm's links as capsules of this radius around the chain from the shoulder on (m).
ARM_RADIUS = 0.06
#: move_base's goal tolerance (fetch_navigation's move_base.yaml: xy_goal_tolerance,
#: yaw_goal_tolerance): it declares success anywhere inside it.
XY_GOAL_TOLERANCE = 0.1
YAW_GOAL_TOLERANCE = 0.1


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

    def aim(self, robot: Mapping[str, float], q: Mapping[str, float],
            point: Iterable[float]) -> list[float]:
        """The head's ``[pan, tilt]`` for a base at ``robot`` (x, y, yaw) with the torso at
        ``q`` looking at ``point`` (x, y, z in ``map``), within the joints' limits, solved as
        the head controller solves it (``robot_controllers``' point_head: the pan from the
        target in the pan joint's frame, then the tilt in the tilt joint's frame at that pan,
        both from the forward kinematics, so the torso's height counts)."""
        p = apply(inverse(planar(robot["x"], robot["y"], robot["yaw"])), tuple(point))
        at = {**q, HEAD_JOINTS[0]: 0.0, HEAD_JOINTS[1]: 0.0}
        pan_frame = self.camera_chain.frames(at)[self.camera_chain.index[HEAD_JOINTS[0]]]
        x, y, _ = apply(inverse(pan_frame), p)
        pan = min(max(math.atan2(y, x), HEAD_PAN[0]), HEAD_PAN[1])
        at[HEAD_JOINTS[0]] = pan
        tilt_frame = self.camera_chain.frames(at)[self.camera_chain.index[HEAD_JOINTS[1]]]
        x, _, z = apply(inverse(tilt_frame), p)
        tilt = min(max(math.atan2(-z, x), HEAD_TILT[0]), HEAD_TILT[1])
        return [pan, tilt]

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


def gripper_in_world(chain: Chain, q: Mapping[str, float],
                     base: Mapping[str, float]) -> tuple[float, float, float]:
    """Where ``gripper_link`` is in the world for the joints ``q`` and the base at ``base``
    (x, y, yaw): the arm's forward kinematics, which both simulators grasp and place by."""
    return apply(planar(base["x"], base["y"], base["yaw"]), chain.tip_position(q))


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


#: The arm's links are the chain's from this joint on; the torso is this joint's link; the
#: links from the elbow on are kept clear of it (the shoulder's stand on it).
ARM_FROM = "shoulder_pan_joint"
TORSO = "torso_lift_joint"
CLEAR_OF_TORSO_FROM = "elbow_flex_joint"


@dataclass(frozen=True)
class KeepOut:
    """Where the arm must not go while it stows, or leaves a stow pose for a motion over the
    table: the table (``map``) from its top down to the floor, grown by ``margin_m`` (the
    links' thickness and the base pose estimate's error); and the robot's own body, grown by
    ``self_margin_m`` (the links' thickness; its pose is exact): the base (``body``, in
    ``base_link``: the URDF's collision cylinder) and the torso (``torso``, the URDF's
    collision box in its own moving frame). The Fetch's own tuck
    (``fetch_teleop/scripts/tuck_arm.py``) plans with MoveIt, which keeps the arm out of the
    robot's body, around a keep-out box for the same reason."""

    table: Table
    margin_m: float = 0.06
    body: Cylinder | None = None
    torso: Box | None = None
    self_margin_m: float = 0.05

    @classmethod
    def of(cls, chain: Chain, table: Table, margin_m: float = 0.06) -> KeepOut:
        """The keep-out of ``table`` and of the robot ``chain`` describes (its base and its
        torso, where its URDF gives them shapes)."""
        return cls(table, margin_m, chain.base_body, chain.boxes.get(TORSO))

    def arm_hit(self, chain: Chain, q: Mapping[str, float],
                base: Mat) -> tuple[float, float, float] | None:
        """Where the arm at joints ``q``, its base at ``base`` (``map``), first enters the
        keep-out, or None: its links from ``ARM_FROM`` on against the table and the base,
        from ``CLEAR_OF_TORSO_FROM`` on against the torso."""
        frames = chain.frames(q)
        hit = self.hit(chain.links_of(frames, ARM_FROM, base), base)
        if hit is not None or self.torso is None or TORSO not in chain.index:
            return hit
        into = inverse(frames[chain.index[TORSO]])
        m = self.self_margin_m
        lo = tuple(v - m for v in self.torso.lo)
        hi = tuple(v + m for v in self.torso.hi)
        arm = [(f[0][3], f[1][3], f[2][3]) for f in frames[chain.index[CLEAR_OF_TORSO_FROM]:]]
        for p, r in zip(arm, arm[1:], strict=False):
            u = _enters_box(apply(into, p), apply(into, r), lo, hi)
            if u is not None:
                return apply(base, tuple(p[k] + (r[k] - p[k]) * u for k in range(3)))
        return None

    def hit(self, points: list[tuple[float, float, float]],
            base: Mat | None = None) -> tuple[float, float, float] | None:
        """Where the polyline ``points`` (``map``) first enters the keep-out, or None; the
        robot's base is kept out of when ``body`` and the base's pose ``base`` are both
        given. Exact for each straight piece (no sampling along it)."""
        m, t = self.margin_m, self.table
        lo = (-m, -m, -math.inf)
        hi = (t.width + m, t.depth + m, t.height + m)
        into = inverse(base) if base is not None and self.body is not None else None
        pts = points if len(points) > 1 else [*points, *points]
        for p, q in zip(pts, pts[1:], strict=False):
            a, b = (*t.to_table((p[0], p[1])), p[2]), (*t.to_table((q[0], q[1])), q[2])
            u = _enters_box(a, b, lo, hi)
            if u is None and into is not None and self.body is not None:
                u = _enters_cylinder(apply(into, p), apply(into, q),
                                     self.body.radius + self.self_margin_m,
                                     self.body.top + self.self_margin_m)
            if u is not None:
                return (p[0] + (q[0] - p[0]) * u, p[1] + (q[1] - p[1]) * u,
                        p[2] + (q[2] - p[2]) * u)
        return None


def _enters_box(a: Sequence[float], b: Sequence[float], lo: Sequence[float],
                hi: Sequence[float]) -> float | None:
    """The first fraction along the segment ``a`` to ``b`` inside the box ``lo``-``hi``
    (axis-aligned; infinite bounds allowed), or None (slab clipping)."""
    u0, u1 = 0.0, 1.0
    for k in range(3):
        d = b[k] - a[k]
        if d == 0:
            if not lo[k] <= a[k] <= hi[k]:
                return None
            continue
        e0, e1 = (lo[k] - a[k]) / d, (hi[k] - a[k]) / d
        if e0 > e1:
            e0, e1 = e1, e0
        u0, u1 = max(u0, e0), min(u1, e1)
        if u0 > u1:
            return None
    return u0


def _enters_cylinder(a: Sequence[float], b: Sequence[float], radius: float,
                     top: float) -> float | None:
    """The first fraction along the segment ``a`` to ``b`` (the cylinder's frame) inside
    the upright cylinder of ``radius`` about the z axis from the floor to ``top``, or
    None."""
    u0, u1 = 0.0, 1.0
    dz = b[2] - a[2]
    if dz == 0:
        if a[2] > top:
            return None
    elif dz > 0:
        u1 = min(u1, (top - a[2]) / dz)
    else:
        u0 = max(u0, (top - a[2]) / dz)
    if u0 > u1:
        return None
    # |A + u D|^2 <= r^2 in the plane: a quadratic in u, inside between its roots.
    dx, dy = b[0] - a[0], b[1] - a[1]
    qa, qb, qc = dx * dx + dy * dy, 2 * (a[0] * dx + a[1] * dy), a[0] ** 2 + a[1] ** 2 - radius ** 2
    if qa == 0:
        return u0 if qc <= 0 else None
    disc = qb * qb - 4 * qa * qc
    if disc < 0:
        return None
    r = math.sqrt(disc)
    v0, v1 = max(u0, (-qb - r) / (2 * qa)), min(u1, (-qb + r) / (2 * qa))
    return v0 if v0 <= v1 else None


#: The joint groups a stow moves in stages, in the arm's order (torso; shoulder pan;
#: shoulder lift; upper arm roll, elbow and forearm roll; every other joint, the wrist),
#: with how many stages each may take: a group goes from where it is to where the stow
#: wants it in that many equal steps, each in a leg of its own or together with other
#: groups' steps. The torso (the slowest joint) and the lift take two, so that the arm can
#: rise or fold while the torso sinks, rather than after it.
STOW_GROUPS: tuple[tuple[tuple[str, ...], int], ...] = (
    (("torso_lift_joint",), 2),
    (("shoulder_pan_joint",), 1),
    (("shoulder_lift_joint",), 2),
    (("upperarm_roll_joint", "elbow_flex_joint", "forearm_roll_joint"), 2),
    ((), 1),
)
#: How many legs one staged search may check before it gives up (and ``clear_path`` tries
#: its ``via`` poses): a bound on the search's time that does not depend on the machine.
STAGED_CHECKS = 1000


def stow_max_legs(via: int = 0) -> int:
    """The most legs ``clear_path`` gives for a move, by way of ``via`` intermediate poses:
    each group's stages one leg apiece, per half."""
    return (via + 1) * sum(n for _, n in STOW_GROUPS)


def joint_distance(a: Sequence[float], b: Sequence[float]) -> float:
    """The largest joint change from ``a`` to ``b``: a cost that never gains from splitting
    a straight move, as ``clear_path`` needs."""
    return max((abs(x - y) for x, y in zip(a, b, strict=True)), default=0.0)


#: Paths found before, by their ends: ``clear_path``'s ``found`` (the caller keeps one; it
#: holds the ``FOUND_KEPT`` latest).
Found = dict[tuple[tuple[float, ...], tuple[float, ...]], list[list[float]]]
FOUND_KEPT = 64


def clear_path(chain: Chain, joints: list[str], here: list[float], rest: list[float],
               keep_out: KeepOut, base: Mat, samples: int = 40,
               via: Sequence[Sequence[float]] = (),
               cost: Callable[[Sequence[float], Sequence[float]], float] = joint_distance,
               found: Found | None = None) -> list[list[float]] | None:
    """Waypoints from ``here`` to ``rest`` whose straight joint-space legs keep every link
    out of ``keep_out`` (each leg sampled ``samples`` times), for a base at ``base`` (its
    pose in ``map``): the direct move when it is clear; else a path found before between
    the same ends (``found``) if every leg of it is clear here too; else the cheapest staged
    path (``staged_path``: the joint groups of ``STOW_GROUPS`` moved in stages, several at
    once where that is clear, within ``STAGED_CHECKS`` legs checked); else by way of the
    first pose of ``via`` (such as the carry pose, the arm high and folded) that both halves
    reach so. None when none does. ``cost`` is a leg's cost (the bridge's: its time by the
    timing law). Used for the stows (to the tuck or carry pose) and for the way out of them
    to a motion's first waypoint over the table; between the fixed poses (tuck and carry)
    ``found`` spares the search each time."""

    order = _coarse_to_fine(samples)

    def clear(a: Sequence[float], b: Sequence[float]) -> bool:
        # Coarse to fine: a leg that enters the keep-out is usually told by its first few
        # samples, and most legs a search looks at do.
        for k in order:
            u = k / samples
            q = dict(zip(joints, [x + (y - x) * u for x, y in zip(a, b, strict=True)],
                         strict=True))
            if keep_out.arm_hit(chain, q, base) is not None:
                return False
        return True

    if clear(here, rest):
        return [list(rest)]
    key = (tuple(here), tuple(rest))
    if found is not None and key in found:
        legs = [list(here), *found[key]]
        if all(clear(a, b) for a, b in zip(legs, legs[1:], strict=False)):
            return [list(q) for q in found[key]]
    path = staged_path(joints, here, rest, clear, cost, STAGED_CHECKS)
    if path is None:
        for v in via:
            first = clear_path(chain, joints, here, list(v), keep_out, base, samples,
                               cost=cost, found=found)
            second = first and clear_path(chain, joints, list(v), rest, keep_out, base,
                                          samples, cost=cost, found=found)
            if first and second:
                path = [*first, *second]
                break
    if path is not None and found is not None:
        found[key] = [list(q) for q in path]
        # Only moves between fixed poses come again; the rest would pile up over a long
        # run: the oldest go first.
        while len(found) > FOUND_KEPT:
            del found[next(iter(found))]
    return path


def stow_vias(joints: Sequence[str], tuck: Sequence[float], carry: Sequence[float],
              order: Sequence[str] | None = None) -> list[list[float]]:
    """The poses a stow goes by when no staged path is clear (``clear_path``'s ``via``), in
    ``order``'s joints (default ``joints``): the tuck raised (its joints with the carry
    pose's torso and shoulder lift: the arm up out of the base's reach, the forearm still
    folded), then the carry pose itself (the arm high and folded)."""
    up = dict(zip(joints, carry, strict=True))
    raised = dict(zip(joints, tuck, strict=True))
    raised.update((j, up[j]) for j in ("torso_lift_joint", "shoulder_lift_joint") if j in up)
    js = list(order or joints)
    return [[raised[j] for j in js], [up[j] for j in js]]


def _coarse_to_fine(n: int) -> list[int]:
    """``0..n`` ordered ends first, then by halving the gaps (van der Corput order)."""
    out, seen, step = [0, n], {0, n}, n
    while step > 1:
        step = (step + 1) // 2
        for k in range(step, n, step):
            if k not in seen:
                seen.add(k)
                out.append(k)
    return [*out, *(k for k in range(n + 1) if k not in seen)]


def staged_path(joints: Sequence[str], here: Sequence[float], rest: Sequence[float],
                clear: Callable[[Sequence[float], Sequence[float]], bool],
                cost: Callable[[Sequence[float], Sequence[float]], float] = joint_distance,
                checks: int | None = None) -> list[list[float]] | None:
    """The cheapest path from ``here`` to ``rest`` among those that move the joint groups
    of ``STOW_GROUPS`` in their stages, each leg advancing any set of groups by any number
    of their stages and every leg ``clear``; its waypoints (``rest`` last), or None.

    A lazy A* over the groups' stage counts: a leg is checked (``clear``, the dear part)
    only when the node it leads to is taken off the queue, so the legs checked are those of
    the paths cheaper than the answer. Contract: ``cost`` is nonnegative and never less for
    a straight move than for the same move split in two (true of a rest-to-rest timing law,
    and of ``joint_distance``), so the heuristic ``cost(node, rest)`` never overestimates
    and the first path to reach ``rest`` is the cheapest. Ties go to the node queued first;
    successors are queued in lexicographic order of their stage counts. With ``checks``,
    the search gives up (None) once it has checked that many legs."""
    index = {j: i for i, j in enumerate(joints)}
    named = {j for g, _ in STOW_GROUPS for j in g}
    groups: list[tuple[list[int], int]] = []
    for names, n in STOW_GROUPS:
        ks = [index[j] for j in names if j in index] if names else \
            [i for j, i in index.items() if j not in named]
        if any(here[k] != rest[k] for k in ks):
            groups.append((ks, n))
    if not groups:
        return [list(rest)]
    goal = tuple(n for _, n in groups)

    def pose(stage: tuple[int, ...]) -> list[float]:
        q = list(here)
        for (ks, n), s in zip(groups, stage, strict=True):
            for k in ks:
                q[k] = here[k] + (rest[k] - here[k]) * s / n if s < n else rest[k]
        return q

    start = tuple(0 for _ in groups)
    came: dict[tuple[int, ...], tuple[int, ...] | None] = {}
    tie = itertools.count()
    todo: list[tuple[float, int, float, tuple[int, ...], tuple[int, ...] | None]] = [
        (cost(here, rest), next(tie), 0.0, start, None)]
    while todo:
        _, _, g, node, parent = heapq.heappop(todo)
        if node in came:
            continue
        if parent is not None:
            if checks is not None:
                if checks <= 0:
                    return None
                checks -= 1
            if not clear(pose(parent), pose(node)):
                continue
        came[node] = parent
        if node == goal:
            path: list[list[float]] = []
            at: tuple[int, ...] | None = node
            while at is not None and at != start:
                path.append(pose(at))
                at = came[at]
            path.reverse()
            path[-1] = list(rest)
            return path
        here_q = pose(node)
        for nxt in itertools.product(*(range(s, n + 1) for s, (_, n) in zip(node, groups,
                                                                             strict=True))):
            if nxt == node or nxt in came:
                continue
            q = pose(nxt)
            g2 = g + cost(here_q, q)
            heapq.heappush(todo, (g2 + cost(q, rest), next(tie), g2, nxt, node))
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


def base_hit(body: Cylinder, base: Mat, points: list[tuple[float, float, float]]
             ) -> tuple[float, float, float] | None:
    """The first point of the arm's polyline ``points`` (``map``, sampled every 2 cm) whose
    link capsule (``LINK_RADIUS``) touches the robot's own base ``body`` (its collision
    cylinder in ``base_link``) for a base at ``base``, or None."""
    into = inverse(base)
    for p in along(points):
        if p[2] <= body.top + LINK_RADIUS and body.distance(apply(into, p)) <= LINK_RADIUS:
            return p
    return None


def torso_hit(chain: Chain, q: Mapping[str, float], base: Mat,
              frames: Sequence[Mat] | None = None) -> tuple[float, float, float] | None:
    """The first point of the arm's polyline from ``CLEAR_OF_TORSO_FROM`` on (``map``,
    sampled every 2 cm) whose link capsule (``LINK_RADIUS``) touches the torso's collision
    box, for joints ``q`` (or their ``frames``, when already computed) and a base at
    ``base``, or None (no box in the URDF: None)."""
    box = chain.boxes.get(TORSO)
    if box is None:
        return None
    frames = frames if frames is not None else chain.frames(q)
    into = inverse(frames[chain.index[TORSO]])
    pts = [(m[0][3], m[1][3], m[2][3]) for m in frames[chain.index[CLEAR_OF_TORSO_FROM]:]]
    for p in along(pts):
        t = apply(into, p)
        out = [max(box.lo[k] - t[k], 0.0, t[k] - box.hi[k]) for k in range(3)]
        if math.hypot(*out) <= LINK_RADIUS:
            return apply(base, p)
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
