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
use super::{QueryError, answering, query};
use crate::capabilities::{
    CommandContext, Look, Manipulate, Manipulation, Navigate, Observe, Robot, RobotError,
};
use crate::config::Config;
use crate::config::GripperConfig;
use crate::control::Control;
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::operator::GoalProgress;
use protocol::robot::{
    ActionFeedback, ActionGoal, ActionResult, CancelRequest, Command, GoalAck, GripperGoal,
    Observation, ObserveRequest, Outcome, RobotStatus, RobotStatusRequest,
};
use protocol::{
    CANCEL_RESULT_WITHIN_S, Header, MAP_FRAME, Pose2, SeqFilter, SeqVerdict, VERSION, decode,
    encode,
};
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
    feedback: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    gripper: GripperConfig,
    next_goal: u64,
    seq: SeqFilter,
    generation: u64,
    accept: Duration,
    action: Duration,
    observe_timeout: Duration,
    observe_n: u64,
    /// The goal the bridge is running for us, for a shutdown to cancel.
    in_flight: Arc<std::sync::Mutex<Option<u64>>>,
    /// A goal given up on while the bridge seemed gone (its token or heartbeats lost in
    /// flight): the bridge may still be running it, and refuses every new goal as busy until
    /// it ends, so the next goal first ends it (`settle_orphan`).
    orphan: Option<u64>,
}

/// Cancels the goal in flight from another thread (a signal handler's): the shutdown path,
/// which must not wait for the machine.
#[derive(Clone, Debug)]
pub struct CancelHandle {
    session: Session,
    key: String,
    log: Arc<WireLog>,
    in_flight: Arc<std::sync::Mutex<Option<u64>>>,
}

impl CancelHandle {
    /// Sends a cancel for the goal in flight, if any, waiting at most `timeout` for its
    /// ack; the goal id cancelled.
    pub fn cancel(&self, timeout: Duration) -> Option<u64> {
        let goal_id = (*self.in_flight.lock().unwrap_or_else(|p| p.into_inner()))?;
        self.cancel_goal(goal_id, timeout);
        Some(goal_id)
    }

