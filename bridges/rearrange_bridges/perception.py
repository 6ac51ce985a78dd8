"""What a Fetch's head camera can see of the table: the perception model the simulators are
to share (#29), written once, in plain Python.

A detection (an AprilTag on top of each object) is seen only when

* its point is inside the camera's **frustum**: within half the horizontal and vertical field
  of view of the optical axis, and between the near and far range along it
  (``CameraModel``: the Fetch head camera's 58 x 45 deg, 0.3-2.5 m, as the issue states them;
  the camera's own figures are in ``../shared/reference/fetch-robot.md``: VGA RGB-D at 15 Hz,
  1.06-1.45 m above the floor with the torso);
* the segment from the camera to it passes through **no other object** (upright cylinders of
  the objects' radius and height standing on the table) and **no link of the arm** (capsules
  around the segments between successive joint origins, as forward kinematics gives them).

A seen detection's position error grows with range (``CameraModel.sigma``: a constant plus a
term in range squared, the shape of a structured-light depth error). Why a detection is not
seen is said (``Seen.why``), so a search can tell "not in view" from "hidden".

Frames: ``map`` is x, y on the floor, z up. The camera looks along its optical axis, given by
the base's yaw plus the head's pan, and the head's tilt (positive looks down, as the Fetch's
``head_tilt_joint``).
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Literal

Vec3 = tuple[float, float, float]
#: Why a believed object is in no image (the protocol's ``UnseenWhy``).
Unseen = Literal["out_of_view", "hidden", "not_there"]


@dataclass(frozen=True)
class CameraModel:
    hfov_deg: float = 58.0
    vfov_deg: float = 45.0
    near_m: float = 0.3
    far_m: float = 2.5
    #: Position error (1 sigma, m) of a detection at range r: sigma0 + k * r^2.
    sigma0_m: float = 0.001
    sigma_k_per_m: float = 0.002

    def sigma(self, range_m: float) -> float:
        return self.sigma0_m + self.sigma_k_per_m * range_m * range_m


@dataclass(frozen=True)
class CameraPose:
    """Where the camera is (``map``) and its axes there: ``forward`` (the optical axis),
    ``left`` and ``up``, unit vectors."""

    position: Vec3
    forward: Vec3
    left: Vec3
    up: Vec3

    @classmethod
    def looking(cls, position: Vec3, heading: float, tilt: float) -> CameraPose:
        """A camera at ``position`` whose axis has ``heading`` (base yaw + head pan) and
        ``tilt`` below the horizon (rad), upright (no roll)."""
        ch, sh = math.cos(heading), math.sin(heading)
        ct, st = math.cos(tilt), math.sin(tilt)
        return cls(position, (ct * ch, ct * sh, -st), (-sh, ch, 0.0), (st * ch, st * sh, ct))

    @classmethod
    def of_optical_frame(cls, m: Sequence[Sequence[float]]) -> CameraPose:
        """The camera whose optical frame (ROS's convention: z along the axis, x right, y
        down, as ``head_camera_rgb_optical_frame``) is the 4x4 homogeneous matrix ``m`` in
        ``map``."""
        col = [(m[0][j], m[1][j], m[2][j]) for j in range(4)]
        neg = [(-c[0], -c[1], -c[2]) for c in col]
        return cls(col[3], col[2], neg[0], neg[1])

    def axes(self) -> tuple[Vec3, Vec3, Vec3]:
        """Forward (the optical axis), left and up, as unit vectors in ``map``."""
        return self.forward, self.left, self.up


def head_camera(base_x: float, base_y: float, base_yaw: float, pan: float, tilt: float,
                height_m: float = 1.1) -> CameraPose:
    """The head camera of a base at ``(base_x, base_y, base_yaw)`` with the head at
    ``pan``, ``tilt``: above the base centre at ``height_m`` (the head's offset from the
    centre, a few centimetres, is neglected)."""
    return CameraPose.looking((base_x, base_y, height_m), base_yaw + pan, tilt)


def in_camera(pose: CameraPose, p: Vec3) -> Vec3:
    """``p`` in the camera's frame: (along the optical axis, to its left, above it)."""
    d = _sub(p, pose.position)
    f, left, up = pose.axes()
    return _dot(d, f), _dot(d, left), _dot(d, up)


def in_frustum(cam: CameraModel, pose: CameraPose, p: Vec3) -> str | None:
    """None if ``p`` is inside the frustum, else why not."""
    z, x, y = in_camera(pose, p)
    if z < cam.near_m:
        return f"nearer than {cam.near_m} m along the axis" if z > 0 else "behind the camera"
    if z > cam.far_m:
        return f"beyond {cam.far_m} m"
    if abs(math.degrees(math.atan2(x, z))) > cam.hfov_deg / 2:
        return "outside the horizontal field of view"
    if abs(math.degrees(math.atan2(y, z))) > cam.vfov_deg / 2:
        return "outside the vertical field of view"
    return None


@dataclass(frozen=True)
class Cylinder:
    """An upright object: centre ``(x, y)``, radius, from ``z0`` to ``z1``."""

    name: str
    x: float
    y: float
    radius: float
    z0: float
    z1: float


