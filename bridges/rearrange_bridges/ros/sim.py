"""A Fetch on the ROS side, for tests and the ROS demo: rospy nodes, not our protocol.

It offers what a real Fetch offers at the same names (``config.Actions``, ``config.Topics``):
``move_base`` (``MoveBaseAction``), ``arm_with_torso_controller/follow_joint_trajectory``,
``gripper_controller/gripper_action``, ``head_controller/point_head``, ``/joint_states``,
``/robot_state`` (a ``fetch_driver_msgs/RobotState`` with ``runstopped``), TF
``map -> odom -> base_link`` at ``TF_HZ`` and ``base_link -> head_camera_rgb_optical_frame``
with every joint state (as robot_state_publisher does, at its stamp), and the head
camera's tag detector as apriltag_ros runs it: ``/tag_detections``
(``apriltag_ros/AprilTagDetectionArray``), one array per image at ``CAMERA_HZ``, stamped at
the image's capture and published ``latency_s`` later, each pose in the optical frame, with
the tag's frame ``tag_<name>`` under the optical frame at the same stamp.

What an image sees is the shared camera model's (``perception``: the Fetch head camera's
frustum for the head's actual pose, found by forward kinematics of the URDF through the
torso and head joints; occlusion by the arm's links and by other objects; an error growing
with range) under ``perception.Behaviour``, each limit switchable (all on by default); while
the head is moving, images are blurred and their arrays empty.

The world is the mock's (``world.World``: table, disks, base, held object). Whether a grasp
holds is decided from the joints the arm was *sent*: when the gripper closes, the forward
kinematics of ``robot_description/urdf/fetch.urdf`` (``fk``) at the arm's joint state, moved
by the base pose, must put ``gripper_link`` within ``GRASP_XY`` of an object's axis and within
``GRASP_Z`` of its top; otherwise the fingers close on nothing. Opening puts the held object
down where the gripper is. A wrong IK, joint order or frame is therefore a missed grasp here,
as it would be on the robot.

Faults (a JSON list, ``FAULT_KINDS``): ``move_base_aborts`` (the ``nth`` navigation goal is
aborted), ``gripper_misses`` (the fingers close on nothing at the ``nth`` close), ``object_moved``
(at the ``nth`` navigation goal an object jumps to ``to``), ``out_of_view`` (from the ``nth``
navigation goal, an object is detected in no image for ``for_s`` s), ``runstop`` (the
hardware run-stop, pressed during the ``nth`` arm goal and released ``release_after_s`` s
later), ``software_runstop`` (the same moment and length, by the software
run-stop), ``controller_rejects`` (the ``nth`` arm goal is rejected) and ``tolerance_aborts``
(the arm ends outside its goal tolerance and the goal is ABORTED with GOAL_TOLERANCE_VIOLATED).
``move_base_aborts`` leaves the base partway along its path after move_base's patience and
recovery turns, or with ``"partway": false`` aborts at once where it stood.
``move_base_aborts`` and ``tolerance_aborts`` may give a ``rate`` (each goal, with that
probability, seeded) instead of ``nth``. ``/sim/ground_truth``
(``std_msgs/String``, JSON, latched) is the truth the tests judge by.

The run-stop, as the real stack behaves (``fetch_driver_msgs/RobotState``, ``fetch_bringup``
``software_runstop.py``, ``joint_trajectory_controller``): the breakers go at the press, so
the controller manager stops the arm controller, whose active goal ends at once, preempted
with "Controller manager forced preemption."; the robot state that says why comes
``STATE_LAG_S`` later (the abort reaches the bridge first). While stopped the arm controller
rejects new goals ("Can't accept new action goals. Controller is not running."), the gripper
aborts, and ``move_base`` keeps its goal while the base cannot move. The hardware run-stop
sets ``runstopped``; the software one leaves it false, reports the arm, base and gripper
breakers disabled in ``breakers`` and publishes ``/software_runstop_enabled`` true.
"""

from __future__ import annotations

import json
import math
import random
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import Any

import actionlib
import rospy
import tf2_ros
from geometry_msgs.msg import TransformStamped
from move_base_msgs.msg import MoveBaseAction, MoveBaseResult
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, String

from .. import body as B
from .. import motion as M
from .. import perception as V
from ..fk import (
    Chain,
    Mat,
    compose,
    from_quaternion,
    inverse,
    planar,
    quaternion,
    yaw_of,
    yaw_quaternion,
)
from ..world import World, write_atomically
from . import msgs

