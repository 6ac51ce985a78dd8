//! The robot bridge over Zenoh.
//!
//! Robot goals follow the ROS-action pattern of `docs/PROTOCOL.md`: a short query that
//! accepts the goal, then feedback and a result by publication, matched on `goal_id`;
//! results for other goals (stale) and repeated `seq`s (duplicates) are logged and ignored.
//! Bridge liveliness is followed by a liveliness subscriber: when the token goes and the
//! heartbeats stop, or the token stays gone for the heartbeat window
//! (`timeouts.heartbeat_miss_s`), a pending goal fails with `Unavailable` instead of waiting
//! for its timeout. A shorter gap while the heartbeats keep coming (a link re-established
//! under a flood) is waited out; when the token is back the bridge's status says whether it
//! still runs the goal (wait on) or ended it meanwhile (its last result is the end). A goal is a
//! [`ZenohGoal`] handle: the machine waits on it and decides when to cancel it; the handle
//! carries the cancel and brings back the end, within the cancel rule's window.

use super::heartbeat::LastBeat;
use super::presence::Presence;
use super::{QueryError, answering, query};
use crate::capabilities::{
    GoalEvent, GoalHandle, Look, Manipulate, Manipulation, Navigate, Observe, Robot, RobotError,
};
use crate::config::Config;
use crate::config::GripperConfig;
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::operator::GoalProgress;
use protocol::pubsub::{Subscription, subscribe};
use protocol::robot::{
    ActionFeedback, ActionGoal, ActionResult, CancelRequest, Command, GoalAck, Observation,
    ObserveRequest, Outcome, RobotStatus, RobotStatusRequest,
};
use protocol::{CANCEL_RESULT_WITHIN_S, Header, MAP_FRAME, Pose2, SeqFilter, SeqVerdict, VERSION};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::Session;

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
    results: Subscription<ActionResult>,
    feedback: Subscription<ActionFeedback>,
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
    key: protocol::keys::Query<CancelRequest, protocol::robot::CancelAck>,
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
        let _ = query(
            &self.session,
            &self.log,
            &self.key,
            "cancel ack",
            &CancelRequest {
                v: VERSION,
                goal_id,
            },
            timeout,
        );
    }
}

impl ZenohRobot {
    pub fn new(session: &Session, cfg: &Config, log: Arc<WireLog>) -> Result<Self, String> {
        let keys = Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?;
        let (presence, sub) = Presence::follow(session, &keys.typed().robot_alive())?;
        let (heartbeat, hb_sub) = LastBeat::follow(session, &keys.typed().robot_heartbeat())?;
        let results = subscribe(session, &keys.typed().action_result())?;
        let feedback = subscribe(session, &keys.typed().action_feedback())?;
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
            key: self.keys.typed().action_cancel(),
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

    /// Sends `command` for task `task_id` and returns once the bridge has accepted it:
    /// the goal's id and deadline (the bridge's own deadline and the time its result needs
    /// to travel). A goal orphaned earlier is ended first (`settle_orphan`).
    fn send(&mut self, task_id: &str, command: Command) -> Result<(u64, Instant), RobotError> {
        self.check_alive()?;
        self.check_generation();
        self.settle_orphan()?;
        self.next_goal += 1;
        let goal_id = self.next_goal;
        let goal = ActionGoal {
            v: VERSION,
            goal_id,
            task_id: task_id.to_string(),
            header: Header::map(),
            deadline_s: self.action.as_secs_f64(),
            command,
        };
        // Drop results and feedback that arrived while idle (late ones of earlier goals).
        while let Some(r) = self.results.try_next() {
            self.log.record(Dir::In, self.results.key(), &r.bytes);
        }
        while let Some(f) = self.feedback.try_next() {
            self.log.record(Dir::In, self.feedback.key(), &f.bytes);
        }
        let ack: Option<GoalAck> = query(
            &self.session,
            &self.log,
            &self.keys.typed().action_goal(),
            "goal ack",
            &goal,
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
        // result time to travel before the goal counts as overdue.
        Ok((goal_id, Instant::now() + self.action + RESULT_TRAVEL))
    }

    /// Sends `command` and wraps it in its handle; `output` makes a result the goal's output.
    fn start<T>(
        &mut self,
        task_id: &str,
        command: Command,
        output: impl Fn(&ActionResult) -> Result<T, RobotError> + 'static,
    ) -> Result<ZenohGoal<'_, T>, RobotError> {
        let kind = command.name();
        let (goal_id, deadline) = self.send(task_id, command)?;
        Ok(ZenohGoal {
            robot: self,
            goal_id,
            kind,
            deadline,
            cancelled: None,
            token_gone: None,
            ended: false,
            output: Box::new(output),
        })
    }

    /// The next fresh result for `goal_id` within `wait`, if one comes. Results for other
    /// goals (stale) and repeated or older `seq`s are logged and skipped; a result in
    /// another frame than `map` is refused.
    fn next_result(
        &mut self,
        goal_id: u64,
        wait: Duration,
    ) -> Result<Option<ActionResult>, RobotError> {
        let Some(got) = self.results.next_within(wait) else {
            return Ok(None);
        };
        self.log.record(Dir::In, self.results.key(), &got.bytes);
        let r: ActionResult = match got.message {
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

    /// The next feedback on `goal_id` that has come, if any (others are logged and skipped).
    fn next_feedback(&mut self, goal_id: u64, kind: &str) -> Option<GoalProgress> {
        while let Some(got) = self.feedback.try_next() {
            self.log.record(Dir::In, self.feedback.key(), &got.bytes);
            match got.message {
                Ok(f) if f.goal_id == goal_id && f.header.frame_id == MAP_FRAME => {
                    return Some(GoalProgress {
                        goal_id,
                        kind: kind.into(),
                        phase: f.phase,
                        fraction: f.progress,
                        robot: f.robot,
                    });
                }
                Ok(_) => {}
                Err(e) => eprintln!("executor: ignoring malformed feedback: {e}"),
            }
        }
        None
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
            got = self.last_result_of(goal_id);
        }
        Ok(got)
    }

    /// The bridge's last result, if its status query answers and it is `goal_id`'s: for a
    /// result whose publication was lost.
    fn last_result_of(&mut self, goal_id: u64) -> Option<ActionResult> {
        self.status()
            .ok()
            .and_then(|s| s.last_result)
            .filter(|r| r.goal_id == goal_id)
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

    fn cancel(&self, goal_id: u64) {
        self.cancel_handle().cancel_goal(goal_id, self.accept);
    }
}

/// How long one wait for a result blocks at most, so liveliness and feedback are looked
/// at between.
const POLL: Duration = Duration::from_millis(10);
/// Time allowed for a result to arrive after the goal's deadline.
const RESULT_TRAVEL: Duration = Duration::from_secs(1);

/// A goal the bridge has accepted ([`GoalHandle`]). Dropped before its end, the goal is
/// left to [`ZenohRobot::settle_orphan`], which ends it before the next one.
pub struct ZenohGoal<'r, T> {
    robot: &'r mut ZenohRobot,
    goal_id: u64,
    kind: &'static str,
    deadline: Instant,
    /// When the cancel was acknowledged (or given up on): the cancel window runs from here.
    cancelled: Option<Instant>,
    /// Since when the bridge's liveliness token has been gone while this goal runs, if it
    /// is: a gap shorter than the heartbeat window is waited out ([`ZenohGoal::wait`]).
    token_gone: Option<Instant>,
    ended: bool,
    output: Output<T>,
}

/// From a goal's result to its output.
type Output<T> = Box<dyn Fn(&ActionResult) -> Result<T, RobotError>>;

impl<T> std::fmt::Debug for ZenohGoal<'_, T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohGoal")
            .field("goal_id", &self.goal_id)
            .field("kind", &self.kind)
            .field("cancelled", &self.cancelled)
            .finish_non_exhaustive()
    }
}

