"""A ROS node that sends the arm controller goals as a client other than the bridge would,
for the simulator's controller tests; prints one line per goal when it ends:
``<case> <STATE> <error_code> <text>``.

Cases: ``wrong_names`` (the controller's joint count, one name misspelt), ``too_few`` (seven
of its eight joints), ``preempt`` (a slow goal, then at once a quick one: the first must end
preempted by the second, which succeeds)."""

from __future__ import annotations

import sys

import actionlib
import rospy
from actionlib_msgs.msg import GoalStatus
from rearrange_bridges import motion as M
from rearrange_bridges.ros import msgs
from trajectory_msgs.msg import JointTrajectoryPoint

NAMES = {v: k for k, v in vars(GoalStatus).items() if k.isupper() and isinstance(v, int)}
ARM = "arm_with_torso_controller/follow_joint_trajectory"


def goal(names: list[str], q: list[float], t: float):
    g = msgs.FollowJointTrajectoryGoal()
    g.trajectory.joint_names = names
    g.trajectory.points.append(JointTrajectoryPoint(positions=q,
                                                    time_from_start=rospy.Duration(t)))
    return g


def main() -> None:
    rospy.init_node("arm_client", disable_signals=True)
    joints, tuck = list(M.JOINT_VELOCITY), list(M.TUCK)
    clients = [actionlib.SimpleActionClient(ARM, msgs.FollowJointTrajectoryAction)
               for _ in range(2)]
    for c in clients:
        if not c.wait_for_server(rospy.Duration(30)):
            print("no arm controller", flush=True)
            sys.exit(1)

    def report(case: str, c) -> None:
        c.wait_for_result(rospy.Duration(60))
        r = c.get_result()
        print(case, NAMES.get(c.get_state(), c.get_state()),
              r.error_code if r is not None else "-", c.get_goal_status_text(), flush=True)

    a, b = clients
    a.send_goal(goal([*joints[:-1], "wrist_roll"], tuck, 1.0))
    report("wrong_names", a)
    a.send_goal(goal(joints[:-1], tuck[:-1], 1.0))
    report("too_few", a)
    # Two clients: a goal from each, the second sent while the first runs.
    a.send_goal(goal(joints, tuck, 1000.0))
    while a.get_state() != GoalStatus.ACTIVE:
        rospy.sleep(0.01)
    b.send_goal(goal(joints, tuck, 0.5))
    report("preempt-first", a)
    report("preempt-second", b)


if __name__ == "__main__":
    main()
