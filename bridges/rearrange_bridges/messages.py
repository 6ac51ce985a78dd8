"""The protocol's message types. GENERATED from ``protocol/schema/messages.json`` (the JSON
Schema the Rust types export, ``protocol::schema``) by ``scripts/gen-python-messages.py``: do
not edit. ``bridges/tests/test_messages.py`` fails when this file is not what the generator
makes of the schema, and ``protocol/tests/fixtures.rs`` when the schema is not the Rust types.

Each TypedDict is both the static type mypy checks the bridges against and the runtime schema
``protocol.check`` validates every incoming message with."""

from typing import Annotated, Any, Literal, NotRequired, TypedDict

#: The protocol major version (docs/PROTOCOL.md, "Version policy").
VERSION = 2

#: The protocol's named values, as the crate defines them.
CANCEL_RESULT_WITHIN_S = 2.0
HEARTBEAT_PERIOD_S = 0.2
MAP_FRAME = "map"
MAX_LINK_MESSAGE_BYTES = 1114112
MAX_MESSAGE_BYTES = 1048576
TABLE_FRAME = "table"


class Header(TypedDict):
    """Where the poses and positions of a message are, and when they were true."""

    #: `MAP_FRAME` or `TABLE_FRAME`.
    frame_id: str
    #: Seconds on the sender's clock: a bridge's is its robot's (ROS time on a robot, the mock's
    #: monotonic clock in tests); the executor's, the planner service's and the operator's are
    #: seconds since that process started (`stamp_now`). Receivers order by it only against the same
    #: sender.
    stamp: float


class Pose2(TypedDict):
    """A base pose on the floor: position (m) and heading (rad) in the world frame."""

    x: float
    y: float
    yaw: float


class ActionFeedback(TypedDict):
    """Publication on `robot/action/feedback` while a goal runs."""

    v: Annotated[int, "uint32"]
    #: Per bridge session, strictly increasing over feedback and results together.
    seq: Annotated[int, "uint64"]
    goal_id: Annotated[int, "uint64"]
    header: Header
    #: `navigating`, `pregrasp`, `descend`, `close`, `lift`, `open`, `retreat`.
    phase: str
    #: 0..1 within the goal.
    progress: float
    robot: Pose2


class NavigateCommand(TypedDict):
    """Drive the base to `pose` (the bridge's navigation goes around the table)."""

    kind: Literal["navigate"]
    pose: Pose2


class GripperGoal(TypedDict):
    """A gripper command, as `control_msgs/GripperCommand`: the finger gap to reach (m) and the most
    force to use getting there (N)."""

    position: float
    max_effort: float


class ArmMotion(TypedDict):
    """An overhand pick or place as joint waypoints per phase, in the order the arm runs them:
    `pregrasp` (from wherever the arm is to above the object), `descend` (the straight descent,
    ending at the grasp), the `gripper` closing (pick) or opening (place), then `retreat` (the
    lift or retreat, ending back above). Each waypoint is a joint vector in `joints` order (torso
    first, then the seven arm joints); no phase is empty."""

    #: The URDF joint names, in waypoint order.
    joints: list[str]
    pregrasp: list[list[float]]
    descend: list[list[float]]
    gripper: GripperGoal
    retreat: list[list[float]]


class PickCommand(TypedDict):
    """Overhand pick of the object at `position`: `arm` goes to the pre-grasp above it, descends,
    closes the gripper and lifts. `yaw` is the gripper's yaw in the world frame."""

    kind: Literal["pick"]
    object: str
    position: list[float]
    yaw: float
    arm: ArmMotion


class PlaceCommand(TypedDict):
    """Overhand place of the held object at `position`: pre-place above, descend, open, retreat."""

    kind: Literal["place"]
    object: str
    position: list[float]
    yaw: float
    arm: ArmMotion


#: What the robot is asked to do.
Command = NavigateCommand | PickCommand | PlaceCommand


class ActionGoal(TypedDict):
    """Query payload on `robot/action/goal` (executor -> bridge)."""

    v: Annotated[int, "uint32"]
    #: Unique per executor session and strictly increasing; results carry it back.
    goal_id: Annotated[int, "uint64"]
    task_id: str
    #: The frame of the command's pose or position (`crate::MAP_FRAME`).
    header: Header
    #: The goal must end within this many seconds of being accepted; a bridge whose goal runs longer
    #: stops it and reports `Failure::Timeout`.
    deadline_s: float
    command: Command


