"""Key expressions, the protocol version, the messages and the JSON codec (mirrors the Rust
``protocol`` crate; the fixtures in ``protocol/fixtures`` are checked by both)."""


import json
import types
from collections.abc import Mapping
from typing import Any, Literal, NotRequired, TypedDict, Union, get_args, get_origin, get_type_hints

from .keys import Keys as Keys  # re-exported: generated from protocol/src/keys.rs

#: The protocol major version (docs/PROTOCOL.md, "Version policy").
VERSION = 2

#: How often the executor and the robot bridge publish a heartbeat (s); as the Rust side.
HEARTBEAT_PERIOD_S = 0.2

#: The world frame, and the planner messages' table frame.
MAP_FRAME = "map"
TABLE_FRAME = "table"

#: A cancelled goal's terminal result is published within this time of the cancel ack (s).
CANCEL_RESULT_WITHIN_S = 2.0

# -- the messages, as the Rust types declare them ---------------------------------------------
# Each TypedDict below is both the static type mypy checks the bridges against and the runtime
# schema `check` validates every incoming message with, nested fields included: field names,
# required or optional (`NotRequired`), and types. Extra fields are refused, as the Rust side
# refuses them (`deny_unknown_fields`), except where the Rust type allows them (the instance).

Xy = list[float]  # [x, y] in metres (world) or planner units (problems and plans)
Joints = list[float]  # DOF = 8: torso lift, then the seven arm joints


class Pose(TypedDict):
    x: float
    y: float
    yaw: float


class Header(TypedDict):
    """The frame of a message's poses, and when they held on the sender's clock (s)."""

    frame_id: str
    stamp: float


class NavigateCommand(TypedDict):
    kind: Literal["navigate"]
    pose: Pose


class GripperGoal(TypedDict):
    position: float  # finger gap (m)
    max_effort: float  # N


class ArmMotion(TypedDict):
    """Joint waypoints per phase, in `joints` order; the bridge sets the timing."""

    joints: list[str]
    pregrasp: list[Joints]
    descend: list[Joints]
    gripper: GripperGoal
    retreat: list[Joints]


class PickCommand(TypedDict):
    kind: Literal["pick"]
    object: str
    position: Xy
    yaw: float
    arm: ArmMotion


class PlaceCommand(TypedDict):
    kind: Literal["place"]
    object: str
    position: Xy
    yaw: float
    arm: ArmMotion


Command = NavigateCommand | PickCommand | PlaceCommand


class ActionGoal(TypedDict):
    v: int
    goal_id: int
    task_id: str
    header: Header
    deadline_s: float
    command: Command


class GoalAck(TypedDict):
    v: int
    goal_id: int
    accepted: bool
    reason: NotRequired[str | None]


class CancelRequest(TypedDict):
    v: int
    goal_id: int


class CancelAck(TypedDict):
    v: int
    goal_id: int
    cancelled: bool


class ActionFeedback(TypedDict):
    v: int
    seq: int
    goal_id: int
    header: Header
    phase: str
    progress: float
    robot: Pose


# The reasons a bridge may send (what the mock sends is checked against this by mypy).
Failure = Literal[
    "grasp_missed", "nothing_held", "placement_blocked", "navigation_failed", "unreachable",
    "bad_command", "emergency_stop", "controller_failed", "motion_planning_failed", "collision",
    "timeout", "perception_failed",
]


class Succeeded(TypedDict):
    status: Literal["succeeded"]


class Failed(TypedDict):
    status: Literal["failed"]
    # Any text: a receiver keeps a reason it does not know (Rust `Failure::Unknown`) rather
    # than refusing the result, so the schema does not restrict it to `Failure`.
    reason: str
    message: str


class Cancelled(TypedDict):
    status: Literal["cancelled"]


Outcome = Succeeded | Failed | Cancelled


class ActionResult(TypedDict):
    v: int
    seq: int
    goal_id: int
    header: Header
    outcome: Outcome
    robot: Pose
    holding: NotRequired[str | None]


class Heartbeat(TypedDict):
    v: int
    seq: int
    sender: str
    period_s: float


class RobotStatusRequest(TypedDict):
    v: int
    request_id: str