    /// The one way a cancel is sent (and logged): for `goal_id`, waiting at most `timeout`
    /// for the ack, which the cancel rule makes advisory (the terminal result decides).
    fn cancel_goal(&self, goal_id: u64, timeout: Duration) {
        let _ = query::<protocol::robot::CancelAck>(
            &self.session,
            &self.log,
            &self.key,
            "cancel ack",
            encode(&CancelRequest {
                v: VERSION,
                goal_id,
            }),
            timeout,
        );
    }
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
        let feedback = session
            .declare_subscriber(keys.action_feedback())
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
            feedback,
            gripper: cfg.gripper.clone(),
            next_goal,
            seq: SeqFilter::default(),
            generation: 0,
            accept: Duration::from_secs_f64(cfg.timeouts.accept_s),
            action: Duration::from_secs_f64(cfg.timeouts.action_s),
            observe_timeout: Duration::from_secs_f64(cfg.timeouts.observe_s),
            observe_n: 0,
            in_flight: Arc::new(std::sync::Mutex::new(None)),
            orphan: None,
        })
    }

    /// A handle that cancels the goal in flight from another thread.
    pub fn cancel_handle(&self) -> CancelHandle {
        CancelHandle {
            session: self.session.clone(),
            key: self.keys.action_cancel(),
            log: self.log.clone(),
            in_flight: self.in_flight.clone(),
        }
    }

    fn set_in_flight(&self, goal: Option<u64>) {
        *self.in_flight.lock().unwrap_or_else(|p| p.into_inner()) = goal;
    }

    /// Time since the bridge's last heartbeat; `None` before its first.
    pub fn heartbeat_age(&self) -> Option<Duration> {
        self.heartbeat.age()
    }

    /// The bridge is there: its liveliness token is present and, once it has sent
    /// heartbeats, they have not stopped for longer than `timeouts.heartbeat_miss_s` (a
    /// connected but hung bridge keeps its token).
    fn check_alive(&self) -> Result<(), RobotError> {
        if let Some(why) = self.heartbeat.incompatible() {
            return Err(RobotError::Incompatible(why));
        }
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

    fn run(
        &mut self,
        ctx: &CommandContext<'_>,
        command: Command,
    ) -> Result<ActionResult, RobotError> {
        let r = self.run_goal(ctx, command);
        self.set_in_flight(None);
        r
    }

    fn run_goal(
        &mut self,
        ctx: &CommandContext<'_>,
        command: Command,
    ) -> Result<ActionResult, RobotError> {
        self.check_alive()?;
        if let Some(c) = ctx.inbox.preempting() {
            // Nothing sent yet: the command is the machine's to act on.
            return Err(RobotError::Preempted(format!(
                "{c:?} before the goal was sent"
            )));
        }
        self.check_generation();
        self.settle_orphan()?;
        self.next_goal += 1;
        let goal_id = self.next_goal;
        let kind = command.name();
        let goal = ActionGoal {
            v: VERSION,
            goal_id,
            task_id: ctx.task_id.to_string(),
            header: Header::map(),
            deadline_s: self.action.as_secs_f64(),
            command,
        };
        // Drop results and feedback that arrived while idle (late ones of earlier goals).
        while let Ok(Some(s)) = self.results.try_recv() {
            self.log
                .record(Dir::In, &self.keys.action_result(), &s.payload().to_bytes());
        }
        while let Ok(Some(s)) = self.feedback.try_recv() {
            self.log.record(
                Dir::In,
                &self.keys.action_feedback(),
                &s.payload().to_bytes(),
            );
        }
        let ack: Option<GoalAck> = query(
            &self.session,
            &self.log,
            &self.keys.action_goal(),
            "goal ack",
            encode(&goal),
            self.accept,
        )
        .map_err(|e| refused(e, RobotError::Rejected))?;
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
        self.set_in_flight(Some(goal_id));
        // The bridge ends the goal by its deadline (with `timeout` if it must); allow the
        // result time to travel before cancelling it ourselves.
        let deadline = Instant::now() + self.action + RESULT_TRAVEL;
        let mut shown = Shown::default();
        loop {
            if let Err(e) = self.check_alive() {
                return Err(match e {
                    RobotError::Unavailable(why) => {
                        self.orphan = Some(goal_id);
                        RobotError::Unavailable(format!("{why} during goal {goal_id}"))
                    }
                    e => e,
                });
            }
            if Instant::now() >= deadline {
                return self.cancel_and_settle(goal_id);
            }
            if let Some(c) = ctx.inbox.preempting() {
                return self.preempt(goal_id, c);
            }
            self.forward_feedback(ctx, goal_id, kind, &mut shown);
            if let Some(r) = self.next_result(goal_id, POLL)? {
                return Ok(r);
            }
        }
    }

    /// The next fresh result for `goal_id` within `wait`, if one comes. Results for other
    /// goals (stale) and repeated or older `seq`s are logged and skipped; a result in
    /// another frame than `map` is refused.
    fn next_result(
        &mut self,
        goal_id: u64,
        wait: Duration,
    ) -> Result<Option<ActionResult>, RobotError> {
        let Ok(Some(s)) = self.results.recv_timeout(wait) else {
            return Ok(None);
        };
        let bytes = s.payload().to_bytes();
        self.log.record(Dir::In, &self.keys.action_result(), &bytes);
        let r: ActionResult = match decode("action result", &bytes) {
            Ok(r) => r,
            Err(e @ protocol::CodecError::Version { .. }) => {
                return Err(RobotError::Incompatible(e.to_string()));
            }
            Err(e) => {
                eprintln!("executor: ignoring a malformed result: {e}");
                return Ok(None);
            }
        };
        if r.goal_id != goal_id {
            eprintln!(
                "executor: ignoring a stale result for goal {} (waiting for {goal_id})",
                r.goal_id
            );
            return Ok(None);
        }
        r.header
            .expect("action result", MAP_FRAME)
            .map_err(|e| RobotError::Incompatible(e.to_string()))?;
        self.check_generation();
        match self.seq.judge(r.seq) {
            SeqVerdict::Fresh => Ok(Some(r)),
            v => {
                eprintln!(
                    "executor: ignoring a {v:?} result seq {} for goal {goal_id}",
                    r.seq
                );
                Ok(None)
            }
        }
    }

    /// Passes the bridge's feedback on `goal_id` to the command's progress sink: each new
    /// phase at once, progress within a phase at most every [`FEEDBACK_SHOWN_EVERY`].
    fn forward_feedback(
        &mut self,
        ctx: &CommandContext<'_>,
        goal_id: u64,
        kind: &str,
        shown: &mut Shown,
    ) {
        while let Ok(Some(s)) = self.feedback.try_recv() {
            let bytes = s.payload().to_bytes();
            self.log
                .record(Dir::In, &self.keys.action_feedback(), &bytes);
            let f = match decode::<ActionFeedback>("action feedback", &bytes) {
                Ok(f) if f.goal_id == goal_id && f.header.frame_id == MAP_FRAME => f,
                Ok(_) => continue,
                Err(e) => {
                    eprintln!("executor: ignoring malformed feedback: {e}");
                    continue;
                }
            };
            let new_phase = shown.phase.as_deref() != Some(f.phase.as_str());
            if new_phase || shown.at.is_none_or(|t| t.elapsed() >= FEEDBACK_SHOWN_EVERY) {
                shown.phase = Some(f.phase.clone());
                shown.at = Some(Instant::now());
                ctx.progress.progress(GoalProgress {
                    goal_id,
                    kind: kind.into(),
                    phase: f.phase,
                    fraction: f.progress,
                    robot: f.robot,
                });
            }
        }
    }

    /// Cancels `goal_id` and waits, as the cancel rule allows, for its terminal result; if
    /// none is published, asks the bridge's status for it (the publication may have been
    /// lost). `None` when neither gives it.
    fn cancel_and_wait(&mut self, goal_id: u64) -> Result<Option<ActionResult>, RobotError> {
        self.cancel(goal_id);
        let until = Instant::now() + Duration::from_secs_f64(CANCEL_RESULT_WITHIN_S);
        let mut got = None;
        while got.is_none() && Instant::now() < until {
            got = self.next_result(goal_id, POLL)?;
        }
        if got.is_none() {
            got = self
                .status()
                .ok()
                .and_then(|s| s.last_result)
                .filter(|r| r.goal_id == goal_id);
        }
        Ok(got)
    }

    /// An operator command arrived during the goal: cancel it, so the base stops (or the
    /// arm at its next safe point). A goal that ended on its own first keeps its outcome.
    fn preempt(&mut self, goal_id: u64, c: Control) -> Result<ActionResult, RobotError> {
        match self.cancel_and_wait(goal_id)? {
            Some(r) if r.outcome != Outcome::Cancelled => Ok(r),
            Some(_) => Err(RobotError::Preempted(format!(
                "{c:?}: goal {goal_id} cancelled"
            ))),
            None => Err(RobotError::Preempted(format!(
                "{c:?}: goal {goal_id} cancelled; no result followed within {CANCEL_RESULT_WITHIN_S} s"
            ))),
        }
    }

    /// A goal orphaned by a bridge that seemed gone mid-goal (`orphan`): if the bridge that
    /// is back still runs it (a blip of the link, not a restart), cancel it and wait for its
    /// end, so the next goal is not refused as busy; a restarted bridge has no such goal.
    /// Its result, if one comes, is only logged: the machine replanned from a fresh look.
    fn settle_orphan(&mut self) -> Result<(), RobotError> {
        let Some(orphan) = self.orphan else {
            return Ok(());
        };
        let running = self.status()?.goal.map(|g| g.goal_id);
        if running == Some(orphan) {
            eprintln!(
                "executor: goal {orphan} is still running after the bridge came back; cancelling it"
            );
            let _ = self.cancel_and_wait(orphan)?;
        }
        self.orphan = None;
        Ok(())
    }

    /// The goal outlived its deadline: cancel it and take its terminal result.
    fn cancel_and_settle(&mut self, goal_id: u64) -> Result<ActionResult, RobotError> {
        let overdue = format!(
            "goal {goal_id} gave no result within its {} s deadline",
            self.action.as_secs_f64()
        );
        match self.cancel_and_wait(goal_id)? {
            Some(r) if r.outcome != Outcome::Cancelled => Ok(r),
            Some(_) => Err(RobotError::Timeout(format!("{overdue}; cancelled"))),
            None => Err(RobotError::Timeout(format!(
                "{overdue}; cancelled, and no result followed within {CANCEL_RESULT_WITHIN_S} s"
            ))),
        }
    }

    fn cancel(&self, goal_id: u64) {
        self.cancel_handle().cancel_goal(goal_id, self.accept);
    }
}