impl<T> ZenohGoal<'_, T> {
    fn end(&mut self, r: Result<T, RobotError>) -> Option<GoalEvent<T>> {
        self.ended = true;
        Some(GoalEvent::Ended(r))
    }

    /// The goal's output from its result; a cancelled end of a goal we cancelled is
    /// [`RobotError::Cancelled`] (one the bridge cancelled on its own is a refusal).
    fn output_of(&self, r: &ActionResult) -> Result<T, RobotError> {
        match (&r.outcome, self.cancelled) {
            (Outcome::Cancelled, Some(_)) => Err(RobotError::Cancelled(format!(
                "goal {} cancelled",
                self.goal_id
            ))),
            _ => (self.output)(r),
        }
    }

    /// The bridge's token is back after a gap shorter than the heartbeat window: this goal
    /// goes on if the bridge still runs it (`None`: keep waiting); otherwise it ended
    /// during the gap, and its end is the bridge's last result for it (or, with none, the
    /// bridge lost it: unavailable, left to the orphan rule like any lost goal).
    fn after_token_gap(&mut self, since: Instant) -> Option<Option<GoalEvent<T>>> {
        let gap = since.elapsed().as_secs_f64();
        let id = self.goal_id;
        let status = self.robot.status();
        let running = status
            .as_ref()
            .ok()
            .and_then(|s| s.goal.as_ref().map(|g| g.goal_id));
        eprintln!(
            "executor: the robot's liveliness token came back after {gap:.2} s during goal {id}; \
             the bridge runs {running:?}"
        );
        if running == Some(id) {
            return None;
        }
        let last = status
            .ok()
            .and_then(|s| s.last_result)
            .filter(|r| r.goal_id == id);
        Some(match last {
            Some(r) => {
                let r = self.output_of(&r);
                self.end(r)
            }
            None => {
                self.robot.orphan = Some(id);
                self.end(Err(RobotError::Unavailable(format!(
                    "goal {id} is not the bridge's after its token was gone {gap:.2} s"
                ))))
            }
        })
    }

    /// The cancel window has passed with no result published: the bridge's status may
    /// have it (the publication may have been lost).
    fn end_from_status(&mut self) -> Option<GoalEvent<T>> {
        let id = self.goal_id;
        let r = match self.robot.last_result_of(id) {
            Some(r) => self.output_of(&r),
            None => Err(RobotError::Cancelled(format!(
                "goal {id} cancelled; no result followed within {CANCEL_RESULT_WITHIN_S} s"
            ))),
        };
        self.end(r)
    }
}

