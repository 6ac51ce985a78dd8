"""Names for a detector that reports unnamed objects, kept by tracking.

A tag detector says which object it sees; a detector of objects (the Fetch's
``basic_grasping_perception``, a point-cloud segmenter, a learned 3-D detector) says only
where something is. The executor's tasks name objects, so the bridge names them: each object
has a track (where it was last seen, or put), and each look's detections are matched to the
tracks nearest first, each within a gate; the robot's own picks and places move the tracks
(the bridge knows where it put what). Identities start from where the deployment says the
objects stand (``[perception.initial]``), matched within a wider gate.

A detection no track claims is a new object, named ``unknown-<k>``. When a look has exactly
one known object unmatched although its place was in view, and exactly one new object (a
box no track claimed, or an unknown track seen again), that object moved (a person put it
elsewhere) and gets its name back, by elimination, now or at a later look. Anything less
certain stays unknown; the executor treats an unknown object as an obstacle once it has
been seen in a row.

Matching is greedy over all (track, detection) pairs in order of distance (ties by name,
then by detection order): with gates under half the objects' least spacing (two disks of
radius 4 cm are at least 8 cm apart), greedy and optimal assignment agree.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence

Xy = tuple[float, float]


class IdentityTracker:
    def __init__(self, initial: Mapping[str, Sequence[float]], gate_m: float = 0.04,
                 first_gate_m: float = 0.10):
        if not 0 < gate_m <= first_gate_m:
            raise ValueError(f"gates must be 0 < gate ({gate_m}) <= first gate "
                             f"({first_gate_m})")
        self.gate_m = gate_m
        self.first_gate_m = first_gate_m
        #: Name -> where the object was last seen or put.
        self.tracks: dict[str, Xy] = {n: (float(p[0]), float(p[1])) for n, p in initial.items()}
        #: Names never seen yet (matched within the first gate).
        self.unconfirmed: set[str] = set(self.tracks)
        self.held: str | None = None
        self._unknown = 0

    def picked(self, name: str) -> None:
        """The gripper holds ``name``: its track follows the gripper, out of every look."""
        self.held = name

    def placed(self, name: str, at: Sequence[float]) -> None:
        """``name`` was put down at ``at``: that is its track now."""
        self.tracks[name] = (float(at[0]), float(at[1]))
        self.unconfirmed.discard(name)
        if self.held == name:
            self.held = None

    def name(self, detections: Sequence[Sequence[float]],
             in_view: Callable[[Xy], bool] = lambda _: True) -> dict[str, Xy]:
        """Names for one look's ``detections`` (x, y in ``map``), the tracks updated;
        ``in_view`` says whether this look had a place in view (unobstructed)."""
        dets = [(float(d[0]), float(d[1])) for d in detections]
        pairs = []
        for name, at in self.tracks.items():
            if name == self.held:
                continue
            gate = self.first_gate_m if name in self.unconfirmed else self.gate_m
            for i, d in enumerate(dets):
                r = math.dist(at, d)
                if r <= gate:
                    pairs.append((r, name, i))
        pairs.sort()
        named: dict[str, Xy] = {}
        used: set[int] = set()
        for _, name, i in pairs:
            if name in named or i in used:
                continue
            named[name] = dets[i]
            used.add(i)
        left = [i for i in range(len(dets)) if i not in used]
        missing = [n for n, at in sorted(self.tracks.items())
                   if n not in named and n != self.held and not _unknown(n) and in_view(at)]
        # The new objects of this look: boxes no track claimed, and unknown tracks seen.
        new = [("", i) for i in left] + [(n, -1) for n in named if _unknown(n)]
        if len(missing) == 1 and len(new) == 1:
            # One known object's place is in view and empty, one object is new: it moved.
            old, i = new[0]
            if old:
                named[missing[0]] = named.pop(old)
                del self.tracks[old]
            else:
                named[missing[0]] = dets[i]
                left = []
        for i in left:
            self._unknown += 1
            named[f"unknown-{self._unknown}"] = dets[i]
        for name, at in named.items():
            self.tracks[name] = at
            self.unconfirmed.discard(name)
        return named


    def still_named(self, seen: Mapping[str, Sequence[float]]) -> dict[str, Sequence[float]]:
        """A look's detections gathered over its images (``seen``, name -> where), less
        the names a later image of the look renamed: an unknown object named by
        elimination in a later image was seen under its old name in an earlier one, and
        kept under both it would be two objects at one place. (The held object keeps its
        track.)"""
        return {n: p for n, p in seen.items() if n in self.tracks}


def _unknown(name: str) -> bool:
    return name.startswith("unknown-")
