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
//! decided by [`commands`]; they wait in the shared [`Inbox`], which robot adapters are
//! handed with every command so that a command can reach a motion in flight.
//!
//! * [`commands`]: command acceptance (the gate the command server asks);
//! * [`steps`]: observe, plan, navigate, pick, place, put down, and the one retry helper;
//! * [`events`]: typed failure reasons.

pub mod commands;
pub mod events;
pub mod goals;
mod steps;

use crate::capabilities::{GoalHandle, Look, Manipulation, PlanService, Robot, RobotError};
use crate::config::Config;
pub use crate::control::Control;
use crate::control::Inbox;
use crate::journal::{Journal, Record, Resumable};
use crate::perception::Tracker;
use crate::world::{self, World, dist};
use commands::{AcceptedTask, Act, Gate, Pending, accept_task};
use events::Reason;
use goals::ProgressSink;
use protocol::operator::{
    CurrentAction, Event, EventData, EventPhase, EventStep, GoalProgress, Metrics, NotAtGoal,
    State, Status, Task,
};
use protocol::robot::Observation;
use protocol::{Header, MAP_FRAME, VERSION, Xy};
use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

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

/// The executor for one robot.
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
    /// Behind a lock so a robot adapter can publish progress while the machine waits on it.
    out: Mutex<Box<dyn Reporter>>,
    status: Status,
    /// The `seq` of the last status published (shared with progress publications).
    status_seq: AtomicU64,
    /// When the current task started.
    task_t0: Instant,
    event_seq: u64,
    plan_id: u64,
    t0: Instant,
    /// Operator commands taken and not acted on yet, and the robot's run-stop.
    pending: Pending,
    /// What the gripper holds by this executor's account, and its planned place.
    carry: Option<Carry>,
    /// Where this executor put objects down (commanded poses). Kept across tasks, as meant:
    /// an object still within `tolerances.belief` of where an earlier task put it is
    /// planned from that place (`snap`), one seen further off drops out of this; a grasp
    /// aims at its sighting either way (`sightings`).
    placed: BTreeMap<String, [f64; 2]>,
    /// The flicker filter over this task's observations.
    tracker: Tracker,
    /// Where every transition is written before it is acted on, for a restarted executor.
    journal: Option<Journal>,
    /// The last checkpoint journaled (state, done, total, replans, faults recovered).
    checkpoint: Option<(State, usize, usize, u32, u32)>,
    /// The objects on the table in the last filtered observation: what a grasp must clear.
    seen: Vec<protocol::robot::ObservedObject>,
    /// The objects the filter held over (not really seen) in the last observation.
    held_over: Vec<String>,
    /// Where each object was last really seen, as seen (not snapped to where it was
    /// placed), and where the base stood for that look: what a grasp from that stand aims
    /// at (`Executor::aimed`). Cleared for an object when the robot moves it.
    sightings: BTreeMap<String, (protocol::Pose2, [f64; 2])>,
    /// The last look came from a bridge that models its camera (it says why expected
    /// objects are unseen): only then can looking elsewhere find more.
    camera_modelled: bool,
    /// The task's goals, by object.
    goals: BTreeMap<String, [f64; 2]>,
    /// Task objects the grasps of the current pick refused yaws for (steps::resolve).
    pick_blockers: Vec<String>,
    /// Objects room was made for in this task (once each: `Executor::make_room`).
    made_room_for: Vec<String>,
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
        Self {
            world: World::new(cfg),
            robot,
            planner,
            fallback: Box::new(crate::in_process::InProcessPlanner),
            inbox: Inbox::new(ctl),
            gate: None,
            out: Mutex::new(out),
            status: Status::idle(),
            status_seq: AtomicU64::new(0),
            task_t0: Instant::now(),
            event_seq: 0,
            plan_id: 0,
            t0: Instant::now(),
            pending: Pending::default(),
            carry: None,
            placed: BTreeMap::new(),
            tracker: Tracker::default(),
            seen: Vec::new(),
            held_over: Vec::new(),
            sightings: BTreeMap::new(),
            camera_modelled: false,
            goals: BTreeMap::new(),
            pick_blockers: Vec::new(),
            made_room_for: Vec::new(),
            journal: None,
            checkpoint: None,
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
        if s.task_id.is_some() && self.checkpoint != Some(cp) {
            self.checkpoint = Some(cp);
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
            m.elapsed_s = self.task_t0.elapsed().as_secs_f64();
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
        let r = match goals::run_goal(&self.inbox, &sink, || start(robot, &task_id)) {
            // The run-stop is not a fault to recover from but a person's hand: the step is
            // interrupted like an operator `stop`, and nothing moves until `resume`.
            Err(e) if e.failure() == Some(protocol::robot::Failure::EmergencyStop) => {
                self.pending.run_stop();
                Err(RobotError::Preempted(format!("the robot's run-stop: {e}")))
            }
            r => r,
        };
        let m = self.status.metrics.get_or_insert_with(Metrics::default);
        m.goals_sent += 1;
        if r.is_err() {
            m.goals_failed += 1;
        }
        self.journal(Record::CommandEnded { ok: r.is_ok() });
        r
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
        self.carry = carry;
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
    fn end(&mut self) {
        if let Some(id) = self.status.task_id.clone() {
            let state = self.status.state;
            self.journal(Record::TaskEnded { task_id: id, state });
        }
        if let Some(g) = &self.gate {
            g.set_idle();
        }
    }

    fn start(&mut self, task: &Task) {
        self.start_with(task, None);
    }

    fn start_with(&mut self, task: &Task, resumed: Option<&Resumable>) {
        self.status = Status {
            seq: self.status.seq,
            task_id: Some(task.task_id.clone()),
            ..Status::idle()
        };
        self.checkpoint = None;
        self.made_room_for.clear();
        self.sightings.clear();
        self.goals = task
            .goals
            .iter()
            .map(|g| (g.name.clone(), g.position))
            .collect();
        self.journal(Record::TaskStarted {
            task: task.clone(),
            resumes: resumed.map_or(0, |r| r.resumes + 1),
        });
        self.task_t0 = Instant::now();
        self.pending = Pending::default();
        self.set_carry(
            resumed.and_then(|r| r.carry.clone().map(|(name, place)| Carry { name, place })),
        );
        self.tracker = Tracker::new(
            self.cfg().perception.clone(),
            task.goals.iter().map(|g| g.name.clone()),
        )
        .with_radius(
            self.cfg().objects.radius,
            self.cfg().tolerances.overlap_noise,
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
    fn rounds(&mut self, task: &Task) -> Status {
        let mut last_obs: Option<Observation> = None;
        let mut rounds = 0u32;
        loop {
            let mut r = self.round(task, &mut last_obs);
            if let Err(Interrupt::Preempted) = r {
                let held = self.carry.as_ref().map(|c| c.name.clone());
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

    fn fail_safely(&mut self, task: &Task, msg: String, last: Option<Observation>) -> Status {
        let obs = self.put_down_if_holding().ok().or(last);
        self.finish(task, State::Failed, msg, obs)
    }

    fn finish(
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
            for b in self.tracker.believed() {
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
        let phase = if state == State::Succeeded {
            EventPhase::Succeeded
        } else {
            Reason::TaskEnded(msg.clone()).failed()
        };
        self.event(EventStep::Task, phase, None, msg.clone());
        self.set_state(state, msg);
        self.status.clone()
    }

    /// One round: observe, maybe finish, plan, execute.
    fn round(&mut self, task: &Task, last_obs: &mut Option<Observation>) -> Step<()> {
        self.checkpoint()?;
        self.set_state(State::Observing, "observing the table");
        let mut obs = self.observe()?;
        if obs.holding.is_some() {
            obs = self.settle(&obs)?;
        }
        if self.camera_modelled && !self.tracker.unlocated().is_empty() {
            obs = self.search(obs)?;
        }
        let mut missing = self.world.not_at_goal(&obs, task);
        if missing.is_empty()
            && self
                .held_over
                .iter()
                .any(|n| task.goals.iter().any(|g| &g.name == n))
        {
            // Done only on a sighting: an object the filter kept at its last position may
            // have been moved while unseen.
            obs = self.observe_task(task)?;
            missing = self.world.not_at_goal(&obs, task);
        }
        *last_obs = Some(obs.clone());
        if missing.is_empty() {
            return Ok(());
        }
        let built = match self.world.problem(&obs, task) {
            Ok(b) => b,
            Err(why) => {
                let (seen, b) = self.plannable(task, why)?;
                obs = seen;
                *last_obs = Some(obs.clone());
                b
            }
        };
        let plan = self.plan(&built.instance)?;
        self.journal(Record::Plan {
            plan_id: self.plan_id,
            source: self.status.planner.clone().unwrap_or_default(),
            names: built.names.clone(),
            plan: plan.clone(),
        });
        self.status.done = 0;
        self.status.total = plan.actions.len();
        self.set_state(State::Executing, format!("executing plan {}", self.plan_id));
        let mut belief: Vec<[f64; 2]> = obs.objects.iter().map(|o| o.position).collect();
        // Belief indexed like the observation; map planner index -> observation index.
        let obs_index: Vec<usize> = built
            .names
            .iter()
            .map(|n| obs.objects.iter().position(|o| &o.name == n))
            .collect::<Option<_>>()
            .ok_or_else(|| Interrupt::Fail("the problem names an object not observed".into()))?;
        for (i, a) in plan.actions.iter().enumerate() {
            self.checkpoint()?;
            let name = built.names[a.object].clone();
            let pick = self.world.to_world(a.pick);
            let place = self.world.to_world(a.place);
            self.status.current_action = Some(CurrentAction {
                plan_id: self.plan_id,
                index: i,
                object: name.clone(),
                pick,
                place,
            });
            self.publish();
            let now = self.observe()?;
            *last_obs = Some(now.clone());
            self.check_belief(&now, &obs, &belief)?;
            let stand = |from: Option<protocol::Pose2>| -> Step<Option<protocol::Pose2>> {
                from.map(|p| {
                    self.world.stand_point(p).ok_or_else(|| {
                        Interrupt::Fail(format!("the plan's stand point {p:?} is not finite"))
                    })
                })
                .transpose()
            };
            let (pick_from, place_from) = (stand(a.pick_from)?, stand(a.place_from)?);
            self.execute_action(&name, (pick, pick_from), (place, place_from))?;
            belief[obs_index[a.object]] = place;
            self.status.done = i + 1;
            self.publish();
        }
        self.status.current_action = None;
        self.round_after_plan(task, last_obs)
    }

    /// The scene could not be made a planner problem (`why`): look again up to
    /// `retries.unplannable` times; if it persists, push shallow overlaps apart as
    /// perception noise (a logged warning) rather than fail the task.
    fn plannable(&mut self, task: &Task, why: String) -> Step<(Observation, world::Built)> {
        let mut why = why;
        let mut obs = None;
        for attempt in 1..=self.cfg().retries.unplannable {
            self.event(
                EventStep::Observe,
                Reason::Unplannable.failed(),
                None,
                format!("attempt {attempt}: {why}"),
            );
            let o = self.observe()?;
            match self.world.problem(&o, task) {
                Ok(b) => return Ok((o, b)),
                Err(e) => why = e,
            }
            obs = Some(o);
        }
        let o = match obs {
            Some(o) => o,
            None => self.observe()?,
        };
        let (snapped, moved) = self
            .world
            .separate(&o)
            .map_err(|e| Interrupt::Fail(format!("{why}; {e}")))?;
        let b = self
            .world
            .problem(&snapped, task)
            .map_err(|e| Interrupt::Fail(format!("{why}; pushed apart, still: {e}")))?;
        self.event(
            EventStep::Observe,
            EventPhase::Succeeded,
            None,
            format!(
                "warning: {} seen overlapping; pushed apart as perception noise ({why})",
                moved.join(", ")
            ),
        );
        Ok((snapped, b))
    }

    /// After a plan completes: observe, every task object really seen; done if every object
    /// is at goal, else replan.
    fn round_after_plan(&mut self, task: &Task, last_obs: &mut Option<Observation>) -> Step<()> {
        let obs = self.observe_task(task)?;
        *last_obs = Some(obs.clone());
        let missing = self.world.not_at_goal(&obs, task);
        if missing.is_empty() && obs.holding.is_none() {
            Ok(())
        } else {
            Err(Interrupt::Replan(format!(
                "plan done but not at goal: {}",
                missing.join(", ")
            )))
        }
    }

    /// Every observed object is where the plan expects it (within `tolerances.belief`).
    fn check_belief(
        &mut self,
        now: &Observation,
        planned: &Observation,
        belief: &[[f64; 2]],
    ) -> Step<()> {
        if now.holding.is_some() {
            return Err(Interrupt::Replan(
                "the gripper holds an object unexpectedly".into(),
            ));
        }
        let tol = self.cfg().belief_tolerance();
        for (o, b) in planned.objects.iter().zip(belief) {
            match now.objects.iter().find(|x| x.name == o.name) {
                None => {
                    self.status.faults_recovered += 1;
                    return Err(Interrupt::Replan(format!("`{}` is no longer seen", o.name)));
                }
                Some(x) if dist(x.position, *b) > tol => {
                    self.status.faults_recovered += 1;
                    self.event(
                        EventStep::Observe,
                        Reason::ObjectMoved.failed(),
                        Some(&o.name),
                        format!("expected at {b:?}, seen at {:?}", x.position),
                    );
                    return Err(Interrupt::Replan(format!("`{}` was moved", o.name)));
                }
                _ => {}
            }
        }
        if let Some(x) = now
            .objects
            .iter()
            .find(|x| !planned.objects.iter().any(|o| o.name == x.name))
        {
            return Err(Interrupt::Replan(format!(
                "a new object `{}` appeared",
                x.name
            )));
        }
        Ok(())
    }

    /// One pick-and-place; each end from the plan's stand point if it gave one, else from
    /// the approach candidates ([`Executor::stand_to_work`]).
    fn execute_action(
        &mut self,
        name: &str,
        (pick, pick_from): ([f64; 2], Option<protocol::Pose2>),
        (place, place_from): ([f64; 2], Option<protocol::Pose2>),
    ) -> Step<()> {
        let pick_here = |ex: &mut Self, at: &protocol::Pose2, m: &Manipulation| {
            ex.look_before_pick(name, pick, at)?;
            let m = ex.aimed(at, m);
            ex.preemptible(None, |ex| ex.pick(at, &m))
        };
        let at = match self.work_at(name, pick, pick_from, None, None, pick_here) {
            Err(Interrupt::MakeRoom { blocker, .. }) => {
                let p = self.make_room(name, &blocker)?;
                // From wherever moving it left the base: a fresh stand and grasp.
                self.work_at(name, p, None, None, None, pick_here)?
            }
            r => r?,
        };
        self.set_carry(Some(Carry {
            name: name.to_string(),
            place: Some(place),
        }));
        // A command that came as the fingers closed acts now, with the object in hand.
        if self.inbox.preempting().is_some() {
            self.act_on_commands(Some(name))?;
        }
        self.work_at(name, place, place_from, Some(name), Some(at), |ex, _, m| {
            ex.preemptible(Some(name), |ex| ex.place(m))
        })?;
        self.set_carry(None);
        // Confirm the placement by observation: sightings, not the filter's memory.
        match self.sighted_placement(name, place)? {
            Some(seen) if dist(seen, place) <= self.cfg().placement_tolerance() => {
                self.placed.insert(name.to_string(), place);
                Ok(())
            }
            Some(seen) => {
                self.status.faults_recovered += 1;
                self.event(
                    EventStep::Place,
                    Reason::PlacementNotConfirmed.failed(),
                    Some(name),
                    format!("placed at {place:?}, seen at {seen:?}"),
                );
                Err(Interrupt::Replan(format!(
                    "`{name}` is not where it was placed"
                )))
            }
            None => {
                self.status.faults_recovered += 1;
                Err(Interrupt::Replan(format!(
                    "`{name}` is not seen after placing"
                )))
            }
        }
    }

    /// Where `name`, just placed at `place`, is seen from the stand it was placed from: one
    /// look, and while the mean of the sightings so far is beyond
    /// [`Config::placement_tolerance`], more looks, up to `perception.placement_looks` in
    /// all. One noisy look does not fail a placement; an object truly off stays off in the
    /// mean. `None` when no look saw it.
    fn sighted_placement(&mut self, name: &str, place: Xy) -> Step<Option<Xy>> {
        let tol = self.cfg().placement_tolerance();
        let mut sightings: Vec<Xy> = Vec::new();
        for k in 0..self.cfg().perception.placement_looks {
            if k > 0 {
                self.count("perception.placement_looked_again");
            }
            let obs = self.observe_seeing(name)?;
            let seen = !self.held_over.iter().any(|n| n == name);
            if let Some(o) = obs.objects.iter().find(|o| o.name == name && seen) {
                sightings.push(o.position);
            }
            if let Some(m) = mean(&sightings)
                && dist(m, place) <= tol
            {
                return Ok(Some(m));
            }
        }
        Ok(mean(&sightings))
    }

    /// Stands to work on `p` ([`Executor::stand_to_work`]) and does `act` there; when the
    /// robot answers `act` with `unreachable` (its arm cannot reach from where the base
    /// truly is, whatever the IK said), moves on to the next approach pose and acts again,
    /// and after the last one replans. Returns where the base stood.
    fn work_at(
        &mut self,
        name: &str,
        p: [f64; 2],
        from: Option<protocol::Pose2>,
        held: Option<&str>,
        here: Option<protocol::Pose2>,
        mut act: impl FnMut(&mut Self, &protocol::Pose2, &Manipulation) -> Step<()>,
    ) -> Step<protocol::Pose2> {
        let mut skip = 0;
        let mut here = here;
        loop {
            let (at, m, next, n) = self.stand_to_work_from(name, p, from, held, here, skip)?;
            match act(self, &at, &m) {
                Ok(()) => return Ok(at),
                Err(Interrupt::Unreached(why)) if next < n => {
                    self.event(
                        EventStep::Navigate,
                        Reason::Robot(protocol::robot::Failure::Unreachable).failed(),
                        Some(name),
                        format!(
                            "{why} from {at:?}; trying approach pose {} of {n}",
                            next + 1
                        ),
                    );
                    self.count("approach.after_unreachable");
                    (skip, here) = (next, None);
                }
                Err(Interrupt::Unreached(why)) => {
                    return Err(Interrupt::Replan(format!(
                        "{why} from each of {n} approach poses"
                    )));
                }
                Err(i) => return Err(i),
            }
        }
    }

    /// Drives to a stand from which the arm reaches `p` and resolves the manipulation there.
    /// The plan's stand point if it gave one; else the approach candidates in order
    /// (`World::approach_candidates`: the approach pose, beside it on the same edge, the
    /// next edge), moving on when the navigation fails after its retries or the arm cannot
    /// reach from where the base arrived. `here`: where the base already stands (no drive
    /// when that is the first candidate and reaches).
    fn stand_to_work(
        &mut self,
        name: &str,
        p: [f64; 2],
        from: Option<protocol::Pose2>,
        held: Option<&str>,
        here: Option<protocol::Pose2>,
    ) -> Step<(protocol::Pose2, Manipulation)> {
        self.stand_to_work_from(name, p, from, held, here, 0)
            .map(|(at, m, _, _)| (at, m))
    }

    /// [`Executor::stand_to_work`] from the `skip`-th candidate on; also returns the index
    /// after the candidate used and how many there are.
    fn stand_to_work_from(
        &mut self,
        name: &str,
        p: [f64; 2],
        from: Option<protocol::Pose2>,
        held: Option<&str>,
        here: Option<protocol::Pose2>,
        skip: usize,
    ) -> Step<(protocol::Pose2, Manipulation, usize, usize)> {
        let cands = match from {
            Some(b) => vec![b],
            None => self
                .world
                .approach_candidates(p)
                .map_err(|e| Interrupt::Fail(e.to_string()))?,
        };
        if skip >= cands.len() {
            return Err(Interrupt::Replan(format!(
                "no approach pose for `{name}` left to try"
            )));
        }
        let n = cands.len();
        let from_here = here
            .filter(|h| skip == 0 && self.cfg().tolerances.same_pose.same(h, &cands[0]))
            .and_then(|h| {
                self.resolve(&h, name, p, 0, held.is_none())
                    .ok()
                    .map(|m| (h, m, 1, n))
            });
        if let Some(hm) = from_here {
            return Ok(hm);
        }
        let mut last = None;
        for (k, base) in cands.iter().enumerate().skip(skip) {
            let next = if k + 1 < n {
                format!("; trying approach pose {} of {n}", k + 2)
            } else {
                String::new()
            };
            match self.preemptible(held, |ex| ex.navigate(base, Some(name))) {
                Ok(at) => match self.resolve(&at, name, p, 0, held.is_none()) {
                    Ok(m) => {
                        if k > 0 {
                            self.status.faults_recovered += 1;
                        }
                        return Ok((at, m, k + 1, n));
                    }
                    Err(e) => {
                        let blocked = matches!(e, robot_description::TableError::Blocked { .. });
                        let detail = if blocked {
                            format!("{e}{next}")
                        } else {
                            format!("{p:?} out of reach from {at:?}: {e}{next}")
                        };
                        self.event(
                            EventStep::Navigate,
                            Reason::Robot(protocol::robot::Failure::Unreachable).failed(),
                            Some(name),
                            detail,
                        );
                        last = Some(if blocked {
                            // The hand does not fit: another stand may come at it from a side
                            // that clears, else the next plan (objects move) may.
                            Interrupt::Replan(format!(
                                "no grasp of `{name}` clears its neighbours from any of {n} \
                                 approach poses: {e}"
                            ))
                        } else {
                            Interrupt::Fail(format!(
                                "`{name}` cannot be reached for an overhand grasp from any of \
                                 {n} approach poses: {e}"
                            ))
                        });
                    }
                },
                Err(Interrupt::Unreached(why)) if k + 1 < n => {
                    self.event(
                        EventStep::Navigate,
                        Reason::Robot(protocol::robot::Failure::NavigationFailed).failed(),
                        Some(name),
                        format!("{why}{next}"),
                    );
                    last = Some(Interrupt::Unreached(why));
                }
                Err(Interrupt::Unreached(why)) => {
                    return Err(Interrupt::Replan(format!(
                        "{why} at each of {n} approach poses"
                    )));
                }
                Err(i) => return Err(i),
            }
        }
        match last {
            // Earlier stands reached by the IK were refused by the robot: what the IK says of
            // the rest does not make the object unreachable; the next plan starts afresh.
            Some(Interrupt::Fail(why)) if skip > 0 => Err(Interrupt::Replan(why)),
            Some(i) => Err(i),
            None => Err(Interrupt::Fail(format!("no approach pose for `{name}`"))),
        }
    }

    /// Holds still after a `pause` or a `stop` (`state` `paused` or `stopped`, with `held`
    /// in the gripper, if any) until `resume`, then observes and replans (the world may have
    /// changed); `abort` ends the task instead. Further pauses, stops and replans change
    /// nothing while held. `cause` says who stopped it (the operator, the run-stop).
    fn hold(&mut self, state: State, held: Option<&str>, cause: &str) -> Step<()> {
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
                Ok(Control::Replan) => self.pending.take(Control::Replan),
                Ok(Control::Pause | Control::Stop) | Err(RecvTimeoutError::Timeout) => {}
            }
        }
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
    fn preemptible<T>(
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
    fn act_on_commands(&mut self, held: Option<&str>) -> Step<()> {
        self.drain();
        match self.pending.first(held.is_some()) {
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
    fn settle(&mut self, obs: &Observation) -> Step<Observation> {
        let Some(held) = obs.holding.clone() else {
            return Ok(obs.clone());
        };
        let planned = self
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
    fn checkpoint(&mut self) -> Step<()> {
        self.act_on_commands(None)
    }

    fn drain(&mut self) {
        while let Some(c) = self.inbox.try_take() {
            self.pending.take(c);
        }
    }

    /// Waits for a lost bridge; then the caller replans from a fresh observation.
    fn robot_lost(&mut self, why: &str) -> Interrupt {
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
            if self.pending.aborting() {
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
