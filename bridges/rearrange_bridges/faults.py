"""Fault injection from scenario files.

A scenario is JSON: ``{"name": ..., "description": ..., "faults": [ ... ]}`` with one entry
per fault; each fires once (or ``times`` times) and is recorded in ``fired``:

=====================  ===========================================================
kind                   fields
=====================  ===========================================================
``grasp_miss``         ``object``, ``attempt`` (k-th pick of that object misses)
``grasp_needs_turn``   ``object`` (its picks miss until the fingers come at it turned by
                       more than 0.3 rad, mod pi, from the first pick's yaw)
``drop``               ``object`` (falls at a random free spot while carried)
``move``               ``object``, ``after_commands``, optional ``to`` [x, y]
``block_place``        ``object``, ``times`` (its place finds the spot occupied)
``nav_fail``           ``at_command``, ``times`` (navigations from then on fail)
``stand_blocked``      ``at_command`` (the goal of the first navigation from then on is
                       blocked for good: every navigation to within 5 cm of it fails)
``crash``              ``at_command``, ``down_s`` (bridge dies mid-action, restarts)
``perception_dropout`` ``at_observation``, ``times`` (observations go unanswered)
``grasp_needs_offset`` ``object`` (its picks miss until one is aimed at least 4 mm from where
                       the first pick was aimed)
``missed_detection``   ``object``, ``at_observation``, ``times`` (the object is missing from
                       that many of the observations from then on that would have seen it,
                       in a row: a look with it out of view is no miss)
``false_detection``    ``at_observation``, ``times``, optional ``name`` (default ``ghost``),
                       ``position`` [x, y] (default a random free spot): a detection of
                       nothing, in that many observations in a row
``perception_bias``    ``offset`` [dx, dy], optional ``object`` (every reported position, or
                       that object's, is off by it for good; fires at the first observation)
``arm_unreachable``    ``at_command``, ``times`` (the first picks or places from then on say
                       the arm cannot reach from where the base stands)
``localisation_error`` ``max_m`` (every navigation ends up to ``max_m`` from its goal, uniform
                       in a disk, while the base reports the goal: the objects are seen, the
                       grasp lands and the object is put down as from the true base; fires
                       at the first navigation)
=====================  ===========================================================
"""

from __future__ import annotations

import json
import math
import random
from pathlib import Path

SPEC = {
    "grasp_miss": ({"object", "attempt"}, set()),
    "grasp_needs_turn": ({"object"}, set()),
    "drop": ({"object"}, set()),
    "move": ({"object", "after_commands"}, {"to"}),
    "block_place": ({"object"}, {"times"}),
    "nav_fail": ({"at_command"}, {"times"}),
    "stand_blocked": ({"at_command"}, set()),
    "crash": ({"at_command"}, {"down_s"}),
    "perception_dropout": ({"at_observation"}, {"times"}),
    "grasp_needs_offset": ({"object"}, set()),
    "missed_detection": ({"object", "at_observation"}, {"times"}),
    "false_detection": ({"at_observation"}, {"times", "name", "position"}),
    "perception_bias": ({"offset"}, {"object"}),
    "localisation_error": ({"max_m"}, set()),
    "arm_unreachable": ({"at_command"}, {"times"}),
}


class ScenarioError(ValueError):
    pass


def parse(spec: dict) -> list[dict]:
    if not isinstance(spec, dict) or not isinstance(spec.get("faults"), list):
        raise ScenarioError("a scenario is an object with a `faults` list")
    extra = spec.keys() - {"name", "description", "faults", "objects", "seed"}
    if extra:
        raise ScenarioError(f"unknown scenario field(s) {sorted(extra)}")
    out = []
    for i, f in enumerate(spec["faults"]):
        kind = f.get("kind") if isinstance(f, dict) else None
        if kind not in SPEC:
            raise ScenarioError(f"fault {i}: unknown kind {kind!r}; known: {sorted(SPEC)}")
        required, optional = SPEC[kind]
        missing = required - f.keys()
        if missing:
            raise ScenarioError(f"fault {i} ({kind}): missing {sorted(missing)}")
        unknown = f.keys() - required - optional - {"kind"}
        if unknown:
            raise ScenarioError(f"fault {i} ({kind}): unknown field(s) {sorted(unknown)}")
        out.append(dict(f))
    return out


