"""Every decoder of every message, fed random and mutated bytes (from the fixtures): a clean
ProtocolError naming the message, never another exception; fed a fixture with any of its
numbers made non-finite or any of its keys repeated, the refusal itself, by its reason (as
``protocol/tests/fuzz.rs``). Hypothesis, seeded by its
database-free derandomised run so a failure reproduces."""

import json
import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from rearrange_bridges import protocol as P
from test_fixtures import KIND

FIX = Path(__file__).resolve().parents[2] / "protocol" / "fixtures" / f"v{P.VERSION}"
FIXTURES = sorted(FIX.glob("*.json"))
SETTINGS = settings(max_examples=100, derandomize=True, database=None, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def decodes_cleanly(kind: str, data: bytes) -> None:
    try:
        P.decode(kind, data)
    except P.ProtocolError:
        pass  # the one way a decoder may say no


@pytest.mark.parametrize("kind", sorted(P.KINDS))
@SETTINGS
@given(data=st.binary(max_size=512))
def test_random_bytes_are_a_protocol_error_or_a_message(kind, data):
    decodes_cleanly(kind, data)


def mutations():
    """A fixture's bytes with bytes flipped, cut, inserted or duplicated."""
    return st.tuples(
        st.sampled_from(FIXTURES),
        st.lists(st.tuples(st.sampled_from(["flip", "cut", "insert", "dup"]),
                           st.integers(min_value=0, max_value=10_000),
                           st.integers(min_value=0, max_value=255)), min_size=1, max_size=6))


def mutate(data: bytes, ops) -> bytes:
    b = bytearray(data)
    for op, at, byte in ops:
        i = at % (len(b) + 1)
        if op == "flip" and b:
            b[i % len(b)] ^= byte or 1
        elif op == "cut":
            del b[i:]
        elif op == "insert":
            b.insert(i, byte)
        elif op == "dup":
            b[i:i] = b[i:i + 16]
    return bytes(b)


@pytest.mark.parametrize("kind", sorted(P.KINDS))
@SETTINGS
@given(case=mutations())
def test_mutated_fixtures_are_a_protocol_error_or_a_message(kind, case):
    path, ops = case
    decodes_cleanly(kind, mutate(path.read_bytes(), ops))


@pytest.mark.parametrize("kind", sorted(P.KINDS))
@SETTINGS
@given(value=st.recursive(st.none() | st.booleans() | st.floats() | st.integers() | st.text(),
                          lambda kids: st.lists(kids) | st.dictionaries(st.text(), kids),
                          max_leaves=30))
def test_any_json_value_is_a_protocol_error_or_a_message(kind, value):
    decodes_cleanly(kind, json.dumps(value).encode())


def test_deep_nesting_and_oversize_are_refused_by_name():
    with pytest.raises(P.ProtocolError, match="nested too deeply"):
        P.decode("status", b"[" * 100_000)
    with pytest.raises(P.ProtocolError, match="over the 1048576-byte limit"):
        P.decode("status", b" " * (P.MAX_MESSAGE_BYTES + 1))


def numbers(text: str) -> list[tuple[int, int]]:
    """The spans of the number values in a fixture's text (after ``:``, ``[`` or ``,``)."""
    out = []
    for m in re.finditer(r"[-0-9][0-9.eE+-]*", text):
        before = text[:m.start()].rstrip()
        if before and before[-1] in ":[," and not text[:m.start()].endswith('"'):
            out.append(m.span())
    return out


def with_key_twice(v, nth: list[int]) -> str:
    """``v`` as JSON text with the ``nth[0]``-th key met (depth first) written twice."""
    if isinstance(v, dict):
        parts = []
        for k, x in v.items():
            twice = nth[0] == 0
            nth[0] -= 1
            for _ in range(2 if twice else 1):
                parts.append(f"{json.dumps(k)}:{with_key_twice(x, nth)}")
        return "{" + ",".join(parts) + "}"
    if isinstance(v, list):
        return "[" + ",".join(with_key_twice(x, nth) for x in v) + "]"
    return json.dumps(v)


def key_count(v) -> int:
    if isinstance(v, dict):
        return len(v) + sum(key_count(x) for x in v.values())
    if isinstance(v, list):
        return sum(key_count(x) for x in v)
    return 0


@SETTINGS
@given(path=st.sampled_from(FIXTURES), at=st.integers(min_value=0),
       token=st.sampled_from(["NaN", "Infinity", "-Infinity", "1e999", "-2e400"]))
def test_a_non_finite_number_anywhere_is_refused_as_such(path, at, token):
    text = path.read_text()
    spots = numbers(text)
    assert spots, path
    a, b = spots[at % len(spots)]
    with pytest.raises(P.ProtocolError, match="non-finite number"):
        P.decode(KIND[path.stem], (text[:a] + token + text[b:]).encode())


@SETTINGS
@given(path=st.sampled_from(FIXTURES), at=st.integers(min_value=0))
def test_a_repeated_key_anywhere_is_refused_by_name(path, at):
    v = json.loads(path.read_text())
    text = with_key_twice(v, [at % key_count(v)])
    with pytest.raises(P.ProtocolError, match="duplicate key `"):
        P.decode(KIND[path.stem], text.encode())
