//! Operator <-> executor: commands (a query, answered at once), status and events
//! (publications). Positions are in the world frame ([`crate::MAP_FRAME`]), named by each
//! message's [`Header`].

use crate::{Header, Pose2, Xy};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Query payload on `executor/command`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OperatorCommand {
    pub v: u32,
    /// Unique per command; a repeated id is answered again, not executed again.
    pub command_id: String,
    pub command: OpCommand,
}

/// What the operator asks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum OpCommand {
    /// Start a task (refused while another runs).
    Submit {
        task: Task,
    },
    /// Re-observe and replan after the current step.
    Replan,
    /// Stop after the current step, with nothing held.
    Pause,
    Resume,
    /// Stop safely: a held object is put down at a free spot first.
    Abort,
    /// Hold still where the robot is, an object in the gripper or not (state `stopped`),
    /// until `resume` (re-observe and replan) or `abort` (put down what is held). Not an
    /// emergency stop: the robot's run-stop is.
    Stop,
    /// Just answer with the status.
    Status,
}

impl OpCommand {
    pub fn name(&self) -> &'static str {
        match self {
            OpCommand::Submit { .. } => "submit",
            OpCommand::Replan => "replan",
            OpCommand::Pause => "pause",
            OpCommand::Resume => "resume",
            OpCommand::Abort => "abort",
            OpCommand::Stop => "stop",
            OpCommand::Status => "status",
        }
    }
}

/// A rearrangement task: where named objects must end up, in the world frame. Objects on
/// the table that the task does not name stay where they are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Task {
    pub task_id: String,
    /// The frame of the goals: [`crate::MAP_FRAME`].
    pub header: Header,
    pub goals: Vec<ObjectGoal>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ObjectGoal {
    pub name: String,
    pub position: Xy,
}

/// Reply to an `OperatorCommand`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct OperatorReply {
    pub v: u32,
    pub command_id: String,
    pub accepted: bool,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reason: Option<String>,
    pub status: Status,
}

/// Executor state.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum State {
    Idle,
    Observing,
    Planning,
    Executing,
    /// Paused by the operator, nothing held.
    Paused,
    /// Stopped by the operator where it was, holding what it held.
    Stopped,
    /// The robot bridge is gone; waiting for it to come back.
    WaitingForRobot,
    /// The planner service is unreachable; waiting for it (or falling back).
    WaitingForPlanner,
    Succeeded,
    Failed,
    Aborted,
}

impl State {
    pub fn is_terminal(self) -> bool {
        matches!(self, State::Succeeded | State::Failed | State::Aborted)
    }
}

/// Publication on `executor/status` (and in every `OperatorReply`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Status {
    pub v: u32,
    /// Per executor session, strictly increasing.
    pub seq: u64,
    /// The frame of the positions below ([`crate::MAP_FRAME`]).
    pub header: Header,
    pub task_id: Option<String>,
    pub state: State,
    /// `object: pick -> place` of the action under way.
    pub current_action: Option<CurrentAction>,
    /// Actions of the current plan done / in the plan.
    pub done: usize,
    pub total: usize,
    pub replans: u32,
    pub faults_recovered: u32,
    /// Objects not at their goal when the task ended, with why.
    pub not_at_goal: Vec<NotAtGoal>,
    pub message: String,
    /// The robot goal in flight and how far it is, from the bridge's feedback.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub progress: Option<GoalProgress>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub metrics: Option<Metrics>,
    /// Which planner produced the plan in use: `service <algorithm>` (the planner service)
    /// or `fallback <algorithm>` (the executor's in-process fallback).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub planner: Option<String>,
    /// The plan still to run while a plan executes: what a viewer draws ahead of the robot.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan: Option<PlanAhead>,
    /// Where the executor believes each object of the scene is while a plan executes, as
    /// the action under way starts: the round's observation with the actions done since
    /// applied. Set beside `plan`; what each look saw is on the wire as it is.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub believed: Option<Vec<ObjectAt>>,
}

/// The actions of the plan in use not yet done, the one under way first, in the world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanAhead {
    /// As in `current_action`.
    pub plan_id: u64,
    /// The cost of the actions listed (planner units), by the plan's own cost model, from
    /// where the plan has the robot before the first of them.
    pub remaining_cost: f64,
    pub actions: Vec<PlannedAction>,
}

/// One pick-and-place of a plan, world frame.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlannedAction {
    pub object: String,
    pub pick: Xy,
    pub place: Xy,
}

/// An object and where it is (world frame).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct ObjectAt {
    pub name: String,
    pub position: Xy,
}

/// The bridge's latest feedback on the goal in flight.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct GoalProgress {
    pub goal_id: u64,
    /// `navigate`, `pick` or `place`.
    pub kind: String,
    /// The bridge's phase name (`navigating`, `descend`, ...).
    pub phase: String,
    /// 0..1 within the goal.
    pub fraction: f64,
    /// Where the base is.
    pub robot: Pose2,
}

