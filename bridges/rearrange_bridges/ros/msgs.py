"""The ROS message classes the Fetch's controllers speak that Debian does not package.

``control_msgs`` (FollowJointTrajectory, GripperCommand, PointHead actions) and a
``fetch_driver_msgs/RobotState`` for the simulator are generated at import from the message
text below with ``genpy.dynamic.generate_dynamic``, the way rosbag rebuilds types it reads.
A node talks to a controller only when every md5 sum matches, and the md5 of a message is
computed from its text (comments dropped) and its dependencies': ``PUBLISHED_MD5`` holds the
sums the released ``control_msgs`` 1.5 (Noetic) classes carry, and the tests check the
generated classes against them, so a slip in a field name or type here is caught before it
meets a robot.

The dependency texts (``std_msgs/Header``, ``actionlib_msgs``, ``trajectory_msgs``,
``geometry_msgs``) are taken from the installed Debian packages' own classes
(``_full_text``), so they are the ones the rest of the system uses.
"""

from __future__ import annotations

from typing import Any

import genpy.dynamic
from actionlib_msgs.msg import GoalID, GoalStatus
from geometry_msgs.msg import PointStamped, PoseWithCovarianceStamped, Vector3
from std_msgs.msg import Header
from trajectory_msgs.msg import JointTrajectory, JointTrajectoryPoint

SEP = "=" * 80

#: control_msgs 1.5 message text (Noetic), the fields only.
JOINT_TOLERANCE = """string name
float64 position
float64 velocity
float64 acceleration
"""

FJT_GOAL = """trajectory_msgs/JointTrajectory trajectory
JointTolerance[] path_tolerance
JointTolerance[] goal_tolerance
duration goal_time_tolerance
"""

FJT_RESULT = """int32 error_code
int32 SUCCESSFUL = 0
int32 INVALID_GOAL = -1
int32 INVALID_JOINTS = -2
int32 OLD_HEADER_TIMESTAMP = -3
int32 PATH_TOLERANCE_VIOLATED = -4
int32 GOAL_TOLERANCE_VIOLATED = -5
string error_string
"""

FJT_FEEDBACK = """Header header
string[] joint_names
trajectory_msgs/JointTrajectoryPoint desired
trajectory_msgs/JointTrajectoryPoint actual
trajectory_msgs/JointTrajectoryPoint error
"""

GRIPPER_COMMAND = """float64 position
float64 max_effort
"""

GC_GOAL = "GripperCommand command\n"

GC_RESULT = """float64 position
float64 effort
bool stalled
bool reached_goal
"""

GC_FEEDBACK = GC_RESULT

PH_GOAL = """geometry_msgs/PointStamped target
geometry_msgs/Vector3 pointing_axis
string pointing_frame
duration min_duration
float64 max_velocity
"""

PH_RESULT = ""

PH_FEEDBACK = "float64 pointing_angle_error\n"

#: A Fetch driver's robot state, as far as the run-stop: the real message has more fields
#: and its md5 differs between driver releases, which is why the bridge reads it as
#: ``rospy.AnyMsg`` and decodes it with the definition its connection header carries.
#: The simulator's robot state: the released message's first fields and its breakers
#: (``fetch_driver_msgs/RobotState``: header, ready, faulted, runstopped, boards, motors,
#: joints, breakers, charger), without the boards, motors, joints and charger the bridge does
#: not read. The bridge decodes whatever definition the connection header carries.
ROBOT_STATE = """Header header
bool ready
bool faulted
bool runstopped
power_msgs/BreakerState[] breakers
"""

#: ``power_msgs/BreakerState``, as released.
BREAKER_STATE = """uint8 STATE_DISABLED = 0
uint8 STATE_ENABLED = 1
uint8 STATE_ERROR = 2
string name
uint8 state
float32 current
float32 temperature
float32 min_rated_current
float32 max_rated_current
float32 max_rated_temperature
"""

#: ``apriltag_ros`` 3.2.1 (Noetic): what its ``continuous_detector`` publishes on
#: ``tag_detections`` for every image, an empty array included, stamped with the image's
#: capture time, each pose in the camera's optical frame.
APRILTAG_DETECTION = """int32[] id
float64[] size
geometry_msgs/PoseWithCovarianceStamped pose
"""