class SucceededOutcome(TypedDict):
    status: Literal["succeeded"]


#: Why a goal failed: a known reason, or one this build does not know (kept as sent).
#: (open: a field of this type accepts any string)
Failure = Literal[
    "grasp_missed", "nothing_held", "placement_blocked", "navigation_failed", "unreachable",
    "bad_command", "emergency_stop", "controller_failed", "motion_planning_failed", "collision",
    "timeout", "perception_failed",
]


class FailedOutcome(TypedDict):
    status: Literal["failed"]
    reason: str
    message: str


class CancelledOutcome(TypedDict):
    status: Literal["cancelled"]


#: How a goal ended.
Outcome = SucceededOutcome | FailedOutcome | CancelledOutcome


class ActionResult(TypedDict):
    """Publication on `robot/action/result`: the end of a goal."""

    v: Annotated[int, "uint32"]
    seq: Annotated[int, "uint64"]
    goal_id: Annotated[int, "uint64"]
    header: Header
    outcome: Outcome
    #: Where the base ended up.
    robot: Pose2
    #: The object in the gripper after the goal, if any.
    holding: NotRequired[str | None]


class CancelAck(TypedDict):
    """Reply to a `CancelRequest`; `cancelled` is false when the goal was not running."""

    v: Annotated[int, "uint32"]
    goal_id: Annotated[int, "uint64"]
    cancelled: bool


class CancelRequest(TypedDict):
    """Query payload on `robot/action/cancel`."""

    v: Annotated[int, "uint32"]
    goal_id: Annotated[int, "uint64"]


#: The step an event is about.
EventStep = Literal[
    "task", "observe", "plan", "navigate", "pick", "place", "put_down", "pause", "stop",
    "wait_for_robot", "wait_for_planner", "resume",
]


class StartedEventPhase(TypedDict):
    phase: Literal["started"]


class SucceededEventPhase(TypedDict):
    phase: Literal["succeeded"]


class FailedEventPhase(TypedDict):
    phase: Literal["failed"]
    reason: str


EventPhase = StartedEventPhase | SucceededEventPhase | FailedEventPhase


class EventData(TypedDict):
    """Typed facts of an `Event` beside its human text."""

    actions: NotRequired[Annotated[int, "uint"] | None]
    #: 1-based attempt of a retried step.
    attempt: NotRequired[Annotated[int, "uint32"] | None]
    #: A plan's cost (planner units) and length.
    cost: NotRequired[float | None]
    #: The robot goal the event is about.
    goal_id: NotRequired[Annotated[int, "uint64"] | None]
    #: A base pose: a navigation's goal when started, where the base is when it ended.
    pose: NotRequired[Pose2 | None]
    #: A pick or place position.
    position: NotRequired[list[float] | None]


class Event(TypedDict):
    """Publication on `executor/events`: one per step start and end."""

    v: Annotated[int, "uint32"]
    seq: Annotated[int, "uint64"]
    #: Seconds since the executor started.
    t: float
    #: The frame of `data`'s pose and position (`crate::MAP_FRAME`); `stamp` equals `t`.
    header: Header
    step: EventStep
    phase: EventPhase
    #: Human text.
    detail: str
    #: The same facts typed, for programs: every field optional.
    data: NotRequired[EventData]
    #: Object concerned, if any.
    object: NotRequired[str | None]
    task_id: NotRequired[str | None]


class GoalAck(TypedDict):
    """Reply to an `ActionGoal`."""

    v: Annotated[int, "uint32"]
    goal_id: Annotated[int, "uint64"]
    accepted: bool
    reason: NotRequired[str | None]


class ObservedObject(TypedDict):
    """One object seen on the table."""

    name: str
    position: list[float]


class GroundTruth(TypedDict):
    """The simulator's true state (tests only)."""

    v: Annotated[int, "uint32"]
    header: Header
    robot: Pose2
    objects: list[ObservedObject]
    #: Faults injected so far, in order (`grasp_miss`, `drop`, ...).
    faults: list[str]
    holding: NotRequired[str | None]


