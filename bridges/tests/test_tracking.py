"""Names for an unnamed detector's objects (``rearrange_bridges.tracking``), worked by hand."""

import pytest
from rearrange_bridges.tracking import IdentityTracker

START = {"a": [0.30, 0.20], "b": [0.60, 0.20], "c": [0.90, 0.50]}


def test_the_first_look_names_objects_near_where_the_deployment_said():
    t = IdentityTracker(START)
    # Each seen up to 7 cm from where it was said to stand (the first gate is 10 cm).
    got = t.name([[0.95, 0.46], [0.36, 0.17], [0.62, 0.25]])
    assert got == {"a": (0.36, 0.17), "b": (0.62, 0.25), "c": (0.95, 0.46)}
    # From then on the tracks are where they were seen: a 5 cm jump is beyond the 4 cm gate.
    # Three unmatched tracks, one detection: not one-to-one, so the jump stays unknown.
    assert t.name([[0.41, 0.17]]) == {"unknown-1": (0.41, 0.17)}


def test_nearest_pairs_win_and_the_robots_own_moves_move_the_tracks():
    t = IdentityTracker(START)
    t.name([[0.30, 0.20], [0.60, 0.20], [0.90, 0.50]])
    t.picked("a")
    # While a is held nothing is named a, even a detection where it stood.
    got = t.name([[0.30, 0.21], [0.60, 0.20], [0.90, 0.50]])
    assert "a" not in got and got["b"] == (0.60, 0.20) and got["c"] == (0.90, 0.50)
    assert "unknown-1" in got
    t.placed("a", [0.60, 0.60])
    got = t.name([[0.601, 0.598], [0.60, 0.20], [0.90, 0.50]])
    assert got["a"] == (0.601, 0.598) and "unknown-2" not in got


def test_a_moved_object_keeps_its_name_by_elimination_only_when_that_is_certain():
    t = IdentityTracker(START)
    t.name([[0.30, 0.20], [0.60, 0.20], [0.90, 0.50]])
    # b moved by a person: its place is in view and empty, one detection is new.
    got = t.name([[0.30, 0.20], [1.00, 0.70], [0.90, 0.50]])
    assert got == {"a": (0.30, 0.20), "b": (1.00, 0.70), "c": (0.90, 0.50)}
    # Two new detections for one missing track: which is b is not certain.
    got = t.name([[0.30, 0.20], [0.20, 0.60], [0.40, 0.60], [0.90, 0.50]])
    assert "b" not in got and {"unknown-1", "unknown-2"} <= set(got)
    # A track out of view is not missing: no elimination.
    t2 = IdentityTracker(START)
    t2.name([[0.30, 0.20], [0.60, 0.20], [0.90, 0.50]])
    got = t2.name([[0.30, 0.20], [1.00, 0.70]], in_view=lambda p: p[0] < 0.5)
    assert got == {"a": (0.30, 0.20), "unknown-1": (1.00, 0.70)}


def test_bad_gates_are_refused():
    with pytest.raises(ValueError, match="gates"):
        IdentityTracker(START, gate_m=0.2, first_gate_m=0.1)


def test_a_moved_object_first_seen_as_new_gets_its_name_back_once_its_place_is_seen_empty():
    t = IdentityTracker(START)
    t.name([[0.30, 0.20], [0.60, 0.20], [0.90, 0.50]])
    # b moved; this look sees the new place but not b's old one (out of view): unknown.
    got = t.name([[1.00, 0.70], [0.90, 0.50]], in_view=lambda p: p[0] > 0.8)
    assert got == {"unknown-1": (1.00, 0.70), "c": (0.90, 0.50)}
    # A later look has b's old place in view and empty, and sees the unknown one again.
    got = t.name([[0.30, 0.20], [1.00, 0.70], [0.90, 0.50]])
    assert got == {"a": (0.30, 0.20), "b": (1.00, 0.70), "c": (0.90, 0.50)}
    assert "unknown-1" not in t.tracks


def test_a_look_of_several_images_keeps_only_the_name_a_later_image_gave():
    """One look, two images (the bridge gathers their detections by name): the first sees
    b's new place, not its old one, so the box is unknown; the second sees b's old place
    empty and the box again, and names it b by elimination. The look reports b once."""
    t = IdentityTracker(START)
    t.name([[0.30, 0.20], [0.60, 0.20], [0.90, 0.50]])
    seen: dict = {}
    seen.update(t.name([[1.00, 0.70], [0.90, 0.50]], in_view=lambda p: p[0] > 0.8))
    assert "unknown-1" in seen
    seen.update(t.name([[0.30, 0.20], [1.001, 0.70], [0.90, 0.50]]))
    assert set(seen) == {"unknown-1", "a", "b", "c"}, "both names gathered"
    merged = t.still_named(seen)
    assert merged == {"a": (0.30, 0.20), "b": (1.001, 0.70), "c": (0.90, 0.50)}
    # The held object keeps no track but is no stale name.
    t.picked("a")
    assert t.still_named({"a": (0.3, 0.2)}) == {"a": (0.3, 0.2)}