def segment_hits_cylinder(a: Vec3, b: Vec3, c: Cylinder, end_margin: float = 1e-6) -> bool:
    """Whether the open segment a-b (its ends excluded by ``end_margin`` of its length)
    passes through the solid cylinder ``c``."""
    dx, dy, dz = _sub(b, a)
    fx, fy = a[0] - c.x, a[1] - c.y
    # The t-interval inside the infinite cylinder (|xy(t) - centre| <= r).
    qa = dx * dx + dy * dy
    qb = 2 * (fx * dx + fy * dy)
    qc = fx * fx + fy * fy - c.radius * c.radius
    if qa < 1e-18:
        if qc > 0:
            return False
        lo, hi = 0.0, 1.0
    else:
        disc = qb * qb - 4 * qa * qc
        if disc < 0:
            return False
        s = math.sqrt(disc)
        lo, hi = (-qb - s) / (2 * qa), (-qb + s) / (2 * qa)
    # ...and between its bottom and top.
    if abs(dz) < 1e-18:
        if not c.z0 <= a[2] <= c.z1:
            return False
    else:
        t0, t1 = (c.z0 - a[2]) / dz, (c.z1 - a[2]) / dz
        lo, hi = max(lo, min(t0, t1)), min(hi, max(t0, t1))
    lo, hi = max(lo, end_margin), min(hi, 1 - end_margin)
    return lo < hi


def segment_distance(p1: Vec3, q1: Vec3, p2: Vec3, q2: Vec3) -> float:
    """The shortest distance between segments p1-q1 and p2-q2."""
    d1, d2, r = _sub(q1, p1), _sub(q2, p2), _sub(p1, p2)
    a, e, f = _dot(d1, d1), _dot(d2, d2), _dot(d2, r)
    eps = 1e-18
    if a <= eps and e <= eps:
        return _norm(r)
    if a <= eps:
        s, t = 0.0, _clamp(f / e)
    else:
        c = _dot(d1, r)
        if e <= eps:
            s, t = _clamp(-c / a), 0.0
        else:
            b = _dot(d1, d2)
            denom = a * e - b * b
            s = _clamp((b * f - c * e) / denom) if denom > eps else 0.0
            t = (b * s + f) / e
            if t < 0:
                s, t = _clamp(-c / a), 0.0
            elif t > 1:
                s, t = _clamp((b - c) / a), 1.0
    c1 = tuple(p + s * d for p, d in zip(p1, d1, strict=True))
    c2 = tuple(p + t * d for p, d in zip(p2, d2, strict=True))
    return _norm(_sub(c1, c2))


@dataclass(frozen=True)
class Seen:
    name: str
    #: None when seen, else why not ("beyond 2.5 m", "hidden by o3", "hidden by the arm").
    why: str | None
    range_m: float


def look(cam: CameraModel, pose: CameraPose, tags: dict[str, Vec3], bodies: Iterable[Cylinder],
         arm: Sequence[Vec3] = (), arm_radius_m: float = 0.06) -> list[Seen]:
    """Each tag (object name -> the tag's point on top of it) as this look sees it: in the
    frustum, and not hidden by another object's body or by the arm (the polyline ``arm`` of
    joint origins, each segment a capsule of ``arm_radius_m``)."""
    bodies = list(bodies)
    links = list(zip(arm, arm[1:], strict=False))
    out = []
    for name, p in sorted(tags.items()):
        rng = _norm(_sub(p, pose.position))
        why = in_frustum(cam, pose, p)
        if why is None:
            for b in bodies:
                if b.name != name and segment_hits_cylinder(pose.position, p, b):
                    why = f"hidden by {b.name}"
                    break
        if why is None:
            for u, v in links:
                if segment_distance(pose.position, p, u, v) < arm_radius_m:
                    why = "hidden by the arm"
                    break
        out.append(Seen(name, why, rng))
    return out


@dataclass(frozen=True)
class Behaviour:
    """Which of the camera's limits a simulator applies, each switchable (all on is the
    robot): a simulator with one off is kinder than the robot in that one respect.

    ``latency_s`` is how late a detection arrives after its capture (uniform in the range,
    in the robot's seconds: a simulator running faster than real time scales it as it scales
    every other duration); ``blind_while_head_moves``: images taken while the head turns are
    blurred, and their detection arrays come back empty."""

    frustum: bool = True
    occlusion: bool = True
    arm: bool = True
    noise: bool = True
    blind_while_head_moves: bool = True
    latency_s: tuple[float, float] = (0.1, 0.3)

    @classmethod
    def parse(cls, table: dict) -> Behaviour:
        """From a JSON object of some of the fields (unknown keys and wrong types refused,
        naming the key); ``{"omniscient": true}`` turns every limit off."""
        if not isinstance(table, dict):
            raise ValueError("perception must be a JSON object")
        t = dict(table)
        if t.pop("omniscient", False) is True:
            if t:
                raise ValueError(f"perception: omniscient takes no other key, got {sorted(t)}")
            return cls(False, False, False, False, False, (0.0, 0.0))
        names = {f for f in cls.__dataclass_fields__}
        unknown = sorted(set(t) - names)
        if unknown:
            raise ValueError(f"perception: unknown key {unknown[0]} (known: "
                             f"{', '.join(sorted(names | {'omniscient'}))})")
        for k, v in t.items():
            if k == "latency_s":
                if (not isinstance(v, list) or len(v) != 2
                        or not all(isinstance(x, int | float) and not isinstance(x, bool)
                                   for x in v) or not 0 <= v[0] <= v[1]):
                    raise ValueError("perception.latency_s must be [low, high], 0 <= low <= high")
                t[k] = (float(v[0]), float(v[1]))
            elif not isinstance(v, bool):
                raise ValueError(f"perception.{k} must be true or false, got {v!r}")
        return cls(**t)