impl<T> GoalHandle<T> for ZenohGoal<'_, T> {
    fn goal_id(&self) -> u64 {
        self.goal_id
    }

    fn deadline(&self) -> Instant {
        self.deadline
    }

    fn wait(&mut self, until: Instant) -> Option<GoalEvent<T>> {
        if self.ended {
            return None;
        }
        let window = self
            .cancelled
            .map(|t| t + Duration::from_secs_f64(CANCEL_RESULT_WITHIN_S));
        loop {
            match self.robot.check_alive() {
                Ok(()) => {
                    if let Some(since) = self.token_gone.take()
                        && let Some(end) = self.after_token_gap(since)
                    {
                        return end;
                    }
                }
                // The token went but the heartbeats have not stopped: a blip (a link
                // re-established under load, a router restart) rather than a lost bridge,
                // waited out for the heartbeat window. Results still arrive meanwhile.
                Err(RobotError::Unavailable(_))
                    if !self.robot.presence.is_up()
                        && !self.robot.heartbeat.stopped(self.robot.heartbeat_miss)
                        && self.token_gone.get_or_insert_with(Instant::now).elapsed()
                            < self.robot.heartbeat_miss => {}
                Err(e) => {
                    let e = match e {
                        RobotError::Unavailable(why) => {
                            self.robot.orphan = Some(self.goal_id);
                            RobotError::Unavailable(format!("{why} during goal {}", self.goal_id))
                        }
                        e => e,
                    };
                    return self.end(Err(e));
                }
            }
            if let Some(p) = self.robot.next_feedback(self.goal_id, self.kind) {
                return Some(GoalEvent::Progress(p));
            }
            let now = Instant::now();
            if window.is_some_and(|w| now >= w) {
                return self.end_from_status();
            }
            if now >= until {
                return None;
            }
            let step = POLL
                .min(until - now)
                .min(window.map_or(POLL, |w| w.saturating_duration_since(now)));
            match self.robot.next_result(self.goal_id, step) {
                Err(e) => return self.end(Err(e)),
                Ok(Some(r)) => {
                    let r = self.output_of(&r);
                    return self.end(r);
                }
                Ok(None) => {}
            }
        }
    }

    fn cancel(&mut self) {
        if self.cancelled.is_none() && !self.ended {
            self.robot.cancel(self.goal_id);
            self.cancelled = Some(Instant::now());
        }
    }
}

impl<T> Drop for ZenohGoal<'_, T> {
    fn drop(&mut self) {
        self.robot.set_in_flight(None);
        if !self.ended {
            self.robot.orphan = Some(self.goal_id);
        }
    }
}

/// A query error as a robot error: another protocol version is [`RobotError::Incompatible`],
/// anything else `other`.
fn refused(e: QueryError, other: fn(String) -> RobotError) -> RobotError {
    match e {
        QueryError::Incompatible(m) => RobotError::Incompatible(m),
        QueryError::Failed(m) | QueryError::Malformed(m) => other(m),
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
    type Goal<'a> = ZenohGoal<'a, Pose2>;

    fn navigate(&mut self, task_id: &str, goal: &Pose2) -> Result<Self::Goal<'_>, RobotError> {
        self.start(task_id, Command::Navigate { pose: *goal }, |r| {
            outcome(r).map(|()| r.robot)
        })
    }
}

impl ZenohRobot {
    /// The pick (or place) command for a resolved manipulation: the gripper closes on a
    /// pick and opens to `gripper.open_width` on a place.
    fn arm_command(&self, pick: bool, m: &Manipulation) -> Command {
        m.command(pick, self.gripper.goal(pick))
    }
}

impl Manipulate for ZenohRobot {
    type Goal<'a> = ZenohGoal<'a, ()>;

    fn pick(&mut self, task_id: &str, m: &Manipulation) -> Result<Self::Goal<'_>, RobotError> {
        let object = m.object.clone();
        self.start(task_id, self.arm_command(true, m), move |r| {
            outcome(r)?;
            if r.holding.as_deref() != Some(object.as_str()) {
                return Err(RobotError::Failed {
                    reason: protocol::robot::Failure::GraspMissed,
                    message: format!("pick reported success but holds {:?}", r.holding),
                });
            }
            Ok(())
        })
    }

    fn place(&mut self, task_id: &str, m: &Manipulation) -> Result<Self::Goal<'_>, RobotError> {
        self.start(task_id, self.arm_command(false, m), outcome)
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
            &self.keys.typed().observe(),
            "observation",
            &ObserveRequest {
                look_at: look.look_at.clone(),
                expect: look.expect.clone(),
                ..ObserveRequest::new(request_id.clone())
            },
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
            &self.keys.typed().robot_status(),
            "robot status",
            &RobotStatusRequest {
                v: VERSION,
                request_id: request_id.clone(),
            },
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