APRILTAG_DETECTION_ARRAY = """std_msgs/Header header
AprilTagDetection[] detections
"""

#: ``vision_msgs`` 0.0.x (Noetic): what a detector of unnamed objects publishes (a
#: point-cloud segmenter, a learned 3-D detector): each detection's box, no identity.
VISION_DETECTION3D_ARRAY = """std_msgs/Header header
Detection3D[] detections
"""

VISION_DETECTION3D = """std_msgs/Header header
ObjectHypothesisWithPose[] results
BoundingBox3D bbox
sensor_msgs/PointCloud2 source_cloud
"""

VISION_HYPOTHESIS = """int64 id
float64 score
geometry_msgs/PoseWithCovariance pose
"""

VISION_BOX = """geometry_msgs/Pose center
geometry_msgs/Vector3 size
"""

#: The sums the released classes carry (control_msgs 1.5, Noetic; apriltag_ros 3.2.1;
#: vision_msgs' Detection3DArray as iviz's generated Noetic messages give it).
PUBLISHED_MD5 = {
    "control_msgs/FollowJointTrajectoryGoal": "69636787b6ecbde4d61d711979bc7ecb",
    "control_msgs/FollowJointTrajectoryActionGoal": "cff5c1d533bf2f82dd0138d57f4304bb",
    "control_msgs/FollowJointTrajectoryResult": "493383b18409bfb604b4e26c676401d2",
    "control_msgs/FollowJointTrajectoryActionResult": "c4fb3b000dc9da4fd99699380efcc5d9",
    "control_msgs/FollowJointTrajectoryFeedback": "10817c60c2486ef6b33e97dcd87f4474",
    "control_msgs/FollowJointTrajectoryActionFeedback": "d8920dc4eae9fc107e00999cce4be641",
    "control_msgs/GripperCommandGoal": "86fd82f4ddc48a4cb6856cfa69217e43",
    "control_msgs/GripperCommandActionGoal": "aa581f648a35ed681db2ec0bf7a82bea",
    "control_msgs/GripperCommandResult": "e4cbff56d3562bcf113da5a5adeef91f",
    "control_msgs/GripperCommandFeedback": "e4cbff56d3562bcf113da5a5adeef91f",
    "control_msgs/PointHeadGoal": "8b92b1cd5e06c8a94c917dc3209a4c1d",
    "control_msgs/PointHeadActionGoal": "b53a8323d0ba7b310ba17a2d3a82a6b8",
    "control_msgs/PointHeadResult": "d41d8cd98f00b204e9800998ecf8427e",
    "control_msgs/PointHeadFeedback": "cce80d27fd763682da8805a73316cab4",
    "control_msgs/FollowJointTrajectoryAction": "bc4f9b743838566551c0390c65f1a248",
    "control_msgs/GripperCommandAction": "950b2a6ebe831f5d4f4ceaba3d8be01e",
    "control_msgs/PointHeadAction": "7252920f1243de1b741f14f214125371",
    "apriltag_ros/AprilTagDetectionArray": "2b6c03434883a5c9897c13b5594dbd91",
    "vision_msgs/Detection3DArray": "05c51d9aea1fb4cfdc8effb94f197b6f",
}


def _dep(cls: Any) -> str:
    """``cls``'s full text (itself, then its dependencies) as one dependency block."""
    return f"{SEP}\nMSG: {cls._type}\n{cls._full_text}"


def _full(text: str, deps: list[str]) -> str:
    return text + "".join(f"\n{d}" for d in deps)


def _block(name: str, text: str) -> str:
    return f"{SEP}\nMSG: {name}\n{text}"