/// How often a running goal looks at the inbox and for its result: bounds the latency from
/// an operator command to the cancel.
const POLL: Duration = Duration::from_millis(10);
/// Time allowed for a result to arrive after the goal's deadline.
const RESULT_TRAVEL: Duration = Duration::from_secs(1);
/// Progress within one phase is shown at most this often.
const FEEDBACK_SHOWN_EVERY: Duration = Duration::from_millis(250);

/// What feedback was last shown.
#[derive(Default)]
struct Shown {
    phase: Option<String>,
    at: Option<Instant>,
}

/// A query error as a robot error: another protocol version is [`RobotError::Incompatible`],
/// anything else `other`.
fn refused(e: QueryError, other: fn(String) -> RobotError) -> RobotError {
    match e {
        QueryError::Incompatible(m) => RobotError::Incompatible(m),
        QueryError::Failed(m) => other(m),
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
        let r = self.run(ctx, Command::Navigate { pose: *goal })?;
        outcome(&r).map(|()| r.robot)
    }
}

impl ZenohRobot {
    /// The pick (or place) command for a resolved manipulation: the gripper closes on a
    /// pick and opens to `gripper.open_width` on a place.
    fn arm_command(&self, pick: bool, m: &Manipulation) -> Command {
        let g = &self.gripper;
        let (object, position, yaw) = (m.object.clone(), m.position, m.yaw);
        let arm = m.arm_motion(GripperGoal {
            position: if pick { 0.0 } else { g.open_width },
            max_effort: g.max_effort,
        });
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

impl Manipulate for ZenohRobot {
    fn pick(&mut self, ctx: &CommandContext<'_>, m: &Manipulation) -> Result<(), RobotError> {
        let r = self.run(ctx, self.arm_command(true, m))?;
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
        let r = self.run(ctx, self.arm_command(false, m))?;
        outcome(&r)
    }
}

impl Observe for ZenohRobot {
    fn observe(&mut self, look: &Look) -> Result<Observation, RobotError> {
        self.check_alive()?;
        self.observe_n += 1;
        let request_id = format!("obs-{}-{}", self.next_goal, self.observe_n);
        let o: Option<Observation> = query(
            &self.session,
            &self.log,
            &self.keys.observe(),
            "observation",
            encode(&ObserveRequest {
                look_at: look.look_at.clone(),
                expect: look.expect.clone(),
                ..ObserveRequest::new(request_id.clone())
            }),
            self.observe_timeout,
        )
        .and_then(|r| answering(r, "observation", &request_id))
        .map_err(|e| refused(e, RobotError::Timeout))?;
        match o {
            None => Err(RobotError::Timeout("perception did not answer".into())),
            Some(o) => {
                o.header
                    .expect("observation", MAP_FRAME)
                    .map_err(|e| RobotError::Incompatible(e.to_string()))?;
                Ok(o)
            }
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
        .and_then(|r| answering(r, "robot status", &request_id))
        .map_err(|e| refused(e, RobotError::Rejected))?;
        s.ok_or_else(|| RobotError::Unavailable("no bridge answered the status query".into()))
    }
}

impl Robot for ZenohRobot {
    fn cancel_leftover(&mut self) -> Result<Option<String>, RobotError> {
        let Some(g) = self.status()?.goal else {
            return Ok(None);
        };
        let end = match self.cancel_and_wait(g.goal_id)? {
            Some(r) => format!("ended {:?}", r.outcome),
            None => format!("no result within {CANCEL_RESULT_WITHIN_S} s"),
        };
        Ok(Some(format!(
            "{} goal {} of task {} ({end})",
            g.kind, g.goal_id, g.task_id
        )))
    }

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