class GroundTruthRequest(TypedDict):
    """Query payload on `sim/ground_truth` (mock bridges only)."""

    v: Annotated[int, "uint32"]


class Heartbeat(TypedDict):
    """Publication on `executor/heartbeat` and `robot/heartbeat`."""

    v: Annotated[int, "uint32"]
    #: Per sender session, strictly increasing.
    seq: Annotated[int, "uint64"]
    #: `executor` or the bridge's name.
    sender: str
    #: The sender's period (s).
    period_s: float


#: Why an expected object is not in an observation (a bridge that models its camera).
UnseenWhy = Literal["out_of_view", "hidden", "not_there"]


class Unseen(TypedDict):
    """An expected object an observation does not list, and why."""

    name: str
    why: UnseenWhy


class Observation(TypedDict):
    """Reply on `robot/observe`: what perception sees now."""

    v: Annotated[int, "uint32"]
    request_id: str
    #: Per bridge session, strictly increasing.
    seq: Annotated[int, "uint64"]
    #: The frame of every pose and position below; `stamp` is when the scene was captured.
    header: Header
    robot: Pose2
    #: Objects on the table (world frame); a held object is not listed here.
    objects: list[ObservedObject]
    holding: NotRequired[str | None]
    #: Each object of the request's `expect` that `objects` does not list, and why. Absent: the
    #: bridge does not say (every miss is taken as one at an object in view).
    unseen: NotRequired[list[Unseen] | None]


class ObserveRequest(TypedDict):
    """Query payload on `robot/observe`."""

    v: Annotated[int, "uint32"]
    request_id: str
    #: Where the executor believes objects are: a bridge that models its camera says of each one it
    #: does not see why (`Observation::unseen`).
    expect: NotRequired[list[ObservedObject]]
    #: Points on the table (world frame) to point the camera at, one image each, in order; the
    #: observation merges them. Empty: the bridge's own default view.
    look_at: NotRequired[list[list[float]]]


class ObjectGoal(TypedDict):
    name: str
    position: list[float]


class Task(TypedDict):
    """A rearrangement task: where named objects must end up, in the world frame. Objects on the
    table that the task does not name stay where they are."""

    task_id: str
    #: The frame of the goals: `crate::MAP_FRAME`.
    header: Header
    goals: list[ObjectGoal]


class SubmitOpCommand(TypedDict):
    """Start a task (refused while another runs)."""

    kind: Literal["submit"]
    task: Task


class ReplanOpCommand(TypedDict):
    """Re-observe and replan after the current step."""

    kind: Literal["replan"]


class PauseOpCommand(TypedDict):
    """Stop after the current step, with nothing held."""

    kind: Literal["pause"]


class ResumeOpCommand(TypedDict):
    kind: Literal["resume"]


class AbortOpCommand(TypedDict):
    """Stop safely: a held object is put down at a free spot first."""

    kind: Literal["abort"]


class StopOpCommand(TypedDict):
    """Hold still where the robot is, an object in the gripper or not (state `stopped`), until
    `resume` (re-observe and replan) or `abort` (put down what is held). Not an emergency stop:
    the robot's run-stop is."""

    kind: Literal["stop"]


class StatusOpCommand(TypedDict):
    """Just answer with the status."""

    kind: Literal["status"]


#: What the operator asks.
OpCommand = (
    SubmitOpCommand | ReplanOpCommand | PauseOpCommand | ResumeOpCommand | AbortOpCommand
    | StopOpCommand | StatusOpCommand
)


class OperatorCommand(TypedDict):
    """Query payload on `executor/command`."""

    v: Annotated[int, "uint32"]
    #: Unique per command; a repeated id is answered again, not executed again.
    command_id: str
    command: OpCommand


#: Executor state.
State = Literal[
    "idle", "observing", "planning", "executing", "succeeded", "failed", "aborted", "paused",
    "stopped", "waiting_for_robot", "waiting_for_planner",
]


class NotAtGoal(TypedDict):
    name: str
    reason: str
    #: Where it is (last observed), `None` if not seen or held.
    position: NotRequired[list[float] | None]


class ObjectAt(TypedDict):
    """An object and where it is (world frame)."""

    name: str
    position: list[float]


