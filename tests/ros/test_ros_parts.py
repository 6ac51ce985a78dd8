"""The ROS bridge's parts without a running stack: the generated control_msgs classes against
the published md5 sums, the config's refusals, the forward kinematics against the Fetch's
published figures, yaw and quaternions, the ROS master check against a fake master, and the
run-stop decoded from a definition the bridge has never seen."""

from __future__ import annotations

import io
import math
import threading
import xmlrpc.server

import genpy.dynamic
import geometry_msgs.msg
import pytest
import rospy
from harness import free_port
from rearrange_bridges.fk import Chain, yaw_of, yaw_quaternion
from rearrange_bridges.ros import config as C
from rearrange_bridges.ros import msgs
from rearrange_bridges.ros.master import master_down, proxy, wait_for_master

# The published sums of control_msgs 1.5 (Noetic), written out here rather than read from
# msgs.PUBLISHED_MD5, so a change there cannot make this test agree with itself.
PUBLISHED = {
    "control_msgs/GripperCommandGoal": "86fd82f4ddc48a4cb6856cfa69217e43",
    "control_msgs/FollowJointTrajectoryResult": "493383b18409bfb604b4e26c676401d2",
    "control_msgs/FollowJointTrajectoryGoal": "69636787b6ecbde4d61d711979bc7ecb",
    "control_msgs/FollowJointTrajectoryActionGoal": "cff5c1d533bf2f82dd0138d57f4304bb",
    "control_msgs/FollowJointTrajectoryActionResult": "c4fb3b000dc9da4fd99699380efcc5d9",
    "control_msgs/FollowJointTrajectoryFeedback": "10817c60c2486ef6b33e97dcd87f4474",
    "control_msgs/FollowJointTrajectoryActionFeedback": "d8920dc4eae9fc107e00999cce4be641",
    "control_msgs/GripperCommandActionGoal": "aa581f648a35ed681db2ec0bf7a82bea",
    "control_msgs/GripperCommandResult": "e4cbff56d3562bcf113da5a5adeef91f",
    "control_msgs/GripperCommandFeedback": "e4cbff56d3562bcf113da5a5adeef91f",
    "control_msgs/PointHeadGoal": "8b92b1cd5e06c8a94c917dc3209a4c1d",
    "control_msgs/PointHeadActionGoal": "b53a8323d0ba7b310ba17a2d3a82a6b8",
    "control_msgs/PointHeadFeedback": "cce80d27fd763682da8805a73316cab4",
    "control_msgs/PointHeadResult": "d41d8cd98f00b204e9800998ecf8427e",
    # apriltag_ros 3.2.1, as its generated rosserial and roslisp classes carry it.
    "apriltag_ros/AprilTagDetectionArray": "2b6c03434883a5c9897c13b5594dbd91",
    # vision_msgs (Noetic), as iviz's generated messages carry it.
    "vision_msgs/Detection3DArray": "05c51d9aea1fb4cfdc8effb94f197b6f",
}


@pytest.mark.parametrize("name", sorted(PUBLISHED))
def test_each_generated_control_msgs_class_has_the_published_md5(name):
    assert msgs.cls(name)._md5sum == PUBLISHED[name]


def test_a_trajectory_goal_survives_serialisation():
    from trajectory_msgs.msg import JointTrajectoryPoint

    g = msgs.FollowJointTrajectoryGoal()
    g.trajectory.joint_names = ["torso_lift_joint", "shoulder_pan_joint"]
    g.trajectory.points.append(JointTrajectoryPoint(positions=[0.1, -0.5],
                                                    time_from_start=rospy.Duration(1.25)))
    buf = io.BytesIO()
    g.serialize(buf)
    back = msgs.FollowJointTrajectoryGoal().deserialize(buf.getvalue())
    assert back.trajectory.joint_names == g.trajectory.joint_names
    assert list(back.trajectory.points[0].positions) == [0.1, -0.5]
    assert back.trajectory.points[0].time_from_start.to_sec() == 1.25


