//! The capability traits over Zenoh, the operator command server, and status and event
//! publication. Everything here uses zenoh's blocking API (`Wait`) from plain threads: the
//! state machine is sequential, and zenoh runs its own multi-thread runtime underneath.
//!
//! Robot goals follow the ROS-action pattern of `docs/PROTOCOL.md`: a short query that
//! accepts the goal, then feedback and a result by publication, matched on `goal_id`;
//! results for other goals (stale) and repeated `seq`s (duplicates) are logged and ignored.
//! Bridge liveliness is followed by a liveliness subscriber: when the token goes, a pending
//! goal fails with `Unavailable` at once instead of waiting for its timeout.

use crate::capabilities::{
    Manipulate, Manipulation, Navigate, Observe, PlanRequest, PlanService, PlanServiceError, Robot,
    RobotError,
};
use crate::config::Config;
use crate::core::{Control, Reporter};
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::operator::{Event, OpCommand, OperatorCommand, OperatorReply, State, Status, Task};
use protocol::planning::{PlanReply, PlanResult};
use protocol::robot::{
    ActionGoal, ActionResult, CancelRequest, Command, GoalAck, Observation, ObserveRequest, Outcome,
};
use protocol::{SeqFilter, SeqVerdict, VERSION, decode, encode};
use robot_description::Pose2;
use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::Sender;
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};
use zenoh::bytes::Encoding;
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

pub use protocol::session::{open, zenoh_config};

/// Sends a query and decodes the first good reply; `Ok(None)` when nobody answered.
fn query<T: serde::de::DeserializeOwned>(
    session: &Session,
    log: &WireLog,
    key: &str,
    what: &'static str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Option<T>, String> {
    log.record(Dir::Out, key, &payload);
    let replies = session
        .get(key)
        .payload(payload)
        .encoding(Encoding::APPLICATION_JSON)
        .timeout(timeout)
        .wait()
        .map_err(|e| e.to_string())?;
    let deadline = Instant::now() + timeout + Duration::from_millis(200);
    if let Ok(Some(reply)) =
        replies.recv_timeout(deadline.saturating_duration_since(Instant::now()))
    {
        // The first reply decides: one queryable serves each of our keys.
        match reply.result() {
            Ok(sample) => {
                let bytes = sample.payload().to_bytes();
                log.record(Dir::In, key, &bytes);
                return decode::<T>(what, &bytes)
                    .map(Some)
                    .map_err(|e| e.to_string());
            }
            Err(e) => {
                let bytes = e.payload().to_bytes();
                log.record(Dir::In, key, &bytes);
                return Err(String::from_utf8_lossy(&bytes).into());
            }
        }
    }
    Ok(None)
}

/// Follows a liveliness token: `true` while present.
#[derive(Clone, Debug)]
pub struct Presence {
    state: Arc<(Mutex<(bool, u64)>, Condvar)>,
}

impl Presence {
    /// Subscribes (with history) to `key`'s token.
    pub fn follow(
        session: &Session,
        key: &str,
    ) -> Result<(Self, zenoh::pubsub::Subscriber<()>), String> {
        let state = Arc::new((Mutex::new((false, 0u64)), Condvar::new()));
        let s2 = state.clone();
        let sub = session
            .liveliness()
            .declare_subscriber(key)
            .history(true)
            .callback(move |sample: Sample| {
                let (m, cv) = &*s2;
                let mut g = m.lock().unwrap_or_else(|p| p.into_inner());
                let up = sample.kind() == SampleKind::Put;
                if up && !g.0 {
                    g.1 += 1;
                }
                g.0 = up;
                cv.notify_all();
            })
            .wait()
            .map_err(|e| e.to_string())?;
        Ok((Self { state }, sub))
    }

    pub fn is_up(&self) -> bool {
        self.state.0.lock().unwrap_or_else(|p| p.into_inner()).0
    }

    /// How many times the token has appeared (a new bridge session each time).
    pub fn generation(&self) -> u64 {
        self.state.0.lock().unwrap_or_else(|p| p.into_inner()).1
    }

    /// Waits until the token is present, at most `timeout`.
    pub fn wait_up(&self, timeout: Duration) -> bool {
        let (m, cv) = &*self.state;
        let g = m.lock().unwrap_or_else(|p| p.into_inner());
        let (g, _) = cv
            .wait_timeout_while(g, timeout, |g| !g.0)
            .unwrap_or_else(|p| p.into_inner());
        g.0
    }
}

/// The robot over Zenoh.
#[derive(Debug)]
pub struct ZenohRobot {
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    presence: Presence,
    _presence_sub: zenoh::pubsub::Subscriber<()>,
    results: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    next_goal: u64,
    seq: SeqFilter,
    generation: u64,
    task_id: Arc<Mutex<String>>,
    accept: Duration,
    action: Duration,
    observe_timeout: Duration,
    observe_n: u64,
}

