"""A ROS node that is not the bridge (a teleop, a person's script), for the bridge's start-up
test: sends one ``move_base`` goal to ``x y`` in ``map``, prints ``sent`` once the server has
it, then the goal's terminal state name (``SUCCEEDED``, ``PREEMPTED``, ...) when it ends."""

from __future__ import annotations

import sys

import actionlib
import rospy
from actionlib_msgs.msg import GoalStatus
from move_base_msgs.msg import MoveBaseAction, MoveBaseGoal

NAMES = {v: k for k, v in vars(GoalStatus).items() if k.isupper() and isinstance(v, int)}


def main() -> None:
    x, y = float(sys.argv[1]), float(sys.argv[2])
    rospy.init_node("teleop", disable_signals=True)
    c = actionlib.SimpleActionClient("move_base", MoveBaseAction)
    if not c.wait_for_server(rospy.Duration(30)):
        print("no move_base", flush=True)
        sys.exit(1)
    g = MoveBaseGoal()
    g.target_pose.header.frame_id = "map"
    g.target_pose.pose.position.x, g.target_pose.pose.position.y = x, y
    g.target_pose.pose.orientation.w = 1.0
    c.send_goal(g)
    while c.get_state() == GoalStatus.PENDING:
        rospy.sleep(0.01)
    print("sent", flush=True)
    c.wait_for_result(rospy.Duration(120))
    print(NAMES.get(c.get_state(), c.get_state()), flush=True)


if __name__ == "__main__":
    main()