/// Counts and measures of the task so far.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Metrics {
    /// Seconds since the task started.
    pub elapsed_s: f64,
    /// Robot goals sent, and how many of them failed.
    pub goals_sent: u64,
    pub goals_failed: u64,
    /// The failed goals by kind and cause, `<kind>.<cause>` (`pick.grasp_missed`,
    /// `navigate.timeout`, `place.preempted`, ...): what the retries and recoveries were for.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub failed_by: BTreeMap<String, u64>,
    /// The cost of the plan in use (planner units), if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_cost: Option<f64>,
    /// The cost of the task's first plan (planner units).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub first_plan_cost: Option<f64>,
    /// Eq. A.1 over the pick-and-place actions the robot carried out in this task (planner
    /// units), each from where the one before it ended (a round's first from where the
    /// robot stood when it was planned).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub executed_cost: Option<f64>,
    /// Seconds the robot stood waiting for a plan in this task.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub plan_wait_s: Option<f64>,
    /// Seconds this task spent in each kind of robot step: `observe` (every look, its
    /// retries included) and each goal kind sent (`navigate`, `pick`, `place`). With
    /// `plan_wait_s` they account for the task's time but the executor's own work.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub step_s: BTreeMap<String, f64>,
    /// Metres the base walked in this task by the mobile model (from each drive's start
    /// to where it arrived, along the table's perimeter, the shorter way round).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub base_walk_m: Option<f64>,
    /// How often each recovery and perception rule fired in this task, by rule name
    /// (`grasp.turned`, `perception.held_over`, ...; docs/PROTOCOL.md lists them).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub counts: BTreeMap<String, u64>,
}

impl Status {
    /// The status of an executor with no task.
    pub fn idle() -> Self {
        Self {
            v: crate::VERSION,
            seq: 0,
            header: Header::map(),
            task_id: None,
            state: State::Idle,
            current_action: None,
            done: 0,
            total: 0,
            replans: 0,
            faults_recovered: 0,
            not_at_goal: vec![],
            message: "idle".into(),
            progress: None,
            metrics: None,
            planner: None,
            plan: None,
            believed: None,
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct CurrentAction {
    pub plan_id: u64,
    pub index: usize,
    pub object: String,
    pub pick: Xy,
    pub place: Xy,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct NotAtGoal {
    pub name: String,
    /// Where it is (last observed), `None` if not seen or held.
    pub position: Option<Xy>,
    pub reason: String,
}

/// Publication on `executor/events`: one per step start and end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub v: u32,
    pub seq: u64,
    /// Seconds since the executor started.
    pub t: f64,
    /// The frame of `data`'s pose and position ([`crate::MAP_FRAME`]); `stamp` equals `t`.
    pub header: Header,
    pub task_id: Option<String>,
    pub step: EventStep,
    pub phase: EventPhase,
    /// Object concerned, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    /// Human text.
    pub detail: String,
    /// The same facts typed, for programs: every field optional.
    #[serde(default, skip_serializing_if = "EventData::is_empty")]
    pub data: EventData,
}

/// Typed facts of an [`Event`] beside its human text.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct EventData {
    /// The robot goal the event is about.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub goal_id: Option<u64>,
    /// 1-based attempt of a retried step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub attempt: Option<u32>,
    /// A base pose: a navigation's goal when started, where the base is when it ended.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pose: Option<Pose2>,
    /// A pick or place position.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub position: Option<Xy>,
    /// A plan's cost (planner units) and length.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cost: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub actions: Option<usize>,
}

impl EventData {
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }
}

/// The step an event is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum EventStep {
    Task,
    Observe,
    Plan,
    Navigate,
    Pick,
    Place,
    PutDown,
    Pause,
    Stop,
    /// A task taken up again (after a stop, or by a restarted executor).
    Resume,
    WaitForRobot,
    WaitForPlanner,
}

impl EventStep {
    /// The name on the wire.
    pub fn name(self) -> &'static str {
        match self {
            Self::Task => "task",
            Self::Observe => "observe",
            Self::Plan => "plan",
            Self::Navigate => "navigate",
            Self::Pick => "pick",
            Self::Place => "place",
            Self::PutDown => "put_down",
            Self::Pause => "pause",
            Self::Stop => "stop",
            Self::Resume => "resume",
            Self::WaitForRobot => "wait_for_robot",
            Self::WaitForPlanner => "wait_for_planner",
        }
    }
}

impl std::fmt::Display for EventStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "phase", rename_all = "snake_case", deny_unknown_fields)]
pub enum EventPhase {
    Started,
    Succeeded,
    Failed { reason: String },
}
