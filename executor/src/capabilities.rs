//! What the executor needs from the world, as small traits with typed errors the recovery
//! logic matches on. Implementations: Zenoh ([`crate::zenoh_io`]) for the real robot and the
//! mock bridges; in-process fakes (`executor::fake`, feature `test-support`) for tests.

use crate::control::Inbox;
use protocol::operator::GoalProgress;
use protocol::robot::{ArmMotion, Failure, GripperGoal, Observation, ObservedObject};
use protocol::{JointVector, Pose2, Xy};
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
    /// An operator command cancelled the goal (the bridge stopped it at a safe point);
    /// the machine takes the command from the inbox and acts on it.
    #[error("cancelled for an operator command: {0}")]
    Preempted(String),
    /// The bridge speaks another protocol version: nothing it says can be trusted, and a
    /// retry will not change it.
    #[error("robot bridge refused: {0}")]
    Incompatible(String),
}

impl RobotError {
    pub fn failure(&self) -> Option<Failure> {
        match self {
            RobotError::Failed { reason, .. } => Some(reason.for_recovery()),
            _ => None,
        }
    }

    /// How recovery takes this error, decided here and nowhere else (docs/PROTOCOL.md,
    /// "Semantics the executor guarantees").
    pub fn recovery(&self) -> Recovery {
        match self {
            RobotError::Unavailable(why) => Recovery::Gone(why.clone()),
            RobotError::Incompatible(why) => Recovery::Incompatible(why.clone()),
            RobotError::Preempted(why) => Recovery::Preempted(why.clone()),
            RobotError::Failed { .. } | RobotError::Rejected(_) | RobotError::Timeout(_) => {
                Recovery::StepRule(self.failure())
            }
        }
    }
}

/// What a robot error means for the task, whatever step it ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Recovery {
    /// The bridge is gone (liveliness lost, no answer): wait for it, then replan from a
    /// fresh look.
    Gone(String),
    /// The bridge speaks another protocol version: nothing it says can be trusted and no
    /// retry changes that; the task fails.
    Incompatible(String),
    /// An operator command (or the run-stop) cancelled the goal: act on the command.
    Preempted(String),
    /// The robot tried and failed (its typed failure, for recovery), refused, or did not
    /// answer in time: the step's own rule decides (retry, another stand, replan).
    StepRule(Option<Failure>),
}

/// A pick or place, already resolved to world coordinates and IK answers.
#[derive(Clone, Debug, PartialEq)]
pub struct Manipulation {
    pub object: String,
    pub position: [f64; 2],
    /// Gripper yaw in the world frame.
    pub yaw: f64,
    /// The joints, by URDF name, in the order of every joint vector here.
    pub joints: Vec<String>,
    /// Above the object.
    pub pregrasp: JointVector,
    /// The straight descent from the pre-grasp; the last waypoint is the grasp. Reversed, it
    /// is the lift or retreat.
    pub descent: Vec<JointVector>,
}

impl Manipulation {
    /// The whole arm motion with the gripper goal `gripper`: pre-grasp, descent, gripper,
    /// and the descent run back up to the pre-grasp.
    pub fn arm_motion(&self, gripper: GripperGoal) -> ArmMotion {
        let mut retreat: Vec<JointVector> = self.descent.iter().rev().skip(1).copied().collect();
        retreat.push(self.pregrasp);
        ArmMotion {
            joints: self.joints.clone(),
            pregrasp: vec![self.pregrasp],
            descend: self.descent.clone(),
            gripper,
            retreat,
        }
    }
}

/// Where an adapter reports the bridge's feedback on the goal in flight (the executor
/// shows it in its status).
pub trait ProgressSink {
    fn progress(&self, p: GoalProgress);
}

/// A sink that drops progress (for callers with nobody to tell).
#[derive(Clone, Copy, Debug, Default)]
pub struct NoProgress;

impl ProgressSink for NoProgress {
    fn progress(&self, _: GoalProgress) {}
}

/// What travels with every robot command: the task it serves, the operator's inbox (so an
/// adapter can see a command arrive while the motion is in flight) and where its feedback
/// goes.
#[derive(Clone, Copy)]
pub struct CommandContext<'a> {
    pub task_id: &'a str,
    pub inbox: &'a Inbox,
    pub progress: &'a dyn ProgressSink,
}

impl std::fmt::Debug for CommandContext<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CommandContext")
            .field("task_id", &self.task_id)
            .finish_non_exhaustive()
    }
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

/// What one look is asked to cover (`protocol::robot::ObserveRequest`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Look {
    /// Table points (world frame) to point the camera at, one image each; empty: the
    /// bridge's default view.
    pub look_at: Vec<Xy>,
    /// Where objects are believed to be: a bridge that models its camera says of each one it
    /// does not see why (`Observation::unseen`).
    pub expect: Vec<ObservedObject>,
}

/// Perception.
pub trait Observe {
    fn observe(&mut self, look: &Look) -> Result<Observation, RobotError>;
}

/// The whole robot, plus knowing whether its bridge is there.
pub trait Robot: Navigate + Manipulate + Observe {
    /// Blocks until the bridge is available or `timeout` passes; true when available.
    fn wait_available(&mut self, timeout: Duration) -> bool;

    /// Stops a goal the bridge is still running that no executor is watching (one a dead
    /// executor sent): cancels it and waits for its end as the cancel rule allows. What was
    /// found, if anything. A robot without a status query has nothing to find.
    fn cancel_leftover(&mut self) -> Result<Option<String>, RobotError> {
        Ok(None)
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    /// Every kind of robot error, and what recovery must make of it (PROTOCOL.md,
    /// "Semantics the executor guarantees"): the bridge gone is waited for; another protocol
    /// fails the task; a preemption is the operator's; the rest is the step's to decide,
    /// with the failure recovery matches on (an unknown one as a controller failure).
    #[test]
    fn each_robot_error_has_one_recovery() {
        let failed = |reason: Failure| RobotError::Failed {
            reason,
            message: "m".into(),
        };
        let cases = [
            (
                RobotError::Unavailable("gone".into()),
                Recovery::Gone("gone".into()),
            ),
            (
                RobotError::Incompatible("v1".into()),
                Recovery::Incompatible("v1".into()),
            ),
            (
                RobotError::Preempted("pause".into()),
                Recovery::Preempted("pause".into()),
            ),
            (
                RobotError::Rejected("busy".into()),
                Recovery::StepRule(None),
            ),
            (RobotError::Timeout("slow".into()), Recovery::StepRule(None)),
            (
                failed(Failure::GraspMissed),
                Recovery::StepRule(Some(Failure::GraspMissed)),
            ),
            (
                failed(Failure::Unreachable),
                Recovery::StepRule(Some(Failure::Unreachable)),
            ),
            (
                failed(Failure::Unknown("new_kind".into())),
                Recovery::StepRule(Some(Failure::ControllerFailed)),
            ),
        ];
        for (e, want) in cases {
            assert_eq!(e.recovery(), want, "{e:?}");
        }
    }
}
