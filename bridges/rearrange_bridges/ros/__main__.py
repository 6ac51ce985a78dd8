"""``python -m rearrange_bridges.ros bridge|sim|record|wait-master ...`` (on the system
python3 with rospy, e.g. ``.venv-ros``): the Fetch bridge, the ROS-side Fetch simulator, a
recorder of the action goals and results into a rosbag, and a bounded wait for the master of
``ROS_MASTER_URI`` (for scripts that start their own). The first three run until SIGTERM /
Ctrl-C; a bad config, scene or fault file exits 2 with a message naming what is wrong."""

from __future__ import annotations

import argparse
import json
import os
import sys

from .. import lifecycle
from ..body import Localiser
from ..perception import Behaviour
from ..world import Table, World, scene_heights


def localiser(sigmas: list[float] | None) -> Localiser:
    """AMCL's error as ``--localisation`` gives it; ``0 0`` is an exact estimate (no drift
    either)."""
    if sigmas is None:
        return Localiser()
    xy, yaw = sigmas
    if xy < 0 or yaw < 0:
        raise ValueError(f"--localisation must be >= 0, got {xy} {yaw}")
    if xy == 0 and yaw == 0:
        return Localiser(0.0, 0.0, 0.0, 0.0, 0.0)
    return Localiser(sigma_xy=xy, sigma_yaw=yaw)


