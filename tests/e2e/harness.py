"""Starts the real binaries (executor, planner serve) and the mock bridge on a private unix
socket, and talks to them over Zenoh as an operator and as a test (ground truth).

Readiness is by liveliness tokens; every wait has a deadline. The executor runs the Zenoh
router (the default) or, with ``router=True``, the standalone ``router`` binary does, so the
executor can be killed or frozen while the network stays; everyone else, this harness
included, connects to it as a client.

With ``secure=True`` the stack runs under the shipped secure profile (``config/secure/``):
certificates made for the test by ``scripts/make-certs.sh``, the profile's files as shipped
but for the certificate directory (``secure_profile``), the standalone router on a TLS port
chosen at run time, every process with its role's file, this harness as an operator. The
profile lets no one query ``sim/ground_truth``, so the truth is read from the mock's truth
file.
"""

from __future__ import annotations

import json
import math
import os
import random
import shutil
import socket
import subprocess
import sys
import threading
import time
import uuid
from collections import deque
from pathlib import Path

import zenoh
from rearrange_bridges import protocol as P
from rearrange_bridges.world import Table, dist, generate

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("REARRANGE_BIN_DIR", ROOT / "target" / "debug"))
SCENARIOS = ROOT / "tests" / "scenarios"
PROFILE = ROOT / "config" / "secure"
#: Where the shipped profile expects the certificates.
PROFILE_CERTS = "/etc/rearrange/certs"
TABLE = Table()
RADIUS = 0.04
START_POSE = {"x": 0.6, "y": -0.35, "yaw": math.pi / 2}
#: How long a restarted process may take to declare its liveliness token. A ROS bridge's
#: start (rospy's imports, the master, every action server) took 6.5 s with four stacks on
#: this machine's two cores; a CI run of the full suite failed this way when the
#: executor gave up after 20 s.
RESTART_S = 45.0
#: The executor's patience with a lost robot bridge: the restart's bound and the kill's own
#: wait for the old token to go, so a restart the harness waits for is one the executor
#: waits for too.
ROBOT_LOST_S = RESTART_S + 15.0


def wait_until(pred, timeout: float, what: str, step: float = 0.02):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        v = pred()
        if v:
            return v
        time.sleep(step)
    raise TimeoutError(f"timed out after {timeout} s waiting for {what}")


#: Listening ports are chosen below Linux's ephemeral range (32768-60999 by default), so no
#: outgoing connection's local port can take one between choosing and binding, and in a slice
#: of it per pytest-xdist worker, so two workers never choose the same.
PORTS = range(20000, 32000)
_PORT_SLICE = 1500


def close_session(session, timeout: float = 3.0) -> None:
    """Closes a zenoh session, waiting ``timeout`` at most: a session whose router is gone may
    take long to close, and the test must not wait for it (the thread is a daemon)."""
    t = threading.Thread(target=session.close, name="zenoh-close", daemon=True)
    t.start()
    t.join(timeout=timeout)


def end_processes(procs) -> None:
    """SIGTERM to each process still running, then a bounded wait, SIGKILL past it."""
    for p in procs:
        if p.poll() is None:
            p.terminate()
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait(timeout=10)


def free_port(udp: bool = False) -> int:
    """A TCP (or, ``udp``, UDP) port on 127.0.0.1 nobody listens on now, from this worker's
    slice of ``PORTS``."""
    worker = os.environ.get("PYTEST_XDIST_WORKER", "gw0")
    k = int(worker[2:]) if worker[2:].isdigit() else 0
    lo = PORTS.start + (k * _PORT_SLICE) % (len(PORTS) - _PORT_SLICE)
    rng = random.Random()
    kind = socket.SOCK_DGRAM if udp else socket.SOCK_STREAM
    for _ in range(200):
        port = rng.randrange(lo, lo + _PORT_SLICE)
        with socket.socket(socket.AF_INET, kind) as s:
            try:
                s.bind(("127.0.0.1", port))
            except OSError:
                continue
            return port
    raise RuntimeError(f"no free port in {lo}-{lo + _PORT_SLICE}")


