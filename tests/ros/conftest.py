"""The stack over real ROS 1 middleware: a ``rosmaster`` per test on a port chosen at run
time, ``ROS_HOME`` in the test's temp dir, the ROS-side Fetch simulator, the recorder, the
ROS bridge, and the real executor and planner service (``tests/e2e/harness.Stack``).

The test process itself is not a ROS node (rospy allows one master per process, and every
test has its own): it reads the simulator's ground truth from the file the simulator keeps,
the master's state over XML-RPC, and the bag with the rosbag API. Every wait is bounded.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rearrange_bridges.ros.master import master_down, proxy, unconnected

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))

from harness import RADIUS, TABLE, Stack, free_port, wait_until  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


class Master:
    """A rosmaster of the test's own."""

    def __init__(self, tmp: Path):
        self.home = tmp / "ros"
        self.home.mkdir(parents=True, exist_ok=True)
        for _ in range(5):  # a port taken between choosing and binding: choose again
            self.port = free_port()
            self.uri = f"http://127.0.0.1:{self.port}"
            self.env = {**os.environ, "ROS_MASTER_URI": self.uri, "ROS_HOSTNAME": "127.0.0.1",
                        "ROS_HOME": str(self.home), "ROS_LOG_DIR": str(self.home / "log"),
                        "PYTHONUNBUFFERED": "1"}
            log = open(tmp / "rosmaster.log", "a")
            self.proc = subprocess.Popen(["rosmaster", "--core", "-p", str(self.port)],
                                         env=self.env, stdout=log, stderr=subprocess.STDOUT)
            try:
                wait_until(self._up, 20, f"rosmaster on {self.port}", step=0.05)
                return
            except TimeoutError:
                self.proc.kill()
                self.proc.wait(timeout=5)
        raise RuntimeError("no rosmaster came up")

    def _up(self) -> bool:
        if self.proc.poll() is not None:
            raise TimeoutError("rosmaster exited")
        return master_down(proxy(self.uri), "/test") is None

    def state(self) -> tuple[list, list, list]:
        """(publishers, subscribers, services), each [topic, [node, ...]]."""
        # A loaded machine may take a while to answer; the callers' waits are bounded too.
        return proxy(self.uri, timeout_s=10.0).getSystemState("/test")[2]

    def subscribed(self, node: str, topics: list[str]) -> bool:
        subs = {t: nodes for t, nodes in self.state()[1]}
        return all(node in subs.get(t, []) for t in topics)

    def stop(self) -> None:
        self.proc.terminate()
        try:
            self.proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            self.proc.kill()