def load(path: str | Path) -> list[dict]:
    return parse(json.loads(Path(path).read_text()))


#: The kinds random faults are drawn from (``Faults(random_rate=...)``): every kind that is
#: one event at one decision point. The structural kinds (a grasp that needs a turn or an
#: offset, a blocked stand, a bias, a localisation error) are scenario-only.
RANDOM_KINDS = ("grasp_miss", "drop", "move", "block_place", "nav_fail", "crash",
                "perception_dropout", "missed_detection", "false_detection", "arm_unreachable")


class Faults:
    """Decides, command by command, which faults fire: those of a scenario, and with
    ``random_rate`` > 0 also random ones, each decision point of each random kind firing with
    that probability from a generator seeded with ``seed`` (the soak)."""

    def __init__(self, faults: list[dict] | None = None, random_rate: float = 0.0,
                 seed: int = 0):
        if not 0.0 <= random_rate <= 1.0:
            raise ScenarioError(f"random fault rate must be in [0, 1], got {random_rate}")
        self.rate = random_rate
        self.rng = random.Random(seed)
        self.ghosts = 0
        self.pending = [dict(f) for f in (faults or [])]
        self.fired: list[str] = []
        self.picks: dict[str, int] = {}
        self.first_yaw: dict[str, float] = {}
        self.blocked: tuple[float, float] | None = None
        self.first_aim: dict[str, tuple[float, float]] = {}
        self.persistent: dict[str, dict] = {}
        self.bias_by: dict[str | None, tuple[float, float]] = {}

    def _random(self, kind: str) -> bool:
        """A random fault of ``kind`` at this decision point (recorded when it fires)."""
        if self.rate > 0 and self.rng.random() < self.rate:
            self.fired.append(kind)
            return True
        return False

    def _take(self, pred) -> dict | None:
        for f in self.pending:
            if pred(f):
                n = f.get("times", 1) - 1
                if n <= 0:
                    self.pending.remove(f)
                else:
                    f["times"] = n
                self.fired.append(f["kind"])
                return f
        return None

    def crash_at(self, command_no: int) -> float | None:
        f = self._take(lambda f: f["kind"] == "crash" and command_no >= f["at_command"])
        if f is None and self._random("crash"):
            return 0.5
        return None if f is None else float(f.get("down_s", 1.0))

    def moves_due(self, command_no: int, names=()) -> list[dict]:
        """The moves due at this command, of objects among ``names`` (those on the table): a
        scheduled move of an object in the gripper waits until it is back on the table, so
        a move is recorded as fired only when it moves something."""
        due: list[dict] = []
        on_table = set(names)
        if on_table and self._random("move"):
            due.append({"kind": "move", "object": self.rng.choice(sorted(on_table))})
        while True:
            f = self._take(lambda f: f["kind"] == "move" and command_no >= f["after_commands"]
                           and f["object"] in on_table)
            if f is None:
                return due
            due.append(f)

    def nav_fails(self, command_no: int) -> bool:
        return self._take(lambda f: f["kind"] == "nav_fail" and command_no >= f["at_command"]) \
            is not None or self._random("nav_fail")

    def stand_blocked(self, command_no: int, goal: tuple[float, float]) -> bool:
        """True when this navigation fails because its goal is the blocked stand. The stand
        is the goal of the first navigation at or after ``at_command`` and stays blocked; the
        fault fires (is recorded) when a navigation elsewhere is tried after it."""
        if self.blocked is None:
            f = next((f for f in self.pending if f["kind"] == "stand_blocked"
                      and command_no >= f["at_command"]), None)
            if f is None:
                return False
            self.blocked = goal
        if math.dist(goal, self.blocked) <= 0.05:
            return True
        if any(f["kind"] == "stand_blocked" for f in self.pending):
            self._take(lambda f: f["kind"] == "stand_blocked")
        return False

    def grasp_misses(self, obj: str) -> bool:
        self.picks[obj] = self.picks.get(obj, 0) + 1
        k = self.picks[obj]
        return self._take(
            lambda f: f["kind"] == "grasp_miss" and f["object"] == obj and f["attempt"] == k
        ) is not None or self._random("grasp_miss")

    def needs_turn(self, obj: str, yaw: float) -> bool:
        """True when this pick misses because the fingers are not turned from the first
        pick's yaw; the fault fires (is recorded) when a turned pick gets through."""
        if not any(f["kind"] == "grasp_needs_turn" and f["object"] == obj for f in self.pending):
            return False
        first = self.first_yaw.setdefault(obj, yaw)
        turn = abs((yaw - first + math.pi / 2) % math.pi - math.pi / 2)
        if turn <= 0.3:
            return True
        self._take(lambda f: f["kind"] == "grasp_needs_turn" and f["object"] == obj)
        return False

    def drops(self, obj: str) -> bool:
        return self._take(lambda f: f["kind"] == "drop" and f["object"] == obj) is not None \
            or self._random("drop")

    def blocks(self, obj: str) -> bool:
        return self._take(lambda f: f["kind"] == "block_place" and f["object"] == obj) \
            is not None or self._random("block_place")

    def dropout(self, observation_no: int) -> bool:
        return self._take(
            lambda f: f["kind"] == "perception_dropout" and observation_no >= f["at_observation"]
        ) is not None or self._random("perception_dropout")

    def needs_offset(self, obj: str, aim: tuple[float, float]) -> bool:
        """True when this pick misses because it is aimed where the first one was (within
        4 mm); the fault fires when a pick aimed elsewhere gets through."""
        if not any(f["kind"] == "grasp_needs_offset" and f["object"] == obj
                   for f in self.pending):
            return False
        first = self.first_aim.setdefault(obj, aim)
        if math.dist(first, aim) < 0.004:
            return True
        self._take(lambda f: f["kind"] == "grasp_needs_offset" and f["object"] == obj)
        return False

    def missed(self, observation_no: int, names) -> set[str]:
        """Objects missing from this observation, of ``names``: the ones it would have seen
        (a fault waits for a look that would see its object)."""
        out = set()
        for name in sorted(names):
            if self._take(lambda f, n=name: f["kind"] == "missed_detection"
                          and f["object"] == n and observation_no >= f["at_observation"]):
                out.add(name)
        if names and self._random("missed_detection"):
            out.add(self.rng.choice(sorted(names)))
        return out

    def ghost(self, observation_no: int) -> dict | None:
        """A false detection due in this observation (its ``name`` and ``position``)."""
        f = self._take(lambda f: f["kind"] == "false_detection"
                       and observation_no >= f["at_observation"])
        if f is None and self._random("false_detection"):
            self.ghosts += 1
            f = {"kind": "false_detection", "name": f"ghost-{self.ghosts}"}
        return f

    def _persistent(self, kind: str) -> dict | None:
        """A fault that holds for good: taken (recorded) at its first use, then kept."""
        if kind not in self.persistent:
            f = self._take(lambda f: f["kind"] == kind)
            if f is None:
                return None
            self.persistent[kind] = f
        return self.persistent[kind]

    def biases(self) -> dict[str | None, tuple[float, float]]:
        """Perception biases by object (``None``: every object), taken at the first call."""
        while (f := self._take(lambda f: f["kind"] == "perception_bias")) is not None:
            self.bias_by[f.get("object")] = (float(f["offset"][0]), float(f["offset"][1]))
        return self.bias_by

    def localisation_error(self) -> float:
        f = self._persistent("localisation_error")
        return 0.0 if f is None else float(f["max_m"])

    def arm_unreachable(self, command_no: int) -> bool:
        return self._take(lambda f: f["kind"] == "arm_unreachable"
                          and command_no >= f["at_command"]) is not None \
            or self._random("arm_unreachable")
