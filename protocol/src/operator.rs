//! Operator <-> executor: commands (a query, answered at once), status and events
//! (publications).

use crate::Xy;
use serde::{Deserialize, Serialize};

/// Query payload on `executor/command`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OperatorCommand {
    pub v: u32,
    /// Unique per command; a repeated id is answered again, not executed again.
    pub command_id: String,
    pub command: OpCommand,
}

/// What the operator asks.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
            OpCommand::Status => "status",
        }
    }
}

/// A rearrangement task: where named objects must end up, in the world frame. Objects on
/// the table that the task does not name stay where they are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Task {
    pub task_id: String,
    pub goals: Vec<ObjectGoal>,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectGoal {
    pub name: String,
    pub position: Xy,
}

/// Reply to an `OperatorCommand`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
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
#[serde(rename_all = "snake_case")]
pub enum State {
    Idle,
    Observing,
    Planning,
    Executing,
    /// Paused by the operator, nothing held.
    Paused,
    /// The robot bridge is gone; waiting for it to come back.
    WaitingForRobot,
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
#[serde(deny_unknown_fields)]
pub struct Status {
    pub v: u32,
    /// Per executor session, strictly increasing.
    pub seq: u64,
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
}

impl Status {
    /// The status of an executor with no task.
    pub fn idle() -> Self {
        Self {
            v: crate::VERSION,
            seq: 0,
            task_id: None,
            state: State::Idle,
            current_action: None,
            done: 0,
            total: 0,
            replans: 0,
            faults_recovered: 0,
            not_at_goal: vec![],
            message: "idle".into(),
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentAction {
    pub plan_id: u64,
    pub index: usize,
    pub object: String,
    pub pick: Xy,
    pub place: Xy,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NotAtGoal {
    pub name: String,
    /// Where it is (last observed), `None` if not seen or held.
    pub position: Option<Xy>,
    pub reason: String,
}

/// Publication on `executor/events`: one per step start and end.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    pub v: u32,
    pub seq: u64,
    /// Seconds since the executor started.
    pub t: f64,
    pub task_id: Option<String>,
    pub step: EventStep,
    pub phase: EventPhase,
    /// Object concerned, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<String>,
    pub detail: String,
}

/// The step an event is about.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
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
    WaitForRobot,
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
            Self::WaitForRobot => "wait_for_robot",
        }
    }
}

impl std::fmt::Display for EventStep {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "phase", rename_all = "snake_case", deny_unknown_fields)]
pub enum EventPhase {
    Started,
    Succeeded,
    Failed { reason: String },
}
