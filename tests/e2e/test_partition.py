"""Partitions: the standalone router restarted, or stopped for a few seconds (a link cut),
in the middle of a task. Every process keeps its session and reconnects; the executor waits
(`waiting_for_robot` / `waiting_for_planner`) and carries on. `operator follow` notices an
executor that is gone for good, says so and exits non-zero. Ground truth checked throughout.

The outage itself is a fault of a chosen length (`OUTAGE_S`); readiness afterwards is by
liveliness, every wait bounded."""

from __future__ import annotations

import os
import signal
import subprocess
import time

from harness import BIN, Stack, events, wait_until
from test_e2e import check_success

# Long enough that the executor must notice, wherever in its cycle the cut falls: every
# exchange it may have in flight when the link goes times out within the outage (a plan
# request at the harness's planner timeout 0.3 s + `timeouts.plan_reply_margin_s` 3.0 s; a
# goal ack at `accept_s` 2.0 s sent up to `heartbeat_miss_s` 1.0 s into the cut, while the
# bridge still looks alive), and every later step checks the bridge first. A 2 s cut could
# fall inside one exchange whose reply then came in time (CI saw the task succeed with no
# wait). The zenoh lease (10 s) is longer, so the links stay open throughout.
OUTAGE_S = 4.0


def back_up(s: Stack) -> None:
    for key in (s.keys.executor_alive, s.keys.robot_alive, s.keys.planner_alive):
        wait_until(lambda k=key: s._alive(k), 30, f"liveliness of {key} after the outage")


def waited(s: Stack) -> list[str]:
    """The executor's own account (its log keeps what the cut network did not deliver): the
    waits it went through."""
    return [e["step"] for e in events(s.entries())
            if e["step"] in ("wait_for_robot", "wait_for_planner")]


def test_a_router_restart_mid_task_is_survived(tmp_path):
    with Stack(tmp_path, n=8, seed=31, router=True, time_scale=0.1) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 2, 120, "two placements")
        s.kill("router")
        time.sleep(OUTAGE_S)  # the outage (a fault), not a readiness wait
        s.restart("router")
        back_up(s)
        final = s.wait_done(task["task_id"], 120)
        check_success(s, final, s.truth())
        assert waited(s), "the executor waited out the outage"
        for name in ("executor", "bridge", "planner"):
            assert s.procs[name].poll() is None, f"{name} died with the router"


def test_a_link_cut_mid_task_is_survived(tmp_path):
    with Stack(tmp_path, n=8, seed=32, router=True, time_scale=0.1) as s:
        task = s.task()
        s.submit(task)
        s.wait_status(lambda st: st["done"] >= 2, 120, "two placements")
        router = s.procs["router"]
        os.kill(router.pid, signal.SIGSTOP)  # nothing passes, nothing is closed
        time.sleep(OUTAGE_S)
        os.kill(router.pid, signal.SIGCONT)
        back_up(s)
        final = s.wait_done(task["task_id"], 120)
        check_success(s, final, s.truth())
        assert waited(s), "the executor waited out the outage"


def test_operator_follow_says_when_the_executor_is_lost(tmp_path):
    with Stack(tmp_path, n=6, seed=33, router=True, time_scale=0.2) as s:
        task = s.task()
        s.submit(task)
        follow = subprocess.Popen(
            [str(BIN / "operator"), "--robot-id", s.robot_id, "--connect", s.endpoint,
             "--lost-after", "2", "follow"],
            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        s.wait_status(lambda st: st["done"] >= 1, 120, "a placement")
        t0 = time.monotonic()
        s.kill("executor")
        out, err = follow.communicate(timeout=30)
        took = time.monotonic() - t0
        assert follow.returncode == 3, (follow.returncode, out, err)
        assert "lost the executor" in err and "liveliness token is gone" in err, err
        assert took < 15, f"noticed after {took:.1f} s"
