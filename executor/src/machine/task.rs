//! A task from start to end: accepted or resumed, run in rounds, ended with its final
//! status (success judged on what the robot sees, and anything held put down first).

use super::*;
use crate::capabilities::{Look, PlanService, Robot};
use crate::machine::events::Reason;
use protocol::operator::{EventPhase, EventStep, State, Task};
use protocol::robot::Observation;

impl<R: Robot, P: PlanService> Executor<R, P> {
    /// Checks `task` and runs it to its end; returns the final status.
    pub fn run_task(&mut self, task: &Task) -> Status {
        match accept_task(&self.world, task.clone()) {
            Ok(t) => self.run_accepted(&t),
            Err(e) => {
                self.start(task);
                let s = self.finish(task, State::Failed, e, None);
                self.end();
                s
            }
        }
    }

    /// Runs an accepted task to its end and returns the final status.
    pub fn run_accepted(&mut self, task: &AcceptedTask) -> Status {
        let task = task.task();
        self.start(task);
        let s = self.rounds(task);
        self.end();
        s
    }

    /// Takes up a task a dead executor left unfinished (`r`, from the journal) and runs it
    /// to its end: its counters and the carried object as journaled, a goal the bridge is
    /// still running cancelled, then rounds from a fresh observation as always. The status
    /// says `resumed` and a `resume` event tells what was found.
    pub fn resume(&mut self, task: &AcceptedTask, r: &Resumable) -> Status {
        let task = task.task();
        self.start_with(task, Some(r));
        let s = self.rounds(task);
        self.end();
        s
    }

    /// The task ended: journaled, and the gate may accept the next.
    pub(super) fn end(&mut self) {
        if let Some(id) = self.status.task_id.clone() {
            let state = self.status.state;
            self.journal(Record::TaskEnded { task_id: id, state });
        }
        if let Some(g) = &self.gate {
            g.set_idle();
        }
    }

    pub(super) fn start(&mut self, task: &Task) {
        self.start_with(task, None);
    }

    pub(super) fn start_with(&mut self, task: &Task, resumed: Option<&Resumable>) {
        self.status = Status {
            seq: self.status.seq,
            task_id: Some(task.task_id.clone()),
            ..Status::idle()
        };
        let tracker = Tracker::new(
            self.cfg().perception.clone(),
            task.goals.iter().map(|g| g.name.clone()),
        )
        .with_radius(
            self.cfg().objects.radius,
            self.cfg().tolerances.overlap_noise,
        );
        let goals = task
            .goals
            .iter()
            .map(|g| (g.name.clone(), g.position))
            .collect();
        self.run = TaskRun::new(goals, tracker, None);
        self.journal(Record::TaskStarted {
            task: task.clone(),
            resumes: resumed.map_or(0, |r| r.resumes + 1),
        });
        self.set_carry(
            resumed.and_then(|r| r.carry.clone().map(|(name, place)| Carry { name, place })),
        );
        // Drain commands meant for an earlier task.
        while self.inbox.try_take().is_some() {}
        self.event(
            EventStep::Task,
            EventPhase::Started,
            None,
            format!("{} goals", task.goals.len()),
        );
        if let Some(r) = resumed {
            self.status.replans = r.replans;
            self.status.faults_recovered = r.faults_recovered;
            self.count("task.resumed");
            let left = match self.robot.cancel_leftover() {
                Ok(Some(what)) => format!("; cancelled what the bridge was still running: {what}"),
                Ok(None) => String::new(),
                Err(e) => format!("; could not ask the bridge for a leftover goal: {e}"),
            };
            let carry = match &r.carry {
                Some((o, _)) => format!("; `{o}` was in the gripper"),
                None => String::new(),
            };
            let in_flight = match &r.in_flight {
                Some(c) => format!("; `{c}` was in flight"),
                None => String::new(),
            };
            let msg = format!(
                "resumed task {} after a restart (resume {}){in_flight}{carry}{left}",
                task.task_id,
                r.resumes + 1
            );
            self.event(EventStep::Resume, EventPhase::Succeeded, None, msg.clone());
            self.set_state(State::Observing, msg);
        }
    }

