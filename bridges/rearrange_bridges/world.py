"""The simulated world: a rectangular table with equal disks, the held object and the base.

Frames and units are the executor's: world metres; the table frame has its origin at the
corner ``(x0, y0)``, x along the width rotated by ``yaw``. Everything random comes from one
seeded ``random.Random``, so a seed gives the same world, the same noise and the same fault
landings.
"""

from __future__ import annotations

import math
import os
import random
from dataclasses import dataclass, field

from .protocol import ObservedObject

Edge = str  # "bottom" | "right" | "top" | "left"

#: The Fetch gripper's fingers (its URDF's finger collision boxes) and the opening the
#: executor commands before a grasp (m).
FINGER_THICKNESS = 0.015
FINGER_WIDTH = 0.025
FINGER_OPENING = 0.10
#: How close the gripper frame must come to an object's top for the fingers to hold it (m).
GRASP_XY = 0.015
GRASP_Z = 0.02


def write_atomically(path: str, text: str) -> None:
    """Writes ``text`` to ``path`` so that a reader, or a kill, sees the old file or the new
    one, never half of one (a temporary beside it, synced, then renamed over)."""
    tmp = f"{path}.tmp"
    with open(tmp, "w") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def closest_edge(
    width: float, height: float, p: tuple[float, float]
) -> tuple[Edge, tuple[float, float], float]:
    """The one closest-edge rule, mirrored from the Rust ``rearrange_types::table``: clamp
    ``p`` onto ``[0, width] x [0, height]``, take the edge at the smallest distance (ties
    bottom, right, top, left, compared exactly); return the edge, the edge point and its arc
    counter-clockwise from ``(0, 0)``. ``bridges/tests/test_edge_rule.py`` checks it against
    answers the Rust rule wrote."""
    w, h = width, height
    x, y = min(max(p[0], 0.0), w), min(max(p[1], 0.0), h)
    db, dr, dt, dl = y, w - x, h - y, x
    m = min(db, dr, dt, dl)
    if db == m:
        return "bottom", (x, 0.0), x
    if dr == m:
        return "right", (w, y), w + y
    if dt == m:
        return "top", (x, h), w + h + (w - x)
    return "left", (0.0, y), 2.0 * w + h + (h - y)


@dataclass(frozen=True)
class Table:
    x0: float = 0.0
    y0: float = 0.0
    yaw: float = 0.0
    width: float = 1.2
    depth: float = 0.8
    height: float = 0.72

    def to_table(self, p: tuple[float, float]) -> tuple[float, float]:
        dx, dy = p[0] - self.x0, p[1] - self.y0
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (c * dx + s * dy, -s * dx + c * dy)

    def to_world(self, t: tuple[float, float]) -> tuple[float, float]:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        return (self.x0 + c * t[0] - s * t[1], self.y0 + s * t[0] + c * t[1])

    def perimeter_arc(self, p: tuple[float, float]) -> float:
        """Arc length along the perimeter (counter-clockwise from the origin corner) of the
        edge point of world point ``p``, by the closest-edge rule (:func:`closest_edge`)."""
        return closest_edge(self.width, self.depth, self.to_table(p))[2]

    def partway(self, a: tuple[float, float], b: tuple[float, float],
                fraction: float) -> dict[str, float]:
        """The base pose ``fraction`` of the walk (:meth:`walk`) from stand ``a`` towards
        stand ``b``, the shorter way round: as far from the table as ``a`` is, facing it."""
        w, h = self.width, self.depth
        per = 2 * (w + h)
        ta = self.to_table(a)
        _, edge_pt, arc_a = closest_edge(w, h, ta)
        standoff = dist(ta, edge_pt)
        d = math.remainder(self.perimeter_arc(b) - arc_a, per)
        s = (arc_a + fraction * d) % per
        if s < w:
            pt, n = (s, 0.0), (0.0, -1.0)
        elif s < w + h:
            pt, n = (w, s - w), (1.0, 0.0)
        elif s < 2 * w + h:
            pt, n = (w - (s - w - h), h), (0.0, 1.0)
        else:
            pt, n = (0.0, h - (s - 2 * w - h)), (-1.0, 0.0)
        x, y = self.to_world((pt[0] + standoff * n[0], pt[1] + standoff * n[1]))
        return {"x": x, "y": y, "yaw": math.remainder(math.atan2(-n[1], -n[0]) + self.yaw,
                                                     math.tau)}

    def walk(self, a: tuple[float, float], b: tuple[float, float]) -> float:
        """Distance the base drives around the table between two stand-off points."""
        per = 2 * (self.width + self.depth)
        da = abs(self.perimeter_arc(a) - self.perimeter_arc(b))
        return min(da, per - da)