impl ZenohRobot {
    pub fn new(
        session: &Session,
        cfg: &Config,
        log: Arc<WireLog>,
        task_id: Arc<Mutex<String>>,
    ) -> Result<Self, String> {
        let keys = Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?;
        let (presence, sub) = Presence::follow(session, &keys.robot_alive())?;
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
            results,
            next_goal,
            seq: SeqFilter::default(),
            generation: 0,
            task_id,
            accept: Duration::from_secs_f64(cfg.timeouts.accept_s),
            action: Duration::from_secs_f64(cfg.timeouts.action_s),
            observe_timeout: Duration::from_secs_f64(cfg.timeouts.observe_s),
            observe_n: 0,
        })
    }

    fn check_generation(&mut self) {
        // A restarted bridge starts its seq again.
        let g = self.presence.generation();
        if g != self.generation {
            self.generation = g;
            self.seq.reset();
        }
    }

    fn run(&mut self, command: Command) -> Result<ActionResult, RobotError> {
        if !self.presence.is_up() {
            return Err(RobotError::Unavailable(
                "robot liveliness token is absent".into(),
            ));
        }
        self.check_generation();
        self.next_goal += 1;
        let goal_id = self.next_goal;
        let task_id = self
            .task_id
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone();
        let goal = ActionGoal {
            v: VERSION,
            goal_id,
            task_id,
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
            if !self.presence.is_up() {
                return Err(RobotError::Unavailable(format!(
                    "robot liveliness lost during goal {goal_id}"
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
            reason: *reason,
            message: message.clone(),
        }),
        Outcome::Cancelled => Err(RobotError::Rejected("the goal was cancelled".into())),
    }
}

impl Navigate for ZenohRobot {
    fn navigate(&mut self, goal: &Pose2) -> Result<Pose2, RobotError> {
        let r = self.run(Command::Navigate { pose: *goal })?;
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
    fn pick(&mut self, m: &Manipulation) -> Result<(), RobotError> {
        let r = self.run(arm_command(true, m))?;
        outcome(&r)?;
        if r.holding.as_deref() != Some(m.object.as_str()) {
            return Err(RobotError::Failed {
                reason: protocol::robot::Failure::GraspMissed,
                message: format!("pick reported success but holds {:?}", r.holding),
            });
        }
        Ok(())
    }

    fn place(&mut self, m: &Manipulation) -> Result<(), RobotError> {
        let r = self.run(arm_command(false, m))?;
        outcome(&r)
    }
}

impl Observe for ZenohRobot {
    fn observe(&mut self) -> Result<Observation, RobotError> {
        if !self.presence.is_up() {
            return Err(RobotError::Unavailable(
                "robot liveliness token is absent".into(),
            ));
        }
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

impl Robot for ZenohRobot {
    fn wait_available(&mut self, timeout: Duration) -> bool {
        self.presence.wait_up(timeout)
    }
}

/// The planner service over Zenoh.
#[derive(Debug)]
pub struct ZenohPlanner {
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    margin: Duration,
}

impl ZenohPlanner {
    pub fn new(session: &Session, cfg: &Config, log: Arc<WireLog>) -> Result<Self, String> {
        Ok(Self {
            session: session.clone(),
            keys: Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?,
            log,
            margin: Duration::from_secs_f64(cfg.timeouts.plan_reply_margin_s.max(0.5)),
        })
    }
}

impl PlanService for ZenohPlanner {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
        let timeout = Duration::from_secs_f64(req.timeout_s) + self.margin;
        let reply: Option<PlanReply> = query(
            &self.session,
            &self.log,
            &self.keys.plan_request(),
            "plan reply",
            encode(req),
            timeout,
        )
        .map_err(PlanServiceError::Unavailable)?;
        match reply {
            None => Err(PlanServiceError::Unavailable(
                "no planner service answered".into(),
            )),
            Some(r) if r.request_id != req.request_id => Err(PlanServiceError::Unavailable(
                format!("reply for {} instead of {}", r.request_id, req.request_id),
            )),
            Some(r) => match r.result {
                PlanResult::Solved { plan } => Ok(plan),
                PlanResult::Error { kind, message } => {
                    Err(PlanServiceError::Refused { kind, message })
                }
            },
        }
    }
}

/// Publishes status and events, keeps the latest status for the command server, logs.
#[derive(Debug)]
pub struct ZenohReporter {
    status_pub: zenoh::pubsub::Publisher<'static>,
    events_pub: zenoh::pubsub::Publisher<'static>,
    keys: Keys,
    log: Arc<WireLog>,
    latest: Arc<Mutex<Status>>,
    echo: bool,
}

impl ZenohReporter {
    pub fn new(
        session: &Session,
        keys: &Keys,
        log: Arc<WireLog>,
        latest: Arc<Mutex<Status>>,
        echo: bool,
    ) -> Result<Self, String> {
        let p = |k: String| {
            session
                .declare_publisher(k)
                .encoding(Encoding::APPLICATION_JSON)
                .wait()
                .map_err(|e| e.to_string())
        };
        Ok(Self {
            status_pub: p(keys.status())?,
            events_pub: p(keys.events())?,
            keys: keys.clone(),
            log,
            latest,
            echo,
        })
    }
}

impl Reporter for ZenohReporter {
    fn status(&mut self, s: &Status) {
        *self.latest.lock().unwrap_or_else(|p| p.into_inner()) = s.clone();
        let b = encode(s);
        self.log.record(Dir::Out, &self.keys.status(), &b);
        if let Err(e) = self.status_pub.put(b).wait() {
            eprintln!("executor: cannot publish status: {e}");
        }
    }

    fn event(&mut self, e: &Event) {
        if self.echo {
            let obj = e.object.as_deref().unwrap_or("");
            eprintln!("[{:7.2}] {} {:?} {obj} {}", e.t, e.step, e.phase, e.detail);
        }
        let b = encode(e);
        self.log.record(Dir::Out, &self.keys.events(), &b);
        if let Err(err) = self.events_pub.put(b).wait() {
            eprintln!("executor: cannot publish an event: {err}");
        }
    }
}

/// What the command server shares with the main loop.
#[derive(Clone, Debug)]
pub struct Shared {
    pub latest: Arc<Mutex<Status>>,
    /// A task is accepted and not finished.
    pub busy: Arc<AtomicBool>,
}

/// Decides an operator command against the current status; `Ok` forwards it.
pub fn judge_command(cmd: &OpCommand, busy: bool, state: State) -> Result<(), String> {
    match cmd {
        OpCommand::Submit { .. } if busy => Err("a task is already running; abort it first".into()),
        OpCommand::Status | OpCommand::Submit { .. } => Ok(()),
        _ if !busy => Err(format!("no task is running; `{}` does nothing", cmd.name())),
        OpCommand::Resume if state != State::Paused => Err("not paused".into()),
        _ => Ok(()),
    }
}

/// Serves `executor/command` until the session closes: answers every query at once with
/// accepted/rejected and the status; forwards accepted commands. A repeated command id gets
/// its first answer again and is not executed twice.
pub fn serve_operator(
    session: &Session,
    keys: &Keys,
    log: Arc<WireLog>,
    shared: Shared,
    world: crate::world::World,
    control: Sender<Control>,
    submit: Sender<Task>,
) -> Result<std::thread::JoinHandle<()>, String> {
    let q = session
        .declare_queryable(keys.operator_command())
        .wait()
        .map_err(|e| e.to_string())?;
    let key = keys.operator_command();
    Ok(std::thread::spawn(move || {
        let mut answered: HashMap<String, Vec<u8>> = HashMap::new();
        while let Ok(query) = q.recv() {
            let bytes = query
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            log.record(Dir::In, &key, &bytes);
            let status = shared
                .latest
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .clone();
            let reply = match decode::<OperatorCommand>("operator command", &bytes) {
                Err(e) => OperatorReply {
                    v: VERSION,
                    command_id: String::new(),
                    accepted: false,
                    reason: Some(e.to_string()),
                    status,
                },
                Ok(c) => {
                    if let Some(prev) = answered.get(&c.command_id) {
                        eprintln!(
                            "executor: duplicate command id {}; answering again",
                            c.command_id
                        );
                        log.record(Dir::Out, &key, prev);
                        let _ = query
                            .reply(query.key_expr().clone(), prev.clone())
                            .encoding(Encoding::APPLICATION_JSON)
                            .wait();
                        continue;
                    }
                    let busy = shared.busy.load(Ordering::SeqCst);
                    let mut verdict = judge_command(&c.command, busy, status.state);
                    if let (Ok(()), OpCommand::Submit { task }) = (&verdict, &c.command) {
                        verdict = world.check_task(task);
                    }
                    if verdict.is_ok() {
                        let sent = match &c.command {
                            OpCommand::Submit { task } => {
                                shared.busy.store(true, Ordering::SeqCst);
                                submit.send(task.clone()).is_ok()
                            }
                            OpCommand::Replan => control.send(Control::Replan).is_ok(),
                            OpCommand::Pause => control.send(Control::Pause).is_ok(),
                            OpCommand::Resume => control.send(Control::Resume).is_ok(),
                            OpCommand::Abort => control.send(Control::Abort).is_ok(),
                            OpCommand::Status => true,
                        };
                        if !sent {
                            verdict = Err("the executor is shutting down".into());
                        }
                    }
                    let r = OperatorReply {
                        v: VERSION,
                        command_id: c.command_id.clone(),
                        accepted: verdict.is_ok(),
                        reason: verdict.err(),
                        status,
                    };
                    answered.insert(c.command_id, encode(&r));
                    r
                }
            };
            let b = encode(&reply);
            log.record(Dir::Out, &key, &b);
            if let Err(e) = query
                .reply(query.key_expr().clone(), b)
                .encoding(Encoding::APPLICATION_JSON)
                .wait()
            {
                eprintln!("executor: cannot answer an operator command: {e}");
            }
        }
    }))
}