def make_certs(dest: Path) -> Path:
    """The test CA and every role's certificate (``scripts/make-certs.sh``) in ``dest``."""
    subprocess.run(["bash", str(ROOT / "scripts" / "make-certs.sh"), str(dest)], check=True,
                   stdout=subprocess.DEVNULL, timeout=60)
    return dest


def secure_profile(dest: Path, certs: Path) -> Path:
    """The shipped secure profile's files in ``dest``, as shipped but for where the
    certificates are (``certs`` instead of ``PROFILE_CERTS``)."""
    dest.mkdir(parents=True, exist_ok=True)
    for f in sorted(PROFILE.glob("*.json5")):
        text = f.read_text()
        assert PROFILE_CERTS in text, f"{f} names no certificate"
        (dest / f.name).write_text(text.replace(PROFILE_CERTS, str(certs)))
    return dest


class Stack:
    def __init__(self, tmp: Path, n: int = 10, seed: int = 1, scenario: str | Path | None = None,
                 time_scale: float = 0.01, noise: float = 0.001, planner_timeout: float = 0.3,
                 planner_iterations: int | None = None, replay_log: Path | None = None,
                 objects: dict | None = None, echo: bool = False, router: bool = False,
                 deadman_s: float = 1.0, speed: float = 1.0, max_replans: int = 20,
                 planner: str | None = "serve", robot: dict | None = None,
                 holding: str | None = None, random_faults: float = 0.0,
                 env: dict[str, str] | None = None, secure: bool = False,
                 planning_mode: str | None = None, endpoint: str | None = None,
                 algorithm: str = "strap", planner_service: str | None = None,
                 robot_id: str | None = None, stands: str | None = None,
                 live: str | None = None):
        self.tmp = tmp
        self.tmp.mkdir(parents=True, exist_ok=True)
        self.robot_id = robot_id or "e2e-" + uuid.uuid4().hex[:8]
        self.keys = P.Keys(self.robot_id)
        self.endpoint = f"unixsock-stream/{tmp / 'z.sock'}"
        #: Whether this stack starts the router (`router`) or joins one already up
        #: (`endpoint` given: a fleet of stacks on one router).
        self.own_router = endpoint is None
        if endpoint is not None:
            self.endpoint, router = endpoint, True
        self.secure = secure
        #: Where this stack's Python processes connect (the bridge, this harness's own
        #: session). Under the secure profile that is the router's QUIC port: the
        #: eclipse-zenoh wheel's TLS link is the released one (eclipse-zenoh/zenoh#2557), as
        #: the shipped robot profile says; the Rust processes use the patched TLS link.
        self.py_endpoint = self.endpoint
        if secure:
            router = True
            self.endpoint = f"tls/localhost:{free_port()}"
            self.py_endpoint = f"quic/localhost:{free_port(udp=True)}"
            self.certs = make_certs(tmp / "certs")
            self.profile = secure_profile(tmp / "profile", self.certs)
        # Where the robot side writes the ground truth, when the tests cannot query it
        # (the secure profile; the ROS simulator): set, `truth` reads it.
        self.truth_file: Path | None = tmp / "truth.json" if secure else None
        self.n, self.seed = n, seed
        start, goal = generate(n, seed, TABLE, RADIUS)
        self.start_objects = objects if objects is not None else start
        self.goals = goal
        #: Object name -> height (m), for objects not of the one height (0.06 m).
        self.heights: dict[str, float] = {}
        self.scenario = scenario
        self.time_scale, self.noise = time_scale, noise
        #: The executor's bound on one look (timeouts.observe_s): a Fetch's 30 s (the arm
        #: out of the camera's view, the head to each point), scaled as the mock scales its
        #: motions, at least 0.5 s.
        self.observe_s = max(0.5, 30.0 * time_scale)
        #: The executor's bound on one robot goal (timeouts.action_s).
        self.action_s = 20.0
        #: `start` returns once the robot bridge is alive too (a test of a bridge that must
        #: not come up says otherwise).
        self.wait_for_robot = True
        self.planner_timeout, self.planner_iterations = planner_timeout, planner_iterations
        #: `[planning] mode` ("anytime", "wait"); None: the executor's default.
        self.planning_mode = planning_mode
        #: The executor's `[planning] stands` (None: its default, the reach model).
        self.stands = stands
        self.algorithm = algorithm
        #: The executor's `[live] listen` (its Foxglove WebSocket), None: no live view.
        self.live = live
        #: `[planner] service`: the one planner service this executor asks (None: any).
        self.planner_service = planner_service
        self.replay_log = replay_log
        self.echo = echo
        self.router = router
        self.deadman_s = deadman_s
        self.speed = speed
        self.max_replans = max_replans
        # "serve" (planner serve), "rogue:<mode>" (tests/e2e/rogue_planner.py) or None.
        self.planner = planner
        self.robot = robot or START_POSE
        self.random_faults = random_faults
        self.holding = holding
        self.log = tmp / "executor.jsonl"
        #: Where the executor writes one MCAP file per task (its `recording`).
        self.recordings = tmp / "recordings"
        # The environment every process is started with (the ROS tests add their master's).
        self.env = env
        self.procs: dict[str, subprocess.Popen] = {}
        self.args: dict[str, list[str]] = {}
        self.history: list[dict] = []
        self.session = None
        #: Under the secure profile, the session the tests read the bridge's own status with
        #: (`robot_status`): only the executor may ask it, so this one holds the executor's
        #: certificate; opened on first use, and used for nothing else.
        self._robot_reader = None
        self.task_no = 0

    # -- processes -------------------------------------------------------------------------

    def _spawn(self, name: str, args: list[str]):
        # Appended: a restarted process keeps its predecessor's output beside its own.
        out = open(self.tmp / f"{name}.log", "a")
        self.procs[name] = subprocess.Popen(args, stdout=out, stderr=subprocess.STDOUT,
                                            env=self.env)
        self.args[name] = args

    def _token(self, name: str) -> str | None:
        return {"executor": self.keys.executor_alive, "bridge": self.keys.robot_alive,
                "planner": self.keys.planner_alive}.get(name)

    def kill(self, name: str) -> None:
        """``kill -9`` of one process: no handler runs, nothing is cleaned up. Returns once
        the network has noticed (its liveliness token is gone), so a restarted process's
        token cannot be mistaken for the dead one's."""
        p = self.procs[name]
        p.kill()
        p.wait(timeout=10)
        if (key := self._token(name)) is not None and self.router:
            wait_until(lambda: not self._alive(key), 30, f"{key} to go")

    def restart(self, name: str) -> None:
        """Starts a killed process again with the same arguments and waits (bounded) for
        its liveliness token when it has one."""
        assert self.procs[name].poll() is not None, f"{name} is still running"
        self._spawn(name, self.args[name])
        if (key := self._token(name)) is not None:
            wait_until(lambda: self._alive(key), RESTART_S, f"liveliness of {key}")

    def role(self, name: str) -> list[str]:
        """The zenoh arguments of a process of role ``name``: the endpoint, and under the
        secure profile the role's file."""
        args = ["--connect", self.py_endpoint if name == "robot" else self.endpoint]
        if self.secure:
            args += ["--zenoh-config", str(self.profile / f"{name}.json5")]
        return args

    def config(self) -> str:
        it = "" if self.planner_iterations is None else f"iterations = {self.planner_iterations}\n"
        if self.planner_service is not None:
            it += f'service = "{self.planner_service}"\n'
        planning = "".join(f'{k} = "{v}"\n' for k, v in
                           (("mode", self.planning_mode), ("stands", self.stands))
                           if v is not None)
        planning = f"[planning]\n{planning}" if planning else ""
        zenoh = (f'mode = "client"\nconnect = ["{self.endpoint}"]\nlisten = []' if self.router
                 else f'mode = "router"\nlisten = ["{self.endpoint}"]')
        if self.secure:
            zenoh += f'\nconfig_file = "{self.profile / "executor.json5"}"'
        live = f'[live]\nlisten = "{self.live}"\n' if self.live is not None else ""
        return f"""robot_id = "{self.robot_id}"
log = "{self.log}"
recording = "{self.recordings}"
journal = "{self.tmp / 'journal.jsonl'}"

[zenoh]
{zenoh}

[planner]
algorithm = "{self.algorithm}"
timeout_s = {self.planner_timeout}
seed = 7
{it}
{planning}
[timeouts]
observe_s = {self.observe_s}
accept_s = 2.0
action_s = {self.action_s}
robot_lost_s = {ROBOT_LOST_S}

[retries]
planner_backoff_s = 0.1
max_replans = {self.max_replans}
{live}"""

    def start(self) -> Stack:
        cfg = self.tmp / "executor.toml"
        cfg.write_text(self.config())
        if self.router and self.own_router:
            secure = (["--zenoh-config", str(self.profile / "router.json5")] if self.secure
                      else [])
            quic = ["--listen", self.py_endpoint] if self.py_endpoint != self.endpoint else []
            self._spawn("router", [str(BIN / "router"), "--listen", self.endpoint, *quic,
                                   "--id", self.robot_id, *secure])
            # Clients only once it listens: a TLS client whose first connect raced the
            # router's start once never came up at all (the executor, silent for 30 s).
            log = self.tmp / "router.log"
            wait_until(lambda: " up on " in log.read_text(), 30, "the router to listen")
        self._spawn("executor", [str(BIN / "executor"), "--config", str(cfg)])
        self.session = zenoh.open(P.zenoh_config(
            connect=[self.py_endpoint],
            file=str(self.profile / "operator.json5") if self.secure else None))
        if self.planner == "serve":
            self._spawn("planner", [str(BIN / "planner"), "serve", "--robot-id",
                                    self.robot_id, *self.role("planner")])
        elif self.planner is not None and self.planner.startswith("rogue:"):
            self._spawn("planner", [sys.executable, str(Path(__file__).parent / "rogue_planner.py"),
                                    "--mode", self.planner.split(":", 1)[1], "--robot-id",
                                    self.robot_id, "--connect", self.py_endpoint])
        self.start_bridge()
        # A callback into an unbounded queue: a bounded channel nobody drains would fill and
        # hold up everything this session receives.
        self._statuses: deque[bytes] = deque()
        self.status_sub = self.session.declare_subscriber(
            self.keys.status, handler=lambda s: self._statuses.append(bytes(s.payload.to_bytes())))
        keys = [self.keys.executor_alive]
        if self.wait_for_robot:
            keys.append(self.keys.robot_alive)
        if self.planner is not None:
            keys.append(self.keys.planner_alive)
        for key in keys:
            wait_until(lambda k=key: self._alive(k), 30, f"liveliness of {key}")
        return self

    def start_bridge(self) -> None:
        """Starts the robot bridge: the replay bridge, or the mock Fetch on the scene."""
        if self.replay_log is not None:
            self._spawn("bridge", [sys.executable, "-m", "rearrange_bridges", "replay",
                                   "--log", str(self.replay_log), "--robot-id", self.robot_id,
                                   "--connect", self.py_endpoint])
        else:
            scene = self.tmp / "scene.json"
            scene.write_text(json.dumps({
                "table": TABLE.__dict__, "radius": RADIUS, "objects": self.start_objects,
                "robot": self.robot, "holding": self.holding, "heights": self.heights}))
            args = [sys.executable, "-m", "rearrange_bridges", "mock", "--scene", str(scene),
                    "--robot-id", self.robot_id, *self.role("robot"),
                    "--seed", str(self.seed), "--noise", str(self.noise),
                    "--time-scale", str(self.time_scale), "--deadman-s", str(self.deadman_s),
                    "--speed", str(self.speed), "--state", str(self.tmp / "mock-state.json"),
                    "--random-faults", str(self.random_faults)]
            if self.truth_file is not None:
                args += ["--truth", str(self.truth_file)]
            if self.scenario:
                f = self.scenario if isinstance(self.scenario, Path) else (
                    SCENARIOS / f"{self.scenario}.json")
                args += ["--scenario", str(f)]
            self._spawn("bridge", args)

    def _alive(self, key: str, timeout: float = 0.5) -> bool:
        return any(r.ok is not None
                   for r in self.session.liveliness().get(key, timeout=timeout))

    #: Processes stopped after all the others, in this order: the recorder once everything
    #: it records has hung up (so its bag holds all they sent), the router last, so the
    #: others leave a network that is still there.
    STOP_LAST = ("recorder", "router")

    def stop(self) -> None:
        def rank(name: str) -> int:
            return self.STOP_LAST.index(name) + 1 if name in self.STOP_LAST else 0

        # The harness's own sessions first, while the router is there to say goodbye to: a
        # QUIC link whose router is gone closes only at zenoh's close timeout.
        for session in (self.session, self._robot_reader):
            if session is not None:
                close_session(session)
        late: list[str] = []
        for r in sorted({rank(n) for n in self.procs}):
            group = [(n, p) for n, p in self.procs.items() if rank(n) == r]
            for _, p in group:
                if p.poll() is None:
                    p.terminate()
            for name, p in group:
                try:
                    p.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    p.kill()
                    p.wait(timeout=10)
                    late.append(name)
        if late:
            raise AssertionError(f"{', '.join(late)} did not exit within 10 s of SIGTERM")

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.stop()

    # -- talking ---------------------------------------------------------------------------

    def submit_to_no_robot(self) -> dict:
        """Submits a task while no robot bridge is alive and returns it once the executor
        waits for the robot, saying the robot's liveliness token is absent."""
        task = self.task()
        self.submit(task)
        waiting = self.wait_status(lambda st: st["state"] == "waiting_for_robot", 30,
                                   "the executor to wait for the robot")
        assert "liveliness token is absent" in waiting["message"], waiting
        return task

    def _ask(self, key: str, msg: dict, timeout: float = 10.0, session=None) -> dict:
        for r in (session or self.session).get(key, payload=P.encode(msg), timeout=timeout):
            if r.ok is not None:
                return json.loads(bytes(r.ok.payload.to_bytes()))
        raise TimeoutError(f"no reply on {key}")

    def robot_status(self) -> dict:
        """The bridge's own status (``robot/status``), checked against the protocol."""
        if self.secure and self._robot_reader is None:
            self._robot_reader = zenoh.open(P.zenoh_config(
                connect=[self.py_endpoint], file=str(self.profile / "executor.json5")))
        return P.check("robot_status", self._ask(
            self.keys.robot_status, {"v": P.VERSION, "request_id": "harness"},
            session=self._robot_reader))

    def command(self, kind: str, **extra) -> dict:
        if "task" in extra:
            extra["task"] = self.wire_task(extra["task"])
        cmd = {"kind": kind, **extra}
        return self._ask(self.keys.operator_command,
                         {"v": P.VERSION, "command_id": uuid.uuid4().hex, "command": cmd})

    @staticmethod
    def wire_task(task: dict) -> dict:
        """A task as a file holds it, with the header the wire message carries."""
        return {"header": P.header(), **task}

    def task(self, goals: dict | None = None) -> dict:
        self.task_no += 1
        goals = goals or self.goals
        return {"task_id": f"task-{self.task_no}",
                "goals": [{"name": k, "position": list(v)} for k, v in sorted(goals.items())]}

    def submit(self, task: dict) -> dict:
        r = self.command("submit", task=task)
        assert r["accepted"], r
        return r

    def statuses(self):
        """The statuses received since the last call (all of them stay in ``history``)."""
        out = []
        while self._statuses:
            out.append(json.loads(self._statuses.popleft()))
        self.history.extend(out)
        return out

    def wait_status(self, pred, timeout: float, what: str) -> dict:
        found = {}

        def check():
            for s in self.statuses():
                if pred(s):
                    found["s"] = s
            return found.get("s")

        return wait_until(check, timeout, what)

    def wait_done(self, task_id: str, timeout: float = 120) -> dict:
        final = self.wait_status(lambda s: s["task_id"] == task_id and s["state"] in
                                 ("succeeded", "failed", "aborted"), timeout, f"{task_id} to end")
        # With REARRANGE_COUNTS set, every task's rule counts are appended there, so a run of
        # the suite says how often each rule fired (scripts/rule-counts.py sums them).
        if path := os.environ.get("REARRANGE_COUNTS"):
            with open(path, "a") as f:
                f.write(json.dumps({"test": os.environ.get("PYTEST_CURRENT_TEST", ""),
                                    "counts": (final.get("metrics") or {}).get("counts", {})})
                        + "\n")
        return final

    def truth(self) -> dict:
        if (f := self.truth_file) is not None:
            wait_until(f.exists, 10, f"the truth file {f}")
            return json.loads(f.read_text())
        return self._ask(self.keys.ground_truth, {"v": P.VERSION})

    def entries(self) -> list[dict]:
        """The executor's wire log so far. The executor may be writing its last line as the
        file is read (seen once: a line cut off mid-string): only whole lines, those ended
        by a newline, are taken."""
        text = self.log.read_text()
        whole = text[:text.rfind("\n") + 1]
        return [json.loads(line) for line in whole.splitlines() if line.strip()]


