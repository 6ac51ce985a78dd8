//! What a robot error means for the step it ended, written once and in this order: the
//! bridge gone or speaking another protocol ([`Executor::gone`]), an operator's preemption
//! ([`Executor::stops`]), both from [`RobotError::recovery`]; else the step's own rule,
//! one table ([`rule`]) a reader can hold against `docs/PROTOCOL.md` ("Semantics the
//! executor guarantees"). Attempts are repeated through one loop ([`Executor::retry`])
//! whose counts come from the config.

use super::{Executor, Interrupt};
use crate::capabilities::{PlanService, Recovery, Robot, RobotError};
use crate::machine::events::Reason;
use protocol::operator::EventStep;
use protocol::robot::Failure;
use std::time::Duration;

/// What a failed attempt means to [`Executor::retry`].
pub(super) enum Next {
    /// Try again (after waiting this long) if attempts remain.
    Retry(Duration),
    /// Stop retrying; the step fails with this interrupt.
    Stop(Interrupt),
    /// Stop retrying: more attempts will not help; the step ends as if exhausted.
    GiveUp,
}

/// How a step's retries ended.
pub(super) enum Retried<T> {
    Done(T),
    /// Every attempt failed, or one failed in a way retrying cannot mend.
    Exhausted,
    Stopped(Interrupt),
}

impl<R: Robot, P: PlanService> Executor<R, P> {
    /// The one retry loop: runs `op` for attempts `1..=tries` until it succeeds or
    /// `on_error` says stop. A success after a failed attempt counts as a recovered fault
    /// when `count_recovery` is set.
    pub(super) fn retry<T, E>(
        &mut self,
        tries: u32,
        count_recovery: bool,
        mut op: impl FnMut(&mut Self, u32) -> Result<T, E>,
        mut on_error: impl FnMut(&mut Self, u32, E) -> Next,
    ) -> Retried<T> {
        for attempt in 1..=tries {
            match op(self, attempt) {
                Ok(v) => {
                    if attempt > 1 && count_recovery {
                        self.status.faults_recovered += 1;
                    }
                    return Retried::Done(v);
                }
                Err(e) => match on_error(self, attempt, e) {
                    Next::Stop(i) => return Retried::Stopped(i),
                    Next::GiveUp => return Retried::Exhausted,
                    Next::Retry(wait) => {
                        if attempt < tries && !wait.is_zero() {
                            std::thread::sleep(wait);
                        }
                    }
                },
            }
        }
        Retried::Exhausted
    }

    /// The interrupt a robot error is when the bridge is gone or cannot be trusted
    /// (`Recovery::Gone`: waited for, then a replan; `Recovery::Incompatible`: the task fails
    /// at once, since waiting or retrying will not change what it speaks), else None.
    pub(super) fn gone(&mut self, e: &RobotError) -> Option<Interrupt> {
        match e.recovery() {
            Recovery::Gone(why) => Some(self.robot_lost(&why)),
            Recovery::Incompatible(why) => {
                Some(Interrupt::Fail(format!("robot bridge refused: {why}")))
            }
            Recovery::Preempted(_) | Recovery::StepRule(_) => None,
        }
    }

    /// The interrupt a robot error is whatever step it ended ([`Executor::gone`], and
    /// `Recovery::Preempted`: the operator's command is acted on, the preemption reported
    /// as the failure of `preempted`'s step and object when given), or None when the step's
    /// own rule decides (`Recovery::StepRule`).
    pub(super) fn stops(
        &mut self,
        e: &RobotError,
        preempted: Option<(EventStep, Option<&str>)>,
    ) -> Option<Interrupt> {
        if let Recovery::Preempted(why) = e.recovery() {
            if let Some((step, object)) = preempted {
                self.event(step, Reason::Preempted.failed(), object, why);
            }
            return Some(Interrupt::Preempted);
        }
        self.gone(e)
    }
}