TF_HZ = 20.0
JOINT_STATE_HZ = 50.0
#: The head camera's frame rate (fetch-robot.md: VGA RGB-D at 15 Hz): one detection array
#: per image.
CAMERA_HZ = 15.0
OPTICAL_FRAME = B.OPTICAL_FRAME
#: The printed tags' side (m), as the detector configuration gives it.
TAG_SIZE = 0.04
FINGER_JOINTS = ["l_gripper_finger_joint", "r_gripper_finger_joint"]
#: The gripper controller (robot_controllers' ParallelGripperController): a goal whose gap
#: the fingers come within GRIPPER_REACHED of succeeds with reached_goal; fingers that have
#: moved less than GRIPPER_STILL for GRIPPER_STALL_S (an object between them) succeed with
#: stalled; the effort is the goal's, or GRIPPER_MAX_EFFORT when it is <= 0 or above it;
#: the gap is clamped to [0, GRIPPER_MAX_POSITION].
GRIPPER_REACHED = 0.002
GRIPPER_STILL = 0.005
GRIPPER_STALL_S = 2.0
GRIPPER_MAX_EFFORT = 100.0
GRIPPER_MAX_POSITION = 0.1
HEAD_JOINTS = list(B.HEAD_JOINTS)
FAULT_KINDS = {"move_base_aborts", "gripper_misses", "object_moved", "out_of_view", "runstop",
               "software_runstop", "controller_rejects", "tolerance_aborts"}
#: Every fault names the goal it comes at; these kinds also need these fields.
FAULT_FIELDS = {"object_moved": ("object", "to"), "out_of_view": ("object", "for_s"),
                "runstop": ("release_after_s",), "software_runstop": ("release_after_s",)}
#: Kinds that may come at a ``rate`` (each goal, with that probability, seeded) instead of
#: at the ``nth`` goal.
RATE_KINDS = {"move_base_aborts", "tolerance_aborts"}
#: robot_controllers' goal tolerance per joint when a goal gives none, and how long after the
#: trajectory's end it waits for the arm to come within it (follow_joint_trajectory.cpp).
DEFAULT_GOAL_TOLERANCE = 0.02
TOLERANCE_WAIT_S = 0.6
XY_GOAL_TOLERANCE = B.XY_GOAL_TOLERANCE
YAW_GOAL_TOLERANCE = B.YAW_GOAL_TOLERANCE
#: A blocked move_base goal: the local planner's patience before the recovery behaviours
#: (fetch_navigation's move_base.yaml: controller_patience), and the recovery behaviours'
#: full turns in place (move_base's defaults: two rotate_recovery), after which it aborts.
CONTROLLER_PATIENCE_S = 15.0
RECOVERY_TURNS = 2
#: How often /robot_state and /software_runstop_enabled are published (Hz).
STATE_HZ = 10.0
#: How long after a run-stop's press (or release) the robot state says so (s): one period,
#: so the arm goal's end always comes first.
STATE_LAG_S = 1.0 / STATE_HZ
#: The breakers the software run-stop disables, as the robot state names them.
BREAKERS = ["arm_breaker", "base_breaker", "gripper_breaker"]
PREEMPTED_BY_MANAGER = "Controller manager forced preemption."
NOT_RUNNING = "Can't accept new action goals. Controller is not running."


def log(msg: str) -> None:
    rospy.loginfo(f"fetch-sim: {msg}")


def check_faults(faults: Any) -> list[dict]:
    """The fault list (bare, or a scenario ``{"name", "description", "faults"}`` as the
    mock's), refused with a message naming what is wrong."""
    if isinstance(faults, dict) and "faults" in faults:
        faults = faults["faults"]
    if not isinstance(faults, list):
        raise ValueError("faults must be a JSON list or a scenario with a faults list")
    for i, f in enumerate(faults):
        if not isinstance(f, dict) or f.get("kind") not in FAULT_KINDS:
            raise ValueError(f"fault {i}: kind must be one of {sorted(FAULT_KINDS)}")
        if f["kind"] in RATE_KINDS and "rate" in f:
            r = f["rate"]
            if isinstance(r, bool) or not isinstance(r, int | float) or not 0 < r <= 1:
                raise ValueError(f"fault {i} ({f['kind']}): rate must be in (0, 1]")
        elif not isinstance(f.get("nth"), int) or f["nth"] < 1:
            raise ValueError(f"fault {i}: nth must be a positive integer")
        if "partway" in f and (f["kind"] != "move_base_aborts"
                               or not isinstance(f["partway"], bool)):
            raise ValueError(f"fault {i}: partway (true or false) is move_base_aborts' only")
        for k in FAULT_FIELDS.get(f["kind"], ()):
            if k not in f:
                raise ValueError(f"fault {i} ({f['kind']}): {k} is missing")
    return faults


