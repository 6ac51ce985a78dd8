"""The ROS 1 Fetch bridge: the robot side of protocol v2 (``robot_server``) driving a Fetch's
own interfaces through rospy. It runs on the robot (or beside it, on its ROS network).

* **navigate**: the arm goes to the tuck pose (gripper empty) or the carry pose (holding)
  first, unless it is there already; then a ``move_base`` goal in ``map``. SUCCEEDED is
  success, ABORTED ``navigation_failed``, REJECTED ``controller_failed``, PREEMPTED by our
  cancel ``cancelled``.
* **pick / place**: the executor's joint waypoints as ``control_msgs/FollowJointTrajectory``
  goals, one per phase (pre-grasp, descent, retreat), each point with velocities and
  accelerations from a timing law that starts from the protocol's timing rule at
  ``arm.velocity_scale`` of the URDF velocity limits and keeps the quintics the controller
  follows within that scale of the
  Fetch's MoveIt velocity and acceleration limits (``motion.timed_trajectory``), from rest
  at the current joint state to rest at the last point; the gripper by ``GripperCommand`` with the
  motion's position and max effort. A grasp is judged from the finger joints in
  ``/joint_states``: fingers that closed below ``gripper.missed_below`` held nothing
  (``grasp_missed``; the arm retreats and opens). A controller that aborts or rejects is
  ``controller_failed`` with its error string. Once the fingers hold an object the retreat
  runs to its end and the goal succeeds whatever cancel arrives (the protocol's cancel rule).
* **observe**: the arm leaves the head camera's view first (``arm.observe``, else the tuck
  pose, or the carry pose holding an object, the torso left where it is; not while a goal
  runs), the head is pointed at
  ``perception.look_at`` (``PointHead``), and the look is the first image captured after
  both came to rest: the tag detector's array (``perception.detections``, apriltag_ros's
  ``AprilTagDetectionArray``) whose stamp is at or after the second joint state following
  the head's result, both on the robot's clock. Each detection is named by its tag id
  (``[objects]``) and put in ``map`` through TF at the image's capture time, and the robot
  pose is TF ``map -> base_link`` at that time too. No such image within
  ``timeouts.capture_s``, or no TF at its time: the query goes unanswered (the executor
  times out and says so).
* **cancel / dead-man**: the actionlib goal in flight is cancelled and its terminal state
  waited for (``timeouts.cancel_s``); the result is ``cancelled``.
* **emergency stop**: a Fetch publishes its run-stop in ``/robot_state``
  (``fetch_driver_msgs/RobotState``, whose md5 differs between driver releases), so the topic
  is read as ``rospy.AnyMsg`` and decoded with the definition its connection header carries,
  as rostopic does; ``topics.runstop_field`` names the boolean. The software run-stop leaves
  that false and disables breakers instead (``topics.breakers``, read from the same message,
  and ``topics.software_runstop``): either stops the robot (``runstop``). While stopped, the
  goal in flight is cancelled and fails ``emergency_stop``, new goals fail the same way, and
  the robot status says ``emergency_stop: true``. A controller goal that ends badly is
  classified only after the robot states that follow it (``runstop.StateRate``): the
  controller manager's preemption can arrive before the state that says the robot stopped.
* **liveliness**: the token is declared only while the master answers, every action server
  is connected, and the robot's clock (measured from the joint states' stamps,
  ``clock.ClockOffset``) is within ``clock.max_offset_s`` of this computer's (checked every
  ``READY_EVERY_S`` on a thread of its own).
* **time**: every pose is read at the stamp of the data it goes with, on the robot's clock
  (an image's capture, the second joint state after a goal's end); the measured offset is
  in the robot status (``clock_offset_s``).
"""

from __future__ import annotations

import json
import math
import os
import threading
import time
from collections import deque
from collections.abc import Sequence
from typing import Any, cast

import actionlib
import genpy.dynamic
import rosgraph
import rospy
import tf2_ros
from actionlib_msgs.msg import GoalID, GoalStatus
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool
from trajectory_msgs.msg import JointTrajectoryPoint

from .. import body as B
from .. import motion as M
from .. import perception as V
from .. import protocol as P
from ..fk import Chain, Mat, apply, from_quaternion, planar, yaw_of, yaw_quaternion
from ..robot_server import RobotServer, Scene, failed, hand_refuses
from ..tracking import IdentityTracker
from . import master, msgs, runstop
from .clock import ClockOffset
from .config import Config, ConfigError

VERSION = "0.1.0"
READY_EVERY_S = 0.5
TERMINAL = {GoalStatus.PREEMPTED, GoalStatus.SUCCEEDED, GoalStatus.ABORTED, GoalStatus.REJECTED,
            GoalStatus.RECALLED, GoalStatus.LOST}
#: States in which a goal is still the server's to end.
LIVE = {GoalStatus.PENDING, GoalStatus.ACTIVE, GoalStatus.PREEMPTING, GoalStatus.RECALLING}
STATE_NAMES = {v: k for k, v in vars(GoalStatus).items() if k.isupper() and isinstance(v, int)}