def _generate() -> dict[str, Any]:
    out: dict[str, Any] = {}
    header, goal_id, status = _dep(Header), _dep(GoalID), _dep(GoalStatus)
    tol = _block("control_msgs/JointTolerance", JOINT_TOLERANCE)

    def action(name: str, goal: tuple[str, list[str]], result: tuple[str, list[str]],
               feedback: tuple[str, list[str]]) -> None:
        pkg = "control_msgs"
        parts = {"Goal": goal, "Result": result, "Feedback": feedback}
        for part, (text, deps) in parts.items():
            out.update(genpy.dynamic.generate_dynamic(f"{pkg}/{name}{part}", _full(text, deps)))
        wrapped = {}
        for part, (text, deps) in parts.items():
            field = part.lower()
            head = "Header header\nactionlib_msgs/GoalID goal_id\n" if part == "Goal" else (
                "Header header\nactionlib_msgs/GoalStatus status\n")
            body = f"{head}{name}{part} {field}\n"
            inner = _block(f"{pkg}/{name}{part}", text)
            extra = [goal_id] if part == "Goal" else [status, goal_id]
            wrapped[part] = (body, [header, *extra, inner, *deps])
            out.update(genpy.dynamic.generate_dynamic(
                f"{pkg}/{name}Action{part}", _full(body, [header, *extra, inner, *deps])))
        action_text = "".join(f"{name}Action{p} action_{p.lower()}\n" for p in parts)
        action_deps: list[str] = []
        for p in parts:
            body, deps = wrapped[p]
            action_deps.append(_block(f"{pkg}/{name}Action{p}", body))
            action_deps.extend(d for d in deps if d not in action_deps)
        out.update(genpy.dynamic.generate_dynamic(f"{pkg}/{name}Action",
                                                  _full(action_text, action_deps)))

    traj, point = _dep(JointTrajectory), _dep(JointTrajectoryPoint)
    action("FollowJointTrajectory", (FJT_GOAL, [traj, tol]), (FJT_RESULT, []),
           (FJT_FEEDBACK, [header, point]))
    action("GripperCommand",
           (GC_GOAL, [_block("control_msgs/GripperCommand", GRIPPER_COMMAND)]),
           (GC_RESULT, []), (GC_FEEDBACK, []))
    action("PointHead", (PH_GOAL, [_dep(PointStamped), _dep(Vector3)]), (PH_RESULT, []),
           (PH_FEEDBACK, []))
    breaker = _block("power_msgs/BreakerState", BREAKER_STATE)
    out.update(genpy.dynamic.generate_dynamic("fetch_driver_msgs/RobotState",
                                              _full(ROBOT_STATE, [header, breaker])))
    detection = _block("apriltag_ros/AprilTagDetection", APRILTAG_DETECTION)
    pose = _dep(PoseWithCovarianceStamped)
    out.update(genpy.dynamic.generate_dynamic(
        "apriltag_ros/AprilTagDetectionArray",
        _full(APRILTAG_DETECTION_ARRAY, [header, detection, pose])))
    from geometry_msgs.msg import Pose, PoseWithCovariance
    from sensor_msgs.msg import PointCloud2

    d3 = _block("vision_msgs/Detection3D", VISION_DETECTION3D)
    hyp = _block("vision_msgs/ObjectHypothesisWithPose", VISION_HYPOTHESIS)
    box = _block("vision_msgs/BoundingBox3D", VISION_BOX)
    out.update(genpy.dynamic.generate_dynamic(
        "vision_msgs/Detection3DArray",
        _full(VISION_DETECTION3D_ARRAY, [header, d3, hyp, _dep(PoseWithCovariance), box,
                                         _dep(Pose), _dep(Vector3), _dep(PointCloud2)])))
    return out


_CLASSES = _generate()


def cls(name: str) -> Any:
    """The generated class of ``pkg/Type``."""
    return _CLASSES[name]


FollowJointTrajectoryAction = cls("control_msgs/FollowJointTrajectoryAction")
FollowJointTrajectoryGoal = cls("control_msgs/FollowJointTrajectoryGoal")
FollowJointTrajectoryResult = cls("control_msgs/FollowJointTrajectoryResult")
JointTolerance = cls("control_msgs/JointTolerance")
GripperCommandAction = cls("control_msgs/GripperCommandAction")
GripperCommandGoal = cls("control_msgs/GripperCommandGoal")
GripperCommandResult = cls("control_msgs/GripperCommandResult")
PointHeadAction = cls("control_msgs/PointHeadAction")
PointHeadGoal = cls("control_msgs/PointHeadGoal")
PointHeadResult = cls("control_msgs/PointHeadResult")
RobotState = cls("fetch_driver_msgs/RobotState")
BreakerState = cls("power_msgs/BreakerState")
AprilTagDetection = cls("apriltag_ros/AprilTagDetection")
AprilTagDetectionArray = cls("apriltag_ros/AprilTagDetectionArray")
Detection3DArray = cls("vision_msgs/Detection3DArray")
Detection3D = cls("vision_msgs/Detection3D")
