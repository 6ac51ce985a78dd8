//! Executor <-> planner service. Problems and plans are the planner's own JSON formats
//! (README, "Formats"), in planner units: [`Instance`], [`Plan`] and [`Action`] from
//! [`rearrange_types`], in the table frame ([`crate::TABLE_FRAME`]).
//!
//! A request may carry a warm start (a previous plan: the service never answers worse than
//! it when it is valid for the problem) and may be cancelled on `planner/cancel`: the
//! service stops the search and answers at once with the best plan so far, or `cancelled`.

use crate::{Header, VERSION};
use rearrange_types::{Action, Instance, Plan};
use serde::{Deserialize, Serialize};

/// Query payload on `planner/request` (executor -> planner service).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanRequest {
    pub v: u32,
    /// Echoed in the reply and in every `PlanUpdate` of this request.
    pub request_id: String,
    /// [`crate::TABLE_FRAME`].
    pub header: Header,
    pub problem: Instance,
    pub algorithm: String,
    /// Wall-clock budget (s).
    pub timeout_s: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub iterations: Option<u64>,
    pub seed: u64,
    /// A plan to start from (typically the rest of the previous plan). Used only if it is
    /// valid for `problem`; the answer is then never costlier than it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub warm_start: Option<Plan>,
}

/// Query payload on `planner/cancel`: stop planning request `request_id`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanCancel {
    pub v: u32,
    pub request_id: String,
}

/// Reply on `planner/cancel`: `cancelled` is false when the request was not being planned
/// (already answered, or never seen). A cancelled request is still answered on
/// `planner/request`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanCancelAck {
    pub v: u32,
    pub request_id: String,
    pub cancelled: bool,
}

/// Why the planner service produced no plan.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum PlanErrorKind {
    /// The request itself did not decode (malformed JSON, wrong version, bad fields).
    BadRequest,
    /// The problem was refused (NaN, overlaps, off-table objects, ...).
    InvalidProblem,
    /// Unknown algorithm or bad planner options.
    InvalidOption,
    /// The budget ran out before any plan.
    NoPlan,
    /// The planner proved there is none within its search space.
    Infeasible,
    /// Cancelled on `planner/cancel` before any plan was found.
    Cancelled,
}

impl PlanErrorKind {
    /// The name on the wire.
    pub fn name(self) -> &'static str {
        match self {
            Self::BadRequest => "bad_request",
            Self::InvalidProblem => "invalid_problem",
            Self::InvalidOption => "invalid_option",
            Self::NoPlan => "no_plan",
            Self::Infeasible => "infeasible",
            Self::Cancelled => "cancelled",
        }
    }
}

/// Reply payload on `planner/request`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanReply {
    pub v: u32,
    /// The request's id; empty when the request did not decode far enough to have one.
    pub request_id: String,
    /// [`crate::TABLE_FRAME`].
    pub header: Header,
    pub result: PlanResult,
}

/// A plan or a typed error.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(tag = "status", rename_all = "snake_case", deny_unknown_fields)]
pub enum PlanResult {
    Solved {
        plan: Plan,
    },
    Error {
        kind: PlanErrorKind,
        message: String,
    },
}

/// Publication on `planner/plans`: each anytime improvement and each final plan.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlanUpdate {
    pub v: u32,
    /// Per planner-service session, strictly increasing.
    pub seq: u64,
    pub request_id: String,
    /// [`crate::TABLE_FRAME`].
    pub header: Header,
    pub cost: f64,
    pub elapsed_s: f64,
    /// `true` for the plan the reply carries (after refinement).
    #[serde(rename = "final")]
    pub is_final: bool,
    pub actions: Vec<Action>,
}

/// Publication on `planner/load/<service>`: how busy one planner service is, on every
/// change and every [`LOAD_PERIOD_S`]. Executors that take any service send each request to
/// the least loaded live one (`docs/PROTOCOL.md`, "Several services").
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PlannerLoad {
    pub v: u32,
    /// Per planner-service session, strictly increasing.
    pub seq: u64,
    /// The service's name (`planner serve --name`): its own request key is
    /// `planner/service/<service>/request`.
    pub service: String,
    /// The Zenoh session id of its liveliness token under `planner/alive`: the service is
    /// live while that token is.
    pub session: String,
    /// Searches running now, over every robot id the process serves.
    pub running: u32,
    /// Requests admitted and waiting for a worker.
    pub waiting: u32,
    /// How many searches the process runs at once without slowing each other: its workers
    /// over every robot id it serves, at most its cores.
    pub capacity: u32,
    /// The period of these publications when nothing changes (s).
    pub period_s: f64,
}

/// How often a planner service says its load when it does not change (s).
pub const LOAD_PERIOD_S: f64 = 1.0;

impl PlanReply {
    pub fn error(request_id: &str, kind: PlanErrorKind, message: impl Into<String>) -> Self {
        Self {
            v: VERSION,
            request_id: request_id.into(),
            header: Header::table(),
            result: PlanResult::Error {
                kind,
                message: message.into(),
            },
        }
    }
}