def test_forward_kinematics_matches_the_published_zero_pose():
    # fetch-robot.md: gripper_link at (1.128, 0, 0.786) with the torso down, z 1.172 raised.
    c = Chain.fetch()
    x, y, z = c.tip_position({})
    assert (round(x, 3), round(y, 3), round(z, 3)) == (1.128, 0.0, 0.786)
    assert round(c.tip_position({"torso_lift_joint": 0.38615})[2], 3) == 1.172
    # Shoulder pan by +90 degrees swings the arm to the robot's left (+y).
    x, y, _ = c.tip_position({"shoulder_pan_joint": math.pi / 2})
    assert abs(x - (-0.0869 + 0.1195)) < 1e-9 and y > 1.0


def test_yaw_and_quaternion_convert_both_ways():
    # A quarter turn about z is (0, 0, sin 45, cos 45); a half turn (0, 0, 1, 0).
    z, w = yaw_quaternion(math.pi / 2)
    assert abs(z - math.sqrt(0.5)) < 1e-12 and abs(w - math.sqrt(0.5)) < 1e-12
    assert yaw_quaternion(math.pi) == pytest.approx((1.0, 0.0), abs=1e-12)
    q = geometry_msgs.msg.Quaternion(x=0.0, y=0.0, z=-math.sqrt(0.5), w=math.sqrt(0.5))
    assert yaw_of(q) == pytest.approx(-math.pi / 2)
    for yaw in (-3.0, -1.0, 0.0, 0.5, 2.5):
        q.z, q.w = yaw_quaternion(yaw)
        assert yaw_of(q) == pytest.approx(yaw)
    # The sign of a quaternion does not change its rotation.
    q.z, q.w = (-c for c in yaw_quaternion(1.0))
    assert yaw_of(q) == pytest.approx(1.0)


class _FakeMaster:
    """An XML-RPC server answering ``getPid`` with whatever the test sets."""

    def __init__(self, answer):
        self.answer = answer
        self.server = xmlrpc.server.SimpleXMLRPCServer(("127.0.0.1", 0), logRequests=False,
                                                       allow_none=True)
        self.server.register_function(lambda caller: self.answer, "getPid")
        self.uri = f"http://127.0.0.1:{self.server.server_address[1]}"
        threading.Thread(target=self.server.serve_forever, daemon=True).start()

    def close(self):
        self.server.shutdown()
        self.server.server_close()


def test_the_master_check_says_why_a_master_is_not_up():
    fake = _FakeMaster([1, "", 4242])
    # A long call timeout: what is tested is the reading of the answer, not the timeout.
    p = proxy(fake.uri, timeout_s=10.0)
    try:
        assert master_down(p, "/t") is None
        wait_for_master(fake.uri, "/t", 5)
        fake.answer = [-1, "no such node", 0]
        assert master_down(p, "/t") == "the ROS master says no such node"
        fake.answer = "hello"
        assert "answered getPid with 'hello'" in master_down(p, "/t")
        with pytest.raises(TimeoutError, match="no ROS master after 0.2 s"):
            wait_for_master(fake.uri, "/t", 0.2)
    finally:
        fake.close()
    port = free_port()
    assert "does not answer" in master_down(proxy(f"http://127.0.0.1:{port}"), "/t")


MINIMAL = 'objects = { o0 = 0 }\n'


def test_the_config_defaults_are_a_fetchs_names():
    c = C.parse(MINIMAL)
    assert c.actions.arm == "arm_with_torso_controller/follow_joint_trajectory"
    assert c.actions.gripper == "gripper_controller/gripper_action"
    assert c.objects == {"o0": 0}