/// A motion step, as the recovery rules name it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Motion {
    Navigate,
    Pick,
    Place,
    PutDown,
}

/// What a step does about a robot failure its own rule decides (`Recovery::StepRule`),
/// once the bridge being gone and a preemption are ruled out ([`Executor::stops`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Rule {
    /// The same motion again, up to the step's retries (then: another stand).
    Again,
    /// A fresh look and a turned, offset grasp, up to `retries.grasp` (then: room made for
    /// it once if a task object blocked the turned grasps, else a replan).
    Regrasp,
    /// The arm cannot reach from where the base is: the next stand.
    OtherStand,
    /// The object fell on the way: replan from where it landed.
    Dropped,
    /// Not this place again: the object goes down elsewhere and the round replans.
    PlaceElsewhere,
    /// The put-down found the gripper empty: look again.
    Reobserve,
    /// The next free spot.
    NextSpot,
    /// More of the same will not help: the step ends as if its retries were spent.
    GiveUp,
}

/// The recovery rules, one row per (step, failure), as `docs/PROTOCOL.md` ("Semantics the
/// executor guarantees", "Recovery that escalates") states them. `failure` is
/// [`RobotError::failure`]: `None` for a refusal or a timeout.
pub(super) fn rule(step: Motion, failure: Option<Failure>) -> Rule {
    use Failure as F;
    match (step, failure) {
        (Motion::Navigate, _) => Rule::Again,
        (Motion::Pick, Some(F::GraspMissed)) => Rule::Regrasp,
        (Motion::Pick | Motion::Place, Some(F::Unreachable)) => Rule::OtherStand,
        (Motion::Pick, _) => Rule::GiveUp,
        (Motion::Place, Some(F::NothingHeld)) => Rule::Dropped,
        (Motion::Place, _) => Rule::PlaceElsewhere,
        (Motion::PutDown, Some(F::NothingHeld)) => Rule::Reobserve,
        (Motion::PutDown, _) => Rule::NextSpot,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The table against PROTOCOL.md's words, row by row.
    #[test]
    fn each_step_failure_has_its_documented_rule() {
        use Failure as F;
        let rows = [
            // "a navigation that fails after `retries.navigation` attempts ... moves to the
            // next stand": every navigation failure is retried first.
            (Motion::Navigate, Some(F::NavigationFailed), Rule::Again),
            (Motion::Navigate, None, Rule::Again),
            // "a missed grasp is retried ... from a fresh look ... with the fingers turned".
            (Motion::Pick, Some(F::GraspMissed), Rule::Regrasp),
            // "a pick or place the robot answers `unreachable` ... moves to the next stand".
            (Motion::Pick, Some(F::Unreachable), Rule::OtherStand),
            (Motion::Place, Some(F::Unreachable), Rule::OtherStand),
            // Only a missed grasp is worth the same pick again.
            (Motion::Pick, Some(F::ControllerFailed), Rule::GiveUp),
            (Motion::Pick, Some(F::Collision), Rule::GiveUp),
            (Motion::Pick, None, Rule::GiveUp),
            // "a drop": replanned from where it landed.
            (Motion::Place, Some(F::NothingHeld), Rule::Dropped),
            // "a blocked place": put down elsewhere, the round replans.
            (
                Motion::Place,
                Some(F::PlacementBlocked),
                Rule::PlaceElsewhere,
            ),
            (
                Motion::Place,
                Some(F::ControllerFailed),
                Rule::PlaceElsewhere,
            ),
            (Motion::Place, None, Rule::PlaceElsewhere),
            (Motion::PutDown, Some(F::NothingHeld), Rule::Reobserve),
            (Motion::PutDown, Some(F::PlacementBlocked), Rule::NextSpot),
        ];
        for (step, failure, want) in rows {
            assert_eq!(rule(step, failure.clone()), want, "{step:?} {failure:?}");
        }
    }
}
