//! Operator commands where the machine acts on them: between steps (checkpoints), and when
//! a motion in flight was cancelled for one; holding still for pause, stop and the
//! run-stop; waiting for a lost bridge.

use super::*;
use crate::capabilities::{PlanService, Robot};
use crate::machine::events::Reason;
use protocol::operator::{EventPhase, EventStep, State};
use protocol::robot::Observation;
use std::time::Duration;

impl<R: Robot, P: PlanService> Executor<R, P> {
    /// Holds still after a `pause` or a `stop` (`state` `paused` or `stopped`, with `held`
    /// in the gripper, if any) until `resume`, then observes and replans (the world may have
    /// changed); `abort` ends the task instead. Further pauses, stops and replans change
    /// nothing while held. `cause` says who stopped it (the operator, the run-stop).
    pub(super) fn hold(&mut self, state: State, held: Option<&str>, cause: &str) -> Step<()> {
        let (step, by) = if state == State::Stopped {
            (EventStep::Stop, "stopped")
        } else {
            (EventStep::Pause, "paused")
        };
        let before = self.status.state;
        let what = match held {
            Some(h) => format!("{by} by {cause}, holding `{h}`"),
            None => format!("{by} by {cause}"),
        };
        self.event(step, EventPhase::Started, held, what.clone());
        self.set_state(state, what);
        loop {
            match self.inbox.take_timeout(Duration::from_millis(20)) {
                Ok(Control::Resume) => break,
                Ok(Control::Abort) | Err(RecvTimeoutError::Disconnected) => {
                    return Err(Interrupt::Abort);
                }
                Ok(Control::Replan) => self.run.pending.take(Control::Replan),
                Ok(Control::Pause | Control::Stop) | Err(RecvTimeoutError::Timeout) => {}
            }
        }
        // Whoever held the robot may have pushed its base.
        self.run.stood = None;
        let why = format!("resumed after a {}", step.name());
        if state == State::Stopped {
            self.event(EventStep::Resume, EventPhase::Started, held, why.clone());
        } else {
            self.event(step, EventPhase::Succeeded, held, why.clone());
        }
        self.set_state(before, format!("{why}; re-observing"));
        Err(Interrupt::Replan(why))
    }

    /// Runs `step` until it ends other than by an operator command: a preempted step
    /// gets the command acted on ([`Executor::act_on_commands`]) and, if that says carry on, runs
    /// again. `held` is the object in the gripper during the step.
    pub(super) fn preemptible<T>(
        &mut self,
        held: Option<&str>,
        mut step: impl FnMut(&mut Self) -> Step<T>,
    ) -> Step<T> {
        loop {
            match step(self) {
                Err(Interrupt::Preempted) => self.act_on_commands(held)?,
                r => return r,
            }
        }
    }

    /// Acts on the operator's commands now: between steps, when one stopped the robot's goal,
    /// or when one arrived as the fingers closed. `abort` ends the task (the round's end puts a
    /// held object down); `stop` and `pause` hold still, object or not, until `resume`;
    /// `replan` with nothing held replans at once, and with an object held lets the caller
    /// finish placing it (the replan follows at the next checkpoint). `Ok` means carry on.
    pub(super) fn act_on_commands(&mut self, held: Option<&str>) -> Step<()> {
        self.drain();
        match self.run.pending.first(held.is_some()) {
            Some(Act::Abort) => Err(Interrupt::Abort),
            Some(Act::HoldForRunStop) => self.hold(State::Stopped, held, "the robot's run-stop"),
            Some(Act::HoldForStop) => self.hold(State::Stopped, held, "the operator"),
            Some(Act::HoldForPause) => self.hold(State::Paused, held, "the operator"),
            Some(Act::Replan) => Err(Interrupt::Replan("the operator asked for a replan".into())),
            None => Ok(()),
        }
    }

    /// The gripper holds an object at the start of a round (a replan, pause or stop caught
    /// it in transit): place it at its planned place when that is known and free, else put
    /// it down at a free spot. Returns the observation after.
    pub(super) fn settle(&mut self, obs: &Observation) -> Step<Observation> {
        let Some(held) = obs.holding.clone() else {
            return Ok(obs.clone());
        };
        let planned = self
            .run
            .carry
            .as_ref()
            .filter(|c| c.name == held)
            .and_then(|c| c.place)
            .filter(|&p| self.world.free_spots(obs, &obs.robot, Some(p)).first() == Some(&p));
        if let Some(place) = planned {
            let (_, m) = self.stand_to_work(&held, place, None, Some(&held), Some(obs.robot))?;
            match self.preemptible(Some(&held), |ex| ex.place(&m)) {
                Ok(()) => {
                    self.set_carry(None);
                    self.placed.insert(held, place);
                    return self.observe();
                }
                // A failed place: fall back to a free spot, from a fresh look.
                Err(Interrupt::Replan(_)) => {}
                Err(i) => return Err(i),
            }
        }
        let now = self.observe()?;
        self.put_down(&now)
    }

    /// Takes operator commands between steps, with nothing held.
    pub(super) fn checkpoint(&mut self) -> Step<()> {
        self.act_on_commands(None)
    }

    pub(super) fn drain(&mut self) {
        while let Some(c) = self.inbox.try_take() {
            self.run.pending.take(c);
        }
    }

    /// Waits for a lost bridge; then the caller replans from a fresh observation.
    pub(super) fn robot_lost(&mut self, why: &str) -> Interrupt {
        let before = self.status.state;
        self.event(
            EventStep::WaitForRobot,
            EventPhase::Started,
            None,
            why.to_string(),
        );
        self.set_state(State::WaitingForRobot, format!("robot bridge lost: {why}"));
        let limit = Duration::from_secs_f64(self.cfg().timeouts.robot_lost_s);
        let t = Instant::now();
        while t.elapsed() < limit {
            self.drain();
            if self.run.pending.aborting() {
                return Interrupt::Abort;
            }
            if self.robot.wait_available(Duration::from_millis(200)) {
                self.status.faults_recovered += 1;
                self.event(
                    EventStep::WaitForRobot,
                    EventPhase::Succeeded,
                    None,
                    "robot bridge is back",
                );
                self.set_state(before, "robot bridge is back; re-observing");
                return Interrupt::Replan("robot bridge came back".into());
            }
        }
        self.event(
            EventStep::WaitForRobot,
            Reason::RobotLost.failed(),
            None,
            why.to_string(),
        );
        Interrupt::Fail(format!(
            "robot bridge did not come back within {} s ({why})",
            limit.as_secs_f64()
        ))
    }
}