@pytest.mark.parametrize("text, says", [
    ("objects = { o0 = 0 }\nspeed = 1\n", "unknown key speed"),
    ("objects = { o0 = 0 }\n[arm]\nvelocity = 1\n", "unknown key arm.velocity"),
    ("objects = { o0 = 0 }\n[arm]\nvelocity_scale = 2.0\n", "velocity_scale"),
    ("objects = { o0 = 0 }\n[perception.object_heights]\no9 = 0.3\n",
     "perception.object_heights.o9: no such object"),
    ("objects = { o0 = 0 }\n[table]\nwidth = 0\n", "table.width must be positive"),
    # 0.7 of the shoulder lift's URDF 1.454 rad/s is past MoveIt's 1.0.
    ("objects = { o0 = 0 }\n[arm]\nvelocity_scale = 0.7\n", "faster than the Fetch's MoveIt"),
    ("objects = { o0 = 0 }\n[arm]\ntuck = [0.0]\n", "arm.tuck has 1 positions"),
    ("objects = { o0 = 0 }\ndeadman_s = 'soon'\n", "deadman_s must be a number"),
    ("objects = { o0 = 'tag_0' }\n", "objects.o0 must be a int"),
    ("objects = { o0 = 3, o1 = 3 }\n", "objects.o1: tag 3 is already o0's"),
    ("objects = { o0 = -1 }\n", "objects.o0: a tag id is not negative"),
    ("objects = { o0 = 0 }\n[arm]\nobserve = [0.1]\n", "arm.observe has 1 positions"),
    ("objects = { o0 = 0 }\n[arm]\ngoal_tolerance = 0\n", "arm.goal_tolerance must be positive"),
    ("objects = { o0 = 0 }\n[arm]\ntolerance_retries = -1\n", "tolerance_retries must be >= 0"),
    ("objects = { o0 = 0 }\n[clock]\nmax_offset_s = 0\n", "clock.max_offset_s must be positive"),
    # The TF-frame detections of earlier releases are gone: said, not ignored.
    ("objects = { o0 = 0 }\n[perception]\nstale_after_s = 1.0\n",
     "unknown key perception.stale_after_s"),
    ("", "names no object"),
    ("objects = [", "not TOML"),
    ("objects = { o0 = 0 }\n[arm]\njoints = ['elbow', 'knee']\n", "no velocity limit"),
])
def test_a_bad_config_is_refused_naming_the_key(text, says):
    with pytest.raises(C.ConfigError, match=says):
        C.parse(text)


def test_the_shipped_config_loads():
    from pathlib import Path

    c = C.load(str(Path(__file__).resolve().parents[2] / "bridges" / "config" / "fetch-ros.toml"))
    assert c.objects


def test_the_run_stop_is_read_from_a_definition_the_bridge_never_saw():
    """A driver release with more fields (and so another md5): decoded from the definition
    the connection header carries, as the bridge does (``RosFetch._on_robot_state``)."""
    from rearrange_bridges.ros.bridge import decode_with_definition

    text = "Header header\nbool ready\nstring[] boards\nbool runstopped\nfloat32 voltage\n" + \
        "=" * 80 + "\nMSG: std_msgs/Header\nuint32 seq\ntime stamp\nstring frame_id\n"
    cls = genpy.dynamic.generate_dynamic("fetch_driver_msgs/RobotState", text)[
        "fetch_driver_msgs/RobotState"]
    assert cls._md5sum != msgs.RobotState._md5sum
    m = cls(ready=True, boards=["mainboard"], runstopped=True, voltage=24.5)
    buf = io.BytesIO()
    m.serialize(buf)
    header = {"type": cls._type, "md5sum": cls._md5sum, "message_definition": text}
    cache: dict = {}
    assert decode_with_definition(header, buf.getvalue(), cache).runstopped is True
    assert cls._md5sum in cache


@pytest.mark.parametrize("faults, says", [
    ({"faults": "soon"}, "JSON list"),
    ([{"kind": "gremlins", "nth": 1}], "kind must be one of"),
    ([{"kind": "runstop", "nth": 0, "release_after_s": 1}], "nth must be a positive"),
    ([{"kind": "object_moved", "nth": 1, "object": "o1"}], "to is missing"),
])
def test_a_bad_fault_file_is_refused_naming_what_is_wrong(faults, says):
    from rearrange_bridges.ros.sim import check_faults

    with pytest.raises(ValueError, match=says):
        check_faults(faults)


