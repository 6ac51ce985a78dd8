"""A fleet on one router (#31): four executors with four mock robots and two planner
services, each service serving every robot (`planner serve --robot-id` repeated). Every task
ends with every object at its goal; one planner service killed with SIGKILL in the middle of
planning a robot's request loses no task: that request ends unanswered, the executor notices
and its retry reaches the other service. An executor pinned to a service asks only it; one
that takes any sends a request away from a busy service. Readiness by liveliness; every wait
bounded."""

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
    procs: list = []
    stacks: list[Stack] = []
    try:
        _fleet(tmp_path, [
            dict(n=6, seed=40 + i,
                 planning_mode="wait" if i == 0 else None,
                 planner_timeout=3.0 if i == 0 else 0.3,
                 # MCTS spends its whole budget (STRAP may prove a plan optimal early).
                 algorithm="mcts" if i == 0 else "strap")
            for i in range(ROBOTS)], procs, stacks)
        logs = [tmp_path / f"plan-{k}.log" for k in range(2)]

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
        _finish(stacks, tasks)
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


def _finish(stacks: list[Stack], tasks: list[dict]) -> list[dict]:
    """Waits for each stack's task; each must succeed with every object at its goal in the
    mock's truth. Returns the final statuses."""
    finals = []
    for s, t in zip(stacks, tasks, strict=True):
        final = s.wait_done(t["task_id"], timeout=240)
        assert final["state"] == "succeeded", (s.robot_id, final)
        truth = s.truth()
        assert_conserved(truth, s.goals)
        assert_at_goals(truth, s.goals)
        finals.append(final)
    return finals


def _fleet(tmp_path, robots: list[dict], procs: list, stacks: list[Stack]) -> None:
    """A router, one stack per entry of ``robots`` (Stack's arguments) on it, and two planner
    services named plan-0 and plan-1 serving every robot, up for each (two tokens). What it
    starts goes into ``procs`` (router, plan-0, plan-1) and ``stacks`` as it starts, so the
    caller stops it all whatever happens."""
    endpoint = f"unixsock-stream/{tmp_path / 'fleet.sock'}"
    router_log = open(tmp_path / "router.log", "a")
    procs.append(subprocess.Popen([str(BIN / "router"), "--listen", endpoint, "--id", "fleet"],
                                  stdout=router_log, stderr=subprocess.STDOUT))
    wait_until(lambda: " up on " in (tmp_path / "router.log").read_text(), 30,
               "the router to listen")
    for i, kw in enumerate(robots):
        stacks.append(Stack(tmp_path / f"robot-{i}", planner=None, endpoint=endpoint,
                            time_scale=0.05, **kw).start())
    ids = [a for s in stacks for a in ("--robot-id", s.robot_id)]
    for k in range(2):
        out = open(tmp_path / f"plan-{k}.log", "a")
        procs.append(subprocess.Popen(
            [str(BIN / "planner"), "serve", *ids, "--connect", endpoint, "--name", f"plan-{k}"],
            stdout=out, stderr=subprocess.STDOUT))
    for s in stacks:
        wait_until(lambda s=s: sum(r.ok is not None for r in s.session.liveliness().get(
            s.keys.planner_alive, timeout=0.5)) >= 2, 30, f"two planners for {s.robot_id}")


def test_a_pinned_robot_asks_only_its_service_and_a_busy_service_is_passed_over(tmp_path):
    """Robot fleet-p is pinned to plan-0 and plans with MCTS for 3 s a round (`wait` mode), so
    plan-0 is busy while it plans. Robot fleet-a takes any service: idle, it prefers plan-0
    (the executor's unit test `robot_fleet_a_prefers_plan_0_when_both_are_idle`), so each of
    its requests planned by plan-1 went there because plan-0 said it was busy."""
    procs: list = []
    stacks: list[Stack] = []
    try:
        _fleet(tmp_path, [
            dict(n=4, seed=50, robot_id="fleet-p", planner_service="plan-0",
                 planning_mode="wait", planner_timeout=3.0, algorithm="mcts"),
            dict(n=6, seed=51, robot_id="fleet-a"),
        ], procs, stacks)
        tasks = []
        for s in stacks:
            t = s.task()
            s.submit(t)
            tasks.append(t)
        finals = _finish(stacks, tasks)
        logs = [(tmp_path / f"plan-{k}.log").read_text() for k in range(2)]

        def planned(k: int, robot: str) -> int:
            return sum(1 for line in logs[k].splitlines()
                       if line.startswith(f"planner: {robot} ") and line.endswith(" s)"))

        pinned, anyone = planned(0, "fleet-p"), [planned(k, "fleet-a") for k in range(2)]
        assert pinned >= 1 and planned(1, "fleet-p") == 0, (pinned, planned(1, "fleet-p"))
        assert anyone[1] >= 1, f"fleet-a's requests by service: {anyone}"
        # The status names the service that made the plan in use.
        assert finals[0]["planner"] == "service mcts on plan-0", finals[0]
    finally:
        for s in stacks:
            s.stop()
        end_processes(procs)