def positions(truth: dict) -> dict:
    return {o["name"]: o["position"] for o in truth["objects"]}


def assert_conserved(truth: dict, names) -> None:
    seen = sorted(list(positions(truth)) + ([truth["holding"]] if truth["holding"] else []))
    assert seen == sorted(names), f"objects lost or duplicated: {seen}"


#: How close to where it was sent a placed object lands on the mock (m): the mock puts it
#: under the gripper, where the arm's joints put that, and the executor's IK accepts joints
#: that put it within ``IkOptions::position_tol`` (robot_description, 0.1 mm) of the aim.
PLACED_WITHIN = 1e-4


def assert_at_goals(truth: dict, goals: dict, tol: float = PLACED_WITHIN) -> None:
    pos = positions(truth)
    assert truth["holding"] is None
    for name, g in goals.items():
        assert dist(pos[name], g) <= tol, f"{name} at {pos[name]}, goal {g}"


def log_story(entries: list[dict]) -> dict:
    """Final object positions as the executor's own log tells them: the position of each
    object's last place goal whose result succeeded."""
    goals = {}
    final = {}
    for e in entries:
        m = e["msg"]
        if e["key"].endswith("robot/action/goal") and e["dir"] == "out":
            goals[m["goal_id"]] = m["command"]
        elif e["key"].endswith("robot/action/result") and e["dir"] == "in":
            c = goals.get(m["goal_id"])
            if c and c["kind"] == "place" and m["outcome"]["status"] == "succeeded":
                final[c["object"]] = c["position"]
    return final