def test_the_bridge_refuses_a_bad_config_before_touching_ros(tmp_path):
    import subprocess
    import sys

    cfg = tmp_path / "bridge.toml"
    cfg.write_text('objects = { o0 = 0 }\n[arm]\nvelocity_scale = 0\n')
    p = subprocess.run([sys.executable, "-m", "rearrange_bridges.ros", "bridge", "--config",
                        str(cfg)], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert "arm.velocity_scale must be in (0, 0.688]" in p.stderr and str(cfg) in p.stderr


def test_the_timing_rules_velocities_are_the_urdfs():
    from rearrange_bridges import motion as M

    limits = Chain.fetch().velocity_limits()
    assert {j: limits[j] for j in M.JOINT_VELOCITY} == M.JOINT_VELOCITY
    # A trajectory segment timed at half the URDF limit of its slowest joint.
    t = M.segment_times([0.0] * 8, [[0.1] + [0.0] * 7], list(M.JOINT_VELOCITY), 0.5, limits)
    assert t == [pytest.approx(0.1 / (0.5 * limits["torso_lift_joint"]))]


@pytest.mark.parametrize("round_", range(3))
@pytest.mark.parametrize("order", ["publisher_first", "recorder_first"])
def test_the_bag_holds_every_message_sent_between_readiness_and_stop(tmp_path, master, round_,
                                                                     order):
    """The race behind a head goal or a cancel missing from the bag: messages published before
    the recorder had connected to their publisher, or still in its socket when it was stopped.
    Here a node publishes the moment the recorder is reported connected and is stopped the
    moment it has sent, with the recorder (SIGTERM to both, the recorder first or last): the
    bag must hold every message, in order. Three rounds of the same race each way."""
    import subprocess
    import sys
    from pathlib import Path

    import rosbag
    from harness import wait_until
    from rearrange_bridges.ros.master import unconnected
    from rearrange_bridges.ros.record import TOPICS

    bag = tmp_path / "run.bag"
    py = sys.executable
    rec = subprocess.Popen([py, "-m", "rearrange_bridges.ros", "record", "--bag", str(bag)],
                           env=master.env, stderr=open(tmp_path / "recorder.log", "w"))
    talker = subprocess.Popen([py, str(Path(__file__).with_name("talker.py"))], env=master.env,
                              stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                              stderr=open(tmp_path / "talker.log", "w"))
    try:
        assert talker.stdout is not None and talker.stdin is not None
        assert talker.stdout.readline().strip() == "up"
        missing: list[str] = []

        def connected() -> bool:
            missing[:] = unconnected(master.uri, "/rearrange_recorder", list(TOPICS),
                                     timeout_s=10.0)
            # ...and the talker's two publishers are among those it found.
            pubs = {t: nodes for t, nodes in master.state()[0]}
            return not missing and all("/talker" in pubs.get(t, []) for t in
                                       ("/move_base/cancel", "/head_controller/point_head/goal"))

        wait_until(connected, 30, "the recorder connected to the talker")
        n = 40
        talker.stdin.write(f"{n}\n")
        talker.stdin.flush()
        assert talker.stdout.readline().strip() == f"sent {n}"
        first, then = (talker, rec) if order == "publisher_first" else (rec, talker)
        first.terminate()
        then.terminate()
        talker.wait(timeout=10)
        rec.wait(timeout=15)
    finally:
        for p in (talker, rec):
            if p.poll() is None:
                p.kill()
    with rosbag.Bag(str(bag)) as b:
        cancels = [m.id for _, m, _ in b.read_messages(topics=["/move_base/cancel"]) if m.id]
        heads = [m.goal_id.id for _, m, _ in b.read_messages(
            topics=["/head_controller/point_head/goal"])]
    want = [f"0-{i}" for i in range(n)]
    assert cancels == want, (len(cancels), cancels[:3], cancels[-3:])
    assert heads == want, (len(heads), heads[:3], heads[-3:])


def test_the_run_stop_is_either_kind_and_names_it():
    from rearrange_bridges.ros import runstop as R

    on, off = msgs.BreakerState.STATE_ENABLED, msgs.BreakerState.STATE_DISABLED
    m = msgs.RobotState(breakers=[msgs.BreakerState(name="arm_breaker", state=off),
                                  msgs.BreakerState(name="/base_breaker", state=2),
                                  msgs.BreakerState(name="gripper_breaker", state=on),
                                  msgs.BreakerState(name="charger_breaker", state=off)])
    watched = ["/arm_breaker", "base_breaker", "gripper_breaker"]
    assert R.breakers_off(m, watched) == ["arm_breaker", "base_breaker"]
    assert R.breakers_off(msgs.RobotState(), watched) == []
    assert R.breakers_off(m, []) == []
    assert R.why_stopped(None, [], None) is None
    assert R.why_stopped(False, [], False) is None
    assert "run-stop is pressed" in R.why_stopped(True, [], False)
    assert R.why_stopped(False, ["arm_breaker"], True) == \
        "the software run-stop is on (breakers off: arm_breaker)"
    assert "breakers off: arm_breaker" in R.why_stopped(False, ["arm_breaker"], None)


def test_the_settling_wait_follows_the_measured_rate_within_bounds():
    from rearrange_bridges.ros.runstop import STATES_TO_SETTLE, StateRate

    r = StateRate()
    assert r.settle_s() == 0.0  # no robot state ever: nothing to wait for
    r.tick(10.0)
    assert r.settle_s() == StateRate.MAX_S  # one state, no rate yet: the bound
    for k in range(1, 50):
        r.tick(10.0 + 0.1 * k)  # 10 Hz
    assert abs(r.settle_s() - (STATES_TO_SETTLE + 1) * 0.1) < 1e-6
    fast = StateRate()
    for k in range(50):
        fast.tick(0.001 * k)  # 1 kHz: at least MIN_S
    assert fast.settle_s() == StateRate.MIN_S
    slow = StateRate()
    for k in range(50):
        slow.tick(5.0 * k)  # a driver at 0.2 Hz: at most MAX_S
    assert slow.settle_s() == StateRate.MAX_S


def test_the_shipped_detector_config_matches_the_bridges_objects():
    from pathlib import Path

    import yaml

    root = Path(__file__).resolve().parents[2] / "bridges" / "config"
    cfg = C.load(str(root / "fetch-ros.toml"))
    settings = yaml.safe_load((root / "apriltag" / "settings.yaml").read_text())
    tags = yaml.safe_load((root / "apriltag" / "tags.yaml").read_text())["standalone_tags"]
    assert settings["tag_family"] == "tag36h11" and settings["publish_tf"] is True
    assert {t["id"] for t in tags} == set(cfg.objects.values())
    by_id = {t["id"]: t for t in tags}
    for name, tag in cfg.objects.items():
        assert by_id[tag]["name"] == f"tag_{name}"
    from rearrange_bridges.ros.sim import TAG_SIZE

    assert {t["size"] for t in tags} == {TAG_SIZE}


def test_the_unnamed_detector_config_is_checked():
    base = "objects = {}\n[perception]\ndetector = \"unnamed\"\n"
    with pytest.raises(C.ConfigError, match="needs \\[perception.initial\\]"):
        C.parse(base)
    c = C.parse(base + "initial = { a = [0.3, 0.2] }\n")
    assert c.names() == {"a"}
    with pytest.raises(C.ConfigError, match="must be \\[x, y\\]"):
        C.parse(base + "initial = { a = [0.3] }\n")
    with pytest.raises(C.ConfigError, match="detector must be"):
        C.parse("objects = { o0 = 0 }\n[perception]\ndetector = \"sonar\"\n")
