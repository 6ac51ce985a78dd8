"""``python -m rearrange_bridges mock|replay ...``: run a bridge until SIGTERM / Ctrl-C.

Shutdown is prompt whatever state the Zenoh session is in (``lifecycle``): the first signal
cancels the goal in flight and closes the session in the background, and the process exits
within ``lifecycle.EXIT_WITHIN_S`` even if closing hangs (a router that is gone); a second
signal exits at once."""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import sys

from . import faults as F
from . import lifecycle
from . import protocol as P
from .body import XY_GOAL_TOLERANCE, YAW_GOAL_TOLERANCE
from .mock_fetch import MockFetch
from .perception import Behaviour, CameraModel
from .replay import ReplayBridge
from .world import Table, World, scene_heights


def main(argv: list[str] | None = None) -> None:
    # First, before any thread exists: every thread started from here on inherits it.
    lifecycle.hold_stop_signals()
    ap = argparse.ArgumentParser(prog="rearrange_bridges")
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("mock", help="the mock Fetch")
    m.add_argument("--scene", required=True,
                   help="JSON: table, radius, objects, robot, optional holding")
    m.add_argument("--scenario", help="fault scenario JSON")
    m.add_argument("--random-faults", type=float, default=0.0, metavar="RATE",
                   help="also inject random faults of every per-event kind, each decision "
                   "point with this probability (seeded by --seed)")
    m.add_argument("--state", help="state file: the world is written there at every change and "
                   "read back by a mock started again after a crash")
    m.add_argument("--truth", help="truth file: the ground truth (as sim/ground_truth answers) "
                   "is written there at every change")
    m.add_argument("--seed", type=int, default=0)
    m.add_argument("--noise", type=float, default=0.001,
                   help="the camera's error at zero range (sigma, m; it grows with range as "
                   "perception.CameraModel says); 0 = no error")
    m.add_argument("--perception", default="{}",
                   help='JSON: which camera limits to model (perception.Behaviour; all on by '
                   'default, {"omniscient": true} for none)')
    m.add_argument("--arrival", type=float, nargs=2, metavar=("XY_M", "YAW_RAD"),
                   help="move_base's goal tolerance the base stops anywhere inside (default "
                   "a Fetch's 0.1 m, 0.1 rad; 0 0 arrives on the goal)")
    m.add_argument("--time-scale", type=float, default=1.0,
                   help="multiplies every motion's duration (0.02 in tests)")
    m.add_argument("--speed", type=float, default=1.0, help="base speed along the edge (m/s)")
    m.add_argument("--deadman-s", type=float, default=1.0,
                   help="cancel the goal in flight after this long without executor heartbeats")
    r = sub.add_parser("replay", help="answer from a recorded executor log")
    r.add_argument("--log", required=True)
    w = sub.add_parser("wait", help="wait for liveliness tokens (planner, robot, executor)")
    w.add_argument("--for", dest="who", default="planner,robot,executor")
    w.add_argument("--timeout", type=float, default=60.0)
    t = sub.add_parser("truth", help="print the mock's ground truth as JSON")
    for p in (m, r, w, t):
        p.add_argument("--robot-id", default="fetch")
        p.add_argument("--connect", action="append", default=[],
                       help=f"router endpoint (default {P.DEFAULT_ENDPOINT}, or the zenoh "
                       "config file's)")
        p.add_argument("--zenoh-config", help="a standard zenoh JSON5 config file (TLS, "
                       "authentication, ...) under --connect")
    a = ap.parse_args(argv)
    keys = P.Keys(a.robot_id)
    # Not named: the defaults', or the zenoh config file's.
    connect: list[str] | None = a.connect or None
    zfile: str | None = a.zenoh_config
    if a.cmd in ("wait", "truth"):
        lifecycle.release_stop_signals()  # short and bounded: Ctrl-C as usual
        tool(a, keys, connect, zfile)
        return
    if a.cmd == "mock":
        scene = json.load(open(a.scene))
        world = World(table=Table(**scene["table"]), radius=scene["radius"],
                      objects={k: list(v) for k, v in scene["objects"].items()},
                      robot=dict(scene["robot"]), seed=a.seed,
                      holding=scene.get("holding"), heights=scene_heights(scene))
        if a.state and os.path.exists(a.state):
            # Killed and started again: the world as the last run left it.
            world.restore(json.load(open(a.state)))
            print(f"mock-fetch: restored the world from {a.state}", file=sys.stderr, flush=True)
        faults = F.Faults(F.load(a.scenario) if a.scenario else [],
                          random_rate=a.random_faults, seed=a.seed)
        try:
            behaviour = Behaviour.parse(json.loads(a.perception))
        except (ValueError, json.JSONDecodeError) as e:
            sys.exit(f"mock-fetch: --perception: {e}")
        if a.noise < 0:
            sys.exit(f"mock-fetch: --noise must be >= 0, got {a.noise}")
        if a.noise == 0:
            behaviour = dataclasses.replace(behaviour, noise=False)
        camera = CameraModel(sigma0_m=a.noise)
        mock = MockFetch(world, keys, connect, faults, time_scale=a.time_scale, speed=a.speed,
                         zenoh_file=zfile,
                         state_file=a.state, truth_file=a.truth,
                         deadman_s=a.deadman_s, perception=behaviour, camera=camera,
                         arrival=((a.arrival[0], a.arrival[1]) if a.arrival else
                                  (XY_GOAL_TOLERANCE, YAW_GOAL_TOLERANCE)))
        mock.start()
        lifecycle.serve_until_stopped(mock.shutdown, "mock-fetch")
    else:
        replay = ReplayBridge(a.log, keys, connect, zfile)
        replay.start()

        def close_replay() -> None:
            replay.shutdown()
            for line in replay.mismatches:
                print(f"replay mismatch: {line}", flush=True)

        lifecycle.serve_until_stopped(close_replay, "replay")


def tool(a, keys: P.Keys, connect: list[str] | None, zfile: str | None) -> None:
    import sys
    import time

    import zenoh

    s = zenoh.open(P.zenoh_config(connect=connect, file=zfile))
    try:
        if a.cmd == "wait":
            deadline = time.monotonic() + a.timeout
            for who in a.who.split(","):
                key = getattr(keys, f"{who}_alive")
                while not any(r.ok is not None for r in s.liveliness().get(key, timeout=0.5)):
                    if time.monotonic() > deadline:
                        sys.exit(f"timed out waiting for {who}")
                    time.sleep(0.05)
        else:
            for r in s.get(keys.ground_truth, payload=P.encode({"v": P.VERSION}), timeout=10):
                if r.ok is not None:
                    print(bytes(r.ok.payload.to_bytes()).decode())
                    return
            sys.exit("no ground truth")
    finally:
        s.close()


if __name__ == "__main__":
    main()
