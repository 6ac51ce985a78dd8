"""Key expressions, the protocol version, the messages and the JSON codec, as the Rust
``protocol`` crate: the keys and the message types are generated from it (``keys.py``,
``messages.py``); the checker and the codec are here. The fixtures in ``protocol/fixtures``
are checked by both languages."""


import json
import math
import types
from collections.abc import Mapping
from typing import (
    Annotated,
    Any,
    Literal,
    NotRequired,
    Union,
    get_args,
    get_origin,
    get_type_hints,
)

from .keys import Keys as Keys  # re-exported: generated from protocol/src/keys.rs
from .messages import *  # noqa: F403  (re-exported: the message types, generated)
from .messages import (
    KINDS,
    MAP_FRAME,
    MAX_LINK_MESSAGE_BYTES,
    MAX_MESSAGE_BYTES,
    OPEN,
    VERSION,
    ArmMotion,
    Header,
)

# The messages are generated from the Rust types (``messages.py``, from the JSON Schema
# ``protocol::schema`` exports): each TypedDict there is both the static type mypy checks the
# bridges against and the runtime schema `check` below validates every incoming message with,
# nested fields included: field names, required or optional (`NotRequired`), and types. Extra
# fields are refused, as the Rust side refuses them (`deny_unknown_fields`), except in the
# types the Rust side leaves open (`OPEN`: the instance, the plan).


class ProtocolError(ValueError):
    """A message that does not decode: names what is wrong."""


def _is_typeddict(t: Any) -> bool:
    return isinstance(t, type) and hasattr(t, "__required_keys__")


#: The range of each integer format of the schema (``Annotated[int, "<format>"]`` in
#: ``messages.py``) and the Rust type's name, as serde names it in its refusal.
INT_RANGES: dict[str, tuple[int, int, str]] = {
    "uint": (0, 2**64 - 1, "usize"),
    **{f"uint{b}": (0, 2**b - 1, f"u{b}") for b in (8, 16, 32, 64)},
    **{f"int{b}": (-(2 ** (b - 1)), 2 ** (b - 1) - 1, f"i{b}") for b in (8, 16, 32, 64)},
}


def _check_value(where: str, t: Any, v: Any) -> None:
    """Raises ProtocolError unless `v` is of type `t` (a TypedDict, a Literal, a union, a list,
    a dict or a plain type), naming the first path that is wrong."""
    origin = get_origin(t)
    if t is Any:
        return
    if origin is Annotated:
        base, fmt = get_args(t)[:2]
        _check_value(where, base, v)
        lo, hi, rust = INT_RANGES[fmt]
        if not -(2**63) <= v <= 2**64 - 1:
            # serde_json reads an integer beyond i64 and u64 as a float and refuses that,
            # writing it in the shortest exponent form, as Python's repr does.
            raise ProtocolError(f"{where}: invalid type: floating point `{float(v)!r}`, "
                                f"expected {rust}")
        if not lo <= v <= hi:
            # serde's words for the same refusal.
            raise ProtocolError(f"{where}: invalid value: integer `{v}`, expected {rust}")
        return
    if origin is NotRequired:
        return _check_value(where, get_args(t)[0], v)
    if origin is Literal:
        if v not in get_args(t):
            raise ProtocolError(f"{where}: {v!r} is not one of {list(get_args(t))}")
        return
    if origin in (Union, types.UnionType):
        errors = []
        for alt in get_args(t):
            try:
                _check_value(where, alt, v)
                return
            except _TagMismatch:
                continue
            except ProtocolError as e:
                errors.append(str(e))
        if not errors:
            # A tagged union none of whose tags matched: name them all.
            tags = [x for alt in get_args(t) for x in _tags(alt)]
            got = v.get(_tag_field(get_args(t)[0])) if isinstance(v, dict) else v
            raise ProtocolError(f"{where}: unknown kind {got!r}; expected one of {tags}")
        raise ProtocolError(" / ".join(errors))
    if origin is list:
        if not isinstance(v, list):
            raise ProtocolError(f"{where}: expected a list, got {type(v).__name__}")
        (item,) = get_args(t)
        for i, x in enumerate(v):
            _check_value(f"{where}[{i}]", item, x)
        return
    if origin is dict or t is dict:
        if not isinstance(v, dict):
            raise ProtocolError(f"{where}: expected an object, got {type(v).__name__}")
        args = get_args(t)
        if len(args) == 2:
            for k, x in v.items():
                _check_value(f"{where}.{k}", args[1], x)
        return
    if _is_typeddict(t):
        _check_fields(where, t, v)
        return
    if t is type(None):
        if v is not None:
            raise ProtocolError(f"{where}: expected null, got {v!r}")
        return
    if t is float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ProtocolError(f"{where}: expected a number, got {v!r}")
        return
    if t is int:
        if isinstance(v, bool) or not isinstance(v, int):
            raise ProtocolError(f"{where}: expected an integer, got {v!r}")
        return
    if not isinstance(v, t):
        raise ProtocolError(f"{where}: expected {t.__name__}, got {type(v).__name__}")