class CurrentAction(TypedDict):
    plan_id: Annotated[int, "uint64"]
    index: Annotated[int, "uint"]
    object: str
    pick: list[float]
    place: list[float]


class Metrics(TypedDict):
    """Counts and measures of the task so far."""

    #: Seconds since the task started.
    elapsed_s: float
    #: Robot goals sent, and how many of them failed.
    goals_sent: Annotated[int, "uint64"]
    goals_failed: Annotated[int, "uint64"]
    #: Metres the base walked in this task by the mobile model (from each drive's start to where it
    #: arrived, along the table's perimeter, the shorter way round).
    base_walk_m: NotRequired[float | None]
    #: How often each recovery and perception rule fired in this task, by rule name (`grasp.turned`,
    #: `perception.held_over`, ...; docs/PROTOCOL.md lists them).
    counts: NotRequired[dict[str, Annotated[int, "uint64"]]]
    #: Eq. A.1 over the pick-and-place actions the robot carried out in this task (planner units),
    #: each from where the one before it ended (a round's first from where the robot stood when it
    #: was planned).
    executed_cost: NotRequired[float | None]
    #: The failed goals by kind and cause, `<kind>.<cause>` (`pick.grasp_missed`,
    #: `navigate.timeout`, `place.preempted`, ...): what the retries and recoveries were for.
    failed_by: NotRequired[dict[str, Annotated[int, "uint64"]]]
    #: The cost of the task's first plan (planner units).
    first_plan_cost: NotRequired[float | None]
    #: The cost of the plan in use (planner units), if any.
    plan_cost: NotRequired[float | None]
    #: Seconds the robot stood waiting for a plan in this task.
    plan_wait_s: NotRequired[float | None]
    #: Seconds this task spent in each kind of robot step: `observe` (every look, its retries
    #: included) and each goal kind sent (`navigate`, `pick`, `place`). With `plan_wait_s` they
    #: account for the task's time but the executor's own work.
    step_s: NotRequired[dict[str, float]]


class PlannedAction(TypedDict):
    """One pick-and-place of a plan, world frame."""

    object: str
    pick: list[float]
    place: list[float]


class PlanAhead(TypedDict):
    """The actions of the plan in use not yet done, the one under way first, in the world frame."""

    #: As in `current_action`.
    plan_id: Annotated[int, "uint64"]
    #: The cost of the actions listed (planner units), by the plan's own cost model, from where the
    #: plan has the robot before the first of them.
    remaining_cost: float
    actions: list[PlannedAction]


class GoalProgress(TypedDict):
    """The bridge's latest feedback on the goal in flight."""

    goal_id: Annotated[int, "uint64"]
    #: `navigate`, `pick` or `place`.
    kind: str
    #: The bridge's phase name (`navigating`, `descend`, ...).
    phase: str
    #: 0..1 within the goal.
    fraction: float
    #: Where the base is.
    robot: Pose2


class Status(TypedDict):
    """Publication on `executor/status` (and in every `OperatorReply`)."""

    v: Annotated[int, "uint32"]
    #: Per executor session, strictly increasing.
    seq: Annotated[int, "uint64"]
    #: The frame of the positions below (`crate::MAP_FRAME`).
    header: Header
    state: State
    #: Actions of the current plan done / in the plan.
    done: Annotated[int, "uint"]
    total: Annotated[int, "uint"]
    replans: Annotated[int, "uint32"]
    faults_recovered: Annotated[int, "uint32"]
    #: Objects not at their goal when the task ended, with why.
    not_at_goal: list[NotAtGoal]
    message: str
    #: Where the executor believes each object of the scene is while a plan executes, as the action
    #: under way starts: the round's observation with the actions done since applied. Set beside
    #: `plan`; what each look saw is on the wire as it is.
    believed: NotRequired[list[ObjectAt] | None]
    #: `object: pick -> place` of the action under way.
    current_action: NotRequired[CurrentAction | None]
    metrics: NotRequired[Metrics | None]
    #: The plan still to run while a plan executes: what a viewer draws ahead of the robot.
    plan: NotRequired[PlanAhead | None]
    #: Which planner produced the plan in use: `service <algorithm>` (the planner service) or
    #: `fallback <algorithm>` (the executor's in-process fallback).
    planner: NotRequired[str | None]
    #: The robot goal in flight and how far it is, from the bridge's feedback.
    progress: NotRequired[GoalProgress | None]
    task_id: NotRequired[str | None]


