"""A fleet on one router (#31): four executors with four mock robots and two planner
services, each service serving every robot (`planner serve --robot-id` repeated). Every task
ends with every object at its goal; one planner service killed with SIGKILL in the middle of
planning a robot's request loses no task: that request ends unanswered, the executor notices
and its retry reaches the other service. Readiness by liveliness; every wait bounded."""

from __future__ import annotations

import signal
import subprocess

from harness import (
    BIN,
    Stack,
    assert_at_goals,
    assert_conserved,
    end_processes,
    events,
    wait_until,
)

ROBOTS = 4


def test_four_robots_two_services_one_killed_loses_no_task(tmp_path):
    endpoint = f"unixsock-stream/{tmp_path / 'fleet.sock'}"
    router_log = open(tmp_path / "router.log", "a")
    procs = [subprocess.Popen([str(BIN / "router"), "--listen", endpoint, "--id", "fleet"],
                              stdout=router_log, stderr=subprocess.STDOUT)]
    stacks: list[Stack] = []
    try:
        wait_until(lambda: " up on " in (tmp_path / "router.log").read_text(), 30,
                   "the router to listen")
        for i in range(ROBOTS):
            s = Stack(tmp_path / f"robot-{i}", n=6, seed=40 + i, planner=None,
                      endpoint=endpoint, time_scale=0.05,
                      planning_mode="wait" if i == 0 else None,
                      planner_timeout=3.0 if i == 0 else 0.3,
                      # MCTS spends its whole budget (STRAP may prove a plan optimal early).
                      algorithm="mcts" if i == 0 else "strap")
            stacks.append(s.start())
        ids = [a for s in stacks for a in ("--robot-id", s.robot_id)]
        for k in range(2):
            out = open(tmp_path / f"planner-{k}.log", "a")
            procs.append(subprocess.Popen(
                [str(BIN / "planner"), "serve", *ids, "--connect", endpoint],
                stdout=out, stderr=subprocess.STDOUT))
        for s in stacks:
            # Two services, each with its own token under every robot's key.
            wait_until(lambda s=s: sum(r.ok is not None for r in s.session.liveliness().get(
                s.keys.planner_alive, timeout=0.5)) >= 2, 30, f"two planners for {s.robot_id}")
        logs = [tmp_path / f"planner-{k}.log" for k in range(2)]

        def said(k: int, what: str) -> bool:
            return what in logs[k].read_text()

        # Robot 0 plans in `wait` mode with MCTS for 3 s: its first request is long enough
        # to be killed in the middle of.
        first = stacks[0]
        tasks = []
        for s in stacks:
            t = s.task()
            s.submit(t)
            tasks.append(t)
        planning = f"{first.robot_id} {tasks[0]['task_id']}/plan-1 planning"
        wait_until(lambda: said(0, planning) or said(1, planning), 60, "robot 0's request")
        k = 0 if said(0, planning) else 1
        procs[1 + k].send_signal(signal.SIGKILL)
        procs[1 + k].wait(timeout=10)
        survivor = 1 - k
        for s, t in zip(stacks, tasks, strict=True):
            final = s.wait_done(t["task_id"], timeout=240)
            assert final["state"] == "succeeded", (s.robot_id, final)
            truth = s.truth()
            assert_conserved(truth, s.goals)
            assert_at_goals(truth, s.goals)
        # Robot 0's request died with the service: the executor saw no answer, and its
        # retry was planned by the survivor.
        failed = [e for e in events(first.entries()) if e["step"] == "plan"
                  and e["phase"] == {"phase": "failed", "reason": "planner_unavailable"}]
        assert failed, "the killed service's request was not noticed as lost"
        assert said(survivor, f"{first.robot_id} {tasks[0]['task_id']}/plan-1 ->")
    finally:
        for s in stacks:
            s.stop()
        end_processes(procs)