def main(argv: list[str] | None = None) -> None:
    # First, before any thread exists (rospy's and zenoh's inherit it): see lifecycle.
    lifecycle.hold_stop_signals()
    ap = argparse.ArgumentParser(prog="rearrange_bridges.ros")
    sub = ap.add_subparsers(dest="cmd", required=True)
    b = sub.add_parser("bridge", help="the Fetch bridge (protocol v2 over Zenoh <-> ROS 1)")
    b.add_argument("--config", required=True, help="the bridge's TOML config")
    b.add_argument("--connect", action="append", default=[],
                   help="zenoh endpoint (overrides the config's connect)")
    b.add_argument("--zenoh-config", help="a zenoh JSON5 file (overrides the config's)")
    s = sub.add_parser("sim", help="a simulated Fetch on the ROS side (tests, demo)")
    s.add_argument("--scene", required=True, help="JSON: table, radius, objects, robot")
    s.add_argument("--faults", help="JSON list of faults (ros/sim.py FAULT_KINDS)")
    s.add_argument("--seed", type=int, default=0)
    s.add_argument("--perception", default="{}",
                   help='JSON: which camera limits to model (perception.Behaviour; all on by '
                        'default), e.g. {"frustum": false} or {"omniscient": true}')
    s.add_argument("--time-scale", type=float, default=0.05)
    s.add_argument("--truth", help="also write the ground truth (JSON) to this file")
    s.add_argument("--arrival", type=float, nargs=2, metavar=("XY_M", "YAW_RAD"),
                   default=None, help="move_base's goal tolerance: the base stops anywhere "
                   "inside it (default the Fetch's 0.1 m, 0.1 rad; 0 0 arrives on the goal)")
    s.add_argument("--localisation", type=float, nargs=2, metavar=("SIGMA_XY_M", "SIGMA_YAW_RAD"),
                   default=None, help="AMCL's error after an update, 1 sigma per axis and in "
                   "yaw (default body.Localiser's 0.005 m, 0.005 rad; 0 0 with no odometry "
                   "drift: the estimate is the truth)")
    s.add_argument("--detector", choices=["tags", "unnamed"], default="tags",
                   help="what the head camera's detector publishes: apriltag_ros's named tags "
                   "on /tag_detections, or unnamed objects' boxes on /detections")
    s.add_argument("--gripper-stall-s", type=float, default=None,
                   help="how long closed fingers stand still before the gripper declares a "
                   "stall (robot_controllers' 2 s; 0 = at once)")
    s.add_argument("--fingers-with-arm", action="store_true",
                   help="the finger joints in the arm's /joint_states messages, not in "
                   "messages of their own")
    s.add_argument("--clock-offset", type=float, default=0.0,
                   help="the robot's clock minus the host's (s): every stamp it publishes")
    r = sub.add_parser("record", help="record action goals and results into a rosbag")
    r.add_argument("--bag", required=True)
    w = sub.add_parser("wait-master", help="wait until the ROS master answers (exit 1 if not)")
    w.add_argument("--timeout", type=float, default=30.0, help="seconds (default 30)")
    a = ap.parse_args(argv)
    if a.cmd == "wait-master":
        lifecycle.release_stop_signals()  # short and bounded: Ctrl-C as usual
        from .master import wait_for_master

        uri = os.environ.get("ROS_MASTER_URI", "http://127.0.0.1:11311")
        try:
            wait_for_master(uri, "/wait_master", a.timeout)
        except TimeoutError as e:
            print(f"wait-master: {e}", file=sys.stderr)
            sys.exit(1)
        return
    if a.cmd == "bridge":
        from .bridge import RosFetch
        from .config import ConfigError, load

        try:
            cfg = load(a.config)
        except ConfigError as e:
            print(f"ros-fetch: {e}", file=sys.stderr)
            sys.exit(2)
        if a.connect:
            cfg.connect = a.connect
        if a.zenoh_config:
            cfg.zenoh_config = a.zenoh_config
        try:
            bridge = RosFetch(cfg)
        except (ConfigError, OSError, ValueError) as e:
            print(f"ros-fetch: {a.config}: {e}", file=sys.stderr)
            sys.exit(2)
        bridge.start()
        lifecycle.serve_until_stopped(bridge.shutdown, "ros-fetch")
    elif a.cmd == "sim":
        import rospy

        from .sim import GRIPPER_STALL_S, XY_GOAL_TOLERANCE, YAW_GOAL_TOLERANCE, FetchSim

        try:
            scene = json.load(open(a.scene))
            faults = json.load(open(a.faults)) if a.faults else []
            world = World(table=Table(**scene["table"]), radius=scene["radius"],
                          objects={k: list(v) for k, v in scene["objects"].items()},
                          robot=dict(scene["robot"]), seed=a.seed,
                          holding=scene.get("holding"),
                          heights=scene_heights(scene))
            behaviour = Behaviour.parse(json.loads(a.perception))
            tags = scene.get("tags")
            if tags is not None and not (isinstance(tags, dict) and all(
                    isinstance(v, int) and not isinstance(v, bool) for v in tags.values())):
                raise ValueError("scene tags must map object names to integer tag ids")
            rospy.init_node("fetch_sim", disable_signals=True)
            sim = FetchSim(world, faults, time_scale=a.time_scale, truth_file=a.truth,
                           perception=behaviour, tags=tags, clock_offset_s=a.clock_offset,
                           arrival=((a.arrival[0], a.arrival[1]) if a.arrival else
                                    (XY_GOAL_TOLERANCE, YAW_GOAL_TOLERANCE)),
                           localiser=localiser(a.localisation), detector=a.detector,
                           gripper_stall_s=(GRIPPER_STALL_S if a.gripper_stall_s is None
                                            else a.gripper_stall_s),
                           fingers_apart=not a.fingers_with_arm)
        except (OSError, ValueError, KeyError, TypeError) as e:
            print(f"fetch-sim: {e}", file=sys.stderr)
            sys.exit(2)
        sim.start()

        def close_sim() -> None:
            sim.stop.set()
            rospy.signal_shutdown("stopped")

        lifecycle.serve_until_stopped(close_sim, "fetch-sim")
    else:
        import rospy

        from .record import DRAIN_S, Recorder

        rospy.init_node("rearrange_recorder", disable_signals=True)
        rec = Recorder(a.bag)
        rec.start()
        # Time for the drain (record.DRAIN_S) and the bag's close.
        lifecycle.serve_until_stopped(rec.close, "recorder", exit_within_s=DRAIN_S + 2.0)


if __name__ == "__main__":
    main()
