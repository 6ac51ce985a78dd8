"""Records the Fetch's action traffic into a rosbag (python3-rosbag), as ``rosbag record``
would: the goal, cancel and result topics of ``move_base``, the arm, the gripper and the head,
with their own message types, so the bag reads back anywhere. ``TOPICS`` names them.

ROS 1 delivers a message only to subscribers already connected to its publisher, and a
subscriber connects to a new publisher some time after the master has told it of one: a
reader that needs the whole record waits until :func:`.master.unconnected` finds every
publisher of ``TOPICS`` connected to the recorder before the traffic starts. At the other end
a message is in the recorder's socket before its callback has written it, so
:meth:`Recorder.close` first waits (bounded) for its publishers to hang up: when every
connection has ended, everything they sent has been written. Stop the publishers first and
the recorder last, and the bag holds every message sent in between.
"""

from __future__ import annotations

import threading
import time
from typing import Any

import rosbag
import rospy
from actionlib_msgs.msg import GoalID
from move_base_msgs.msg import MoveBaseActionGoal, MoveBaseActionResult

from . import msgs
from .config import Actions

_A = Actions()
TOPICS: dict[str, Any] = {
    f"/{_A.move_base}/goal": MoveBaseActionGoal,
    f"/{_A.move_base}/cancel": GoalID,
    f"/{_A.move_base}/result": MoveBaseActionResult,
    f"/{_A.arm}/goal": msgs.cls("control_msgs/FollowJointTrajectoryActionGoal"),
    f"/{_A.arm}/result": msgs.cls("control_msgs/FollowJointTrajectoryActionResult"),
    f"/{_A.gripper}/goal": msgs.cls("control_msgs/GripperCommandActionGoal"),
    f"/{_A.gripper}/result": msgs.cls("control_msgs/GripperCommandActionResult"),
    f"/{_A.head}/goal": msgs.cls("control_msgs/PointHeadActionGoal"),
}

#: How long :meth:`Recorder.close` waits for the publishers to hang up (s).
DRAIN_S = 3.0


class Recorder:
    def __init__(self, path: str):
        self.bag = rosbag.Bag(path, "w")
        self.lock = threading.Lock()
        self.subs: list[Any] = []
        self.open = True

    def start(self) -> None:
        for topic, cls in TOPICS.items():
            self.subs.append(rospy.Subscriber(topic, cls, self._write, callback_args=topic,
                                              queue_size=100))

    def _write(self, msg: Any, topic: str) -> None:
        with self.lock:
            if self.open:
                self.bag.write(topic, msg, rospy.Time.now())

    def close(self, drain_s: float = DRAIN_S) -> None:
        """Waits up to ``drain_s`` for every publisher to hang up (module docs), then closes
        the bag."""
        deadline = time.monotonic() + drain_s
        while (any(s.get_num_connections() for s in self.subs)
               and time.monotonic() < deadline):
            time.sleep(0.01)
        for s in self.subs:
            s.unregister()
        with self.lock:
            self.open = False
            self.bag.close()
