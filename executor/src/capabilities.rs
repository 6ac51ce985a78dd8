//! What the executor needs from the world, as small traits with typed errors the recovery
//! logic matches on. Implementations: Zenoh ([`crate::zenoh_io`]) for the real robot and the
//! mock bridges; in-process fakes (`executor::fake`, feature `test-support`) for tests.

use crate::control::Inbox;
use protocol::robot::{Failure, Observation};
use protocol::{JointVector, Pose2};
use std::time::Duration;
use thiserror::Error;

/// Why a robot capability call did not succeed.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum RobotError {
    /// The robot tried and reported a typed failure.
    #[error("{reason:?}: {message}")]
    Failed { reason: Failure, message: String },
    /// The bridge is gone (liveliness lost) or does not answer.
    #[error("robot bridge unavailable: {0}")]
    Unavailable(String),
    /// The bridge refused the command.
    #[error("robot refused the command: {0}")]
    Rejected(String),
    /// No result within the configured time.
    #[error("timed out: {0}")]
    Timeout(String),
}

impl RobotError {
    pub fn failure(&self) -> Option<Failure> {
        match self {
            RobotError::Failed { reason, .. } => Some(reason.clone()),
            _ => None,
        }
    }
}

/// A pick or place, already resolved to world coordinates and IK answers.
#[derive(Clone, Debug, PartialEq)]
pub struct Manipulation {
    pub object: String,
    pub position: [f64; 2],
    /// Gripper yaw in the world frame.
    pub yaw: f64,
    pub pregrasp: JointVector,
    pub grasp: JointVector,
}

/// What travels with every robot command: the task it serves, and the operator's inbox,
/// so an adapter can see a command arrive while the motion is in flight.
#[derive(Clone, Copy, Debug)]
pub struct CommandContext<'a> {
    pub task_id: &'a str,
    pub inbox: &'a Inbox,
}

/// Drive the base.
pub trait Navigate {
    /// Returns the pose the base reached.
    fn navigate(&mut self, ctx: &CommandContext<'_>, goal: &Pose2) -> Result<Pose2, RobotError>;
}

/// Arm and gripper.
pub trait Manipulate {
    /// Overhand pick; success means the object is in the gripper.
    fn pick(&mut self, ctx: &CommandContext<'_>, m: &Manipulation) -> Result<(), RobotError>;
    /// Overhand place of the held object; success means the gripper opened at the target.
    fn place(&mut self, ctx: &CommandContext<'_>, m: &Manipulation) -> Result<(), RobotError>;
}

/// Perception.
pub trait Observe {
    fn observe(&mut self) -> Result<Observation, RobotError>;
}

/// The whole robot, plus knowing whether its bridge is there.
pub trait Robot: Navigate + Manipulate + Observe {
    /// Blocks until the bridge is available or `timeout` passes; true when available.
    fn wait_available(&mut self, timeout: Duration) -> bool;
}

/// Why the planner service gave no plan.
#[derive(Clone, Debug, Error, PartialEq)]
pub enum PlanServiceError {
    /// No answer (service down, timeout): worth retrying.
    #[error("planner service unavailable: {0}")]
    Unavailable(String),
    /// A typed refusal: retrying the same request will not help.
    #[error("planner refused ({kind:?}): {message}")]
    Refused {
        kind: protocol::planning::PlanErrorKind,
        message: String,
    },
}

pub use protocol::planning::PlanRequest;

/// Something that plans.
pub trait PlanService {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError>;
}