class OperatorReply(TypedDict):
    """Reply to an `OperatorCommand`."""

    v: Annotated[int, "uint32"]
    command_id: str
    accepted: bool
    status: Status
    reason: NotRequired[str | None]


class PlanCancel(TypedDict):
    """Query payload on `planner/cancel`: stop planning request `request_id`."""

    v: Annotated[int, "uint32"]
    request_id: str


class PlanCancelAck(TypedDict):
    """Reply on `planner/cancel`: `cancelled` is false when the request was not being planned
    (already answered, or never seen). A cancelled request is still answered on
    `planner/request`."""

    v: Annotated[int, "uint32"]
    request_id: str
    cancelled: bool


#: A point (or disk centre) on the table, in planner units (the table's own units).
Point = list[float]


class Action(TypedDict):
    """One pick-and-place: take `object` from `pick` and put it at `place`.

    A plan for a robot with a reach (`robot.reach`) also says where the base stands for each
    (`pick_from`, `place_from`: points on the table's perimeter in the table frame, planner
    units, with the heading into the table); the executor stands the base off the table there
    instead of at its own approach pose. Plans for a robot without a reach leave both out (the
    closest-edge rule places the base)."""

    object: Annotated[int, "uint"]
    pick: Point
    place: Point
    pick_from: NotRequired[Pose2 | None]
    place_from: NotRequired[Pose2 | None]


class Plan(TypedDict):
    """A plan as written to disk."""

    algorithm: str
    #: Eq. A.1 under the problem's cost model.
    cost: float
    actions: list[Action]
    stats: NotRequired[dict[str, Any]]


class SolvedPlanResult(TypedDict):
    status: Literal["solved"]
    plan: Plan


#: Why the planner service produced no plan.
PlanErrorKind = Literal[
    "bad_request", "invalid_problem", "invalid_option", "no_plan", "infeasible", "cancelled",
]


class ErrorPlanResult(TypedDict):
    status: Literal["error"]
    kind: PlanErrorKind
    message: str


#: A plan or a typed error.
PlanResult = SolvedPlanResult | ErrorPlanResult


class PlanReply(TypedDict):
    """Reply payload on `planner/request`."""

    v: Annotated[int, "uint32"]
    #: The request's id; empty when the request did not decode far enough to have one.
    request_id: str
    #: `crate::TABLE_FRAME`.
    header: Header
    result: PlanResult


class Table(TypedDict):
    """A rectangular table `[0, width] x [0, height]` (in whatever unit its user works in)."""

    width: float
    height: float


#: How the robot moves, which decides the travel cost.
RobotModel = Literal["stationary", "mobile"]


class Robot(TypedDict):
    model: RobotModel
    #: Where the end effector (stationary) or the base's reference point (mobile) starts.
    start: Point
    #: A mobile base's reach (planner units): it works at any point within `reach` of where it
    #: stands on the perimeter, and a plan says where it stands for each pick and place
    #: (`Action::pick_from`, `place_from`). Absent: the closest-edge model.
    reach: NotRequired[float | None]
    #: With a reach: what each walk to another stand costs beside the walk (planner units, at least
    #: 0; a differential base turns to its path and back to the table whatever the walk's length).
    #: Absent: 0.
    stop_cost: NotRequired[float | None]


class Instance(TypedDict):
    """The instance file as it is on disk. Extra fields are allowed (and ignored) so files can carry
    provenance such as a generator seed."""

    table: Table
    radius: float
    robot: Robot
    start: list[Point]
    goal: list[Point]
    manipulation_cost: NotRequired[float]


class PlanRequest(TypedDict):
    """Query payload on `planner/request` (executor -> planner service)."""

    v: Annotated[int, "uint32"]
    #: Echoed in the reply and in every `PlanUpdate` of this request.
    request_id: str
    #: `crate::TABLE_FRAME`.
    header: Header
    problem: Instance
    algorithm: str
    #: Wall-clock budget (s).
    timeout_s: float
    seed: Annotated[int, "uint64"]
    iterations: NotRequired[Annotated[int, "uint64"] | None]
    #: A plan to start from (typically the rest of the previous plan). Used only if it is valid for
    #: `problem`; the answer is then never costlier than it.
    warm_start: NotRequired[Plan | None]


