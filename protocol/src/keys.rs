//! Every key expression, built in one place from the robot id: `rearrange/<robot>/...`.

/// Key expressions for one robot.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    robot: String,
}

/// Why a robot id cannot be used in key expressions.
#[derive(Debug, thiserror::Error, Clone, PartialEq, Eq)]
#[error("robot id `{0}` must be non-empty ASCII letters, digits, `-` or `_`")]
pub struct BadRobotId(pub String);

impl Keys {
    pub fn new(robot: &str) -> Result<Self, BadRobotId> {
        let ok = !robot.is_empty()
            && robot
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
        if !ok {
            return Err(BadRobotId(robot.into()));
        }
        Ok(Self {
            robot: robot.into(),
        })
    }

    pub fn robot_id(&self) -> &str {
        &self.robot
    }

    fn k(&self, tail: &str) -> String {
        format!("rearrange/{}/{tail}", self.robot)
    }

    /// Queryable (planner service): `PlanRequest` -> `PlanReply`.
    pub fn plan_request(&self) -> String {
        self.k("planner/request")
    }
    /// Publication (planner service): `PlanUpdate`, every improvement and every final plan.
    pub fn plan_updates(&self) -> String {
        self.k("planner/plans")
    }
    /// Queryable (planner service): `PlanCancel` -> `PlanCancelAck`.
    pub fn plan_cancel(&self) -> String {
        self.k("planner/cancel")
    }
    /// Liveliness tokens of the planner service (followers subscribe or query this; a
    /// service declares [`Keys::token`] of it).
    pub fn planner_alive(&self) -> String {
        self.k("planner/alive/**")
    }

    /// Queryable (robot bridge): `ActionGoal` -> `GoalAck`.
    pub fn action_goal(&self) -> String {
        self.k("robot/action/goal")
    }
    /// Queryable (robot bridge): `CancelRequest` -> `CancelAck`.
    pub fn action_cancel(&self) -> String {
        self.k("robot/action/cancel")
    }
    /// Publication (robot bridge): `ActionFeedback`.
    pub fn action_feedback(&self) -> String {
        self.k("robot/action/feedback")
    }
    /// Publication (robot bridge): `ActionResult`.
    pub fn action_result(&self) -> String {
        self.k("robot/action/result")
    }
    /// Queryable (perception bridge): `ObserveRequest` -> `Observation`.
    pub fn observe(&self) -> String {
        self.k("robot/observe")
    }
    /// Queryable (robot bridge): `RobotStatusRequest` -> `RobotStatus`: what the bridge is
    /// doing, and its last result again.
    pub fn robot_status(&self) -> String {
        self.k("robot/status")
    }
    /// Publication (robot bridge): `Heartbeat` every [`crate::HEARTBEAT_PERIOD_S`].
    pub fn robot_heartbeat(&self) -> String {
        self.k("robot/heartbeat")
    }
    /// Publication (executor): `Heartbeat` every [`crate::HEARTBEAT_PERIOD_S`].
    pub fn executor_heartbeat(&self) -> String {
        self.k("executor/heartbeat")
    }
    /// Liveliness tokens of the robot bridge (see [`Keys::token`]).
    pub fn robot_alive(&self) -> String {
        self.k("robot/alive/**")
    }
    /// Queryable (mock bridge only, for tests): `GroundTruthRequest` -> `GroundTruth`.
    pub fn ground_truth(&self) -> String {
        self.k("sim/ground_truth")
    }

    /// Queryable (executor): `OperatorCommand` -> `OperatorReply`.
    pub fn operator_command(&self) -> String {
        self.k("executor/command")
    }
    /// Queryable (executor), read-only: `OperatorCommand` -> `OperatorReply`, answering
    /// `status` and refusing every other command. Its own key so that the router's access
    /// control can let viewers read the status without letting them command
    /// (`config/secure/`).
    pub fn status_view(&self) -> String {
        self.k("executor/view")
    }
    /// Publication (executor): `Status`.
    pub fn status(&self) -> String {
        self.k("executor/status")
    }
    /// Publication (executor): `Event`.
    pub fn events(&self) -> String {
        self.k("executor/events")
    }
    /// Liveliness tokens of the executor (see [`Keys::token`]).
    pub fn executor_alive(&self) -> String {
        self.k("executor/alive/**")
    }

    /// The key one session declares its liveliness token on: `<role>/alive/<instance>`
    /// under one of the `*_alive` patterns above, `instance` its Zenoh session id. Each
    /// session's token is its own key, so followers see every instance appear and go
    /// (Zenoh merges tokens on one key: a restarted peer's new token would otherwise go
    /// unseen while the old one lingers).
    pub fn token(alive: &str, instance: &str) -> String {
        format!("{}/{instance}", alive.trim_end_matches("/**"))
    }

    /// Every key above, for documentation and tests.
    pub fn all(&self) -> Vec<String> {
        vec![
            self.plan_request(),
            self.plan_updates(),
            self.plan_cancel(),
            self.planner_alive(),
            self.action_goal(),
            self.action_cancel(),
            self.action_feedback(),
            self.action_result(),
            self.observe(),
            self.robot_status(),
            self.robot_heartbeat(),
            self.executor_heartbeat(),
            self.robot_alive(),
            self.ground_truth(),
            self.operator_command(),
            self.status_view(),
            self.status(),
            self.events(),
            self.executor_alive(),
        ]
    }
}
