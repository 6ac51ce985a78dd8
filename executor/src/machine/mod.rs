//! The executor's state machine, written against the capability traits only, so every
//! failure path and operator command is unit-tested with in-process fakes.
//!
//! A task runs as rounds. Each round observes, puts down anything held, stops if every
//! named object is at its goal, plans from the **observed** scene and robot pose, and then
//! executes the plan action by action. Before each action the scene is observed again and
//! compared with what the plan expects; any difference ends the round (a replan). Within an
//! action: navigate to the pick's approach pose (retried), pick (retried on a missed grasp),
//! navigate to the place's approach pose, place, and confirm the placement by observation.
//! Faults that retries do not absorb end the round the same way, so the next plan always
//! starts from what the robot sees, never from the plan's belief.
//!
//! Perception noise is absorbed by [`Executor::snap`]: an object seen within tolerance of
//! where the executor placed it is taken to be exactly there.
//!
//! Operator commands are taken between steps, with nothing in the gripper: pause waits for
//! resume or abort; replan ends the round; abort puts a held object down at a free spot and
//! ends the task. A lost robot bridge makes the executor hold (state `waiting_for_robot`)
//! until it returns, then re-observe and replan. Which commands are accepted at all is
//! decided by [`commands`]; they wait in the [`Inbox`], which the machine also looks into
//! while a goal runs, so that a command reaches the motion in flight ([`goals`]).
//!
//! What lives for the process is the [`Executor`]; what lives for one task, its `TaskRun`
//! (`task_run`). The machine's files, in the order a task meets them:
//!
//! * `task`: a task from start to end (accepted, resumed, its rounds, its final status);
//! * `round`: one round (observe, plan, each action from a stand the base can reach);
//! * `look`: observations through the flicker filter, and the look before a pick;
//! * `plan`: the planner service, then the fallback ladder, every plan validated;
//! * `anytime`: the first plan on a short budget, the rest replanned while each action
//!   runs (`planning.mode`);
//! * `motion`: navigate, pick, place and put down as steps, with their retries;
//! * [`goals`]: one goal driven to its end, cancelled for a command or its deadline;
//! * `recovery`: what a robot error means for the step (the one retry loop, and the
//!   interrupts for a bridge gone or a preemption);
//! * `hold`: acting on operator commands, holding still, waiting for a lost bridge;
//! * [`commands`]: command acceptance (the gate the command server asks) and the order
//!   pending commands are acted on;
//! * [`events`]: typed failure reasons.

mod anytime;
pub mod commands;
pub mod events;
pub mod goals;
mod hold;
mod look;
mod motion;
mod plan;
mod recovery;
mod round;
mod task;
mod task_run;

use crate::capabilities::{GoalHandle, PlanService, Robot, RobotError};
use crate::config::Config;
pub use crate::control::Control;
use crate::control::Inbox;
use crate::journal::{Journal, Record, Resumable};
use crate::perception::Tracker;
use crate::world::{self, World};
use commands::{AcceptedTask, Act, Gate, accept_task};
use goals::ProgressSink;
use protocol::operator::{
    CurrentAction, Event, EventData, EventPhase, EventStep, GoalProgress, Metrics, NotAtGoal,
    State, Status,
};
use protocol::{Header, MAP_FRAME, VERSION, Xy};
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::Instant;
use task_run::TaskRun;

/// Where status and events go (Zenoh publications, a test recorder).
pub trait Reporter: Send {
    fn status(&mut self, s: &Status);
    fn event(&mut self, e: &Event);
}

/// Why a round ended early.
#[derive(Debug)]
enum Interrupt {
    /// Observe and plan again; the string says why.
    Replan(String),
    Abort,
    Fail(String),
    /// An operator command cancelled the robot's goal; [`Executor::act_on_commands`] acts on it.
    Preempted,
    /// The base could not get to a stand after its retries: try the next stand, or replan.
    Unreached(String),
    /// A pick failed because the grasp it needs is blocked by task object `blocker`: the
    /// action moves it out of the way and picks again (`Executor::make_room`); elsewhere
    /// it is a replan.
    MakeRoom {
        blocker: String,
        why: String,
    },
}

/// The object in the gripper and where the plan puts it (`None` once a place there
/// failed: it is not tried again).
#[derive(Clone, Debug)]
struct Carry {
    name: String,
    place: Option<[f64; 2]>,
}

type Step<T> = Result<T, Interrupt>;

/// A goal the robot took, as the machine holds it while it runs.
type Started<'r, T> = Result<Box<dyn GoalHandle<T> + 'r>, RobotError>;

/// A robot adapter's goal handle as the machine holds it.
fn started<'r, T, G: GoalHandle<T> + 'r>(g: Result<G, RobotError>) -> Started<'r, T> {
    g.map(|g| Box::new(g) as Box<dyn GoalHandle<T> + 'r>)
}

/// Status publication: numbers each status and tells the gate and the reporter.
struct Outbox<'a> {
    out: &'a Mutex<Box<dyn Reporter>>,
    gate: &'a Option<Gate>,
    seq: &'a AtomicU64,
}

