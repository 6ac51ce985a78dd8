"""The mock's closest-edge rule agrees with the Rust one (cost model, approach pose, the
executor's view of the base) on every case the Rust rule wrote to its fixture."""

from __future__ import annotations

import json
import math
from pathlib import Path

from rearrange_bridges.world import closest_edge

FIXTURE = Path(__file__).resolve().parents[2] / "rearrange_types" / "fixtures" / "edge_rule.json"


def _walk(width: float, height: float, a: tuple[float, float], b: tuple[float, float]) -> float:
    d = abs(closest_edge(width, height, a)[2] - closest_edge(width, height, b)[2])
    return min(d, 2 * (width + height) - d)


def test_every_case_matches_the_rust_rule() -> None:
    doc = json.loads(FIXTURE.read_text())
    cases = doc["cases"]
    edges = {c["closest"]["edge"] for c in cases}
    assert edges == {"bottom", "right", "top", "left"}, "the fixture covers every edge"
    for c in cases:
        t, p, want = c["table"], tuple(c["point"]), c["closest"]
        edge, point, arc = closest_edge(t["width"], t["height"], (p[0], p[1]))
        assert edge == want["edge"], c
        assert math.isclose(point[0], want["point"][0], abs_tol=1e-12), c
        assert math.isclose(point[1], want["point"][1], abs_tol=1e-12), c
        assert math.isclose(arc, want["arc"], rel_tol=1e-12, abs_tol=1e-12), c
    for w in doc["walks"]:
        t = w["table"]
        got = _walk(t["width"], t["height"], tuple(w["a"]), tuple(w["b"]))
        assert math.isclose(got, w["walk"], rel_tol=1e-12, abs_tol=1e-12), w


def test_ties_follow_the_documented_order() -> None:
    # Written independently of the fixture: equidistant points go bottom, right, top, left.
    assert closest_edge(4.0, 2.0, (0.5, 0.5))[0] == "bottom"
    assert closest_edge(4.0, 2.0, (3.5, 1.5))[0] == "right"
    assert closest_edge(2.0, 2.0, (0.5, 1.5))[0] == "top"
    assert closest_edge(4.0, 2.0, (-1.0, 1.0)) == ("left", (0.0, 1.0), 11.0)