    /// Rounds until the task succeeds, fails or is aborted.
    pub(super) fn rounds(&mut self, task: &Task) -> Status {
        let mut last_obs: Option<Observation> = None;
        let mut rounds = 0u32;
        loop {
            let mut r = self.round(task, &mut last_obs);
            if let Err(Interrupt::Preempted) = r {
                let held = self.run.carry.as_ref().map(|c| c.name.clone());
                r = self
                    .act_on_commands(held.as_deref())
                    .and(Err(Interrupt::Replan("after an operator command".into())));
            }
            match r {
                // Acted on above; never left over, but if it were, the next round observes.
                Err(Interrupt::Preempted) => {}
                Ok(()) => {
                    return self.finish(
                        task,
                        State::Succeeded,
                        "every object is at its goal",
                        last_obs,
                    );
                }
                Err(
                    Interrupt::Replan(why)
                    | Interrupt::Unreached(why)
                    | Interrupt::MakeRoom { why, .. },
                ) => {
                    rounds += 1;
                    self.status.replans += 1;
                    if rounds > self.cfg().retries.max_replans {
                        let msg = format!("gave up after {} replans; last: {why}", rounds - 1);
                        return self.fail_safely(task, msg, last_obs);
                    }
                    self.event(
                        EventStep::Plan,
                        EventPhase::Started,
                        None,
                        format!("replan: {why}"),
                    );
                }
                Err(Interrupt::Abort) => {
                    let obs = self.put_down_if_holding().ok().or(last_obs);
                    return self.finish(task, State::Aborted, "aborted by the operator", obs);
                }
                Err(Interrupt::Fail(msg)) => return self.fail_safely(task, msg, last_obs),
            }
        }
    }

    pub(super) fn fail_safely(
        &mut self,
        task: &Task,
        msg: String,
        last: Option<Observation>,
    ) -> Status {
        let obs = self.put_down_if_holding().ok().or(last);
        self.finish(task, State::Failed, msg, obs)
    }

    pub(super) fn finish(
        &mut self,
        task: &Task,
        state: State,
        msg: impl Into<String>,
        obs: Option<Observation>,
    ) -> Status {
        let msg = msg.into();
        let obs = obs.or_else(|| self.robot.observe(&Look::default()).ok());
        // A last look sees only what the camera takes in: an object out of its view is
        // reported where the filter believes it is.
        let obs = obs.map(|mut o| {
            for b in self.run.tracker.believed() {
                if !o.objects.iter().any(|x| x.name == b.name)
                    && o.holding.as_deref() != Some(b.name.as_str())
                {
                    o.objects.push(b);
                }
            }
            o
        });
        self.status.not_at_goal = match &obs {
            Some(o) => self
                .world
                .not_at_goal(o, task)
                .into_iter()
                .map(|name| NotAtGoal {
                    position: o
                        .objects
                        .iter()
                        .find(|x| x.name == name)
                        .map(|x| x.position),
                    reason: if o.holding.as_deref() == Some(name.as_str()) {
                        "still held".into()
                    } else {
                        msg.clone()
                    },
                    name,
                })
                .collect(),
            None => task
                .goals
                .iter()
                .map(|g| NotAtGoal {
                    name: g.name.clone(),
                    position: None,
                    reason: format!("not observed: {msg}"),
                })
                .collect(),
        };
        self.status.current_action = None;
        self.status.plan = None;
        self.status.believed = None;
        let phase = if state == State::Succeeded {
            EventPhase::Succeeded
        } else {
            Reason::TaskEnded(msg.clone()).failed()
        };
        self.event(EventStep::Task, phase, None, msg.clone());
        self.set_state(state, msg);
        self.status.clone()
    }
}
