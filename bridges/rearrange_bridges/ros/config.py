"""The ROS bridge's configuration: one TOML file, typed, unknown keys refused.

Every table and key is a field of a dataclass below with its default (a Fetch's names and
sensible timings), so a file names only what differs on a given robot. A file that is not
TOML, has a key the bridge does not know, or a value of the wrong type or range is refused
with a message naming the key (``ConfigError``), before the bridge touches the robot.

Example (``bridges/config/fetch-ros.toml`` is the shipped one)::

    robot_id = "fetch"
    connect = ["tcp/192.168.1.10:7447"]

    [objects]                    # object name -> its AprilTag's id
    o0 = 0
    o1 = 1
"""

from __future__ import annotations

import dataclasses
import tomllib
import types
from dataclasses import dataclass, field
from typing import Any, Union, get_args, get_origin, get_type_hints

from .. import motion as M
from ..world import Table


class ConfigError(ValueError):
    pass


@dataclass
class Frames:
    map: str = "map"
    base: str = "base_link"
    #: The frame the head is pointed in (the table is given in ``map``).
    head_target: str = "map"


@dataclass
class Actions:
    move_base: str = "move_base"
    arm: str = "arm_with_torso_controller/follow_joint_trajectory"
    gripper: str = "gripper_controller/gripper_action"
    head: str = "head_controller/point_head"


@dataclass
class Topics:
    joint_states: str = "/joint_states"
    robot_state: str = "/robot_state"
    #: The boolean field of the robot state message that is true while the run-stop is in.
    runstop_field: str = "runstopped"
    #: The breakers a software run-stop disables (``fetch_bringup``'s software_runstop.py:
    #: arm, base, gripper), by name in the robot state's ``breakers``; one of them not enabled
    #: stops the robot. [] = breakers not watched.
    breakers: list[str] = field(
        default_factory=lambda: ["arm_breaker", "base_breaker", "gripper_breaker"])
    #: The software run-stop node's ``std_msgs/Bool`` (true while it holds the breakers off);
    #: "" = not subscribed.
    software_runstop: str = "/software_runstop_enabled"


@dataclass
class Arm:
    joints: list[str] = field(default_factory=lambda: list(M.JOINT_VELOCITY))
    #: The robot description the trajectories are timed from (its joint velocity limits);
    #: "" = the project's Fetch URDF (robot_description/urdf/fetch.urdf).
    urdf: str = ""
    #: Fraction of each joint's URDF velocity limit the trajectories are timed at.
    velocity_scale: float = 0.5
    tuck: list[float] = field(default_factory=lambda: list(M.TUCK))
    #: Where the arm is carried with an object in the gripper while the base moves.
    carry: list[float] = field(default_factory=lambda: list(M.CARRY))
    #: Where the arm goes, empty-handed, before a look, out of the head camera's view
    #: ([] = the tuck pose's arm joints, the torso where it is); with an object in the
    #: gripper it goes to ``carry``'s arm joints, the torso where it is.
    observe: list[float] = field(default_factory=list)
    #: A joint counts as there within this (rad or m) when deciding whether to tuck.
    at_pose_tolerance: float = 0.02
    #: While the arm stows, and on its way out of a stow pose to a motion over the table, it
    #: keeps out of the table (``[table]``, from its top down) grown by this margin (the
    #: links' thickness and the base estimate's error); body.clear_path finds the legs.
    keep_out_margin_m: float = 0.06
    #: Every arm goal's goal tolerance per joint (rad or m), given to the controller.
    goal_tolerance: float = 0.02
    #: An arm goal that ends outside it (GOAL_TOLERANCE_VIOLATED) is sent again this many
    #: times, timed from where the arm then is.
    tolerance_retries: int = 1


@dataclass
class Gripper:
    open_position: float = 0.10
    finger_joints: list[str] = field(
        default_factory=lambda: ["l_gripper_finger_joint", "r_gripper_finger_joint"])
    #: A grasp is missed when the finger gap (sum of both finger joints) closes below this.
    missed_below: float = 0.01


@dataclass
class Camera:
    """The head camera's view (``perception.CameraModel``; a Fetch's figures by default):
    what the bridge judges an expected object's place visible by."""

    hfov_deg: float = 58.0
    vfov_deg: float = 45.0
    near_m: float = 0.3
    far_m: float = 2.5