@dataclass
class World:
    table: Table
    radius: float
    objects: dict[str, list[float]]
    robot: dict[str, float]
    seed: int = 0
    holding: str | None = None
    #: Where the base truly is minus where it reports being (localisation error, m).
    base_error: tuple[float, float] = (0.0, 0.0)
    #: Object name -> its height (m), for objects not of the scene's one height.
    heights: dict[str, float] = field(default_factory=dict)
    rng: random.Random = field(init=False)

    def __post_init__(self):
        self.rng = random.Random(self.seed)
        for name, p in self.objects.items():
            if not self.on_table(p):
                raise ValueError(f"object {name} at {p} is not on the table")
        names = sorted(self.objects)
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                if dist(self.objects[a], self.objects[b]) < 2 * self.radius:
                    raise ValueError(f"objects {a} and {b} overlap")

    def height_of(self, name: str, default: float) -> float:
        return self.heights.get(name, default)

    def on_table(self, p, margin: float | None = None) -> bool:
        m = self.radius if margin is None else margin
        x, y = self.table.to_table(p)
        return m - 1e-9 <= x <= self.table.width - m + 1e-9 and (
            m - 1e-9 <= y <= self.table.depth - m + 1e-9
        )

    def free(self, p, ignore: str | None = None, clearance: float | None = None) -> bool:
        c = 2 * self.radius - 1e-3 if clearance is None else clearance
        return self.on_table(p) and all(
            dist(q, p) >= c for n, q in self.objects.items() if n != ignore
        )

    def random_free_spot(self, clearance: float | None = None) -> list[float]:
        c = 2 * self.radius + 0.01 if clearance is None else clearance
        m = self.radius + 0.01
        for _ in range(10_000):
            t = (
                self.rng.uniform(m, self.table.width - m),
                self.rng.uniform(m, self.table.depth - m),
            )
            p = list(self.table.to_world(t))
            if self.free(p, clearance=c):
                return p
        raise RuntimeError("no free spot on the table")

    def grasped(self, tip: tuple[float, float, float], default_height: float) -> str | None:
        """The object a gripper closing with ``gripper_link`` at ``tip`` (true world
        frame) takes, or None: the one whose axis is within ``GRASP_XY`` of the tip and
        whose top is within ``GRASP_Z`` of it. The one rule of both simulators (the mock
        and the ROS side): the arm reaches what its joints put the gripper over, no more."""
        for name, at in self.objects.items():
            top = self.table.height + self.height_of(name, default_height)
            if dist(at, tip[:2]) <= GRASP_XY and abs(tip[2] - top) <= GRASP_Z:
                return name
        return None

    def true_point(self, p) -> list[float]:
        """Where a point the robot aims at (in the frame it believes) truly is."""
        return [p[0] + self.base_error[0], p[1] + self.base_error[1]]

    def finger_hits(self, aim, yaw: float, ignore: str | None = None,
                    opening: float = FINGER_OPENING) -> str | None:
        """The object a finger comes down on when the hand descends over (true) point
        ``aim`` at grasp ``yaw``, or None. The fingers open along ``yaw + pi/2``; each is a
        Fetch finger's footprint (1.5 cm thick, 2.5 cm wide) with its inner face
        ``opening / 2`` from the aim."""
        ux, uy = -math.sin(yaw), math.cos(yaw)  # the line the fingers open on
        for name in sorted(self.objects):
            if name == ignore:
                continue
            q = self.objects[name]
            dx, dy = q[0] - aim[0], q[1] - aim[1]
            along, across = dx * ux + dy * uy, -dx * uy + dy * ux
            for side in (1.0, -1.0):
                c = side * (opening / 2 + FINGER_THICKNESS / 2)
                ex = max(abs(along - c) - FINGER_THICKNESS / 2, 0.0)
                ey = max(abs(across) - FINGER_WIDTH / 2, 0.0)
                if math.hypot(ex, ey) < self.radius:
                    return name
        return None

    def state(self) -> dict:
        """What a restarted mock needs to have the same world (``restore``)."""
        return {"objects": {n: list(p) for n, p in self.objects.items()},
                "holding": self.holding, "robot": dict(self.robot),
                "base_error": list(self.base_error)}

    def restore(self, state: dict) -> None:
        """The world of ``state`` (a mock's state file), checked as a scene is."""
        objects = {str(n): [float(p[0]), float(p[1])] for n, p in state["objects"].items()}
        holding = state.get("holding")
        if holding is not None and (not isinstance(holding, str) or holding in objects):
            raise ValueError(f"state file: bad holding {holding!r}")
        for name, p in objects.items():
            if not self.on_table(p):
                raise ValueError(f"state file: {name} at {p} is not on the table")
        r = state["robot"]
        self.objects = objects
        self.holding = holding
        self.robot = {"x": float(r["x"]), "y": float(r["y"]), "yaw": float(r["yaw"])}
        e = state.get("base_error", [0.0, 0.0])
        self.base_error = (float(e[0]), float(e[1]))

    def truth(self) -> list[ObservedObject]:
        return [{"name": n, "position": list(p)} for n, p in sorted(self.objects.items())]


def dist(a, b) -> float:
    return math.hypot(a[0] - b[0], a[1] - b[1])


def generate(n: int, seed: int, table: Table, radius: float = 0.04) -> tuple[dict, dict]:
    """Random start and goal arrangements of ``n`` disks ``o0..``, each well apart (2R + 1 cm)
    and 1 cm inside the table."""
    rng = random.Random(seed)
    m = radius + 0.01

    def arrangement():
        pts: list[list[float]] = []
        while len(pts) < n:
            t = (rng.uniform(m, table.width - m), rng.uniform(m, table.depth - m))
            p = list(table.to_world(t))
            if all(dist(p, q) >= 2 * radius + 0.01 for q in pts):
                pts.append(p)
        return pts

    start, goal = arrangement(), arrangement()
    names = [f"o{i}" for i in range(n)]
    return dict(zip(names, start, strict=True)), dict(zip(names, goal, strict=True))


def scene_heights(scene: dict) -> dict[str, float]:
    """A scene's optional ``heights`` (object name -> height, m, for objects not of the one
    height), checked: unknown objects and heights that are not positive numbers are
    refused, naming them."""
    hs = scene.get("heights", {})
    if not isinstance(hs, dict):
        raise ValueError("scene heights must map object names to heights (m)")
    objects = set(scene.get("objects", {})) | ({scene["holding"]} if scene.get("holding")
                                                else set())
    out = {}
    for name, h in hs.items():
        if name not in objects:
            raise ValueError(f"scene heights: {name} is no object of the scene")
        if isinstance(h, bool) or not isinstance(h, int | float) or not h > 0:
            raise ValueError(f"scene heights: {name}'s height must be a positive number, "
                             f"got {h!r}")
        out[name] = float(h)
    return out
