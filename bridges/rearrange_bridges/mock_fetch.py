"""The mock Fetch: a simulated robot behind the shared robot side of ``docs/PROTOCOL.md``
(``robot_server``: goals, cancel, status, heartbeat, dead-man, liveliness), plus
``sim/ground_truth`` (queryable, tests only). Observations are noisy positions of the world.

Motions take as long as a Fetch's (``motion``): navigation drives around the table's edge
with the base's speed profile (at most ``speed`` m/s, 0.35 m/s^2) and turns in place; each
arm phase is timed from its joint waypoints by the protocol's timing rule at the URDF
velocity limits (velocity scale ``arm_scale``), the gripper at its finger speed. All
durations are multiplied by ``time_scale`` so tests and the demo run fast. A goal that outlives its
``deadline_s`` is stopped and reported as ``timeout``; a cancelled goal stops within one
``POLL_S`` slice and publishes ``cancelled`` (well within the protocol's
``CANCEL_RESULT_WITHIN_S``). A crash fault closes the Zenoh session in the middle of a goal
(the token disappears, the goal never ends), waits, and opens a new session: the world,
including the object in the gripper, survives. Every pose goes out in the ``map`` frame,
stamped on the mock's monotonic clock.

It has the ROS-side simulator's body (``body``, ``perception``), so a test that stands in
for the hardware sees what the hardware would: a look sees only what the head camera sees
for the head's and the arm's actual joints (the frustum, the arm's links and the objects in
the way, an error growing with range; each switchable with ``perception``), and says why
each expected object was not seen; before a look, with no goal running, the arm is taken
out of the camera's view as the ROS bridge takes it (tucked, or in the carry pose holding
an object, the torso where it is), and the head is pointed at each ``look_at`` point in
turn (solved for the torso's height, as the head controller does); before a drive the whole
pose is stowed, torso and all, as the ROS bridge does; ``move_base`` stops anywhere inside
its goal tolerance (``arrival``), not on the goal. A pick or place goes where its joints put
the gripper: the fingers close on the object the arm's forward kinematics of the descent's
last waypoint puts them round, from where the base truly stands, and a placed object lands
under them (``World.grasped``, the ROS-side simulator's rule); the mock has no reach test of
its own beyond the arm's (an injected ``arm_unreachable`` stands in for a refusing arm).
"""

from __future__ import annotations

import json
import math
import random
import time
from typing import cast

from . import body as B
from . import motion as M
from . import perception as V
from . import protocol as P
from .faults import Faults
from .robot_server import POLL_S, RobotServer, Scene, failed, hand_refuses
from .world import World, write_atomically

#: The mock's version, reported in its robot status.
VERSION = "0.2.0"

__all__ = ["MockFetch", "POLL_S", "VERSION", "failed"]