@dataclass
class Perception:
    #: The tag detector's ``apriltag_ros/AprilTagDetectionArray`` topic: one array per image,
    #: stamped at its capture, poses in the camera's optical frame.
    detections: str = "/tag_detections"
    #: The point the head looks at when the executor names none (the table centre, at the
    #: table's height: the executor's points are put at this height), in head_target.
    look_at: list[float] = field(default_factory=lambda: [0.6, 0.4, 0.72])
    #: The objects' size: a tag lies on top, ``object_height`` above the table; both decide
    #: whether an expected object's tag was in view or hidden behind another object.
    object_height: float = 0.06
    object_radius: float = 0.04
    #: Object name -> its height (m), for objects taller or shorter than ``object_height``
    #: (a bottle among cups hides what stands behind it).
    object_heights: dict[str, float] = field(default_factory=dict)
    camera: Camera = field(default_factory=Camera)
    #: "tags": an AprilTag detector names what it sees (``[objects]`` maps names to tag
    #: ids); "unnamed": a detector of objects (``vision_msgs/Detection3DArray`` on
    #: ``detections``: boxes, no identity), named by tracking (``tracking``), starting from
    #: where ``[perception.initial]`` says each object stands.
    detector: str = "tags"
    #: Object name -> [x, y] in map where it stands when the bridge starts (detector
    #: "unnamed"), matched within ``first_gate_m``; after that within ``gate_m`` of where
    #: it was last seen or put.
    initial: dict[str, list[float]] = field(default_factory=dict)
    gate_m: float = 0.04
    first_gate_m: float = 0.10


@dataclass
class Timeouts:
    #: The head gets this long to point before an observation goes ahead anyway.
    head_s: float = 5.0
    #: Once the arm and the head are at rest, an image captured after that is waited for
    #: this long (the detector's latency and one frame; past it the look is not answered).
    capture_s: float = 1.0
    #: After a cancel, the controller's terminal state is waited for this long.
    cancel_s: float = 2.0


@dataclass
class Corner:
    x: float = 0.0
    y: float = 0.0
    yaw: float = 0.0


@dataclass
class TableConfig:
    """The table in ``map``, as the executor's ``[table]`` gives it: what the arm keeps out
    of while it stows."""

    width: float = 1.2
    depth: float = 0.8
    height: float = 0.72
    corner: Corner = field(default_factory=Corner)

    def geometry(self) -> Table:
        c = self.corner
        return Table(x0=c.x, y0=c.y, yaw=c.yaw, width=self.width, depth=self.depth,
                     height=self.height)


@dataclass
class Clock:
    #: The robot's clock may be this far from this computer's, either way (s); beyond it
    #: the bridge does not serve (its liveliness is withdrawn, the reason logged).
    max_offset_s: float = 0.5