class PlanUpdate(TypedDict):
    """Publication on `planner/plans`: each anytime improvement and each final plan."""

    v: Annotated[int, "uint32"]
    #: Per planner-service session, strictly increasing.
    seq: Annotated[int, "uint64"]
    request_id: str
    #: `crate::TABLE_FRAME`.
    header: Header
    cost: float
    elapsed_s: float
    #: `true` for the plan the reply carries (after refinement).
    final: bool
    actions: list[Action]


class PlannerLoad(TypedDict):
    """Publication on `planner/load/<service>`: how busy one planner service is, on every change and
    every `LOAD_PERIOD_S`. Executors that take any service send each request to the least loaded
    live one (`docs/PROTOCOL.md`, "Several services")."""

    v: Annotated[int, "uint32"]
    #: Per planner-service session, strictly increasing.
    seq: Annotated[int, "uint64"]
    #: The service's name (`planner serve --name`): its own request key is
    #: `planner/service/<service>/request`.
    service: str
    #: The Zenoh session id of its liveliness token under `planner/alive`: the service is live while
    #: that token is.
    session: str
    #: Searches running now, over every robot id the process serves.
    running: Annotated[int, "uint32"]
    #: Requests admitted and waiting for a worker.
    waiting: Annotated[int, "uint32"]
    #: How many searches the process runs at once without slowing each other: its workers over every
    #: robot id it serves, at most its cores.
    capacity: Annotated[int, "uint32"]
    #: The period of these publications when nothing changes (s).
    period_s: float


GoalState = Literal["running", "cancelling"]


class GoalInFlight(TypedDict):
    """A goal the bridge is running."""

    goal_id: Annotated[int, "uint64"]
    task_id: str
    #: `navigate`, `pick` or `place`.
    kind: str
    state: GoalState


class RobotStatus(TypedDict):
    """Reply on `robot/status`: what the bridge is doing. A restarted executor finds an orphaned
    goal here, and a result whose publication it missed (`last_result`)."""

    v: Annotated[int, "uint32"]
    request_id: str
    #: The bridge's name and version, e.g. `mock-fetch 0.1.0`.
    bridge: str
    #: The robot's run-stop is pressed.
    emergency_stop: bool
    #: The robot's clock minus the bridge's (s), where the bridge measures it (from the robot's
    #: message stamps); a bridge serves only within its bound.
    clock_offset_s: NotRequired[float | None]
    #: The goal in flight, if any.
    goal: NotRequired[GoalInFlight | None]
    holding: NotRequired[str | None]
    #: The result of the last goal that ended, as it was published.
    last_result: NotRequired[ActionResult | None]


class RobotStatusRequest(TypedDict):
    """Query payload on `robot/status` (anyone -> bridge)."""

    v: Annotated[int, "uint32"]
    request_id: str


#: Message kind -> its type.
KINDS: dict[str, Any] = {
    "action_feedback": ActionFeedback,
    "action_goal": ActionGoal,
    "action_result": ActionResult,
    "cancel_ack": CancelAck,
    "cancel_request": CancelRequest,
    "event": Event,
    "goal_ack": GoalAck,
    "ground_truth": GroundTruth,
    "ground_truth_request": GroundTruthRequest,
    "heartbeat": Heartbeat,
    "observation": Observation,
    "observe_request": ObserveRequest,
    "operator_command": OperatorCommand,
    "operator_reply": OperatorReply,
    "plan_cancel": PlanCancel,
    "plan_cancel_ack": PlanCancelAck,
    "plan_reply": PlanReply,
    "plan_request": PlanRequest,
    "plan_update": PlanUpdate,
    "planner_load": PlannerLoad,
    "robot_status": RobotStatus,
    "robot_status_request": RobotStatusRequest,
    "status": Status,
}

#: TypedDicts whose extra fields are allowed (their Rust type allows them).
OPEN: set[Any] = {Plan, Table, Robot, Instance}