class MockFetch(RobotServer):
    name = "mock-fetch"
    version = VERSION

    def __init__(self, world: World, keys: P.Keys, connect: list[str] | None,
                 faults: Faults | None = None, time_scale: float = 1.0,
                 speed: float = M.BASE_SPEED, arm_scale: float = 1.0, deadman_s: float = 1.0,
                 state_file: str | None = None, zenoh_file: str | None = None,
                 truth_file: str | None = None, perception: V.Behaviour | None = None,
                 camera: V.CameraModel | None = None, object_height: float = 0.06,
                 arrival: tuple[float, float] = (B.XY_GOAL_TOLERANCE, B.YAW_GOAL_TOLERANCE)):
        super().__init__(keys, connect, deadman_s=deadman_s, zenoh_file=zenoh_file)
        self.world = world
        #: What the head camera sees (all the robot's limits by default), its error model,
        #: and the objects' height (their tags are on top).
        self.perception = perception or V.Behaviour()
        self.camera = camera or V.CameraModel()
        self.object_height = object_height
        self.body = B.Body()
        #: move_base's goal tolerance (xy m, yaw rad): where in it the base stops is drawn
        #: from a generator of navigation's own (seeded), so the same seed gives the same
        #: arrivals whatever the camera drew.
        self.arrival = arrival
        self.nav_rng = random.Random(f"navigation-{world.seed}")
        self.faults = faults or Faults()
        self.time_scale = time_scale
        self.speed = speed
        self.arm_scale = arm_scale
        # The world is written here at every change, so a mock killed and started again
        # has the same world (``__main__`` restores it).
        self.state_file = state_file
        # The ground truth is also written here at every change, for tests whose access
        # control does not let them query ``sim/ground_truth`` (config/secure/).
        self.truth_file = truth_file
        if truth_file is not None:
            with self.lock:
                self._save()
        # The torso's and arm's joints (they start tucked), the head's (pan, tilt) and the
        # finger gap: for timing motions and for what the camera sees past.
        self.q: dict[str, float] = dict(zip(M.JOINT_VELOCITY, M.TUCK, strict=True))
        self.head = [0.0, 0.0]
        self.gripper_width = 0.10
        self.commands = 0
        self.observations = 0
        self.commands_log: list[dict] = []

    def crash(self, down_s: float) -> None:
        self.log(f"crash: down for {down_s} s")
        self._close()
        # The goal in flight dies with the process: the mock that comes back is idle (before
        # its token is seen, so a goal sent at once is not refused as busy).
        with self.lock:
            self.running_goal = None
            self.running_task = None
            self.cancel_goal = None
        time.sleep(down_s)
        self._open()

    # -- the robot, for the server ------------------------------------------------------------

    def pose(self) -> P.Pose2:
        r = self.world.robot
        return {"x": r["x"], "y": r["y"], "yaw": r["yaw"]}

    def holding(self) -> str | None:
        return self.world.holding

    def check_goal(self, g: P.ActionGoal) -> str | None:
        cmd = g["command"]
        if cmd["kind"] != "navigate":
            unknown = [j for j in cmd["arm"]["joints"] if j not in M.JOINT_VELOCITY]
            if unknown:
                return f"joints {unknown} are not a Fetch's"
        return None

    def extra_queryables(self):
        return {"truth": (self.keys.ground_truth, self._on_truth)}

    def observation(self, ask: P.ObserveRequest) -> Scene | None:
        """One look, as the ROS bridge takes it on a Fetch: the arm out of the camera's view
        (when no goal is running), then for each ``look_at`` point (else the table's centre)
        the head pointed at it and one image taken; a later image's sighting wins. The
        faults (dropouts, misses, biases, ghosts) act on what the camera saw."""
        with self.lock:
            self.observations += 1
            if self.faults.dropout(self.observations):
                self.log(f"perception dropout on observation {self.observations}")
                return None  # no reply: the asker times out
            n = self.observations
            busy = self.running_goal is not None
        if not busy:
            self._clear_view()
        t = self.world.table
        z = t.height
        centre = t.to_world((t.width / 2, t.depth / 2))
        points = [(x, y, z) for x, y in ask.get("look_at", [])] or [(centre[0], centre[1], z)]
        seen: dict[str, list[float]] = {}
        views: list[tuple[V.CameraPose, list[V.Vec3]]] = []
        for point in points:
            with self.lock:
                aim = self.body.aim(self.world.robot, self.q, point)
            if aim != self.head:
                time.sleep(B.POINT_HEAD_S * self.time_scale)
                self.head = aim
            with self.lock:
                v = self.body.view(self.world, self.q, self.head, self.object_height)
                dets, _ = V.detect(self.camera, self.perception, v.camera, v.tags, v.bodies,
                                   v.arm, self.world.rng, B.ARM_RADIUS)
            views.append((v.camera, v.arm))
            seen.update({d.name: [d.position[0], d.position[1]] for d in dets})
        with self.lock:
            # A detector misses what it would have seen: an object out of this look's view
            # is unseen anyway, and leaves the fault for a look that sees it.
            missed = self.faults.missed(n, seen.keys())
            biases = self.faults.biases()
            e = self.world.base_error
            objects: list[P.ObservedObject] = []
            for name, (x, y) in sorted(seen.items()):
                if name in missed:
                    continue
                b = biases.get(name, biases.get(None, (0.0, 0.0)))
                # Seen from where the base believes it stands (off by its localisation error).
                objects.append({"name": name, "position": [x + b[0] - e[0], y + b[1] - e[1]]})
            if missed:
                self.log(f"observation {n} misses {sorted(missed)}")
            if (g := self.faults.ghost(n)) is not None:
                at = g.get("position") or self.world.random_free_spot()
                objects.append({"name": g.get("name", "ghost"), "position": list(at)})
                self.log(f"observation {n} sees {g.get('name', 'ghost')} at {at}, "
                         "which is not there")
            # Why each expected object is unseen, judged as the bridge judges it: from the
            # images' views, the object where it is believed (in the true frame).
            expected = {o["name"]: self.world.true_point(o["position"])
                        for o in ask.get("expect", [])}
            reported = {o["name"]: self.world.true_point(o["position"]) for o in objects}
            unseen = V.unseen_of(self.camera, views, expected, reported, self.world.holding,
                                 table_z=z, height=self.object_height, radius=self.world.radius,
                                 heights=self.world.heights)
            return self.pose(), objects, cast(list[P.Unseen], unseen)

    def _clear_view(self) -> None:
        """The arm to where the camera sees past it (the carry pose holding an object, else
        tucked; the torso stays, ``motion.view_clearing``), in the time a Fetch takes, unless
        it is there."""
        joints = list(M.JOINT_VELOCITY)
        here = [self.q[j] for j in joints]
        self._stow(M.view_clearing(M.CARRY if self.world.holding is not None else M.TUCK, here,
                                   joints), None)

    def _stow(self, rest: list[float], gid: int | None) -> P.Outcome | None:
        """The torso and arm to ``rest`` in the time a Fetch takes, unless they are there;
        during goal ``gid`` (None: a look's, not cancellable) the outcome that ended it
        early, or None."""
        joints = list(M.JOINT_VELOCITY)
        here = [self.q[j] for j in joints]
        if max(abs(a - b) for a, b in zip(here, rest, strict=True)) <= 0.02:
            return None
        took = M.segment_times(here, [rest], joints, self.arm_scale)[0]
        if gid is None:
            time.sleep(took * self.time_scale)
        elif (early := self._sleep(took, gid)) is not None:
            return early
        with self.lock:
            self.q.update(zip(joints, rest, strict=True))
        return None

    def _on_truth(self, query) -> None:
        P.decode("ground_truth_request", P.payload(query))
        with self.lock:
            msg = self._truth()
        self.reply(query, msg)

    def _truth(self) -> P.GroundTruth:
        """The ground truth (called with the lock held)."""
        r = self.world.robot
        e = self.world.base_error
        return {
            "v": P.VERSION, "header": P.header(),
            "robot": {"x": r["x"] + e[0], "y": r["y"] + e[1], "yaw": r["yaw"]},
            "objects": self.world.truth(), "holding": self.world.holding,
            "faults": list(self.faults.fired),
        }

    # -- executing goals ---------------------------------------------------------------------

    def _save(self) -> None:
        """Writes the world to the state file and the ground truth to the truth file (if
        any), atomically: a kill leaves the old file or the new one, never half of one.
        Called with the lock held."""
        if self.state_file is not None:
            write_atomically(self.state_file, json.dumps(self.world.state()))
        if self.truth_file is not None:
            write_atomically(self.truth_file, json.dumps(self._truth()))

    def _sleep(self, seconds: float, gid: int) -> P.Outcome | None:
        """Sleeps scaled time in slices of ``POLL_S``; the outcome that ends the goal early
        (cancelled, or past its deadline), or None."""
        until = time.monotonic() + max(0.0, seconds * self.time_scale)
        while True:
            if (early := self.cancelled(gid)) is not None:
                return early
            left = until - time.monotonic()
            if left <= 0:
                return None
            time.sleep(min(left, POLL_S))

    def run(self, gid: int, cmd: dict) -> P.Outcome | None:
        with self.lock:
            self.commands += 1
            n = self.commands
            self.commands_log.append(cmd)
            for f in self.faults.moves_due(n, self.world.objects.keys()):
                to = f.get("to") or self.world.random_free_spot()
                if f["object"] in self.world.objects:
                    self.world.objects[f["object"]] = list(to)
                    self.log(f"a person moved {f['object']} to {to}")
                    self._save()
            crash = self.faults.crash_at(n)
        if crash is not None:
            self.feedback(gid, "starting", 0.0)
            self.crash(crash)
            return None
        return getattr(self, "_" + cmd["kind"])(gid, cmd)

    def _navigate(self, gid: int, cmd: dict) -> P.Outcome:
        pose = cmd["pose"]
        with self.lock:
            here = (self.world.robot["x"], self.world.robot["y"])
            fails = self.faults.nav_fails(self.commands)
            blocked = self.faults.stand_blocked(self.commands, (pose["x"], pose["y"]))
        if blocked:
            return failed("navigation_failed", "the stand is blocked (injected)")
        # As the ROS bridge drives: the whole pose stowed first, torso and all (the carry
        # pose holding an object, else the tuck).
        self.feedback(gid, "stowing", 0.0)
        if (early := self._stow(M.CARRY if self.world.holding is not None else M.TUCK,
                                gid)) is not None:
            return early
        length = self.world.table.walk(here, (pose["x"], pose["y"])) + 0.2
        turn = math.remainder(pose["yaw"] - self.world.robot["yaw"], math.tau)
        took = M.base_time(length, turn, speed=self.speed)
        steps = 4
        for k in range(steps):
            if (early := self._sleep(took / steps, gid)) is not None:
                return early
            if fails and k == 1:
                return failed("navigation_failed", "the path is blocked")
            self.feedback(gid, "navigating", (k + 1) / steps)
        with self.lock:
            self.world.robot = B.arrival(self.world, here, pose["x"], pose["y"], pose["yaw"],
                                         self.arrival, self.nav_rng)
            if (m := self.faults.localisation_error()) > 0:
                # Uniform in the disk of radius m: the base is off, and does not know it.
                rho, phi = m * math.sqrt(self.world.rng.random()), self.world.rng.uniform(
                    -math.pi, math.pi)
                self.world.base_error = (rho * math.cos(phi), rho * math.sin(phi))
            self._save()
        return {"status": "succeeded"}

    def _arm(self, gid: int, cmd: dict, phases: list[str]) -> P.Outcome | None:
        """Runs arm phases of ``cmd``'s motion, each as long as a Fetch takes (module docs);
        the outcome that ended them early, or None. ``close``/``open`` move the gripper to
        the motion's gripper goal; ``lift``/``retreat`` run the ``retreat`` waypoints."""
        arm = cmd["arm"]
        for k, ph in enumerate(phases):
            self.feedback(gid, ph, k / len(phases))
            if ph in ("close", "open"):
                to = float(arm["gripper"]["position"])
                if (early := self._sleep(M.gripper_time(self.gripper_width, to), gid)) is not None:
                    return early
                self.gripper_width = to
                continue
            wps = arm["retreat" if ph == "lift" else ph]
            joints = arm["joints"]
            times = M.segment_times([self.q[j] for j in joints], wps, joints, self.arm_scale)
            for q, t in zip(wps, times, strict=True):
                if (early := self._sleep(t, gid)) is not None:
                    return early
                with self.lock:
                    self.q.update(zip(joints, q, strict=True))
        return None

    def _tip(self) -> tuple[float, float, float]:
        """Where the gripper truly is: the arm's joints from where the base truly stands
        (its believed pose off by the localisation error)."""
        x, y, z = B.gripper_in_world(self.body.chain, self.q, self.world.robot)
        tx, ty = self.world.true_point((x, y))
        return tx, ty, z

    def _arm_refuses(self, p) -> P.FailedOutcome | None:
        """An injected refusal of the arm (``arm_unreachable``), as a refusing arm planner
        would answer; the mock's arm has no reach test of its own."""
        if self.faults.arm_unreachable(self.commands):
            return failed("unreachable", f"{p} is out of reach from {self.world.robot} "
                          "(injected)")
        return None

    def _pick(self, gid: int, cmd: dict) -> P.Outcome:
        obj, p = cmd["object"], cmd["position"]
        with self.lock:
            if (refused := hand_refuses(cmd, self.world.holding)) is not None:
                return refused
            if (refused := self._arm_refuses(p)) is not None:
                return refused
        if (early := self._arm(gid, cmd, ["pregrasp", "descend"])) is not None:
            return early
        with self.lock:
            if self.faults.grasp_misses(obj):
                return failed("grasp_missed", "the gripper closed on nothing (injected)")
            if self.faults.needs_turn(obj, cmd["yaw"]):
                return failed("grasp_missed", "the fingers slid off at this yaw (injected)")
            if self.faults.needs_offset(obj, (p[0], p[1])):
                return failed("grasp_missed", "a finger landed on the rim (injected)")
            tip = self._tip()
            hit = self.world.finger_hits(tip[:2], cmd["yaw"], ignore=obj)
            if hit is not None:
                return failed("collision", f"a finger came down on {hit}")
            # The fingers close on whatever the arm put them round, as on the ROS side.
            held = self.world.grasped(tip, self.object_height)
            if held is None:
                return failed("grasp_missed", "the gripper closed on nothing at "
                              f"({tip[0]:.3f}, {tip[1]:.3f}, {tip[2]:.3f}), aimed at {p}")
            del self.world.objects[held]
            self.world.holding = held
            self._save()
        # The object is held once the fingers close: the lift runs to its end, and the goal
        # succeeds, whatever arrives meanwhile.
        self._arm(gid, cmd, ["close", "lift"])
        return {"status": "succeeded"}

    def _place(self, gid: int, cmd: dict) -> P.Outcome:
        obj, p = cmd["object"], cmd["position"]
        with self.lock:
            if (refused := hand_refuses(cmd, self.world.holding)) is not None:
                return refused
            if self.faults.drops(obj):
                spot = self.world.random_free_spot()
                self.world.objects[obj] = spot
                self.world.holding = None
                self._save()
                self.log(f"{obj} fell during transport, landed at {spot}")
                return failed("nothing_held", "the object fell during transport (injected)")
            if (refused := self._arm_refuses(p)) is not None:
                return refused
        if (early := self._arm(gid, cmd, ["pregrasp", "descend"])) is not None:
            return early
        with self.lock:
            if self.faults.blocks(obj):
                return failed("placement_blocked", "something is in the way (injected)")
            lands = list(self._tip()[:2])
            hit = self.world.finger_hits(lands, cmd["yaw"], ignore=obj)
            if hit is not None:
                return failed("collision", f"a finger came down on {hit}")
            if not self.world.free(lands):
                return failed("placement_blocked", f"{p} overlaps another object")
            self.world.objects[obj] = lands
            self.world.holding = None
            self._save()
        self._arm(gid, cmd, ["open", "retreat"])
        return {"status": "succeeded"}