@dataclass(frozen=True)
class Detection:
    name: str
    #: Where the tag is seen (``map``), with the camera's error.
    position: Vec3
    range_m: float


def detect(cam: CameraModel, behaviour: Behaviour, pose: CameraPose, tags: dict[str, Vec3],
           bodies: Iterable[Cylinder], arm: Sequence[Vec3], rng: random.Random,
           arm_radius_m: float = 0.06) -> tuple[list[Detection], list[Seen]]:
    """One image's detections under ``behaviour``, and why each tag was or was not seen.
    The error of a seen tag is mostly along the ray (a depth camera's): ``cam.sigma(range)``
    along it, ``cam.sigma0_m`` across it."""
    seen = look(cam if behaviour.frustum else _UNBOUNDED, pose, tags,
                bodies if behaviour.occlusion else (), arm if behaviour.arm else (),
                arm_radius_m)
    out = []
    for s in seen:
        if s.why is not None:
            continue
        p: Sequence[float] = tags[s.name]
        if behaviour.noise and s.range_m > 0:
            ray = [c / s.range_m for c in _sub(p, pose.position)]
            along = rng.gauss(0.0, cam.sigma(s.range_m))
            across = [rng.gauss(0.0, cam.sigma0_m) for _ in range(3)]
            # The across-ray part: a random vector with its component along the ray removed.
            dot = _dot(across, ray)
            p = [pi + along * ri + ai - dot * ri
                 for pi, ri, ai in zip(p, ray, across, strict=True)]
        out.append(Detection(s.name, (p[0], p[1], p[2]), s.range_m))
    return out, seen


def why_unseen(cam: CameraModel, views: Sequence[tuple[CameraPose, Sequence[Vec3]]],
               name: str, at: Sequence[float], others: Mapping[str, Sequence[float]],
               table_z: float, height: float, radius: float,
               heights: Mapping[str, float] | None = None) -> Unseen:
    """Why ``name``, believed at ``at`` (x, y on a table at ``table_z``), is in none of the
    images taken from ``views`` (each the camera's pose and the arm's polyline then), the
    ``others`` standing where they are (upright cylinders of ``radius`` and ``height``, or
    the height ``heights`` gives by name):
    ``not_there`` if one image had its tag's place in view and unobstructed, else
    ``hidden`` if one had it in view behind the arm or another object, else
    ``out_of_view``."""
    hs = heights or {}
    top = table_z + hs.get(name, height)
    bodies = [Cylinder(n, p[0], p[1], radius, table_z, table_z + hs.get(n, height))
              for n, p in others.items() if n != name]
    why: Unseen = "out_of_view"
    for pose, arm in views:
        s = look(cam, pose, {name: (at[0], at[1], top)}, bodies, arm)[0]
        if s.why is None:
            return "not_there"
        if s.why.startswith("hidden"):
            why = "hidden"
    return why


def unseen_of(cam: CameraModel, views: Sequence[tuple[CameraPose, Sequence[Vec3]]],
              expected: Mapping[str, Sequence[float]], seen: Mapping[str, Sequence[float]],
              held: str | None, table_z: float, height: float,
              radius: float, heights: Mapping[str, float] | None = None
              ) -> list[dict[str, str]]:
    """The protocol's ``unseen`` list of one observation: each ``expected`` object (name ->
    where it is believed) that is neither ``seen`` nor ``held``, with why
    (:func:`why_unseen`), the others standing where they were seen, else where believed."""
    others = {**expected, **seen}
    return [{"name": name, "why": why_unseen(cam, views, name, at, others, table_z, height,
                                              radius, heights)}
            for name, at in sorted(expected.items()) if name not in seen and name != held]


#: A camera that sees everything in front of it (``Behaviour.frustum`` off).
_UNBOUNDED = CameraModel(hfov_deg=360.0, vfov_deg=360.0, near_m=-math.inf, far_m=math.inf)


def _sub(a: Sequence[float], b: Sequence[float]) -> Vec3:
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def _dot(a: Sequence[float], b: Sequence[float]) -> float:
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _norm(a: Sequence[float]) -> float:
    return math.sqrt(_dot(a, a))


def _clamp(x: float) -> float:
    return min(1.0, max(0.0, x))