impl Outbox<'_> {
    fn status(&self, s: &mut Status) {
        s.seq = self.seq.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(g) = self.gate {
            g.set_status(s);
        }
        self.out.lock().unwrap_or_else(|p| p.into_inner()).status(s);
    }
}

/// The progress sink a robot command gets: the machine's status with the goal's progress.
struct ProgressOut<'a> {
    outbox: Outbox<'a>,
    status: &'a Status,
}

impl ProgressSink for ProgressOut<'_> {
    fn progress(&self, p: GoalProgress) {
        let mut s = self.status.clone();
        s.header = Header::map();
        s.progress = Some(p);
        self.outbox.status(&mut s);
    }
}

/// The executor for one robot: what lives for the process. What lives for one task is
/// its [`TaskRun`].
pub struct Executor<R: Robot, P: PlanService> {
    world: World,
    robot: R,
    planner: P,
    /// What the fallback ladder (`planner.fallback`) plans with: the planner library in
    /// process unless told otherwise ([`Executor::with_fallback`]).
    fallback: Box<dyn PlanService + Send>,
    inbox: Inbox,
    /// Where accepted commands come from; told of every status and of the task's end.
    gate: Option<Gate>,
    /// Behind a lock so progress can be published while the status is borrowed.
    out: Mutex<Box<dyn Reporter>>,
    status: Status,
    /// The `seq` of the last status published (shared with progress publications).
    status_seq: AtomicU64,
    event_seq: u64,
    plan_id: u64,
    /// Look-ahead requests made (numbers their ids and seeds).
    lookaheads: u64,
    t0: Instant,
    /// Where this executor put objects down (commanded poses). Kept across tasks, as meant:
    /// an object still within `tolerances.belief` of where an earlier task put it is
    /// planned from that place (`snap`), one seen further off drops out of this; a grasp
    /// aims at its sighting either way (`TaskRun::sightings`).
    placed: BTreeMap<String, [f64; 2]>,
    /// Where every transition is written before it is acted on, for a restarted executor.
    journal: Option<Journal>,
    /// The task being run (or the last one, until the next starts).
    run: TaskRun,
}

impl<R: Robot, P: PlanService> std::fmt::Debug for Executor<R, P> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Executor")
            .field("status", &self.status)
            .finish_non_exhaustive()
    }
}

impl<R: Robot, P: PlanService> Executor<R, P> {
    pub fn new(
        cfg: Config,
        robot: R,
        planner: P,
        ctl: Receiver<Control>,
        out: Box<dyn Reporter>,
    ) -> Self {
        let world = World::new(cfg);
        if world.cfg.planning.stands == crate::config::Stands::Reach {
            // The reach is a second of IK: measured while the robot first looks.
            let w = world.clone();
            std::thread::spawn(move || w.reach_disk());
        }
        Self {
            world,
            robot,
            planner,
            fallback: Box::new(crate::in_process::InProcessPlanner),
            inbox: Inbox::new(ctl),
            gate: None,
            out: Mutex::new(out),
            status: Status::idle(),
            status_seq: AtomicU64::new(0),
            event_seq: 0,
            plan_id: 0,
            lookaheads: 0,
            t0: Instant::now(),
            placed: BTreeMap::new(),
            journal: None,
            run: TaskRun::default(),
        }
    }

    /// Plans the fallback ladder's stages with `fallback` instead of the planner library in
    /// process.
    pub fn with_fallback(mut self, fallback: Box<dyn PlanService + Send>) -> Self {
        self.fallback = fallback;
        self
    }

    /// Journals every transition to `journal` (see [`crate::journal`]).
    pub fn with_journal(mut self, journal: Journal) -> Self {
        self.journal = Some(journal);
        self
    }

    /// Reports every status to `gate` and marks it idle when a task ends.
    pub fn with_gate(mut self, gate: Gate) -> Self {
        self.gate = Some(gate);
        self
    }