CommandKind = Literal["navigate", "pick", "place"]
GoalState = Literal["running", "cancelling"]


class GoalInFlight(TypedDict):
    goal_id: int
    task_id: str
    kind: CommandKind
    state: GoalState


class RobotStatus(TypedDict):
    v: int
    request_id: str
    bridge: str
    goal: GoalInFlight | None
    holding: str | None
    emergency_stop: bool
    last_result: ActionResult | None
    #: The robot's clock minus the bridge's (s), where the bridge measures it.
    clock_offset_s: NotRequired[float]


class ObservedObject(TypedDict):
    name: str
    position: Xy


class ObserveRequest(TypedDict):
    v: int
    request_id: str
    #: Table points to point the camera at, one image each, merged; absent: the default view.
    look_at: NotRequired[list[Xy]]
    #: Where the executor believes objects are: each one not seen is said why (``unseen``).
    expect: NotRequired[list[ObservedObject]]


UnseenWhy = Literal["out_of_view", "hidden", "not_there"]


class Unseen(TypedDict):
    name: str
    why: UnseenWhy


class Observation(TypedDict):
    v: int
    request_id: str
    seq: int
    header: Header
    robot: Pose
    objects: list[ObservedObject]
    holding: str | None
    #: Absent: the bridge does not model its camera (every miss counts as one in view).
    unseen: NotRequired[list[Unseen]]


class GroundTruthRequest(TypedDict):
    v: int


class GroundTruth(TypedDict):
    v: int
    header: Header
    robot: Pose
    objects: list[ObservedObject]
    holding: str | None
    faults: list[str]


class ObjectGoal(TypedDict):
    name: str
    position: Xy


class Task(TypedDict):
    task_id: str
    header: Header
    goals: list[ObjectGoal]


class Submit(TypedDict):
    kind: Literal["submit"]
    task: Task


class Bare(TypedDict):
    kind: Literal["replan", "pause", "resume", "abort", "stop", "status"]


class OperatorCommand(TypedDict):
    v: int
    command_id: str
    command: Submit | Bare


State = Literal[
    "idle", "observing", "planning", "executing", "paused", "stopped", "waiting_for_robot",
    "waiting_for_planner", "succeeded", "failed", "aborted",
]


class CurrentAction(TypedDict):
    plan_id: int
    index: int
    object: str
    pick: Xy
    place: Xy


class NotAtGoal(TypedDict):
    name: str
    position: Xy | None
    reason: str


class GoalProgress(TypedDict):
    goal_id: int
    kind: CommandKind
    phase: str
    fraction: float
    robot: Pose


class Metrics(TypedDict):
    elapsed_s: float
    goals_sent: int
    goals_failed: int
    plan_cost: NotRequired[float | None]
    counts: NotRequired[dict[str, int]]


class Status(TypedDict):
    v: int
    seq: int
    header: Header
    task_id: str | None
    state: State
    current_action: CurrentAction | None
    done: int
    total: int
    replans: int
    faults_recovered: int
    not_at_goal: list[NotAtGoal]
    message: str
    progress: NotRequired[GoalProgress | None]
    metrics: NotRequired[Metrics | None]
    planner: NotRequired[str | None]  # "service <algorithm>" or "fallback <algorithm>"


class OperatorReply(TypedDict):
    v: int
    command_id: str
    accepted: bool
    reason: NotRequired[str | None]
    status: Status


EventStep = Literal[
    "task", "observe", "plan", "navigate", "pick", "place", "put_down", "pause", "stop",
    "resume", "wait_for_robot", "wait_for_planner",
]


class PhaseStarted(TypedDict):
    phase: Literal["started"]


class PhaseSucceeded(TypedDict):
    phase: Literal["succeeded"]


class PhaseFailed(TypedDict):
    phase: Literal["failed"]
    reason: str


class EventData(TypedDict):
    goal_id: NotRequired[int]
    attempt: NotRequired[int]
    pose: NotRequired[Pose]
    position: NotRequired[Xy]
    cost: NotRequired[float]
    actions: NotRequired[int]