def events(entries: list[dict]) -> list[dict]:
    return [e["msg"] for e in entries if e["key"].endswith("executor/events")]


def seeded_tasks(stack: Stack, tasks: int, timeout: float, label: dict,
                 figures) -> list[dict]:
    """The benchmarks' task loop: on ``stack``, ``tasks`` tasks back to back, task k's goals
    from seed 100 + k on the harness table; per task ``label``, the task index and
    ``figures(stack, task_id, final)``, printed as a JSON line as it ends."""
    out = []
    for k in range(tasks):
        _, stack.goals = generate(stack.n, 100 + k, TABLE)
        task = stack.task()
        stack.submit(task)
        final = stack.wait_done(task["task_id"], timeout=timeout)
        out.append({**label, "task": k, **figures(stack, task["task_id"], final)})
        print(json.dumps(out[-1]), flush=True)
    return out


def compare(variants, objects, logs: Path, out: Path, run) -> list[dict]:
    """The benchmarks' comparison loop: ``logs`` emptied, then ``run(variant, n, logs)``
    for each object count and each variant in turn (its rows), all rows written to ``out``
    as JSON lines and returned."""
    if logs.exists():
        shutil.rmtree(logs)
    logs.mkdir(parents=True)
    rows: list[dict] = []
    for n in objects:
        for v in variants:
            rows += run(v, n, logs.resolve())
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("".join(json.dumps(r) + "\n" for r in rows))
    return rows

