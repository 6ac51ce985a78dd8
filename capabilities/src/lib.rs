//! What the executor needs from the world, as small traits with typed errors the recovery
//! logic matches on, and no zenoh: the robot ([`Navigate`], [`Manipulate`], [`Observe`],
//! [`Robot`]) and the planner ([`PlanService`]). Implementations: the executor's Zenoh
//! adapters for the real robot, the mock bridges and the planner service; its in-process
//! fakes (`executor::fake`) for tests; its fallback ladder for planning in process.
//!
//! A motion is a goal the robot runs while the caller goes on: `navigate`, `pick` and
//! `place` send it and return a [`GoalHandle`] at once. The caller waits on the handle with
//! a deadline of its own choosing, takes the goal's feedback from it, and decides when to
//! [`GoalHandle::cancel`] it (an operator command, the goal's own deadline); the adapter
//! only carries the cancel to the robot and brings back how the goal ended. So the machine
//! can plan and look while the robot moves, and no adapter polls for operator commands.

use protocol::operator::GoalProgress;
use protocol::robot::{ArmMotion, Command, Failure, GripperGoal, Observation, ObservedObject};
use protocol::{JointVector, Plan, Pose2, Xy};
use std::time::Instant;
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
    /// The goal ended cancelled, as its caller asked ([`GoalHandle::cancel`]); the caller,
    /// who knows why it cancelled, says what that means (a preemption, a timeout).
    #[error("cancelled: {0}")]
    Cancelled(String),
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

    /// Why the goal failed, as one short name: the robot's failure reason as the wire
    /// spells it (`grasp_missed`, `navigation_failed`, ...), else the kind of error
    /// (`unavailable`, `rejected`, `timeout`, `preempted`, `cancelled`, `incompatible`).
    pub fn cause(&self) -> &str {
        match self {
            RobotError::Failed { reason, .. } => reason.name(),
            RobotError::Unavailable(_) => "unavailable",
            RobotError::Rejected(_) => "rejected",
            RobotError::Timeout(_) => "timeout",
            RobotError::Preempted(_) => "preempted",
            RobotError::Cancelled(_) => "cancelled",
            RobotError::Incompatible(_) => "incompatible",
        }
    }

    /// How recovery takes this error, decided here and nowhere else (docs/PROTOCOL.md,
    /// "Semantics the executor guarantees").
    pub fn recovery(&self) -> Recovery {
        match self {
            RobotError::Unavailable(why) => Recovery::Gone(why.clone()),
            RobotError::Incompatible(why) => Recovery::Incompatible(why.clone()),
            RobotError::Preempted(why) | RobotError::Cancelled(why) => {
                Recovery::Preempted(why.clone())
            }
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

    /// The robot's command for this manipulation: a pick (`pick`) or a place, its arm
    /// motion with the gripper goal `gripper`.
    pub fn command(&self, pick: bool, gripper: GripperGoal) -> Command {
        let (object, position, yaw) = (self.object.clone(), self.position, self.yaw);
        let arm = self.arm_motion(gripper);
        if pick {
            Command::Pick {
                object,
                position,
                yaw,
                arm,
            }
        } else {
            Command::Place {
                object,
                position,
                yaw,
                arm,
            }
        }
    }
}

/// What waiting on a goal brought.
#[derive(Clone, Debug, PartialEq)]
pub enum GoalEvent<T> {
    /// The robot's feedback on the goal.
    Progress(GoalProgress),
    /// The goal ended: its output, or why it did not succeed ([`RobotError::Cancelled`]
    /// when it ended cancelled).
    Ended(Result<T, RobotError>),
}

/// One goal the robot runs: what `navigate`, `pick` and `place` return once the robot has
/// taken it. The goal runs while its caller does other work; the caller ends up waiting
/// for its end (a handle dropped before its end leaves the goal to the adapter, which ends
/// it before the next one).
pub trait GoalHandle<T> {
    /// The robot's id of this goal.
    fn goal_id(&self) -> u64;
    /// When the robot should have ended the goal by, its own deadline included, with time
    /// for the result to travel: after it, the caller cancels.
    fn deadline(&self) -> Instant;
    /// Waits until the goal has news or `until` passes (`None`). After [`Self::cancel`],
    /// the end comes within the protocol's cancel window (`CANCEL_RESULT_WITHIN_S`) plus
    /// one status query, `Cancelled` or the goal's own end if it came first.
    fn wait(&mut self, until: Instant) -> Option<GoalEvent<T>>;
    /// Asks the robot to stop the goal at its next safe point (the cancel is advisory:
    /// the end still comes from [`Self::wait`]). Once is enough; again is harmless.
    fn cancel(&mut self);
}

/// Drive the base.
pub trait Navigate {
    /// The goal's output is the pose the base reached.
    type Goal<'a>: GoalHandle<Pose2>
    where
        Self: 'a;
    /// Sends the goal (for task `task_id`); `Err` when the robot did not take it.
    fn navigate(&mut self, task_id: &str, goal: &Pose2) -> Result<Self::Goal<'_>, RobotError>;
}

/// Arm and gripper.
pub trait Manipulate {
    type Goal<'a>: GoalHandle<()>
    where
        Self: 'a;
    /// Overhand pick; success means the object is in the gripper.
    fn pick(&mut self, task_id: &str, m: &Manipulation) -> Result<Self::Goal<'_>, RobotError>;
    /// Overhand place of the held object; success means the gripper opened at the target.
    fn place(&mut self, task_id: &str, m: &Manipulation) -> Result<Self::Goal<'_>, RobotError>;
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
    fn wait_available(&mut self, timeout: std::time::Duration) -> bool;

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

/// Something that plans: the planner service over the wire, or the planner library in
/// process (the executor's fallback ladder).
pub trait PlanService {
    /// Plans `req` and waits for the answer.
    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanServiceError>;

    /// Starts planning `req` and returns at once: the caller goes on (the robot moves) and
    /// takes the answer from the [`PendingPlan`] later. A service that cannot plan in the
    /// background plans now and hands the answer back ready (the default).
    fn start(&mut self, req: &PlanRequest) -> Box<dyn PendingPlan> {
        Box::new(Ready(Some(self.plan(req))))
    }
}

/// A plan request under way ([`PlanService::start`]). Dropping it before its answer was
/// taken cancels the request: a plan nobody will use is not planned on.
pub trait PendingPlan: std::fmt::Debug {
    /// The answer, waiting until `until` at most; `None` while it may still come.
    fn answer_by(&mut self, until: Instant) -> Option<Result<Plan, PlanServiceError>>;
    /// Asks the planner to stop now: the answer then comes at once, the best plan found so
    /// far or an error.
    fn cancel(&mut self);
}

/// An answer made already.
#[derive(Debug)]
pub struct Ready(pub Option<Result<Plan, PlanServiceError>>);

impl PendingPlan for Ready {
    fn answer_by(&mut self, _: Instant) -> Option<Result<Plan, PlanServiceError>> {
        Some(self.0.take().unwrap_or_else(|| {
            Err(PlanServiceError::Unavailable(
                "the answer was taken already".into(),
            ))
        }))
    }
    fn cancel(&mut self) {}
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
                RobotError::Cancelled("asked".into()),
                Recovery::Preempted("asked".into()),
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