    pub fn status(&self) -> &Status {
        &self.status
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    fn cfg(&self) -> &Config {
        &self.world.cfg
    }

    fn publish(&mut self) {
        let s = &self.status;
        let cp = (s.state, s.done, s.total, s.replans, s.faults_recovered);
        if s.task_id.is_some() && self.run.checkpoint != Some(cp) {
            self.run.checkpoint = Some(cp);
            self.journal(Record::Checkpoint {
                state: cp.0,
                done: cp.1,
                total: cp.2,
                replans: cp.3,
                faults_recovered: cp.4,
            });
        }
        self.status.header = Header::map();
        if self.status.task_id.is_some() {
            let m = self.status.metrics.get_or_insert_with(Metrics::default);
            m.elapsed_s = self.run.task_t0.elapsed().as_secs_f64();
            m.first_plan_cost = self.run.first_plan_cost;
            m.executed_cost = self.run.executed_cost;
            m.plan_wait_s = Some(self.run.plan_wait_s);
            m.step_s = self.run.step_s.clone();
            m.base_walk_m = Some(self.run.base_walk_m);
        }
        let mut s = self.status.clone();
        Outbox {
            out: &self.out,
            gate: &self.gate,
            seq: &self.status_seq,
        }
        .status(&mut s);
        self.status.seq = s.seq;
    }

    /// Runs one robot command (`kind` on `object`) to its end ([`goals::run_goal`]):
    /// `start` sends it for the task, the machine waits on its handle, shows its feedback
    /// and cancels it for an operator command or its deadline. Counted in the task's
    /// metrics and journaled before it is sent and when it ends.
    fn command<T>(
        &mut self,
        kind: &str,
        object: Option<&str>,
        start: impl for<'r> FnOnce(&'r mut R, &str) -> Started<'r, T>,
    ) -> Result<T, RobotError> {
        self.journal(Record::Command {
            kind: kind.into(),
            object: object.map(String::from),
        });
        let task_id = self.task_id();
        let sink = ProgressOut {
            outbox: Outbox {
                out: &self.out,
                gate: &self.gate,
                seq: &self.status_seq,
            },
            status: &self.status,
        };
        let robot = &mut self.robot;
        let t0 = Instant::now();
        let r = match goals::run_goal(&self.inbox, &sink, || start(robot, &task_id)) {
            // The run-stop is not a fault to recover from but a person's hand: the step is
            // interrupted like an operator `stop`, and nothing moves until `resume`.
            Err(e) if e.failure() == Some(protocol::robot::Failure::EmergencyStop) => {
                self.run.pending.run_stop();
                Err(RobotError::Preempted(format!("the robot's run-stop: {e}")))
            }
            r => r,
        };
        self.spent(kind, t0);
        let m = self.status.metrics.get_or_insert_with(Metrics::default);
        m.goals_sent += 1;
        if let Err(e) = &r {
            m.goals_failed += 1;
            *m.failed_by
                .entry(format!("{kind}.{}", e.cause()))
                .or_insert(0) += 1;
        }
        self.journal(Record::CommandEnded { ok: r.is_ok() });
        r
    }

    /// Adds the time since `t0` to the task's `kind` steps (`Metrics::step_s`).
    fn spent(&mut self, kind: &str, t0: Instant) {
        *self.run.step_s.entry(kind.to_string()).or_insert(0.0) += t0.elapsed().as_secs_f64();
    }

    /// The base is at `p` (a look's or a goal's pose); after a drive (`drove`), the walk
    /// from where it was is added to the task's (`Metrics::base_walk_m`).
    fn base_at(&mut self, p: protocol::Pose2, drove: bool) {
        if drove && let Some(from) = self.run.base_at {
            self.run.base_walk_m += self.world.walk(&from, &p);
        }
        self.run.base_at = Some(p);
    }

    /// Writes `r` to the task journal, if there is one.
    fn journal(&mut self, r: Record) {
        if let Some(j) = &mut self.journal {
            j.write(r);
        }
    }

    /// What the gripper holds by this executor's account, journaled.
    fn set_carry(&mut self, carry: Option<Carry>) {
        self.journal(Record::Carry {
            object: carry.as_ref().map(|c| c.name.clone()),
            place: carry.as_ref().and_then(|c| c.place),
        });
        self.run.carry = carry;
    }

    /// Counts one firing of the rule `rule` in the task's metrics.
    fn count(&mut self, rule: &str) {
        let m = self.status.metrics.get_or_insert_with(Metrics::default);
        *m.counts.entry(rule.to_string()).or_default() += 1;
    }

    fn task_id(&self) -> String {
        self.status.task_id.clone().unwrap_or_default()
    }

    fn set_state(&mut self, state: State, message: impl Into<String>) {
        if matches!(state, State::Observing | State::Planning) {
            // A new round: the plan ahead and the belief are the last round's.
            self.status.plan = None;
            self.status.believed = None;
        }
        self.status.state = state;
        self.status.message = message.into();
        self.publish();
    }

    fn event(
        &mut self,
        step: EventStep,
        phase: EventPhase,
        object: Option<&str>,
        detail: impl Into<String>,
    ) {
        self.event_with(step, phase, object, detail, EventData::default());
    }

    /// An event with typed facts beside its text.
    fn event_with(
        &mut self,
        step: EventStep,
        phase: EventPhase,
        object: Option<&str>,
        detail: impl Into<String>,
        data: EventData,
    ) {
        self.event_seq += 1;
        let t = self.t0.elapsed().as_secs_f64();
        let e = Event {
            v: VERSION,
            seq: self.event_seq,
            t,
            header: Header {
                frame_id: MAP_FRAME.into(),
                stamp: t,
            },
            task_id: self.status.task_id.clone(),
            step,
            phase,
            object: object.map(String::from),
            detail: detail.into(),
            data,
        };
        self.out.lock().unwrap_or_else(|p| p.into_inner()).event(&e);
    }
}

/// The mean of some points, `None` of none.
fn mean(points: &[Xy]) -> Option<Xy> {
    if points.is_empty() {
        return None;
    }
    let n = points.len() as f64;
    let (x, y) = points
        .iter()
        .fold((0.0, 0.0), |(x, y), p| (x + p[0], y + p[1]));
    Some([x / n, y / n])
}
