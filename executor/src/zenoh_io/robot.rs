//! The robot bridge over Zenoh.
//!
//! Robot goals follow the ROS-action pattern of `docs/PROTOCOL.md`: a short query that
//! accepts the goal, then feedback and a result by publication, matched on `goal_id`;
//! results for other goals (stale) and repeated `seq`s (duplicates) are logged and ignored.
//! Bridge liveliness is followed by a liveliness subscriber: when the token goes, a pending
//! goal fails with `Unavailable` at once instead of waiting for its timeout. The task id of
//! each goal comes with the command ([`CommandContext`]).

use super::heartbeat::LastBeat;
use super::presence::Presence;
use super::query;
use crate::capabilities::{
    CommandContext, Manipulate, Manipulation, Navigate, Observe, Robot, RobotError,
};
use crate::config::Config;
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::robot::{
    ActionGoal, ActionResult, CancelRequest, Command, GoalAck, Observation, ObserveRequest,
    Outcome, RobotStatus, RobotStatusRequest,
};
use protocol::{Pose2, SeqFilter, SeqVerdict, VERSION, decode, encode};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// The robot over Zenoh.
#[derive(Debug)]
pub struct ZenohRobot {
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    presence: Presence,
    _presence_sub: zenoh::pubsub::Subscriber<()>,
    heartbeat: LastBeat,
    _heartbeat_sub: zenoh::pubsub::Subscriber<()>,
    heartbeat_miss: Duration,
    results: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    next_goal: u64,
    seq: SeqFilter,
    generation: u64,
    accept: Duration,
    action: Duration,
    observe_timeout: Duration,
    observe_n: u64,
}

impl ZenohRobot {
    pub fn new(session: &Session, cfg: &Config, log: Arc<WireLog>) -> Result<Self, String> {
        let keys = Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?;
        let (presence, sub) = Presence::follow(session, &keys.robot_alive())?;
        let (heartbeat, hb_sub) = LastBeat::follow(session, &keys.robot_heartbeat())?;
        let results = session
            .declare_subscriber(keys.action_result())
            .wait()
            .map_err(|e| e.to_string())?;
        // Goal ids only grow, across executor restarts too: start from the clock.
        let next_goal = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(1, |d| d.as_millis() as u64);
        Ok(Self {
            session: session.clone(),
            keys,
            log,
            presence,
            _presence_sub: sub,
            heartbeat,
            _heartbeat_sub: hb_sub,
            heartbeat_miss: Duration::from_secs_f64(cfg.timeouts.heartbeat_miss_s),
            results,
            next_goal,
            seq: SeqFilter::default(),
            generation: 0,
            accept: Duration::from_secs_f64(cfg.timeouts.accept_s),
            action: Duration::from_secs_f64(cfg.timeouts.action_s),
            observe_timeout: Duration::from_secs_f64(cfg.timeouts.observe_s),
            observe_n: 0,
        })
    }

    /// Time since the bridge's last heartbeat; `None` before its first.
    pub fn heartbeat_age(&self) -> Option<Duration> {
        self.heartbeat.age()
    }

    /// The bridge is there: its liveliness token is present and, once it has sent
    /// heartbeats, they have not stopped for longer than `timeouts.heartbeat_miss_s` (a
    /// connected but hung bridge keeps its token).
    fn check_alive(&self) -> Result<(), RobotError> {
        if !self.presence.is_up() {
            return Err(RobotError::Unavailable(
                "robot liveliness token is absent".into(),
            ));
        }
        if self.heartbeat.stopped(self.heartbeat_miss) {
            return Err(RobotError::Unavailable(format!(
                "robot heartbeats stopped {:.1} s ago",
                self.heartbeat.age().unwrap_or_default().as_secs_f64()
            )));
        }
        Ok(())
    }

    fn check_generation(&mut self) {
        // A restarted bridge starts its seq again.
        let g = self.presence.generation();
        if g != self.generation {
            self.generation = g;
            self.seq.reset();
        }
    }

    fn run(&mut self, task_id: &str, command: Command) -> Result<ActionResult, RobotError> {
        self.check_alive()?;
        self.check_generation();
        self.next_goal += 1;
        let goal_id = self.next_goal;
        let goal = ActionGoal {
            v: VERSION,
            goal_id,
            task_id: task_id.to_string(),
            command,
        };
        // Drop results that arrived while idle (late results of earlier goals).
        while let Ok(Some(s)) = self.results.try_recv() {
            self.log
                .record(Dir::In, &self.keys.action_result(), &s.payload().to_bytes());
        }
        let ack: Option<GoalAck> = query(
            &self.session,
            &self.log,
            &self.keys.action_goal(),
            "goal ack",
            encode(&goal),
            self.accept,
        )
        .map_err(RobotError::Rejected)?;
        match ack {
            None => {
                return Err(RobotError::Unavailable(
                    "no bridge accepted the goal".into(),
                ));
            }
            Some(a) if a.goal_id != goal_id => {
                return Err(RobotError::Rejected(format!(
                    "ack for goal {} instead of {goal_id}",
                    a.goal_id
                )));
            }
            Some(a) if !a.accepted => {
                return Err(RobotError::Rejected(a.reason.unwrap_or_default()));
            }
            Some(_) => {}
        }
        let deadline = Instant::now() + self.action;
        loop {
            if let Err(RobotError::Unavailable(why)) = self.check_alive() {
                return Err(RobotError::Unavailable(format!(
                    "{why} during goal {goal_id}"
                )));
            }
            if Instant::now() >= deadline {
                self.cancel(goal_id);
                return Err(RobotError::Timeout(format!(
                    "goal {goal_id} gave no result in {} s",
                    self.action.as_secs_f64()
                )));
            }
            let Ok(Some(s)) = self.results.recv_timeout(Duration::from_millis(50)) else {
                continue;
            };
            let bytes = s.payload().to_bytes();
            self.log.record(Dir::In, &self.keys.action_result(), &bytes);
            let r: ActionResult = match decode("action result", &bytes) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("executor: ignoring a malformed result: {e}");
                    continue;
                }
            };
            if r.goal_id != goal_id {
                eprintln!(
                    "executor: ignoring a stale result for goal {} (waiting for {goal_id})",
                    r.goal_id
                );
                continue;
            }
            self.check_generation();
            match self.seq.judge(r.seq) {
                SeqVerdict::Fresh => return Ok(r),
                v => eprintln!(
                    "executor: ignoring a {v:?} result seq {} for goal {goal_id}",
                    r.seq
                ),
            }
        }
    }

    fn cancel(&self, goal_id: u64) {
        let _ = query::<protocol::robot::CancelAck>(
            &self.session,
            &self.log,
            &self.keys.action_cancel(),
            "cancel ack",
            encode(&CancelRequest {
                v: VERSION,
                goal_id,
            }),
            self.accept,
        );
    }
}

