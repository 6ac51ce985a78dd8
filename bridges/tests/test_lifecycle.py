"""How a bridge process stops (``rearrange_bridges.lifecycle``), and the hang it replaced.

The hang: the mock bridge slept through SIGTERM in the e2e suite's teardown (its log ended at
the dead-man's line). Its SIGTERM handler set a ``threading.Event`` the main thread was
waiting on; a handler runs in the main thread between bytecodes, and when the signal landed
while the main thread held that Event's internal lock (inside ``Event.wait``), the handler
waited forever for a lock its own thread held. ``test_..._deadlocks_the_old_way`` makes that
moment deterministic (the main thread holds the lock when the signal comes); the tests after
it put the shipped code through the same moment, and the real mock through the sequence the
suite saw (a goal running, the executor's token gone, the dead-man, SIGTERM), many times.
"""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import time
import uuid

import pytest
import zenoh
from rearrange_bridges import lifecycle
from rearrange_bridges import protocol as P
from rearrange_bridges.world import Table

#: How long a process may take to exit after its first stop signal in these tests: the
#: shipped bound plus interpreter start-up slack on a loaded machine.
EXIT_BOUND_S = lifecycle.EXIT_WITHIN_S + 3.0


def run_script(body: str, timeout: float) -> subprocess.CompletedProcess | None:
    """Runs ``body`` in a fresh interpreter; None if it had not exited within ``timeout``
    (it is killed then)."""
    p = subprocess.Popen([sys.executable, "-c", textwrap.dedent(body)],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        out, err = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        p.communicate(timeout=10)
        return None
    return subprocess.CompletedProcess(p.args, p.returncode, out, err)


def test_a_handler_that_sets_an_event_deadlocks_the_old_way():
    # The old __main__: a handler setting the Event the main thread waits on. The signal
    # lands while the main thread holds the Event's lock, as it does for a moment inside
    # every Event.wait: the handler runs in that thread and waits for that lock.
    r = run_script("""
        import os, signal, threading, time
        stop = threading.Event()
        signal.signal(signal.SIGTERM, lambda *_: stop.set())
        with stop._cond:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)  # the handler runs here, in this thread
        print("exited")
        """, timeout=3.0)
    assert r is None, "the old pattern survived the signal inside Event.wait's lock"


def test_a_stop_signal_while_the_main_thread_holds_a_lock_is_taken_and_the_close_runs():
    # The same moment with the shipped code: the signal waits (blocked) until the main thread
    # takes it, so nothing runs while the lock is held, and the close can take the lock.
    r = run_script("""
        import os, signal, threading, time
        from rearrange_bridges import lifecycle
        lifecycle.hold_stop_signals()
        lock = threading.Lock()
        with lock:
            os.kill(os.getpid(), signal.SIGTERM)
            time.sleep(0.2)
        def close():
            with lock:
                print("closing ran", flush=True)
        lifecycle.serve_until_stopped(close, "t")
        """, timeout=EXIT_BOUND_S)
    assert r is not None, "did not exit"
    assert r.returncode == 0, r
    assert "closing ran" in r.stdout, r
    assert "t: SIGTERM: closing" in r.stderr and "t: closed" in r.stderr, r.stderr


def test_a_close_that_hangs_is_abandoned_after_the_bound():
    t0 = time.monotonic()
    r = run_script("""
        import os, signal, threading
        from rearrange_bridges import lifecycle
        lifecycle.hold_stop_signals()
        threading.Timer(0.1, lambda: os.kill(os.getpid(), signal.SIGTERM)).start()
        lifecycle.serve_until_stopped(threading.Event().wait, "t", exit_within_s=0.5)
        """, timeout=EXIT_BOUND_S)
    took = time.monotonic() - t0
    assert r is not None, "did not exit"
    assert r.returncode == 0 and "closing took longer than 0.5 s; exiting" in r.stderr, r
    assert took >= 0.5, took


def test_a_second_signal_exits_at_once_while_closing():
    r = run_script("""
        import os, signal, threading
        from rearrange_bridges import lifecycle
        lifecycle.hold_stop_signals()
        def twice():
            os.kill(os.getpid(), signal.SIGINT)
            threading.Timer(0.2, lambda: os.kill(os.getpid(), signal.SIGTERM)).start()
        threading.Timer(0.1, twice).start()
        lifecycle.serve_until_stopped(threading.Event().wait, "t", exit_within_s=60)
        """, timeout=EXIT_BOUND_S)
    assert r is not None, "did not exit"
    assert "t: SIGINT: closing" in r.stderr and "a second SIGTERM: exiting now" in r.stderr, r


def test_serving_without_holding_the_signals_is_refused():
    r = run_script("""
        from rearrange_bridges import lifecycle
        try:
            lifecycle.serve_until_stopped(lambda: None, "t")
        except RuntimeError as e:
            print(e)
        """, timeout=EXIT_BOUND_S)
    assert r is not None and "stop signals are not held" in r.stdout, r


@pytest.mark.parametrize("round_", range(8))
def test_the_mock_exits_on_sigterm_after_its_dead_man_fired(tmp_path, round_):
    """The sequence the e2e suite saw hang, as a test drives it: a goal running, the
    executor's token gone, the dead-man cancelling, then SIGTERM at once. Eight rounds."""
    robot_id = "life-" + uuid.uuid4().hex[:8]
    keys = P.Keys(robot_id)
    ep = f"unixsock-stream/{tmp_path / 'z.sock'}"
    router = zenoh.open(P.zenoh_config(listen=[ep], mode="router"))
    alive = router.liveliness().declare_subscriber(keys.robot_alive, history=True)
    scene = tmp_path / "scene.json"
    scene.write_text(json.dumps({"table": Table().__dict__, "radius": 0.04,
                                 "objects": {"a": [0.3, 0.2]},
                                 "robot": {"x": 0.6, "y": -0.35, "yaw": 1.5707963}}))
    log = tmp_path / "mock.log"
    mock = subprocess.Popen([sys.executable, "-m", "rearrange_bridges", "mock", "--scene",
                             str(scene), "--robot-id", robot_id, "--connect", ep,
                             "--time-scale", "1.0", "--deadman-s", "0.3"],
                            stdout=open(log, "w"), stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 20
        while alive.try_recv() is None:
            assert time.monotonic() < deadline, "the mock's token in time"
            assert mock.poll() is None, log.read_text()
            time.sleep(0.01)
        token = router.liveliness().declare_token(P.Keys.token(keys.executor_alive, router))
        goal = {"v": P.VERSION, "goal_id": 1, "task_id": "t", "header": P.header(),
                "deadline_s": 60.0,
                "command": {"kind": "navigate", "pose": {"x": 1.5, "y": 0.5, "yaw": 0.0}}}
        acks = [json.loads(bytes(r.ok.payload.to_bytes()))
                for r in router.get(keys.action_goal, payload=P.encode(goal), timeout=10)
                if r.ok is not None]
        assert acks and acks[0]["accepted"], acks
        deadline = time.monotonic() + 20
        while "executor up" not in log.read_text():
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.01)
        token.undeclare()
        deadline = time.monotonic() + 20
        while "dead-man" not in log.read_text():
            assert time.monotonic() < deadline, log.read_text()
            time.sleep(0.01)
        t0 = time.monotonic()
        mock.terminate()
        try:
            mock.wait(timeout=EXIT_BOUND_S)
        except subprocess.TimeoutExpired:
            raise AssertionError(f"the mock slept through SIGTERM: {log.read_text()}") from None
        assert mock.returncode == 0, log.read_text()
        assert time.monotonic() - t0 < EXIT_BOUND_S
        assert "mock-fetch: SIGTERM: closing" in log.read_text()
    finally:
        if mock.poll() is None:
            mock.kill()
            mock.wait(timeout=10)
        router.close()