class RosStack(Stack):
    """``Stack`` with the ROS bridge in place of the mock, behind the simulator."""

    def __init__(self, tmp: Path, master: Master, faults: list | None = None,
                 sim_time_scale: float = 0.02, record: bool = True,
                 perception: dict | None = None, clock_offset_s: float = 0.0, **kw):
        super().__init__(tmp, env=master.env, **kw)
        self.master = master
        #: The simulator's camera limits (perception.Behaviour): all on unless a test says.
        self.perception = perception or {}
        #: The simulated robot's clock minus this machine's (s).
        self.clock_offset_s = clock_offset_s
        #: A look on the ROS bridge clears the arm from the camera's view (a stow of up to
        #: ~20 s at the robot's own speed) and waits for an image taken after the head came
        #: to rest: the executor's default, 30 s.
        self.observe_s = 30.0
        #: A goal at the robot's own speed: a pick (the arm out of its stow pose, the
        #: descent, a stalled close, the lift) takes seconds of it; the deployment's 60 s.
        self.action_s = max(20.0, 60.0 * sim_time_scale)
        #: Each object's tag id, as the detector's tags.yaml would give it.
        self.tags = {n: i for i, n in enumerate(sorted(self.start_objects))}
        self.faults = faults or []
        self.sim_time_scale = sim_time_scale
        self.record = record
        self.truth_file = tmp / "truth.json"
        self.bag = tmp / "run.bag"
        #: The head camera's detector: "tags" (named by tag id) or "unnamed" (boxes, named
        #: by the bridge's tracking from where each object stands at start).
        self.detector = "tags"

    def start(self) -> RosStack:
        super().start()
        if self.record:
            # The bridge's action clients are up (its token says so): the bag holds every goal
            # from here on only once the recorder is connected to each of their publishers.
            from rearrange_bridges.ros.record import TOPICS

            missing: list[str] = ["not asked yet"]

            def connected() -> bool:
                try:
                    missing[:] = unconnected(self.master.uri, "/rearrange_recorder",
                                             list(TOPICS), timeout_s=10.0)
                except OSError as e:  # a node busy starting up: ask again
                    missing[:] = [f"no answer: {e}"]
                return not missing

            try:
                wait_until(connected, 30, "the recorder's connections to every publisher")
            except TimeoutError as e:
                raise TimeoutError(f"{e}; still unconnected: {missing}") from None
        return self

    def bridge_config(self) -> str:
        objects = "\n".join(f"{n} = {i}" for n, i in sorted(self.tags.items()))
        heights = "\n".join(f"{n} = {h}" for n, h in sorted(self.heights.items()))
        unnamed = ""
        if self.detector == "unnamed":
            initial = ", ".join(f"{n} = [{p[0]}, {p[1]}]"
                                for n, p in sorted(self.start_objects.items()))
            unnamed = (f'detector = "unnamed"\ndetections = "/detections"\n'
                       f"initial = {{ {initial} }}")
        return f"""robot_id = "{self.robot_id}"
connect = ["{self.endpoint}"]
deadman_s = {self.deadman_s}
state_file = "{self.tmp / 'bridge-state.json'}"

[perception]
look_at = [{TABLE.x0 + TABLE.width / 2}, {TABLE.y0 + TABLE.depth / 2}, {TABLE.height}]
{unnamed}

[table]
width = {TABLE.width}
depth = {TABLE.depth}
height = {TABLE.height}
corner = {{ x = {TABLE.x0}, y = {TABLE.y0}, yaw = {TABLE.yaw} }}

[perception.object_heights]
{heights}

[objects]
{objects}
"""

    def start_bridge(self) -> None:
        py = sys.executable
        scene = self.tmp / "scene.json"
        scene.write_text(json.dumps({"table": TABLE.__dict__, "radius": RADIUS,
                                     "objects": self.start_objects, "robot": self.robot,
                                     "tags": self.tags, "heights": self.heights}))
        faults = self.tmp / "faults.json"
        faults.write_text(json.dumps(self.faults))
        if self.record:
            self._spawn("recorder", [py, "-m", "rearrange_bridges.ros", "record",
                                     "--bag", str(self.bag)])
        self._spawn("sim", [py, "-m", "rearrange_bridges.ros", "sim", "--scene", str(scene),
                            "--faults", str(faults), "--seed", str(self.seed),
                            "--perception", json.dumps(self.perception),
                            "--clock-offset", str(self.clock_offset_s),
                            "--detector", self.detector,
                            "--time-scale", str(self.sim_time_scale),
                            "--truth", str(self.truth_file)])
        if self.record:
            from rearrange_bridges.ros.record import TOPICS

            wait_until(lambda: self.master.subscribed("/rearrange_recorder", list(TOPICS)), 30,
                       "the recorder's subscriptions")
        self.before_bridge()
        cfg = self.tmp / "bridge.toml"
        cfg.write_text(self.bridge_config())
        self._spawn("bridge", [py, "-m", "rearrange_bridges.ros", "bridge", "--config", str(cfg)])

    def before_bridge(self) -> None:
        """Runs once the simulator (and the recorder) are started, before the bridge is: a
        test's hook for what must be on the robot before the bridge comes up."""




@pytest.fixture
def master(tmp_path):
    m = Master(tmp_path)
    yield m
    m.stop()


def wait_for(pred, timeout: float, what: str):
    return wait_until(pred, timeout, what)


__all__ = ["Master", "RosStack", "time", "wait_for"]
