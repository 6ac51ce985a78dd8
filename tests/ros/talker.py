"""A ROS node for the recorder's test: publishes on some of the recorder's topics, as the
bridge's action clients do, when told. Reads lines on stdin: ``N`` publishes N numbered
``move_base`` cancels (the id says which) and N head goals, each publish synchronous, then
prints ``sent N``; SIGTERM ends it (the default action: its sockets close at once)."""

from __future__ import annotations

import sys

import rospy
from actionlib_msgs.msg import GoalID
from rearrange_bridges.ros import msgs


def main() -> None:
    rospy.init_node("talker", disable_signals=True)
    # queue_size=None: publish() returns once the message is in every connection's socket,
    # so "sent" means sent.
    cancel = rospy.Publisher("/move_base/cancel", GoalID, queue_size=None)
    head = rospy.Publisher("/head_controller/point_head/goal",
                           msgs.cls("control_msgs/PointHeadActionGoal"), queue_size=None)
    print("up", flush=True)
    batch = 0
    for line in sys.stdin:
        n = int(line)
        for i in range(n):
            cancel.publish(GoalID(id=f"{batch}-{i}"))
            g = msgs.cls("control_msgs/PointHeadActionGoal")()
            g.goal_id.id = f"{batch}-{i}"
            head.publish(g)
        print(f"sent {n}", flush=True)
        batch += 1


if __name__ == "__main__":
    main()
