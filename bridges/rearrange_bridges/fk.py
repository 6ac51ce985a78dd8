"""Forward kinematics of a serial chain read from a URDF, in plain Python.

The ROS-side simulator uses it to decide where the gripper really is for the joint positions
the arm controller was sent, independently of the executor's Rust IK
(``robot_description``): a wrong IK, joint order or frame shows up as a gripper that is not
over the object, hence a missed grasp. Only what a Fetch's chain needs: fixed, revolute,
continuous and prismatic joints, origins with ``xyz`` and ``rpy``, unit axes.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

Mat = list[list[float]]

#: The robot description the whole project uses.
FETCH_URDF = Path(__file__).resolve().parents[2] / "robot_description" / "urdf" / "fetch.urdf"


def planar(x: float, y: float, yaw: float) -> Mat:
    """The pose ``(x, y, yaw)`` on the floor as a 4x4 matrix."""
    return _origin((x, y, 0.0), (0.0, 0.0, yaw))


def compose(a: Mat, b: Mat) -> Mat:
    """``a`` then ``b``: the pose ``b`` (given in frame ``a``) in ``a``'s parent."""
    return _mul(a, b)


def quaternion(m: Mat) -> tuple[float, float, float, float]:
    """The rotation of ``m`` as a unit quaternion ``(x, y, z, w)``."""
    r = m
    tr = r[0][0] + r[1][1] + r[2][2]
    if tr > 0:
        s = math.sqrt(tr + 1.0) * 2
        return ((r[2][1] - r[1][2]) / s, (r[0][2] - r[2][0]) / s, (r[1][0] - r[0][1]) / s,
                0.25 * s)
    if r[0][0] > r[1][1] and r[0][0] > r[2][2]:
        s = math.sqrt(1.0 + r[0][0] - r[1][1] - r[2][2]) * 2
        return (0.25 * s, (r[0][1] + r[1][0]) / s, (r[0][2] + r[2][0]) / s,
                (r[2][1] - r[1][2]) / s)
    if r[1][1] > r[2][2]:
        s = math.sqrt(1.0 + r[1][1] - r[0][0] - r[2][2]) * 2
        return ((r[0][1] + r[1][0]) / s, 0.25 * s, (r[1][2] + r[2][1]) / s,
                (r[0][2] - r[2][0]) / s)
    s = math.sqrt(1.0 + r[2][2] - r[0][0] - r[1][1]) * 2
    return ((r[0][2] + r[2][0]) / s, (r[1][2] + r[2][1]) / s, 0.25 * s, (r[1][0] - r[0][1]) / s)


def from_quaternion(t: Sequence[float], q: Sequence[float]) -> Mat:
    """The pose of translation ``t`` and unit quaternion ``q = (x, y, z, w)`` as a 4x4."""
    x, y, z, w = q
    return [
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w), t[0]],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w), t[1]],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y), t[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]


