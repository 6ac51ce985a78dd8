//! Why a step failed, typed: the recovery logic and the tests match on these, and each has
//! exactly one name on the wire (the `reason` of a failed event).

use crate::capabilities::RobotError;
use protocol::operator::EventPhase;
use protocol::planning::PlanErrorKind;
use protocol::robot::Failure;

/// A failed step's reason.
#[derive(Clone, Debug, PartialEq)]
pub enum Reason {
    /// The robot reported a typed failure.
    Robot(Failure),
    /// The bridge refused the command.
    Rejected,
    /// No result in time.
    Timeout,
    /// The bridge disappeared.
    Unavailable,
    /// The bridge speaks another protocol version.
    Incompatible,
    /// An operator command cancelled the goal.
    Preempted,
    /// An observation failed.
    Perception,
    /// An object is not where the plan expects it.
    ObjectMoved,
    /// A known object is missing from an observation (held over, or after enough misses
    /// in a row taken as gone).
    ObjectMissed,
    /// An object nobody named is seen, not yet often enough to be believed.
    UnknownObject,
    /// A grasp yaw the arm reaches was refused: the hand would hit a neighbour or the table.
    Clearance,
    /// The scene cannot be made a planner problem (objects seen overlapping, ...).
    Unplannable,
    /// The object is not seen where it was just placed.
    PlacementNotConfirmed,
    /// No planner service answered.
    PlannerUnavailable,
    /// The planner service refused the request.
    PlannerRefused(PlanErrorKind),
    /// A plan failed validation against the observed problem.
    InvalidPlan,
    /// The bridge did not come back in time.
    RobotLost,
    /// A task ended without success; the text is its end message.
    TaskEnded(String),
}

impl Reason {
    /// The reason for a robot error.
    pub fn of(e: &RobotError) -> Self {
        match e {
            RobotError::Failed { reason, .. } => Self::Robot(reason.clone()),
            RobotError::Unavailable(_) => Self::Unavailable,
            RobotError::Rejected(_) => Self::Rejected,
            RobotError::Timeout(_) => Self::Timeout,
            RobotError::Incompatible(_) => Self::Incompatible,
            RobotError::Preempted(_) | RobotError::Cancelled(_) => Self::Preempted,
        }
    }

    /// The name on the wire.
    pub fn name(&self) -> &str {
        match self {
            Self::Robot(f) => f.name(),
            Self::Rejected => "rejected",
            Self::Timeout => "timeout",
            Self::Unavailable => "unavailable",
            Self::Incompatible => "incompatible",
            Self::Preempted => "preempted",
            Self::Perception => "perception",
            Self::ObjectMoved => "object_moved",
            Self::ObjectMissed => "object_missed",
            Self::UnknownObject => "unknown_object",
            Self::Clearance => "clearance",
            Self::Unplannable => "unplannable",
            Self::PlacementNotConfirmed => "placement_not_confirmed",
            Self::PlannerUnavailable => "planner_unavailable",
            Self::PlannerRefused(kind) => kind.name(),
            Self::InvalidPlan => "invalid_plan",
            Self::RobotLost => "robot_lost",
            Self::TaskEnded(msg) => msg,
        }
    }

    /// The failed event phase with this reason.
    pub fn failed(&self) -> EventPhase {
        EventPhase::Failed {
            reason: self.name().to_string(),
        }
    }
}