class _TagMismatch(ProtocolError):
    """A tagged-union alternative whose tag field does not match: try the next one."""


def _tag_field(td: Any) -> str | None:
    """The field of a TypedDict whose type is a Literal (the union tag), if any."""
    if not _is_typeddict(td):
        return None
    for k, t in get_type_hints(td).items():
        if get_origin(t) is Literal:
            return k
    return None


def _tags(td: Any) -> list[Any]:
    f = _tag_field(td)
    return list(get_args(get_type_hints(td)[f])) if f else []


def _check_fields(where: str, td: Any, msg: Any) -> None:
    if not isinstance(msg, dict):
        raise ProtocolError(f"{where}: expected a JSON object, got {type(msg).__name__}")
    hints = get_type_hints(td, include_extras=True)
    tag = _tag_field(td)
    if tag is not None and msg.get(tag) not in get_args(hints[tag]):
        raise _TagMismatch(f"{where}.{tag}: {msg.get(tag)!r} is not one of {_tags(td)}")
    missing = td.__required_keys__ - msg.keys()
    if missing:
        raise ProtocolError(f"{where}: missing field(s) {sorted(missing)}")
    extra = msg.keys() - hints.keys()
    if extra and td not in OPEN:
        raise ProtocolError(f"{where}: unknown field(s) {sorted(extra)}")
    for k, t in hints.items():
        if k in msg:
            _check_value(f"{where}.{k}", t, msg[k])


def check(kind: str, msg: Any) -> dict[str, Any]:
    """Checks a decoded message's version and every field, nested ones included; returns it."""
    if not isinstance(msg, dict):
        raise ProtocolError(f"{kind}: expected a JSON object, got {type(msg).__name__}")
    if msg.get("v") != VERSION:
        raise ProtocolError(
            f"{kind} message has protocol version {msg.get('v')!r}, this bridge speaks {VERSION}"
        )
    _check_fields(kind, KINDS[kind], msg)
    return msg


#: The longest id accepted (``protocol::codec::strict::MAX_ID_CHARS``).
MAX_ID_CHARS = 128
#: The reason for a non-finite number (``protocol::codec::strict::NON_FINITE``).
NON_FINITE = "non-finite number"


class _Refused(ValueError):
    """A strict-parse refusal (``protocol::codec::strict``): its reason, word for word."""


def _non_finite(_: str) -> Any:
    raise _Refused(NON_FINITE)


def _finite_float(text: str) -> float:
    x = float(text)
    if not math.isfinite(x):
        raise _Refused(NON_FINITE)
    return x


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in pairs:
        if k in out:
            raise _Refused(f"duplicate key `{k}`")
        out[k] = v
    return out


def is_identifier(s: str) -> bool:
    """A short printable identifier: 1 to ``MAX_ID_CHARS`` printable ASCII characters, no
    space (``protocol::codec::strict::is_identifier``)."""
    return 1 <= len(s) <= MAX_ID_CHARS and all("!" <= c <= "~" for c in s)


def _check_ids(v: Any) -> None:
    if isinstance(v, dict):
        for k, x in v.items():
            if (k.endswith("_id") and isinstance(x, str) and not is_identifier(x)
                    and not (k == "request_id" and x == "")):
                raise _Refused(f"`{k}` is not a short printable identifier (1 to {MAX_ID_CHARS}"
                               " printable ASCII characters, no spaces)")
            _check_ids(x)
    elif isinstance(v, list):
        for x in v:
            _check_ids(x)


def strict_loads(data: bytes | str) -> Any:
    """``json.loads`` refusing what ``protocol::codec::strict`` refuses, with its reasons: a
    key twice in one object, ``NaN``, ``Infinity`` and numbers that overflow to it, and ids
    that are not short printable identifiers (raised as ``ValueError``)."""
    v = json.loads(data, parse_constant=_non_finite, parse_float=_finite_float,
                   object_pairs_hook=_unique_keys)
    _check_ids(v)
    return v


def decode(kind: str, data: bytes) -> dict[str, Any]:
    """Decodes and checks one message; anything wrong is a ProtocolError naming it. The
    strict parse's refusals read as Rust's: ``malformed <kind> message: <reason>``."""
    if len(data) > MAX_MESSAGE_BYTES:
        raise ProtocolError(
            f"{kind} message of {len(data)} bytes is over the {MAX_MESSAGE_BYTES}-byte limit")
    try:
        msg = strict_loads(data)
    except _Refused as e:
        raise ProtocolError(f"malformed {kind} message: {e}") from None
    except (ValueError, UnicodeDecodeError) as e:
        raise ProtocolError(f"{kind}: malformed JSON: {e}") from e
    except RecursionError:
        raise ProtocolError(f"{kind}: malformed JSON: nested too deeply") from None
    return check(kind, msg)