class FetchSim:
    def __init__(self, world: World, faults: list[dict], time_scale: float = 0.05,
                 object_height: float = 0.06, chain: Chain | None = None,
                 truth_file: str | None = None, perception: V.Behaviour | None = None,
                 tags: dict[str, int] | None = None, camera: V.CameraModel | None = None,
                 clock_offset_s: float = 0.0,
                 arrival: tuple[float, float] = (XY_GOAL_TOLERANCE, YAW_GOAL_TOLERANCE),
                 localiser: B.Localiser | None = None, detector: str = "tags",
                 gripper_stall_s: float = GRIPPER_STALL_S, fingers_apart: bool = True):
        self.world = world
        #: How long fingers closed on an object stand still before the gripper controller
        #: declares the stall (0: at once), and whether the fingers come on /joint_states in
        #: messages of their own (False: in the arm's).
        self.gripper_stall_s = gripper_stall_s
        self.fingers_apart = fingers_apart
        #: "tags": apriltag_ros's detections on /tag_detections (named by tag id);
        #: "unnamed": a detector of objects' vision_msgs/Detection3DArray on /detections
        #: (each object's box in the optical frame, no identity).
        if detector not in ("tags", "unnamed"):
            raise ValueError(f"detector must be tags or unnamed, got {detector!r}")
        self.detector = detector
        #: Where the robot believes its base is (odometry and AMCL's jumps): what TF says.
        self.localiser = localiser or B.Localiser()
        self.localiser.start(world.robot)
        #: move_base's goal tolerance (xy m, yaw rad): where in it the base stops is drawn
        #: (seeded); (0, 0) arrives on the goal.
        self.arrival = arrival
        #: The robot's clock minus the ROS clock of whoever runs beside it (s): every stamp
        #: the simulated robot publishes is on its own clock.
        self.clock_offset = rospy.Duration.from_sec(clock_offset_s)
        #: What the head camera sees and how late (``perception.Behaviour``, all on by
        #: default), and each object's tag id (default: its index among the sorted names).
        self.perception = perception or V.Behaviour()
        self.camera_model = camera or V.CameraModel()
        self.tags = tags if tags is not None else {
            n: i for i, n in enumerate(sorted(world.objects))}
        missing = sorted(set(world.objects) - set(self.tags))
        if missing:
            raise ValueError(f"no tag id for {missing}")
        # One generator per source, each seeded from the scene's seed: the camera's draws
        # depend on how many images were taken (timing), navigation's only on the goals.
        self.rng = random.Random(f"camera-{world.seed}")
        self.nav_rng = random.Random(f"navigation-{world.seed}")
        self.arm_rng = random.Random(f"arm-{world.seed}")
        self.loc_rng = random.Random(f"localisation-{world.seed}")
        # The truth is also written here (atomically) at every change, for tests that are
        # not ROS nodes themselves (rospy allows one master per process).
        self.truth_file = truth_file
        self.faults: list[dict] = check_faults(faults)
        self.fired: list[str] = []
        self.time_scale = time_scale
        self.object_height = object_height
        self.body = B.Body(chain)
        self.chain = self.body.chain
        self.lock = threading.RLock()
        # Detection arrays captured and not yet published: (due, stamp, detections), in order.
        self.pending: deque[tuple[float, Any, list[tuple[V.Detection, Mat]]]] = deque()
        self.head_moving = False
        self.q = dict(zip(M.JOINT_VELOCITY, M.TUCK, strict=True))
        self.fingers = 0.05  # each finger's opening (m)
        self.head = [0.0, 0.0]
        self.counts = {"navigate": 0, "arm": 0, "close": 0}
        # Where the arm touched the table (the truth's "collisions"), once per goal.
        self.collisions: list[dict] = []
        self.collided_goals: set[str] = set()
        self.hidden: dict[str, float] = {}  # object -> wall time it comes back into view
        # The run-stop in force: its kind ("hardware" or "software"), when it was pressed and
        # when it is released (monotonic); None when none is.
        self.stopped_by: tuple[str, float, float] | None = None
        # What the robot state reports, STATE_LAG_S behind: (since, kind or None).
        self.reported: list[tuple[float, str | None]] = [(0.0, None)]
        self.stop = threading.Event()

    # -- faults -------------------------------------------------------------------------

    def _due(self, kind: str, counter: str) -> list[dict]:
        n = self.counts[counter]
        due = [f for f in self.faults if f["kind"] == kind and (
            f.get("nth") == n if "rate" not in f else
            (self.nav_rng if counter == "navigate" else self.arm_rng).random() < f["rate"])]
        for f in due:
            self.fired.append(kind)
            log(f"fault {kind} at {counter} {n}: {f}")
        return due

    def runstopped(self) -> bool:
        """Whether a run-stop (either kind) holds the breakers off now."""
        with self.lock:
            if self.stopped_by is not None and time.monotonic() >= self.stopped_by[2]:
                log(f"{self.stopped_by[0]} run-stop released")
                self.stopped_by = None
                self.reported.append((time.monotonic() + STATE_LAG_S, None))
                self._publish_truth()
            return self.stopped_by is not None

    def _press(self, kind: str, release_after_s: float) -> None:
        """A run-stop of ``kind`` pressed now (called with the lock held)."""
        now = time.monotonic()
        self.stopped_by = (kind, now, now + release_after_s)
        self.reported.append((now + STATE_LAG_S, kind))
        log(f"{kind} run-stop pressed")

    def _reported(self) -> str | None:
        """The run-stop kind the robot state says now (``STATE_LAG_S`` behind)."""
        self.runstopped()  # a release that is due
        now = time.monotonic()
        with self.lock:
            kind = None
            for since, k in self.reported:
                if since <= now:
                    kind = k
            return kind

    # -- start -------------------------------------------------------------------------

    def start(self) -> None:
        self.truth_pub = rospy.Publisher("/sim/ground_truth", String, queue_size=1, latch=True)
        self.joint_pub = rospy.Publisher("/joint_states", JointState, queue_size=10)
        self.state_pub = rospy.Publisher("/robot_state", msgs.RobotState, queue_size=10)
        self.sw_pub = rospy.Publisher("/software_runstop_enabled", Bool, queue_size=1)
        self.tag_pub = rospy.Publisher("/tag_detections", msgs.AprilTagDetectionArray,
                                       queue_size=10)
        self.box_pub = rospy.Publisher("/detections", msgs.Detection3DArray, queue_size=10)
        self.tf = tf2_ros.TransformBroadcaster()
        self.nav = actionlib.SimpleActionServer("move_base", MoveBaseAction, self._navigate,
                                                auto_start=False)
        self.arm = actionlib.ActionServer("arm_with_torso_controller/follow_joint_trajectory",
                                          msgs.FollowJointTrajectoryAction, self._arm_goal,
                                          self._arm_cancel, auto_start=False)
        self.gripper = actionlib.SimpleActionServer("gripper_controller/gripper_action",
                                                    msgs.GripperCommandAction, self._grip,
                                                    auto_start=False)
        self.head_server = actionlib.SimpleActionServer("head_controller/point_head",
                                                        msgs.PointHeadAction, self._point_head,
                                                        auto_start=False)
        self.arm_cancels: set[str] = set()
        # The goal the arm controller is following, and those a newer goal preempted.
        self.arm_active: str | None = None
        self.arm_preempted: set[str] = set()
        for s in (self.nav, self.arm, self.gripper, self.head_server):
            s.start()
        self._publish_truth()
        for loop in (self._tf_loop, self._joint_loop, self._state_loop, self._camera_loop,
                     self._detections_loop):
            threading.Thread(target=loop, daemon=True).start()
        log("up")

    def _now(self) -> Any:
        """Now on the robot's clock."""
        return rospy.Time.now() + self.clock_offset

    def _every(self, hz: float, body: Callable[[], None]) -> None:
        period = 1.0 / hz
        while not self.stop.is_set() and not rospy.is_shutdown():
            body()
            self.stop.wait(period)

    def _tf_loop(self) -> None:
        self._every(TF_HZ, self._broadcast)

    def _joint_loop(self) -> None:
        self._every(JOINT_STATE_HZ, self._joint_state)

    def _state_loop(self) -> None:
        self._every(STATE_HZ, self._robot_state)

    def _camera_loop(self) -> None:
        self._every(CAMERA_HZ, self._capture)

    def _transform(self, parent: str, child: str, x: float, y: float, z: float,
                   yaw: float, stamp: Any) -> TransformStamped:
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id = parent
        t.child_frame_id = child
        t.transform.translation.x, t.transform.translation.y = x, y
        t.transform.translation.z = z
        t.transform.rotation.z, t.transform.rotation.w = yaw_quaternion(yaw)
        return t

    def _stamped(self, parent: str, child: str, m: Mat, stamp: Any) -> TransformStamped:
        t = TransformStamped()
        t.header.stamp = stamp
        t.header.frame_id = parent
        t.child_frame_id = child
        t.transform.translation.x, t.transform.translation.y = m[0][3], m[1][3]
        t.transform.translation.z = m[2][3]
        r = t.transform.rotation
        r.x, r.y, r.z, r.w = quaternion(m)
        return t

    def _broadcast(self) -> None:
        """The base's frames, as AMCL and the base driver publish them: ``map -> odom``
        (corrected in jumps) and ``odom -> base_link`` (wheel odometry, drifting)."""
        now = self._now()
        with self.lock:
            mo = self.localiser.map_odom
            ob = self.localiser.odom
        assert ob is not None
        ts = [self._transform("map", "odom", mo[0], mo[1], 0.0, mo[2], now),
              self._transform("odom", "base_link", ob[0], ob[1], 0.0, ob[2], now)]
        self.tf.sendTransform(ts)

    # -- the head camera and its tag detector ----------------------------------------------

    def _capture(self) -> None:
        """One image: its detections (none while the head moves, if blurred images are
        modelled), to be published ``latency_s`` later, stamped now (the capture)."""
        stamp = self._now()
        b = self.perception
        with self.lock:
            wall = time.monotonic()
            for name, until in list(self.hidden.items()):
                if wall >= until:
                    del self.hidden[name]
                    log(f"{name} back in view")
            dets: list[tuple[V.Detection, Mat]] = []
            if not (self.head_moving and b.blind_while_head_moves):
                v = self.body.view(self.world, self.q, self.head, self.object_height,
                                   self.hidden)
                seen, _ = V.detect(self.camera_model, b, v.camera, v.tags, v.bodies, v.arm,
                                   self.rng, B.ARM_RADIUS)
                dets = [(d, v.optical) for d in seen]
            lo, hi = b.latency_s
            due = wall + self.rng.uniform(lo, hi) * self.time_scale
            # A detector works through its images in order.
            if self.pending and due < self.pending[-1][0]:
                due = self.pending[-1][0]
            self.pending.append((due, stamp, dets))

    def _detections_loop(self) -> None:
        while not self.stop.is_set() and not rospy.is_shutdown():
            with self.lock:
                ready = []
                while self.pending and self.pending[0][0] <= time.monotonic():
                    ready.append(self.pending.popleft())
            for _, stamp, dets in ready:
                self._publish_detections(stamp, dets)
            self.stop.wait(0.002)

    def _publish_boxes(self, stamp: Any, dets: list[tuple[V.Detection, Mat]]) -> None:
        """As a detector of objects: one Detection3DArray per image, each object's box
        (centre and size, in the optical frame) and nothing that says which object it is."""
        m = msgs.Detection3DArray()
        m.header.stamp, m.header.frame_id = stamp, OPTICAL_FRAME
        for d, optical in dets:
            h = self.world.height_of(d.name, self.object_height)
            centre = from_quaternion((d.position[0], d.position[1], d.position[2] - h / 2),
                                     (0.0, 0.0, 0.0, 1.0))
            in_cam = compose(inverse(optical), centre)
            box = msgs.Detection3D()
            box.header = m.header
            c = box.bbox.center
            c.position.x, c.position.y, c.position.z = in_cam[0][3], in_cam[1][3], in_cam[2][3]
            c.orientation.x, c.orientation.y, c.orientation.z, c.orientation.w = \
                quaternion(in_cam)
            box.bbox.size.x = box.bbox.size.y = 2 * self.world.radius
            box.bbox.size.z = h
            m.detections.append(box)
        self.box_pub.publish(m)

    def _publish_detections(self, stamp: Any, dets: list[tuple[V.Detection, Mat]]) -> None:
        """As apriltag_ros's continuous detector: one array per image, each pose in the
        optical frame, and (``publish_tf``) each tag's frame ``tag_<name>`` under it."""
        if self.detector == "unnamed":
            return self._publish_boxes(stamp, dets)
        m = msgs.AprilTagDetectionArray()
        m.header.stamp, m.header.frame_id = stamp, OPTICAL_FRAME
        ts = []
        for d, optical in dets:
            # The tag lies flat on its object, facing up (its frame is map-aligned).
            flat = from_quaternion(d.position, (0.0, 0.0, 0.0, 1.0))
            in_cam = compose(inverse(optical), flat)
            det = msgs.AprilTagDetection()
            det.id, det.size = [self.tags[d.name]], [TAG_SIZE]
            det.pose.header = m.header
            p = det.pose.pose.pose
            p.position.x, p.position.y, p.position.z = in_cam[0][3], in_cam[1][3], in_cam[2][3]
            o = p.orientation
            o.x, o.y, o.z, o.w = quaternion(in_cam)
            m.detections.append(det)
            ts.append(self._stamped(OPTICAL_FRAME, f"tag_{d.name}", in_cam, stamp))
        self.tag_pub.publish(m)
        if ts:
            self.tf.sendTransform(ts)

    def _joint_state(self) -> None:
        """The joint states, and the frames they move as robot_state_publisher publishes
        them: from the same joint values, at the same stamp (so TF at a joint state's stamp
        is the robot as that state says, the camera's frame included)."""
        m = JointState()
        m.header.stamp = self._now()
        with self.lock:
            m.name = [*self.q, *HEAD_JOINTS]
            m.position = [*self.q.values(), *self.head]
            camera = self.body.camera_in_base(self.q, self.head)
            fingers = self.fingers
        if not self.fingers_apart:
            m.name += FINGER_JOINTS
            m.position += [fingers, fingers]
        self.tf.sendTransform([self._stamped("base_link", OPTICAL_FRAME, camera,
                                             m.header.stamp)])
        self.joint_pub.publish(m)
        if not self.fingers_apart:
            return
        # The gripper's fingers come in messages of their own (its controller publishes
        # them apart from the arm's), after the arm's.
        f = JointState()
        f.header.stamp = self._now()
        f.name = list(FINGER_JOINTS)
        f.position = [fingers, fingers]
        self.joint_pub.publish(f)

    def _robot_state(self) -> None:
        kind = self._reported()
        m = msgs.RobotState()
        m.header.stamp = self._now()
        m.ready = True
        m.runstopped = kind == "hardware"
        off = kind == "software"
        m.breakers = [msgs.BreakerState(
            name=b, state=msgs.BreakerState.STATE_DISABLED if off else
            msgs.BreakerState.STATE_ENABLED) for b in BREAKERS]
        self.state_pub.publish(m)
        self.sw_pub.publish(Bool(off))

    def _publish_truth(self) -> None:
        with self.lock:
            r = self.world.robot
            e = self.localiser.estimate()
            msg = {"robot": {"x": r["x"], "y": r["y"], "yaw": r["yaw"]},
                   # Where the robot believes it is (map -> base_link on TF).
                   "estimate": {"x": e[0], "y": e[1], "yaw": e[2]},
                   "objects": self.world.truth(), "holding": self.world.holding,
                   "faults": list(self.fired), "runstopped": self.stopped_by is not None,
                   "collisions": list(self.collisions),
                   # Goals each server has taken so far: what the robot was asked to do.
                   "goals": dict(self.counts),
                   "q": list(self.q.values()), "fingers": self.fingers}
            text = json.dumps(msg)
            if self.truth_file is not None:
                write_atomically(self.truth_file, text)
        self.truth_pub.publish(String(text))

    # -- waiting ---------------------------------------------------------------------------

    def _wait(self, seconds: float, stopped: Callable[[], bool]) -> bool:
        """Waits scaled ``seconds``; False as soon as ``stopped()`` or the run-stop."""
        until = time.monotonic() + seconds * self.time_scale
        while time.monotonic() < until:
            if stopped() or self.runstopped():
                return False
            time.sleep(0.005)
        return not (stopped() or self.runstopped())

    def _drive(self, seconds: float, stopped: Callable[[], bool]) -> bool:
        """Drives for scaled ``seconds`` of motion; while a run-stop holds the base the goal
        stays active and the clock of the motion stands still. False once ``stopped()``."""
        left = seconds * self.time_scale
        last = time.monotonic()
        while left > 0:
            if stopped():
                return False
            time.sleep(0.005)
            now = time.monotonic()
            if not self.runstopped():
                left -= now - last
            last = now
        return not stopped()

    # -- move_base ---------------------------------------------------------------------------

    def _navigate(self, goal: Any) -> None:
        p = goal.target_pose.pose
        with self.lock:
            self.counts["navigate"] += 1
            aborts = self._due("move_base_aborts", "navigate")
            for f in self._due("object_moved", "navigate"):
                if f["object"] in self.world.objects:
                    self.world.objects[f["object"]] = list(f["to"])
                else:
                    # A person cannot move what the gripper holds: the fault did nothing,
                    # and the truth must not say it fired.
                    self.fired.remove("object_moved")
                    log(f"fault object_moved: {f['object']} is not on the table, not moved")
            for f in self._due("out_of_view", "navigate"):
                self.hidden[f["object"]] = time.monotonic() + f["for_s"]
            here = (self.world.robot["x"], self.world.robot["y"])
            turn = math.remainder(yaw_of(p.orientation) - self.world.robot["yaw"], math.tau)
        self._publish_truth()
        if goal.target_pose.header.frame_id != "map":
            self.nav.set_aborted(MoveBaseResult(), f"goal in {goal.target_pose.header.frame_id}")
            return
        walk = self.world.table.walk(here, (p.position.x, p.position.y))
        took = M.base_time(walk + 0.2, turn)
        if aborts and not all(f.get("partway", True) for f in aborts):
            # Aborted where it stood, at once (the fault's "partway": false).
            self.nav.set_aborted(MoveBaseResult(), "the path is blocked (injected)")
            return
        if aborts:
            # Blocked partway: the base stops there, the local planner gives up after its
            # patience, the recovery behaviours turn the base round in place twice, and
            # move_base aborts with the base where it stopped.
            frac = self.nav_rng.uniform(0.2, 0.8)
            if not self._drive(took * frac, self.nav.is_preempt_requested):
                return self._nav_stopped()
            with self.lock:
                old = dict(self.world.robot)
                self.world.robot = self.world.table.partway(here, (p.position.x, p.position.y),
                                                            frac)
                self.localiser.moved(old, self.world.robot, walk * frac, self.loc_rng)
            self._broadcast()
            self._publish_truth()
            spin = RECOVERY_TURNS * math.tau
            if not self._drive(CONTROLLER_PATIENCE_S + spin / M.BASE_TURN,
                               self.nav.is_preempt_requested):
                return self._nav_stopped()
            with self.lock:
                stood = dict(self.world.robot)
                self.localiser.moved(stood, stood, 0.0, self.loc_rng, turned_rad=spin)
            self._broadcast()
            self.nav.set_aborted(MoveBaseResult(), "the path is blocked (injected)")
            return
        if not self._drive(took, self.nav.is_preempt_requested):
            return self._nav_stopped()
        with self.lock:
            old = dict(self.world.robot)
            self.world.robot = B.arrival(self.world, here, p.position.x, p.position.y,
                                         yaw_of(p.orientation), self.arrival, self.nav_rng)
            self.localiser.moved(old, self.world.robot, walk, self.loc_rng)
        self._broadcast()  # the new pose on TF before the goal ends, as a localiser would
        self._publish_truth()
        self.nav.set_succeeded(MoveBaseResult())

    def _nav_stopped(self) -> None:
        self.nav.set_preempted(MoveBaseResult(), "cancelled")

    # -- the arm ---------------------------------------------------------------------------

    def _arm_goal(self, gh: Any) -> None:
        goal = gh.get_goal()
        names = list(goal.trajectory.joint_names)
        with self.lock:
            self.counts["arm"] += 1
            rejects = self._due("controller_rejects", "arm")
            misses = bool(self._due("tolerance_aborts", "arm"))
            for f in self._due("runstop", "arm"):
                self._press("hardware", f["release_after_s"])
            for f in self._due("software_runstop", "arm"):
                self._press("software", f["release_after_s"])
            pressed = any(f["kind"] in ("runstop", "software_runstop") and
                          f["nth"] == self.counts["arm"] for f in self.faults)
        result = msgs.FollowJointTrajectoryResult()
        if self.runstopped() and not pressed:
            # The controller manager stopped the controller with the breakers.
            gh.set_rejected(result, NOT_RUNNING)
            return
        if rejects:
            result.error_code = result.INVALID_GOAL
            result.error_string = "rejected (injected)"
            gh.set_rejected(result, "rejected (injected)")
            return
        gh.set_accepted()
        # robot_controllers' FollowJointTrajectoryController: accepted first, then ABORTED
        # with INVALID_JOINTS when the goal's joints are not the controller's (never REJECTED).
        bad = None
        if len(names) != len(self.q):
            bad = "Trajectory goal size does not match controlled joints size."
        elif sorted(names) != sorted(self.q):
            bad = "Trajectory goal does not match controlled joints"
        if bad is not None:
            result.error_code = result.INVALID_JOINTS
            result.error_string = bad
            gh.set_aborted(result, bad)
            return
        if not goal.trajectory.points:
            gh.set_succeeded(result, "stopped")  # an empty trajectory stops the controller
            return
        with self.lock:
            # One goal at a time: a new one preempts the active one (a SimpleActionServer).
            if self.arm_active is not None:
                self.arm_preempted.add(self.arm_active)
            self.arm_active = gh.get_goal_id().id
        threading.Thread(target=self._follow, args=(gh, goal, names, misses),
                         daemon=True).start()

    def _arm_cancel(self, gh: Any) -> None:
        with self.lock:
            self.arm_cancels.add(gh.get_goal_id().id)

    def _follow(self, gh: Any, goal: Any, names: list[str], misses: bool = False) -> None:
        """Follows the trajectory; ``misses``: the arm ends outside its goal tolerance on
        one joint (half as much again off), and the goal is ABORTED with
        GOAL_TOLERANCE_VIOLATED after ``TOLERANCE_WAIT_S``, as robot_controllers does."""
        gid = gh.get_goal_id().id
        result = msgs.FollowJointTrajectoryResult()

        def cancelled() -> bool:
            with self.lock:
                return gid in self.arm_cancels or gid in self.arm_preempted

        t_prev = 0.0
        v_prev = [0.0] * len(names)
        a_prev = [0.0] * len(names)
        for pt in goal.trajectory.points:
            t = pt.time_from_start.to_sec()
            span = t - t_prev
            with self.lock:
                start = [self.q[n] for n in names]
            # robot_controllers' spline sampler: positions only are linear; with velocities
            # a cubic (Hermite) between the two points; with accelerations too, a quintic
            # (its QuinticSpline, motion.quintic).
            v_next = list(pt.velocities) if len(pt.velocities) == len(names) else None
            a_next = (list(pt.accelerations) if v_next is not None
                      and len(pt.accelerations) == len(names) else None)
            quintics = [M.quintic(b - a, v_prev[i], v_next[i], a_prev[i], a_next[i], span)
                        for i, (a, b) in enumerate(zip(start, pt.positions, strict=True))
                        ] if a_next is not None and v_next is not None and span > 0 else None
            steps = max(1, int(span * self.time_scale / 0.01))
            for k in range(1, steps + 1):
                if not self._wait((t - t_prev) / steps, cancelled):
                    # A cancel, a newer goal, or the controller stopped under it by the
                    # controller manager: preempted either way.
                    gh.set_canceled(result, "Trajectory preempted" if cancelled() else
                                    PREEMPTED_BY_MANAGER)
                    self._arm_ended(gid)
                    return
                u = k / steps
                with self.lock:
                    self._touches(gid)
                    for i, (n, a, b) in enumerate(zip(names, start, pt.positions, strict=True)):
                        if quintics is not None:
                            x = u * span
                            self.q[n] = a + sum(c * x**e for e, c in enumerate(quintics[i]))
                        elif v_next is None:
                            self.q[n] = a + (b - a) * u
                        else:
                            self.q[n] = ((2 * u**3 - 3 * u**2 + 1) * a
                                         + (u**3 - 2 * u**2 + u) * span * v_prev[i]
                                         + (-2 * u**3 + 3 * u**2) * b
                                         + (u**3 - u**2) * span * v_next[i])
            t_prev = t
            v_prev = v_next if v_next is not None else [0.0] * len(names)
            a_prev = a_next if a_next is not None else [0.0] * len(names)
        if misses:
            tol = {t.name: t.position for t in goal.goal_tolerance if t.position > 0}
            with self.lock:
                j = self.arm_rng.choice(names)
                self.q[j] += 1.5 * tol.get(j, DEFAULT_GOAL_TOLERANCE)
            self._wait(TOLERANCE_WAIT_S, lambda: False)
            result.error_code = result.GOAL_TOLERANCE_VIOLATED
            gh.set_aborted(result, "Trajectory not executed within time limits.")
            log(f"arm goal ended outside its tolerance on {j} (injected)")
            self._arm_ended(gid)
            self._publish_truth()
            return
        result.error_code = result.SUCCESSFUL
        gh.set_succeeded(result, "Trajectory succeeded.")
        self._arm_ended(gid)
        self._publish_truth()

    def _touches(self, gid: str) -> None:
        """Whether the arm as it is now touches the table's top or the robot's own base or
        torso (lock held): recorded once per goal in the truth's ``collisions`` (a real arm
        would have hit it)."""
        if gid in self.collided_goals:
            return
        r = self.world.robot
        base = planar(r["x"], r["y"], r["yaw"])
        # One forward kinematics for the three checks: this runs at every 10 ms step.
        frames = self.chain.frames(self.q)
        arm = self.chain.links_of(frames, B.ARM_FROM, base)
        body = self.chain.base_body
        for what, hit in (("table", B.table_hit(self.world, arm)),
                          ("base", B.base_hit(body, base, arm) if body else None),
                          ("torso", B.torso_hit(self.chain, self.q, base, frames))):
            if hit is not None:
                self.collided_goals.add(gid)
                self.collisions.append({"arm_goal": self.counts["arm"], "with": what,
                                        "at": [round(c, 3) for c in hit],
                                        "q": [round(v, 3) for v in self.q.values()]})
                log(f"the arm touched the {what} at {hit} (arm goal {self.counts['arm']})")
                return

    def _arm_ended(self, gid: str) -> None:
        with self.lock:
            if self.arm_active == gid:
                self.arm_active = None

    # -- the gripper and the head -----------------------------------------------------------

    def _gripper_in_world(self) -> tuple[float, float, float]:
        return B.gripper_in_world(self.chain, self.q, self.world.robot)

    def _grip(self, goal: Any) -> None:
        target = min(max(goal.command.position, 0.0), GRIPPER_MAX_POSITION)
        effort = goal.command.max_effort
        if effort <= 0.0 or effort > GRIPPER_MAX_EFFORT:
            effort = GRIPPER_MAX_EFFORT
        result = msgs.GripperCommandResult()
        with self.lock:
            closing = target < 2 * self.fingers
            gx, gy, gz = self._gripper_in_world()
            misses: list[dict] = []
            if closing:
                self.counts["close"] += 1
                misses = self._due("gripper_misses", "close")
        took = M.gripper_time(2 * self.fingers, target)
        if not self._wait(took, self.gripper.is_preempt_requested):
            if self.gripper.is_preempt_requested():
                self.gripper.set_preempted(result, "cancelled")
            else:
                self.gripper.set_aborted(result, "run-stop pressed")
            return
        with self.lock:
            if closing and self.world.holding is None:
                held = None
                if not misses:
                    held = self.world.grasped((gx, gy, gz), self.object_height)
                if held is not None:
                    del self.world.objects[held]
                    self.world.holding = held
                    self.fingers = self.world.radius
                    result.stalled, result.reached_goal = True, False
                else:
                    self.fingers = max(target, 0.0) / 2
                    result.stalled, result.reached_goal = False, True
                    log(f"closed on nothing at ({gx:.3f}, {gy:.3f}, {gz:.3f})")
            elif not closing:
                if self.world.holding is not None:
                    self.world.objects[self.world.holding] = [gx, gy]
                    log(f"released {self.world.holding} at ({gx:.3f}, {gy:.3f}, {gz:.3f})")
                    self.world.holding = None
                self.fingers = target / 2
                result.stalled, result.reached_goal = False, True
            result.position = 2 * self.fingers
            result.effort = effort if result.stalled else 0.0
        self._publish_truth()
        if result.stalled and not self._wait(self.gripper_stall_s,
                                             self.gripper.is_preempt_requested):
            # Stopped before the stall was declared: the fingers hold what they hold.
            if self.gripper.is_preempt_requested():
                self.gripper.set_preempted(result, "cancelled")
            else:
                self.gripper.set_aborted(result, "run-stop pressed")
            return
        self.gripper.set_succeeded(result)

    def _point_head(self, goal: Any) -> None:
        p = goal.target.point
        with self.lock:
            aim = self.body.aim(self.world.robot, self.q, (p.x, p.y, p.z))
            self.head_moving = True
        try:
            if not self._wait(B.POINT_HEAD_S, self.head_server.is_preempt_requested):
                self.head_server.set_preempted(msgs.PointHeadResult())
                return
            with self.lock:
                self.head = aim
        finally:
            with self.lock:
                self.head_moving = False
        self.head_server.set_succeeded(msgs.PointHeadResult())