class RosFetch(RobotServer):
    name = "ros-fetch"
    version = VERSION

    def __init__(self, cfg: Config):
        super().__init__(P.Keys(cfg.robot_id), cfg.connect, deadman_s=cfg.deadman_s,
                         zenoh_file=cfg.zenoh_config or None)
        self.cfg = cfg
        # Trajectories are timed at the velocity limits of the robot's own description.
        chain = Chain(open(cfg.arm.urdf).read()) if cfg.arm.urdf else Chain.fetch()
        self.chain = chain
        #: The stow paths found so far, by their ends (``body.clear_path``'s ``found``).
        self.stow_paths: B.Found = {}
        c = cfg.perception.camera
        self.camera_model = V.CameraModel(hfov_deg=c.hfov_deg, vfov_deg=c.vfov_deg,
                                          near_m=c.near_m, far_m=c.far_m)
        limits = chain.velocity_limits()
        missing = [j for j in cfg.arm.joints if j not in limits]
        if missing:
            raise ConfigError(f"arm.joints {missing} are not in the URDF's chain")
        self.limits = {j: limits[j] for j in cfg.arm.joints}
        rospy.init_node(cfg.node_name, disable_signals=True)
        a = cfg.actions
        self.clients = {
            "move_base": actionlib.SimpleActionClient(a.move_base, MoveBaseAction),
            "arm": actionlib.SimpleActionClient(a.arm, msgs.FollowJointTrajectoryAction),
            "gripper": actionlib.SimpleActionClient(a.gripper, msgs.GripperCommandAction),
            "head": actionlib.SimpleActionClient(a.head, msgs.PointHeadAction),
        }
        self.tf = tf2_ros.Buffer(cache_time=rospy.Duration(10))
        self.tf_listener = tf2_ros.TransformListener(self.tf)
        self.joints: dict[str, float] = {}
        self.joints_at = 0.0
        self.joints_stamp: Any = None
        # When a joint state last carried the finger joints (they may come on their own).
        self.fingers_at = 0.0
        # The robot's clock minus this computer's, from the joint states' stamps.
        self.clock = ClockOffset()
        # The detector's latest arrays (one per image), and tag ids already said unknown.
        self.images: deque[Any] = deque(maxlen=64)
        self._unknown_tags: set[tuple[int, ...]] = set()
        # The run-stop as the robot states say it: the hardware flag, the watched breakers
        # not enabled, the software run-stop's own topic; and how often states come.
        self.hw_runstop: bool | None = None
        self.breakers_off: list[str] = []
        self.sw_runstop: bool | None = None
        self.state_rate = runstop.StateRate()
        self._said_stop: str | None = None  # the stop last logged
        self._decoders: dict[str, Any] = {}
        # What the gripper holds, kept in the state file (if any) at every change, so a bridge
        # restarted with an object in the gripper still knows which one (the executor trusts
        # the bridge's `holding`); checked against the fingers once they are seen.
        self.held: str | None = self._load_held()
        self.held_checked = self.held is None
        self.active: actionlib.SimpleActionClient | None = None
        self._ready_why: str | None = "not checked yet"
        self.swept = False
        # ROS time this bridge started at: a goal of its node name stamped before is not its.
        self.started_at = rospy.Time.now().to_sec()
        self.master = master.proxy(rosgraph.get_master_uri())
        self.last_pose: P.Pose2 = {"x": 0.0, "y": 0.0, "yaw": 0.0}
        rospy.Subscriber(cfg.topics.joint_states, JointState, self._on_joints, queue_size=10)
        rospy.Subscriber(cfg.topics.robot_state, rospy.AnyMsg, self._on_robot_state,
                         queue_size=10)
        per = cfg.perception
        #: With a detector of unnamed objects, names come from tracking.
        self.tracker = (IdentityTracker(per.initial, per.gate_m, per.first_gate_m)
                        if per.detector == "unnamed" else None)
        if self.tracker is not None and self.held is not None:
            self.tracker.picked(self.held)
        if self.tracker is None:
            rospy.Subscriber(per.detections, msgs.AprilTagDetectionArray,
                             self._on_detections, queue_size=10)
        else:
            # vision_msgs' Noetic release (its md5 checked in the tests).
            rospy.Subscriber(per.detections, msgs.Detection3DArray, self._on_detections,
                             queue_size=10)
        if cfg.topics.software_runstop:
            rospy.Subscriber(cfg.topics.software_runstop, Bool, self._on_software_runstop,
                             queue_size=10)

    # -- readiness -------------------------------------------------------------------------

    def start(self) -> None:
        self._check_ready()
        threading.Thread(target=self._ready_loop, daemon=True).start()
        super().start()

    def _ready_loop(self) -> None:
        while not self.closed.wait(READY_EVERY_S):
            self._check_ready()

    def _check_ready(self) -> None:
        why = master.master_down(self.master, "/" + self.cfg.node_name)
        if why is None:
            down = [n for n, c in self.clients.items()
                    if not c.wait_for_server(rospy.Duration(0.05))]
            if down:
                why = f"action servers not up: {', '.join(down)}"
        if why is None:
            # Serving only once the robot's clock is measured, and within the bound.
            with self.lock:
                if self.clock.offset() is None:
                    why = (f"no {self.cfg.topics.joint_states} yet: the robot's clock is not "
                           "measured")
                else:
                    why = self.clock.beyond(self.cfg.clock.max_offset_s)
        if why != self._ready_why:
            self.log(f"readiness: {why or 'master and every action server up'}")
        if why is None and not self.swept:
            self._sweep()
        self._ready_why = why

    def _sweep(self) -> None:
        """A bridge killed mid-goal leaves its goal running on the robot (nobody cancels it):
        the first time the servers are up, the goals still live on them that a bridge of this
        node name sent before this one started are cancelled, by id. Goals of other clients
        (teleop, MoveIt, a person's script) are theirs: left alone. actionlib names a goal
        ``<node>-<count>-<stamp>`` (``GoalIDGenerator``), and each server's status lists the
        goals it tracks."""
        mine = rospy.get_name() + "-"
        cancelled = []
        for which, c in self.clients.items():
            st = c.action_client.last_status_msg
            for g in (st.status_list if st is not None else []):
                gid = g.goal_id
                if (gid.id.startswith(mine) and g.status in LIVE
                        and gid.stamp.to_sec() < self.started_at):
                    c.action_client.pub_cancel.publish(GoalID(id=gid.id, stamp=rospy.Time(0)))
                    cancelled.append(f"{which} {gid.id}")
        self.swept = True
        self.log(f"cancelled {len(cancelled)} goal(s) a previous bridge left on the action "
                 f"servers{': ' + ', '.join(cancelled) if cancelled else ''}")

    def ready(self) -> str | None:
        return self._ready_why

    # -- what the robot reports ---------------------------------------------------------------

    def _on_joints(self, m: Any) -> None:
        with self.lock:
            for n, q in zip(m.name, m.position, strict=False):
                self.joints[n] = q
            # Arm and head states apart from finger-only ones: a stamp at which the head was
            # at rest must come from a message that says where the head is.
            now = time.monotonic()
            fingers = self.cfg.gripper.finger_joints
            if any(n not in fingers for n in m.name):
                self.joints_at = now
                self.joints_stamp = m.header.stamp
            if any(n in fingers for n in m.name):
                self.fingers_at = now
            self.clock.add(m.header.stamp.to_sec(), rospy.get_time())
            if not self.held_checked and all(j in self.joints
                                             for j in self.cfg.gripper.finger_joints):
                self.held_checked = True
                gap = self._gap()
                g = self.cfg.gripper
                if gap < g.missed_below or gap > g.open_position - 0.005:
                    self.log(f"the state file says {self.held} is held, but the fingers are at "
                             f"{gap:.3f} m: holding nothing")
                    self._set_held(None)

    def _load_held(self) -> str | None:
        path = self.cfg.state_file
        if not path or not os.path.exists(path):
            return None
        try:
            state = json.load(open(path))
            held = state["holding"]
            if held is not None and held not in self.cfg.objects:
                raise ValueError(f"{held!r} is not a configured object")
        except (OSError, ValueError, KeyError, TypeError) as e:
            self.log(f"ignoring the state file {path}: {e}")
            return None
        self.log(f"restored from {path}: holding {held}")
        return held

    def _set_held(self, obj: str | None) -> None:
        with self.lock:
            self.held = obj
            path = self.cfg.state_file
            if path:
                tmp = f"{path}.tmp"
                with open(tmp, "w") as f:
                    json.dump({"holding": obj}, f)
                    f.flush()
                    os.fsync(f.fileno())
                os.replace(tmp, path)

    def _on_robot_state(self, raw: Any) -> None:
        """Decodes the driver's robot state with the definition it was sent with."""
        try:
            m = decode_with_definition(raw._connection_header, raw._buff, self._decoders)
            hw = bool(getattr(m, self.cfg.topics.runstop_field))
            off = runstop.breakers_off(m, self.cfg.topics.breakers)
        except Exception as e:
            self.log(f"cannot read the run-stop from {self.cfg.topics.robot_state}: {e}")
            return
        with self.lock:
            self.state_rate.tick(time.monotonic())
            self.hw_runstop, self.breakers_off = hw, off
        self._stop_changed()

    def _on_software_runstop(self, m: Any) -> None:
        with self.lock:
            self.sw_runstop = bool(m.data)
        self._stop_changed()

    def _stopped(self) -> str | None:
        """Why the robot is stopped now (``runstop.why_stopped``), or None."""
        with self.lock:
            return runstop.why_stopped(self.hw_runstop, self.breakers_off, self.sw_runstop)

    def _stop_changed(self) -> None:
        with self.lock:
            why = self._stopped()
            if why != self._said_stop:
                self.log(f"stopped: {why}" if why else "run-stop released")
                self._said_stop = why
            gid = self.running_goal
            if why and gid is not None and self.cancel_goal != gid and self.active is not None:
                self.active.cancel_goal()

    def emergency_stop(self) -> bool:
        return self._stopped() is not None

    def clock_offset(self) -> float | None:
        with self.lock:
            return self.clock.offset()

    def holding(self) -> str | None:
        return self.held

    def pose(self) -> P.Pose2:
        """The latest base pose TF has (feedback), or the last one known."""
        return self._base_pose(rospy.Time(0), None)

    def settled_pose(self) -> P.Pose2:
        # As of a moment after the goal ended, on the robot's clock (the stamp of the second
        # joint state since): the latest transform just after a move may still be the old
        # pose, the executor solves the next grasp from the pose a result reports, and this
        # computer's "now" is the robot's past or future by the clocks' offset.
        at = self._fresh_joints(time.monotonic())
        return self._base_pose(at if at is not None else rospy.Time(0), rospy.Duration(0.5))

    def _base_pose(self, at: Any, wait: Any) -> P.Pose2:
        try:
            if wait is None:
                t = self.tf.lookup_transform(self.cfg.frames.map, self.cfg.frames.base, at)
            else:
                t = self.tf.lookup_transform(self.cfg.frames.map, self.cfg.frames.base, at,
                                             wait)
        except Exception as e:
            if wait is not None:
                self.log(f"no base pose from TF at {at.to_sec():.3f} on the robot's clock ({e}); "
                         "reporting the last known")
            return self.last_pose  # feedback and results still carry a pose
        self.last_pose = _pose2(t)
        return self.last_pose

    def check_goal(self, g: P.ActionGoal) -> str | None:
        cmd = g["command"]
        mine = self.cfg.arm.joints
        if cmd["kind"] != "navigate" and sorted(cmd["arm"]["joints"]) != sorted(mine):
            return f"joints {cmd['arm']['joints']} are not the arm controller's {mine}"
        return None

    def on_cancel(self, gid: int) -> None:
        if self.active is not None:
            self.active.cancel_goal()

    # -- observing ---------------------------------------------------------------------------

    def observation(self, ask: P.ObserveRequest) -> Scene | None:
        """One look, as a robot with a body takes it: the arm out of the camera's view (when
        no goal is running), then for each point of ``ask["look_at"]`` (or the configured
        one) the head pointed at it and the first image captured after the head and the arm
        came to rest: the tag detector's array (``perception.detections``) whose stamp is at
        or after the second joint state following the head's result, both on the robot's
        clock. Each detection is put in ``map`` through TF at its image's capture time (a
        later image's sighting wins), the robot pose is the last image's, and each expected
        object not seen is said why (``perception.why_unseen``)."""
        self._clear_view()
        per = self.cfg.perception
        cx, cy, z = per.look_at
        points = [(x, y, z) for x, y in ask.get("look_at", [])] or [(cx, cy, z)]
        seen: dict[str, list[float]] = {}
        views: list[tuple[V.CameraPose, list[V.Vec3]]] = []
        base: Any = None
        for point in points:
            image = self._image_at(point)
            if image is None:
                continue
            stamp = image.header.stamp
            f = self.cfg.frames
            try:
                base = self.tf.lookup_transform(f.map, f.base, stamp, rospy.Duration(0.5))
                cam = self.tf.lookup_transform(f.map, image.header.frame_id, stamp,
                                               rospy.Duration(0.5))
            except Exception as e:
                self.log(f"no robot pose from TF at the image's capture: {e}")
                continue
            camera = _matrix(cam)
            views.append((V.CameraPose.of_optical_frame(camera), self._arm_in_map(base)))
            for name, xy in self._named(image, camera, views[-1]).items():
                seen[name] = xy
        if base is None:
            return None  # no image: unanswered, the executor times out and says so
        if self.tracker is not None:
            seen = {n: list(p) for n, p in self.tracker.still_named(seen).items()}
        objects: list[P.ObservedObject] = [{"name": n, "position": p}
                                           for n, p in sorted(seen.items())]
        expected = {o["name"]: o["position"] for o in ask.get("expect", [])}
        unseen = V.unseen_of(self.camera_model, views, expected, seen, self.held, table_z=z,
                             height=per.object_height, radius=per.object_radius,
                             heights=per.object_heights)
        return _pose2(base), objects, cast(list[P.Unseen], unseen)

    def _image_at(self, point: tuple[float, float, float]) -> Any:
        """The head pointed at ``point``, the first detection array captured once it is at
        rest, or None (said why)."""
        self._point_head(point)
        # The second joint state after the head's result was sent after the head stopped:
        # its stamp (the robot's clock) is a time at which it was at rest.
        rest = self._fresh_joints(time.monotonic())
        if rest is None:
            self.log("no joint state after pointing the head: cannot tell when it stopped")
            return None
        image = self._image_after(rest, self.cfg.timeouts.capture_s)
        if image is None:
            self.log(f"no image captured after the head came to rest within "
                     f"{self.cfg.timeouts.capture_s} s on {self.cfg.perception.detections}")
        return image

    def _named(self, image: Any, camera: Mat,
               view: tuple[V.CameraPose, list[V.Vec3]]) -> dict[str, list[float]]:
        """The image's detections of configured objects (not the held one), in ``map``;
        with an unnamed detector, named by the tracker (``view``: what this image had in
        view, for naming a moved object by elimination)."""
        if self.tracker is not None:
            return self._tracked(image, camera, view)
        by_id = {tag: name for name, tag in self.cfg.objects.items()}
        out = {}
        for d in image.detections:
            name = by_id.get(d.id[0]) if len(d.id) == 1 else None
            if name is None:
                if tuple(d.id) not in self._unknown_tags:
                    self._unknown_tags.add(tuple(d.id))
                    self.log(f"tag {list(d.id)} is no configured object's: ignored")
                continue
            if name == self.held:
                continue
            p = d.pose.pose.pose.position
            x, y, _ = apply(camera, (p.x, p.y, p.z))
            out[name] = [x, y]
        return out

    def _tracked(self, image: Any, camera: Mat,
                 view: tuple[V.CameraPose, list[V.Vec3]]) -> dict[str, list[float]]:
        """An unnamed detector's boxes (``vision_msgs/Detection3D``: the box centre, in the
        image's frame) in ``map``, named by tracking."""
        assert self.tracker is not None
        per = self.cfg.perception
        pose, arm = view
        z = per.look_at[2]
        # The other objects where they are tracked, as the bodies that may hide a place.
        bodies = [V.Cylinder(n, p[0], p[1], per.object_radius, z,
                             z + per.object_heights.get(n, per.object_height))
                  for n, p in self.tracker.tracks.items() if n != self.held]

        # Certain only well inside the frustum: near its edges the base estimate's error
        # (a few millimetres, a few milliradians) decides whether the camera truly saw.
        cam = self.camera_model
        inner = V.CameraModel(hfov_deg=cam.hfov_deg - 8.0, vfov_deg=cam.vfov_deg - 8.0,
                              near_m=cam.near_m + 0.05, far_m=cam.far_m - 0.2)

        def in_view(p: tuple[float, float]) -> bool:
            """The place is well inside the frustum and nothing (the arm, another object)
            hides it."""
            mine = [b for b in bodies if math.dist((b.x, b.y), p) > 1e-9]
            return V.look(inner, pose, {"place": (p[0], p[1], z + per.object_height)},
                          mine, arm)[0].why is None

        points = []
        for d in image.detections:
            c = d.bbox.center.position
            x, y, _ = apply(camera, (c.x, c.y, c.z))
            points.append((x, y))
        named = self.tracker.name(points, in_view)
        return {n: [p[0], p[1]] for n, p in named.items() if n != self.held}

    def _arm_in_map(self, base: Any) -> list[V.Vec3]:
        """The arm's polyline (shoulder to gripper) in ``map`` for the latest joints."""
        with self.lock:
            q = dict(self.joints)
        return self.chain.links_from("shoulder_pan_joint", q, _matrix(base))

    def _on_detections(self, m: Any) -> None:
        with self.lock:
            self.images.append(m)

    def _image_after(self, stamp: Any, within_s: float) -> Any:
        """The first detection array captured at or after ``stamp``, waited for
        ``within_s`` at most."""
        deadline = time.monotonic() + within_s
        while True:
            with self.lock:
                for m in self.images:
                    if m.header.stamp >= stamp:
                        return m
            if time.monotonic() >= deadline:
                return None
            time.sleep(0.005)

    def _clear_view(self) -> None:
        """The arm to where the camera sees past it (``arm.observe``, else the tuck pose, or
        the carry pose holding an object, with the torso where it is:
        ``motion.view_clearing``), unless it is there or a goal is running (the goal's
        own motion is not the look's to change)."""
        with self.lock:
            if self.running_goal is not None:
                return
        arm = self.cfg.arm
        here = self._current(arm.joints)
        rest = (arm.observe if self.held is None and arm.observe else
                M.view_clearing(arm.carry if self.held is not None else arm.tuck, here,
                                arm.joints))
        if max(abs(a - b) for a, b in zip(here, rest, strict=True)) <= arm.at_pose_tolerance:
            return
        path = self._stow_path(here, rest)
        out = self._arm(-1, arm.joints, path, "clearing the camera's view", cancellable=False,
                        stops=len(path))
        if out is not None:
            self.log(f"the arm did not clear the camera's view ({out.get('reason', out)}); "
                     "looking past it")

    def _stow_path(self, here: list[float], rest: list[float],
                   joints: list[str] | None = None) -> list[list[float]]:
        """Waypoints from ``here`` to ``rest`` (a stow pose, or a motion's first waypoint)
        that keep the arm out of the table in front of the base and out of the base itself
        (``body.clear_path``), the quickest of those it tries; the
        straight move, said so, when none does (the arm is in the keep-out already)."""
        arm = self.cfg.arm
        keep = B.KeepOut.of(self.chain, self.cfg.table.geometry(), arm.keep_out_margin_m)
        p = self.pose()
        at = planar(p["x"], p["y"], p["yaw"])
        js = joints or arm.joints

        def took(a: Sequence[float], b: Sequence[float]) -> float:
            # A leg's cost is its time, from rest to rest, by the law the goal is timed by.
            return M.rest_to_rest_time(a, b, js, arm.velocity_scale, self.limits)

        path = B.clear_path(self.chain, js, here, rest, keep, at,
                            via=B.stow_vias(arm.joints, arm.tuck, arm.carry, js), cost=took,
                            found=self.stow_paths)
        if path is None:
            start = keep.arm_hit(self.chain, dict(zip(js, here, strict=True)), at)
            self.log("no path keeps the arm clear of the table and the robot's body from "
                     f"{[round(v, 3) for v in here]} to {[round(v, 3) for v in rest]} with the "
                     f"base at ({p['x']:.3f}, {p['y']:.3f}, {p['yaw']:.3f})"
                     + (f" (the arm is in the keep-out at {start})" if start else "")
                     + "; moving straight")
            return [rest]
        return path

    def _point_head(self, point: tuple[float, float, float]) -> None:
        g = msgs.PointHeadGoal()
        g.target.header.frame_id = self.cfg.frames.head_target
        g.target.point.x, g.target.point.y, g.target.point.z = point
        g.pointing_frame = "head_camera_rgb_optical_frame"
        g.pointing_axis.z = 1.0
        g.min_duration = rospy.Duration(0.2)
        c = self.clients["head"]
        c.send_goal(g)
        if not c.wait_for_result(rospy.Duration(self.cfg.timeouts.head_s)):
            c.cancel_goal()
            self.log("the head did not point in time; observing anyway")

    # -- running goals -----------------------------------------------------------------------

    def run(self, gid: int, cmd: dict) -> P.Outcome | None:
        if (why := self._stopped()) is not None:
            return failed("emergency_stop", why)
        if cmd["kind"] == "navigate":
            return self._navigate(gid, cmd)
        if cmd["kind"] == "pick":
            return self._pick(gid, cmd)
        return self._place(gid, cmd)

    def _send(self, gid: int, which: str, goal: Any, what: str, cancellable: bool = True,
              ok: frozenset[int] = frozenset({GoalStatus.SUCCEEDED})) -> P.Outcome | None:
        """Sends ``goal`` to the ``which`` action server and waits for its end; None when it
        ended in one of the ``ok`` states, else the outcome that ends the protocol goal."""
        c = self.clients[which]
        with self.lock:
            if cancellable and (early := self.cancelled(gid)) is not None:
                return early
            if (stop := self._stopped()) is not None:
                return failed("emergency_stop", stop)
            self.active = c if cancellable else None
        c.send_goal(goal)
        cancel_sent: float | None = None
        why: P.Outcome | None = None
        while not c.wait_for_result(rospy.Duration(0.01)):
            with self.lock:
                if why is None and (stop := self._stopped()) is not None:
                    why = failed("emergency_stop", f"{stop} (during {what})")
                elif cancellable and why is None:
                    why = self.cancelled(gid)
            if why is not None and cancel_sent is None:
                c.cancel_goal()
                cancel_sent = time.monotonic()
            limit = self.cfg.timeouts.cancel_s
            if cancel_sent is not None and time.monotonic() - cancel_sent > limit:
                self.log(f"{which} did not end within {limit} s of a cancel")
                break
        with self.lock:
            self.active = None
            if why is None and cancellable:
                # The cancel (from on_cancel) may have ended the goal before this loop saw it.
                why = self.cancelled(gid)
        state = c.get_state()
        self.log(f"{what}: {which} {STATE_NAMES.get(state, state)}")
        if state in ok and why is None:
            return None
        # A controller stopped by a run-stop may end before the driver's robot state says
        # so (runstop module docs): the states that follow decide.
        self._settle_robot_state()
        if (stop := self._stopped()) is not None:
            return failed("emergency_stop", f"{stop} ({what})")
        if why is not None:
            return why
        text = c.get_goal_status_text()
        result = c.get_result()
        detail = getattr(result, "error_string", "") or text
        if which == "move_base" and state == GoalStatus.ABORTED:
            return failed("navigation_failed", f"move_base aborted: {detail}")
        if state in (GoalStatus.PREEMPTED, GoalStatus.RECALLED):
            return failed("controller_failed", f"{which} preempted by another client")
        return failed("controller_failed", f"{which} {STATE_NAMES.get(state, state)} "
                      f"{what}: {detail}")

    def _settle_robot_state(self) -> None:
        """Waits for ``runstop.STATES_TO_SETTLE`` robot states more, or the measured rate's
        bound (``runstop.StateRate.settle_s``; none when the robot publishes none), or until
        a run-stop is seen."""
        with self.lock:
            want = self.state_rate.count + runstop.STATES_TO_SETTLE
            bound = self.state_rate.settle_s()
        deadline = time.monotonic() + bound
        while time.monotonic() < deadline:
            with self.lock:
                if self.state_rate.count >= want or self._stopped() is not None:
                    return
            time.sleep(0.005)

    def _current(self, joints: list[str]) -> list[float]:
        with self.lock:
            return [self.joints.get(j, q) for j, q in zip(joints, self.cfg.arm.tuck, strict=True)]

    def _trajectory(self, joints: list[str], waypoints: list[list[float]],
                    stops: int = 0) -> Any:
        timed = M.timed_trajectory(self._current(joints), waypoints, joints,
                                   self.cfg.arm.velocity_scale, self.limits, stops=stops)
        g = msgs.FollowJointTrajectoryGoal()
        g.trajectory.joint_names = list(joints)
        # Explicit, so the controller's default is not what decides (robot_controllers: 0.02
        # per joint when a goal gives none).
        g.goal_tolerance = [msgs.JointTolerance(name=j, position=self.cfg.arm.goal_tolerance)
                            for j in joints]
        for p in timed:
            g.trajectory.points.append(JointTrajectoryPoint(
                positions=p.positions, velocities=p.velocities, accelerations=p.accelerations,
                time_from_start=rospy.Duration(p.t)))
        return g

    def _arm(self, gid: int, joints: list[str], wps: list[list[float]], what: str,
             cancellable: bool = True, stops: int = 0) -> P.Outcome | None:
        """The waypoints as one arm goal, the first ``stops`` passed at rest (the legs of
        a stow path, which keep clear only along their straight lines); a goal that ends
        outside its goal tolerance (GOAL_TOLERANCE_VIOLATED) is sent again from where the
        arm is now to its last waypoint, up to ``arm.tolerance_retries`` times."""
        out = None
        for attempt in range(1 + self.cfg.arm.tolerance_retries):
            out = self._send(gid, "arm", self._trajectory(joints, wps, stops), what,
                             cancellable)
            r = self.clients["arm"].get_result()
            if not (out is not None and out.get("reason") == "controller_failed"
                    and r is not None and r.error_code == r.GOAL_TOLERANCE_VIOLATED):
                return out
            self.log(f"{what}: the arm ended outside its goal tolerance; again from where it "
                     f"is (retry {attempt + 1} of {self.cfg.arm.tolerance_retries})")
            self._fresh_joints(time.monotonic())
            # The trajectory ran to its end, so the arm is near its last waypoint: sent whole
            # again it would swing back to the first over a leg cleared from where the arm
            # started, not from here (the ROS simulator showed one through the torso). From
            # here to the last waypoint only; a stow by a path cleared from here.
            here = self._current(joints)
            wps = self._stow_path(here, wps[-1], joints) if stops else [wps[-1]]
            stops = len(wps) if stops else 0
        return out

    def _gripper(self, gid: int, position: float, effort: float, what: str,
                 cancellable: bool = True) -> P.Outcome | None:
        g = msgs.GripperCommandGoal()
        g.command.position, g.command.max_effort = position, effort
        # A gripper stalled on an object may end ABORTED (it never reached the commanded gap);
        # whether it holds anything is judged from the finger joints, not from the state.
        return self._send(gid, "gripper", g, what, cancellable,
                          ok=frozenset({GoalStatus.SUCCEEDED, GoalStatus.ABORTED}))

    def _gap(self) -> float:
        with self.lock:
            return sum(self.joints.get(j, 0.0) for j in self.cfg.gripper.finger_joints)

    def _fresh_fingers(self, after: float) -> bool:
        """Waits (bounded) for the second joint state carrying the finger joints received
        after ``after``; whether it came."""
        deadline = time.monotonic() + 1.0
        seen, last = 0, after
        while time.monotonic() < deadline and seen < 2:
            with self.lock:
                if self.fingers_at > last:
                    seen += 1
                    last = self.fingers_at
            time.sleep(0.002)
        return seen >= 2

    def _fresh_joints(self, after: float) -> Any:
        """Waits (bounded) for the second joint state received after ``after`` (the first
        may have been on its way already); its stamp, or None if none came."""
        deadline = time.monotonic() + 1.0
        seen = 0
        last = after
        stamp = None
        while time.monotonic() < deadline and seen < 2:
            with self.lock:
                if self.joints_at > last:
                    seen += 1
                    last = self.joints_at
                    stamp = self.joints_stamp
            time.sleep(0.002)
        return stamp if seen >= 2 else None

    def _navigate(self, gid: int, cmd: dict) -> P.Outcome:
        arm = self.cfg.arm
        rest = arm.carry if self.held is not None else arm.tuck
        here = self._current(arm.joints)
        if max(abs(a - b) for a, b in zip(here, rest, strict=True)) > arm.at_pose_tolerance:
            self.feedback(gid, "stowing", 0.0)
            path = self._stow_path(here, rest)
            if (early := self._arm(gid, arm.joints, path, "stowing the arm",
                                   stops=len(path))) is not None:
                return early
        pose = cmd["pose"]
        g = MoveBaseGoal()
        g.target_pose.header.frame_id = self.cfg.frames.map
        # The robot's clock (its last joint state's stamp), not this computer's.
        with self.lock:
            g.target_pose.header.stamp = self.joints_stamp or rospy.Time(0)
        g.target_pose.pose.position.x, g.target_pose.pose.position.y = pose["x"], pose["y"]
        o = g.target_pose.pose.orientation
        o.z, o.w = yaw_quaternion(pose["yaw"])
        self.feedback(gid, "navigating", 0.0)
        return self._send(gid, "move_base", g, "navigating") or {"status": "succeeded"}

    def _approach(self, gid: int, cmd: dict) -> P.Outcome | None:
        arm = cmd["arm"]
        joints = arm["joints"]
        for phase in ("pregrasp", "descend"):
            self.feedback(gid, phase, 0.0)
            wps, stops = arm[phase], 0
            if phase == "pregrasp" and wps:
                # Out of the stow pose over the table's edge: the legs that keep clear of
                # it and of the robot come first, each passed at rest (the executor's
                # straight move would sweep the forearm through the table's edge).
                legs = self._stow_path(self._current(joints), wps[0], joints)
                wps, stops = [*legs[:-1], *wps], len(legs)
            if (early := self._arm(gid, joints, wps, phase, stops=stops)) is not None:
                return early
        return None

    def _pick(self, gid: int, cmd: dict) -> P.Outcome:
        obj, arm = cmd["object"], cmd["arm"]
        if (refused := hand_refuses(cmd, self.held)) is not None:
            return refused
        g = self.cfg.gripper
        if self._gap() < g.open_position - 0.01:
            self.feedback(gid, "open", 0.0)
            if (early := self._gripper(gid, g.open_position, arm["gripper"]["max_effort"],
                                       "opening before the grasp")) is not None:
                return early
        if (early := self._approach(gid, cmd)) is not None:
            return early
        self.feedback(gid, "close", 0.5)
        if (early := self._gripper(gid, arm["gripper"]["position"], arm["gripper"]["max_effort"],
                                   "closing")) is not None:
            return early
        # The fingers as they are now the gripper says it is done, not as they were before:
        # a joint state that carries them (they may come in messages of their own).
        if not self._fresh_fingers(time.monotonic()):
            self.log("no finger joint state after closing: judging the grasp by the last one")
        gap = self._gap()
        if gap < g.missed_below:
            self.log(f"grasp of {obj} missed: the fingers closed to {gap:.4f} m")
            self._arm(gid, arm["joints"], arm["retreat"], "retreating after a miss")
            self._gripper(gid, g.open_position, arm["gripper"]["max_effort"],
                          "opening after a miss")
            return failed("grasp_missed", f"the fingers closed to {gap:.4f} m on nothing")
        with self.lock:
            self._set_held(obj)
            if self.tracker is not None:
                self.tracker.picked(obj)
        # Held: the lift runs to its end and the goal succeeds, whatever arrives meanwhile.
        self.feedback(gid, "lift", 0.75)
        if (early := self._arm(gid, arm["joints"], arm["retreat"], "lifting",
                               cancellable=False)) is not None and early["status"] == "failed":
            return early
        return {"status": "succeeded"}

    def _place(self, gid: int, cmd: dict) -> P.Outcome:
        obj, arm = cmd["object"], cmd["arm"]
        if (refused := hand_refuses(cmd, self.held)) is not None:
            return refused
        if (early := self._approach(gid, cmd)) is not None:
            return early
        self.feedback(gid, "open", 0.5)
        if (early := self._gripper(gid, arm["gripper"]["position"], arm["gripper"]["max_effort"],
                                   "releasing")) is not None:
            return early
        with self.lock:
            self._set_held(None)
            if self.tracker is not None:
                # Where the executor aimed the place: the object's track from now on.
                self.tracker.placed(obj, cmd["position"])
        self.feedback(gid, "retreat", 0.75)
        self._arm(gid, arm["joints"], arm["retreat"], "retreating", cancellable=False)
        return {"status": "succeeded"}


def decode_with_definition(header: dict, buff: bytes, cache: dict[str, Any]) -> Any:
    """A message received as ``rospy.AnyMsg``, decoded with the type and definition its
    connection header carries (classes cached by md5)."""
    cls = cache.get(header["md5sum"])
    if cls is None:
        t = header["type"]
        cls = genpy.dynamic.generate_dynamic(t, header["message_definition"])[t]
        cache[header["md5sum"]] = cls
    return cls().deserialize(buff)


def _matrix(t: Any) -> Mat:
    """A ``TransformStamped`` as a 4x4 matrix."""
    tr, q = t.transform.translation, t.transform.rotation
    return from_quaternion((tr.x, tr.y, tr.z), (q.x, q.y, q.z, q.w))


def _pose2(t: Any) -> P.Pose2:
    tr, q = t.transform.translation, t.transform.rotation
    return {"x": tr.x, "y": tr.y, "yaw": yaw_of(q)}