def inverse(m: Mat) -> Mat:
    """The inverse of a rigid transform."""
    rt = [[m[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(rt[i][k] * m[k][3] for k in range(3)) for i in range(3)]
    return [[*rt[0], t[0]], [*rt[1], t[1]], [*rt[2], t[2]], [0.0, 0.0, 0.0, 1.0]]


def apply(m: Mat, p: Sequence[float]) -> tuple[float, float, float]:
    """The point ``p`` (in ``m``'s child frame) in its parent frame."""
    return (m[0][0] * p[0] + m[0][1] * p[1] + m[0][2] * p[2] + m[0][3],
            m[1][0] * p[0] + m[1][1] * p[1] + m[1][2] * p[2] + m[1][3],
            m[2][0] * p[0] + m[2][1] * p[1] + m[2][2] * p[2] + m[2][3])


def yaw_of(q: Any) -> float:
    """The heading of a rotation given as a quaternion (anything with ``x, y, z, w``): its
    rotation about z, the only one a base pose or a planar frame has."""
    return math.atan2(2 * (q.w * q.z + q.x * q.y), 1 - 2 * (q.y * q.y + q.z * q.z))


def yaw_quaternion(yaw: float) -> tuple[float, float]:
    """The ``(z, w)`` of the quaternion turning by ``yaw`` about z (its ``x`` and ``y`` are 0),
    the inverse of :func:`yaw_of`."""
    return math.sin(yaw / 2), math.cos(yaw / 2)


def _collision(root: ET.Element, link: str,
               shape: str) -> tuple[ET.Element, list[float]] | None:
    """``link``'s first collision geometry when it is a ``shape`` (``box``, ``cylinder``)
    placed without rotation: the shape's element and its origin's ``xyz``; else None."""
    for ln in root.iter("link"):
        if ln.get("name") != link:
            continue
        c = ln.find("collision")
        el = c.find(f"geometry/{shape}") if c is not None else None
        if c is None or el is None:
            return None
        o = c.find("origin")
        xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        return None if any(abs(v) > 1e-9 for v in rpy) else (el, xyz)
    return None


def _collision_box(root: ET.Element, link: str) -> Box | None:
    """``link``'s collision box, when its first collision geometry is one along the link's
    axes, else None."""
    found = _collision(root, link, "box")
    if found is None:
        return None
    box, xyz = found
    try:
        size = [float(v) for v in box.get("size", "").split()]
    except ValueError:
        size = []
    if len(size) != 3:
        raise ValueError(f"link {link}'s collision box has no size of three numbers")
    return Box((xyz[0] - size[0] / 2, xyz[1] - size[1] / 2, xyz[2] - size[2] / 2),
               (xyz[0] + size[0] / 2, xyz[1] + size[1] / 2, xyz[2] + size[2] / 2))


def _collision_cylinder(root: ET.Element, link: str) -> Cylinder | None:
    """``link``'s collision cylinder, when its first collision geometry is one upright on
    the link's z axis, else None."""
    found = _collision(root, link, "cylinder")
    if found is None or abs(found[1][0]) > 1e-9 or abs(found[1][1]) > 1e-9:
        return None
    cyl, xyz = found
    try:
        r, h = float(cyl.get("radius", "")), float(cyl.get("length", ""))
    except ValueError:
        raise ValueError(f"link {link}'s collision cylinder has no radius or length") \
            from None
    return Cylinder(r, xyz[2] - h / 2, xyz[2] + h / 2)


def _mul(a: Mat, b: Mat) -> Mat:
    # Both are rigid (or affine) transforms, last row 0 0 0 1: written out, since forward
    # kinematics is most of what the simulators' contact checks and the stow search cost.
    (a00, a01, a02, a03), (a10, a11, a12, a13), (a20, a21, a22, a23) = a[0], a[1], a[2]
    (b00, b01, b02, b03), (b10, b11, b12, b13), (b20, b21, b22, b23) = b[0], b[1], b[2]
    return [
        [a00 * b00 + a01 * b10 + a02 * b20, a00 * b01 + a01 * b11 + a02 * b21,
         a00 * b02 + a01 * b12 + a02 * b22, a00 * b03 + a01 * b13 + a02 * b23 + a03],
        [a10 * b00 + a11 * b10 + a12 * b20, a10 * b01 + a11 * b11 + a12 * b21,
         a10 * b02 + a11 * b12 + a12 * b22, a10 * b03 + a11 * b13 + a12 * b23 + a13],
        [a20 * b00 + a21 * b10 + a22 * b20, a20 * b01 + a21 * b11 + a22 * b21,
         a20 * b02 + a21 * b12 + a22 * b22, a20 * b03 + a21 * b13 + a22 * b23 + a23],
        [0.0, 0.0, 0.0, 1.0],
    ]


def _origin(xyz: Sequence[float], rpy: Sequence[float]) -> Mat:
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = (math.cos(r), math.sin(r), math.cos(p), math.sin(p),
                              math.cos(y), math.sin(y))
    # URDF: R = Rz(yaw) Ry(pitch) Rx(roll).
    return [
        [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr, xyz[0]],
        [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr, xyz[1]],
        [-sp, cp * sr, cp * cr, xyz[2]],
        [0.0, 0.0, 0.0, 1.0],
    ]


def _rotation(axis: Sequence[float], q: float) -> Mat:
    x, y, z = axis
    c, s, t = math.cos(q), math.sin(q), 1 - math.cos(q)
    return [
        [t * x * x + c, t * x * y - s * z, t * x * z + s * y, 0.0],
        [t * x * y + s * z, t * y * y + c, t * y * z - s * x, 0.0],
        [t * x * z - s * y, t * y * z + s * x, t * z * z + c, 0.0],
        [0.0, 0.0, 0.0, 1.0],
    ]


def _translation(axis: Sequence[float], d: float) -> Mat:
    return [[1.0, 0.0, 0.0, axis[0] * d], [0.0, 1.0, 0.0, axis[1] * d],
            [0.0, 0.0, 1.0, axis[2] * d], [0.0, 0.0, 0.0, 1.0]]


@dataclass(frozen=True)
class Cylinder:
    """An upright cylinder in a link's frame: what the URDF's collision geometry gives a
    round body, such as a Fetch's base (radius 0.3 m, from the floor to 0.36 m)."""

    radius: float
    bottom: float
    top: float

    def distance(self, p: Sequence[float]) -> float:
        """How far the point ``p`` (the link's frame) is outside the cylinder; <= 0 inside
        (minus its depth)."""
        out_r, out_z = math.hypot(p[0], p[1]) - self.radius, max(self.bottom - p[2],
                                                                  p[2] - self.top)
        if out_r > 0 or out_z > 0:
            return math.hypot(max(out_r, 0.0), max(out_z, 0.0))
        return max(out_r, out_z)


@dataclass(frozen=True)
class Box:
    """A box in a link's frame, its faces along the frame's axes: what the URDF's collision
    geometry gives a link such as a Fetch's torso (0.26 x 0.32 x 0.7 m)."""

    lo: tuple[float, float, float]
    hi: tuple[float, float, float]


@dataclass(frozen=True)
class Joint:
    name: str
    kind: str
    parent: str
    child: str
    origin: Mat
    axis: tuple[float, float, float]
    #: The URDF velocity limit (m/s or rad/s); None for a fixed joint or none given.
    velocity: float | None = None


class Chain:
    """The joints from ``base`` to ``tip`` of a URDF."""

    def __init__(self, urdf_text: str, base: str = "base_link", tip: str = "gripper_link"):
        try:
            root = ET.fromstring(urdf_text)
        except ET.ParseError as e:
            raise ValueError(f"the URDF is not XML: {e}") from None
        by_child: dict[str, Joint] = {}
        for j in root.iter("joint"):
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            a = j.find("axis")
            axis = [float(v) for v in (a.get("xyz", "1 0 0") if a is not None else "1 0 0").split()]
            parent, child = j.find("parent"), j.find("child")
            if parent is None or child is None:
                raise ValueError(f"joint {j.get('name')} has no parent or child")
            n = math.sqrt(sum(v * v for v in axis)) or 1.0
            lim = j.find("limit")
            vel = lim.get("velocity") if lim is not None else None
            by_child[child.get("link", "")] = Joint(
                j.get("name", ""), j.get("type", ""), parent.get("link", ""),
                child.get("link", ""), _origin(xyz, rpy),
                (axis[0] / n, axis[1] / n, axis[2] / n), None if vel is None else float(vel))
        joints = []
        link = tip
        while link != base:
            if link not in by_child:
                raise ValueError(f"no joint chain from {base} to {tip} (stuck at {link})")
            joints.append(by_child[link])
            link = by_child[link].parent
        self.joints = list(reversed(joints))
        self.movable = [j.name for j in self.joints if j.kind != "fixed"]
        #: Each joint's place in ``joints`` (and of its child frame in ``frames``).
        self.index = {j.name: i for i, j in enumerate(self.joints)}
        #: The base link's body as its collision geometry gives it, when that is an upright
        #: cylinder (the Fetch's is); None otherwise.
        self.base_body = _collision_cylinder(root, base)
        #: Each link of the chain whose collision geometry is a box along its axes (the
        #: Fetch's torso), by the joint whose child it is.
        self.boxes: dict[str, Box] = {
            j.name: b for j in self.joints
            if (b := _collision_box(root, j.child)) is not None}

    def velocity_limits(self) -> dict[str, float]:
        """Each moving joint's URDF velocity limit; a moving joint without one is refused."""
        out = {}
        for j in self.joints:
            if j.kind == "fixed":
                continue
            if j.velocity is None or not j.velocity > 0:
                raise ValueError(f"joint {j.name} has no positive velocity limit")
            out[j.name] = j.velocity
        return out

    @classmethod
    def fetch(cls, tip: str = "gripper_link") -> Chain:
        """The project's Fetch, from ``base_link`` to ``tip``."""
        return cls(FETCH_URDF.read_text(), tip=tip)

    def frames(self, q: Mapping[str, float]) -> list[Mat]:
        """Each joint's child frame in the base frame for joint positions ``q`` (missing:
        0), from the base's first joint to the tip."""
        t = _origin((0, 0, 0), (0, 0, 0))
        out = []
        for j in self.joints:
            t = _mul(t, j.origin)
            v = q.get(j.name, 0.0)
            if j.kind in ("revolute", "continuous"):
                t = _mul(t, _rotation(j.axis, v))
            elif j.kind == "prismatic":
                t = _mul(t, _translation(j.axis, v))
            out.append(t)
        return out

    def tip(self, q: Mapping[str, float]) -> Mat:
        """The tip's pose in the base frame for joint positions ``q`` (missing: 0)."""
        return self.frames(q)[-1]

    def links_from(self, joint: str, q: Mapping[str, float],
                   base: Mat) -> list[tuple[float, float, float]]:
        """The origins of the frames from ``joint``'s child on (the polyline of the links
        after it), for joint positions ``q``, in the frame ``base`` gives the chain's base."""
        return self.links_of(self.frames(q), joint, base)

    def links_of(self, frames: Sequence[Mat], joint: str,
                 base: Mat) -> list[tuple[float, float, float]]:
        """``links_from`` for frames already computed (``frames(q)``)."""
        return [apply(base, (m[0][3], m[1][3], m[2][3])) for m in frames[self.index[joint]:]]

    def points(self, q: Mapping[str, float]) -> list[tuple[float, float, float]]:
        """The origins of the chain's frames (base frame), the base's own first: the
        polyline a capsule model of the links is drawn around."""
        return [(0.0, 0.0, 0.0), *((m[0][3], m[1][3], m[2][3]) for m in self.frames(q))]

    def tip_position(self, q: Mapping[str, float]) -> tuple[float, float, float]:
        t = self.tip(q)
        return t[0][3], t[1][3], t[2][3]