class Event(TypedDict):
    v: int
    seq: int
    t: float
    header: Header
    task_id: str | None
    step: EventStep
    phase: PhaseStarted | PhaseSucceeded | PhaseFailed
    object: NotRequired[str | None]
    detail: str
    data: NotRequired[EventData]


class TableSize(TypedDict):
    width: float
    height: float


class RobotStart(TypedDict):
    model: Literal["stationary", "mobile"]
    start: Xy


class Instance(TypedDict):
    """Extra fields are allowed (provenance), as the Rust `Instance` allows them."""

    table: TableSize
    radius: float
    manipulation_cost: NotRequired[float]
    robot: RobotStart
    start: list[Xy]
    goal: list[Xy]


class Action(TypedDict):
    object: int
    pick: Xy
    place: Xy
    pick_from: NotRequired[Pose]  # base stand points, table frame, planner units
    place_from: NotRequired[Pose]


class Plan(TypedDict):
    algorithm: str
    cost: float
    actions: list[Action]
    stats: NotRequired[dict[str, Any]]


class PlanRequest(TypedDict):
    v: int
    request_id: str
    header: Header
    problem: Instance
    algorithm: str
    timeout_s: float
    iterations: NotRequired[int | None]
    seed: int
    warm_start: NotRequired[Plan | None]


class PlanCancel(TypedDict):
    v: int
    request_id: str


class PlanCancelAck(TypedDict):
    v: int
    request_id: str
    cancelled: bool


class Solved(TypedDict):
    status: Literal["solved"]
    plan: Plan


class PlanError(TypedDict):
    status: Literal["error"]
    kind: Literal[
        "bad_request", "invalid_problem", "invalid_option", "no_plan", "infeasible", "cancelled",
    ]
    message: str


class PlanReply(TypedDict):
    v: int
    request_id: str
    header: Header
    result: Solved | PlanError


class PlanUpdate(TypedDict):
    v: int
    seq: int
    request_id: str
    header: Header
    cost: float
    elapsed_s: float
    final: bool
    actions: list[Action]


#: Message kind -> its type.
KINDS: dict[str, Any] = {
    "action_goal": ActionGoal, "goal_ack": GoalAck, "cancel_request": CancelRequest,
    "cancel_ack": CancelAck, "action_feedback": ActionFeedback, "action_result": ActionResult,
    "observe_request": ObserveRequest, "observation": Observation,
    "robot_status_request": RobotStatusRequest, "robot_status": RobotStatus,
    "heartbeat": Heartbeat,
    "ground_truth_request": GroundTruthRequest, "ground_truth": GroundTruth,
    "operator_command": OperatorCommand, "operator_reply": OperatorReply, "status": Status,
    "event": Event, "plan_request": PlanRequest, "plan_reply": PlanReply,
    "plan_update": PlanUpdate, "plan_cancel": PlanCancel, "plan_cancel_ack": PlanCancelAck,
}

#: TypedDicts whose extra fields are allowed.
OPEN = {Instance}


class ProtocolError(ValueError):
    """A message that does not decode: names what is wrong."""


def _is_typeddict(t: Any) -> bool:
    return isinstance(t, type) and hasattr(t, "__required_keys__")


def _check_value(where: str, t: Any, v: Any) -> None:
    """Raises ProtocolError unless `v` is of type `t` (a TypedDict, a Literal, a union, a list,
    a dict or a plain type), naming the first path that is wrong."""
    origin = get_origin(t)
    if t is Any:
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
    hints = get_type_hints(td)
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


#: The largest payload any message may have (``protocol::codec::MAX_MESSAGE_BYTES``).
MAX_MESSAGE_BYTES = 1 << 20


def decode(kind: str, data: bytes) -> dict[str, Any]:
    """Decodes and checks one message; anything wrong is a ProtocolError naming it."""
    if len(data) > MAX_MESSAGE_BYTES:
        raise ProtocolError(
            f"{kind} message of {len(data)} bytes is over the {MAX_MESSAGE_BYTES}-byte limit")
    try:
        msg = json.loads(data)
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
    control, marked reliable, like ``protocol::session::reliable_publisher``. Progress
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
    first: the defaults (scouting off, a 10 s connect timeout with fast retries, ``mode``, a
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
