"""Every key expression, prefixed by the robot id. GENERATED from the declaration in
``protocol/src/keys.rs`` (``protocol::keys::python_keys``) by
``cargo run -p protocol --example write_fixtures``: do not edit;
``protocol/tests/fixtures.rs`` fails when this file and the declaration differ."""

from __future__ import annotations

import re
from typing import Any

_ID = re.compile(r"^[A-Za-z0-9_-]+$")


class Keys:
    """Every key expression, prefixed by the robot id (as ``protocol::keys::Keys``)."""

    def __init__(self, robot: str):
        if not _ID.match(robot):
            raise ValueError(f"robot id {robot!r} must be ASCII letters, digits, - or _")
        self.robot = robot

    def _k(self, tail: str) -> str:
        return f"rearrange/{self.robot}/{tail}"

    #: query PlanRequest -> PlanReply, by the planner service
    plan_request = property(lambda s: s._k("planner/request"))
    #: topic PlanUpdate, by the planner service
    plan_updates = property(lambda s: s._k("planner/plans"))
    #: query PlanCancel -> PlanCancelAck, by the planner service
    plan_cancel = property(lambda s: s._k("planner/cancel"))
    #: liveliness tokens, by the planner service
    planner_alive = property(lambda s: s._k("planner/alive/**"))
    #: query PlanRequest -> PlanReply, by the planner service
    service_plan_request = property(lambda s: s._k("planner/service/*/request"))
    #: topic PlannerLoad, by the planner service
    planner_load = property(lambda s: s._k("planner/load/*"))
    #: query ActionGoal -> GoalAck, by the robot bridge
    action_goal = property(lambda s: s._k("robot/action/goal"))
    #: query CancelRequest -> CancelAck, by the robot bridge
    action_cancel = property(lambda s: s._k("robot/action/cancel"))
    #: topic ActionFeedback, by the robot bridge
    action_feedback = property(lambda s: s._k("robot/action/feedback"))
    #: topic ActionResult, by the robot bridge
    action_result = property(lambda s: s._k("robot/action/result"))
    #: query ObserveRequest -> Observation, by the robot bridge
    observe = property(lambda s: s._k("robot/observe"))
    #: query RobotStatusRequest -> RobotStatus, by the robot bridge
    robot_status = property(lambda s: s._k("robot/status"))
    #: topic Heartbeat, by the robot bridge
    robot_heartbeat = property(lambda s: s._k("robot/heartbeat"))
    #: topic Heartbeat, by the executor
    executor_heartbeat = property(lambda s: s._k("executor/heartbeat"))
    #: liveliness tokens, by the robot bridge
    robot_alive = property(lambda s: s._k("robot/alive/**"))
    #: query GroundTruthRequest -> GroundTruth, by the mock bridge
    ground_truth = property(lambda s: s._k("sim/ground_truth"))
    #: query OperatorCommand -> OperatorReply, by the executor
    operator_command = property(lambda s: s._k("executor/command"))
    #: query OperatorCommand -> OperatorReply, by the executor
    status_view = property(lambda s: s._k("executor/view"))
    #: topic Status, by the executor
    status = property(lambda s: s._k("executor/status"))
    #: topic Event, by the executor
    events = property(lambda s: s._k("executor/events"))
    #: liveliness tokens, by the executor
    executor_alive = property(lambda s: s._k("executor/alive/**"))

    @staticmethod
    def token(alive: str, session: Any) -> str:
        """The key ``session`` declares its liveliness token on, under pattern ``alive``."""
        return f"{alive.removesuffix('/**')}/{session.info.zid()}"