fn outcome(r: &ActionResult) -> Result<(), RobotError> {
    match &r.outcome {
        Outcome::Succeeded => Ok(()),
        Outcome::Failed { reason, message } => Err(RobotError::Failed {
            reason: reason.clone(),
            message: message.clone(),
        }),
        Outcome::Cancelled => Err(RobotError::Rejected("the goal was cancelled".into())),
    }
}

impl Navigate for ZenohRobot {
    fn navigate(&mut self, ctx: &CommandContext<'_>, goal: &Pose2) -> Result<Pose2, RobotError> {
        let r = self.run(ctx.task_id, Command::Navigate { pose: *goal })?;
        outcome(&r).map(|()| r.robot)
    }
}

/// The pick (or place) command for a resolved manipulation.
fn arm_command(pick: bool, m: &Manipulation) -> Command {
    let (object, position, yaw, pregrasp, grasp) =
        (m.object.clone(), m.position, m.yaw, m.pregrasp, m.grasp);
    if pick {
        Command::Pick {
            object,
            position,
            yaw,
            pregrasp,
            grasp,
        }
    } else {
        Command::Place {
            object,
            position,
            yaw,
            pregrasp,
            grasp,
        }
    }
}

impl Manipulate for ZenohRobot {
    fn pick(&mut self, ctx: &CommandContext<'_>, m: &Manipulation) -> Result<(), RobotError> {
        let r = self.run(ctx.task_id, arm_command(true, m))?;
        outcome(&r)?;
        if r.holding.as_deref() != Some(m.object.as_str()) {
            return Err(RobotError::Failed {
                reason: protocol::robot::Failure::GraspMissed,
                message: format!("pick reported success but holds {:?}", r.holding),
            });
        }
        Ok(())
    }

    fn place(&mut self, ctx: &CommandContext<'_>, m: &Manipulation) -> Result<(), RobotError> {
        let r = self.run(ctx.task_id, arm_command(false, m))?;
        outcome(&r)
    }
}

impl Observe for ZenohRobot {
    fn observe(&mut self) -> Result<Observation, RobotError> {
        self.check_alive()?;
        self.observe_n += 1;
        let request_id = format!("obs-{}-{}", self.next_goal, self.observe_n);
        let o: Option<Observation> = query(
            &self.session,
            &self.log,
            &self.keys.observe(),
            "observation",
            encode(&ObserveRequest {
                v: VERSION,
                request_id: request_id.clone(),
            }),
            self.observe_timeout,
        )
        .map_err(RobotError::Timeout)?;
        match o {
            None => Err(RobotError::Timeout("perception did not answer".into())),
            Some(o) if o.request_id != request_id => Err(RobotError::Timeout(format!(
                "observation for {} instead of {request_id}",
                o.request_id
            ))),
            Some(o) => Ok(o),
        }
    }
}

impl ZenohRobot {
    /// Asks the bridge what it is doing: the goal in flight, what it holds, the run-stop,
    /// and its last result (for a result whose publication was missed).
    pub fn status(&mut self) -> Result<RobotStatus, RobotError> {
        self.observe_n += 1;
        let request_id = format!("status-{}-{}", self.next_goal, self.observe_n);
        let s: Option<RobotStatus> = query(
            &self.session,
            &self.log,
            &self.keys.robot_status(),
            "robot status",
            encode(&RobotStatusRequest {
                v: VERSION,
                request_id: request_id.clone(),
            }),
            self.accept,
        )
        .map_err(RobotError::Rejected)?;
        match s {
            None => Err(RobotError::Unavailable(
                "no bridge answered the status query".into(),
            )),
            Some(s) if s.request_id != request_id => Err(RobotError::Rejected(format!(
                "status for {} instead of {request_id}",
                s.request_id
            ))),
            Some(s) => Ok(s),
        }
    }
}

impl Robot for ZenohRobot {
    fn wait_available(&mut self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        if !self.presence.wait_up(timeout) {
            return false;
        }
        // Connected; wait (within the same limit) for its heartbeats to resume if they had
        // stopped.
        while self.heartbeat.stopped(self.heartbeat_miss) {
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        true
    }
}