@dataclass
class Config:
    robot_id: str = "fetch"
    connect: list[str] = field(default_factory=lambda: ["tcp/127.0.0.1:7447"])
    #: A standard zenoh JSON5 config file (TLS, authentication, ...) under `connect`.
    zenoh_config: str = ""
    node_name: str = "rearrange_bridge"
    deadman_s: float = 1.0
    #: Where the bridge keeps what the gripper holds across its own restarts ("" = nowhere).
    state_file: str = ""
    frames: Frames = field(default_factory=Frames)
    actions: Actions = field(default_factory=Actions)
    topics: Topics = field(default_factory=Topics)
    arm: Arm = field(default_factory=Arm)
    gripper: Gripper = field(default_factory=Gripper)
    perception: Perception = field(default_factory=Perception)
    timeouts: Timeouts = field(default_factory=Timeouts)
    clock: Clock = field(default_factory=Clock)
    table: TableConfig = field(default_factory=TableConfig)
    #: Object name -> the id of the AprilTag on it (the detector's ``tags.yaml``).
    objects: dict[str, int] = field(default_factory=dict)

    def names(self) -> set[str]:
        """The objects the bridge can name: the tags' (``[objects]``), or with an unnamed
        detector the tracked ones (``[perception.initial]``)."""
        if self.perception.detector == "unnamed":
            return set(self.perception.initial)
        return set(self.objects)

    def check(self) -> None:
        def positive(key: str, v: float) -> None:
            if not v > 0:
                raise ConfigError(f"{key} must be positive, got {v}")

        positive("deadman_s", self.deadman_s)
        unknown = [j for j in self.arm.joints
                   if j not in M.JOINT_VELOCITY or j not in M.MOVEIT_VELOCITY]
        if unknown:
            raise ConfigError(f"arm.joints: no velocity limit for {unknown}")
        # At the timing rule's scale of the URDF's velocities, the joint nearest its MoveIt
        # limit must stay within it (the shoulder lift: 1.0 of 1.454 rad/s).
        top = M.max_velocity_scale({j: M.JOINT_VELOCITY[j] for j in self.arm.joints})
        if not 0 < self.arm.velocity_scale <= top:
            raise ConfigError(
                f"arm.velocity_scale must be in (0, {top:.3f}] (above it the timing rule "
                f"moves a joint faster than the Fetch's MoveIt limits), got "
                f"{self.arm.velocity_scale}")
        for name in ("tuck", "carry", "observe"):
            q = getattr(self.arm, name)
            if name == "observe" and not q:
                continue
            if len(q) != len(self.arm.joints):
                raise ConfigError(f"arm.{name} has {len(q)} positions for "
                                  f"{len(self.arm.joints)} joints")
        if len(self.perception.look_at) != 3:
            raise ConfigError("perception.look_at must be [x, y, z]")
        per = self.perception
        if per.detector not in ("tags", "unnamed"):
            raise ConfigError(f"perception.detector must be \"tags\" or \"unnamed\", got "
                              f"{per.detector!r}")
        if per.detector == "unnamed":
            if not per.initial:
                raise ConfigError("perception.detector = \"unnamed\" needs "
                                  "[perception.initial]: where each object stands at start")
            for name, p in per.initial.items():
                if len(p) != 2:
                    raise ConfigError(f"perception.initial.{name} must be [x, y]")
            if not 0 < per.gate_m <= per.first_gate_m:
                raise ConfigError(f"perception gates must be 0 < gate_m ({per.gate_m}) <= "
                                  f"first_gate_m ({per.first_gate_m})")
        for name, h in self.perception.object_heights.items():
            positive(f"perception.object_heights.{name}", h)
            if name not in self.objects:
                raise ConfigError(f"perception.object_heights.{name}: no such object in "
                                  "[objects]")
        for k in ("object_height", "object_radius"):
            positive(f"perception.{k}", getattr(self.perception, k))
        cam = self.perception.camera
        for k in ("hfov_deg", "vfov_deg"):
            if not 0 < getattr(cam, k) < 180:
                raise ConfigError(f"perception.camera.{k} must be in (0, 180), got "
                                  f"{getattr(cam, k)}")
        if not 0 <= cam.near_m < cam.far_m:
            raise ConfigError("perception.camera: 0 <= near_m < far_m must hold, got "
                              f"{cam.near_m}, {cam.far_m}")
        positive("clock.max_offset_s", self.clock.max_offset_s)
        positive("arm.goal_tolerance", self.arm.goal_tolerance)
        for k in ("width", "depth", "height"):
            positive(f"table.{k}", getattr(self.table, k))
        if not self.arm.keep_out_margin_m >= 0:
            raise ConfigError(
                f"arm.keep_out_margin_m must be >= 0, got {self.arm.keep_out_margin_m}")
        if self.arm.tolerance_retries < 0:
            raise ConfigError(f"arm.tolerance_retries must be >= 0, got "
                              f"{self.arm.tolerance_retries}")
        for k in ("head_s", "cancel_s", "capture_s"):
            positive(f"timeouts.{k}", getattr(self.timeouts, k))
        if self.perception.detector == "tags" and not self.objects:
            raise ConfigError("[objects] names no object: the bridge would see nothing")
        by_id: dict[int, str] = {}
        for name, tag in sorted(self.objects.items()):
            if tag < 0:
                raise ConfigError(f"objects.{name}: a tag id is not negative, got {tag}")
            if tag in by_id:
                raise ConfigError(f"objects.{name}: tag {tag} is already {by_id[tag]}'s")
            by_id[tag] = name


def _convert(where: str, t: Any, v: Any) -> Any:
    origin = get_origin(t)
    if dataclasses.is_dataclass(t):
        if not isinstance(v, dict):
            raise ConfigError(f"{where} must be a table")
        return _build(where, t, v)
    if origin is list:
        (item,) = get_args(t)
        if not isinstance(v, list):
            raise ConfigError(f"{where} must be a list")
        return [_convert(f"{where}[{i}]", item, x) for i, x in enumerate(v)]
    if origin is dict:
        kt, vt = get_args(t)
        if not isinstance(v, dict):
            raise ConfigError(f"{where} must be a table")
        return {_convert(f"{where} key", kt, k): _convert(f"{where}.{k}", vt, x)
                for k, x in v.items()}
    if origin in (Union, types.UnionType):
        raise ConfigError(f"{where}: unions are not configurable")  # none in the schema
    if t is float:
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ConfigError(f"{where} must be a number, got {v!r}")
        return float(v)
    if t is bool or t is int or t is str:
        if type(v) is not t:
            raise ConfigError(f"{where} must be a {t.__name__}, got {v!r}")
        return v
    raise ConfigError(f"{where}: unsupported type {t}")


def _build(where: str, cls: Any, table: dict) -> Any:
    hints = get_type_hints(cls)
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(table) - names)
    if unknown:
        prefix = f"{where}." if where else ""
        raise ConfigError(f"unknown key {prefix}{unknown[0]} (known: {', '.join(sorted(names))})")
    kwargs = {k: _convert(f"{where}.{k}" if where else k, hints[k], v) for k, v in table.items()}
    return cls(**kwargs)


def parse(text: str) -> Config:
    try:
        table = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ConfigError(f"not TOML: {e}") from None
    c: Config = _build("", Config, table)
    c.check()
    return c


def load(path: str) -> Config:
    try:
        text = open(path).read()
    except OSError as e:
        raise ConfigError(f"cannot read {path}: {e}") from None
    try:
        return parse(text)
    except ConfigError as e:
        raise ConfigError(f"{path}: {e}") from None