def payload(query: Any) -> bytes:
    """A zenoh query's payload as bytes (empty when it carries none)."""
    p = query.payload
    return b"" if p is None else bytes(p.to_bytes())


def header(frame_id: str = MAP_FRAME, stamp: float | None = None) -> Header:
    """A header in `frame_id`, stamped on this process's monotonic clock unless given."""
    import time

    return {"frame_id": frame_id, "stamp": time.monotonic() if stamp is None else stamp}


def arm_problem(arm: ArmMotion) -> str | None:
    """Why an arm motion cannot run as sent (as Rust ``ArmMotion::check``), or None."""
    if len(arm["joints"]) != 8:
        return f"{len(arm['joints'])} joint names, expected 8"
    for name in ("pregrasp", "descend", "retreat"):
        phase = arm[name]
        if not phase:
            return f"phase `{name}` has no waypoints"
        for i, q in enumerate(phase):
            if len(q) != 8:
                return f"phase `{name}` waypoint {i} has {len(q)} joints, expected 8"
            if any(x != x or x in (float("inf"), float("-inf")) for x in q):
                return f"phase `{name}` waypoint {i} is not finite"
    return None


def encode(msg: Mapping[str, Any]) -> bytes:
    return json.dumps(msg, separators=(",", ":")).encode()


def reliable_publisher(session: Any, key: str) -> Any:
    """A publisher for messages that must not be lost (robot results): blocking congestion
    control, marked reliable, like ``protocol::pubsub::Delivery::Reliable``. Progress
    (feedback) keeps zenoh's drop-on-congestion default."""
    import zenoh

    return session.declare_publisher(
        key, encoding=zenoh.Encoding.APPLICATION_JSON,
        congestion_control=zenoh.CongestionControl.BLOCK,
        reliability=zenoh.Reliability.RELIABLE,
    )


#: Where the executor's router listens by default (``protocol::session::DEFAULT_ENDPOINT``).
DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def _leaves(prefix: str, v: Any, out: list[tuple[str, Any]]) -> None:
    if isinstance(v, dict) and v:
        for k, x in v.items():
            _leaves(f"{prefix}/{k}" if prefix else k, x, out)
    else:
        out.append((prefix, v))


def zenoh_file_leaves(path: str) -> list[tuple[str, Any]]:
    """The fields a standard zenoh JSON5 file sets, as (``a/b/c``, value); errors name it."""
    import json5

    try:
        v = json5.loads(open(path).read())
    except OSError as e:
        raise ValueError(f"zenoh config {path}: {e}") from None
    except ValueError as e:
        raise ValueError(f"{path}: not a zenoh JSON5 file: {e}") from None
    if not isinstance(v, dict):
        raise ValueError(f"{path}: a zenoh config is a JSON5 object")
    out: list[tuple[str, Any]] = []
    _leaves("", v, out)
    return out


def zenoh_config(connect: list[str] | None = None, listen: list[str] | None = None,
                 mode: str = "client", file: str | None = None):
    """A zenoh config by the one precedence (``protocol::session::ZenohConfig``), lowest
    first: the defaults (scouting off, a 10 s connect timeout with fast retries, links that
    refuse messages over ``MAX_LINK_MESSAGE_BYTES``, ``mode``, a
    client connecting to ``DEFAULT_ENDPOINT``), then every field of the zenoh JSON5 ``file``
    (TLS, authentication, access control...), then the endpoints named here (``connect``,
    ``listen``: None = not named)."""
    import zenoh

    c = zenoh.Config()

    def put(key: str, value: Any, origin: str) -> None:
        try:
            c.insert_json5(key, json.dumps(value))
        except Exception as e:
            raise ValueError(f"{origin}: cannot set `{key}` to {value!r}: {e}") from None

    defaults: list[tuple[str, Any]] = [
        ("mode", mode),
        ("connect/endpoints", [DEFAULT_ENDPOINT] if mode == "client" else []),
        ("listen/endpoints", []),
        ("scouting/multicast/enabled", False),
        ("scouting/gossip/enabled", False),
        ("connect/timeout_ms", 10000),
        ("transport/link/rx/max_message_size", MAX_LINK_MESSAGE_BYTES),
        ("connect/retry", {"period_init_ms": 100, "period_max_ms": 1000,
                           "period_increase_factor": 2}),
    ]
    for k, v in defaults:
        put(k, v, "defaults")
    if file is not None:
        for k, v in zenoh_file_leaves(file):
            put(k, v, file)
    if connect is not None:
        put("connect/endpoints", connect, "connect")
    if listen is not None:
        put("listen/endpoints", listen, "listen")
    return c
