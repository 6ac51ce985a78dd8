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
//! until it returns, then re-observe and replan.

use crate::capabilities::{
    Manipulation, PlanRequest, PlanService, PlanServiceError, Robot, RobotError,
};
use crate::config::Config;
use crate::world::{World, dist};
use protocol::VERSION;
use protocol::operator::{CurrentAction, Event, EventPhase, NotAtGoal, State, Status, Task};
use protocol::robot::{Failure, Observation};
use robot_description::Pose2;
use std::collections::BTreeMap;
use std::sync::mpsc::{Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

/// Operator commands the core acts on (submit and status are handled by the server).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    Replan,
    Pause,
    Resume,
    Abort,
}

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
}

type Step<T> = Result<T, Interrupt>;

/// The executor for one robot.
pub struct Executor<R: Robot, P: PlanService> {
    world: World,
    robot: R,
    planner: P,
    ctl: Receiver<Control>,
    out: Box<dyn Reporter>,
    status: Status,
    event_seq: u64,
    plan_id: u64,
    t0: Instant,
    pause_requested: bool,
    replan_requested: bool,
    abort_requested: bool,
    /// Where this executor put objects down (commanded poses).
    placed: BTreeMap<String, [f64; 2]>,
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
            ctl,
            out,
            status: Status::idle(),
            event_seq: 0,
            plan_id: 0,
            t0: Instant::now(),
            pause_requested: false,
            replan_requested: false,
            abort_requested: false,
            placed: BTreeMap::new(),
        }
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
        self.status.seq += 1;
        let s = self.status.clone();
        self.out.status(&s);
    }

    fn set_state(&mut self, state: State, message: impl Into<String>) {
        self.status.state = state;
        self.status.message = message.into();
        self.publish();
    }

    fn event(
        &mut self,
        step: &str,
        phase: EventPhase,
        object: Option<&str>,
        detail: impl Into<String>,
    ) {
        self.event_seq += 1;
        let e = Event {
            v: VERSION,
            seq: self.event_seq,
            t: self.t0.elapsed().as_secs_f64(),
            task_id: self.status.task_id.clone(),
            step: step.into(),
            phase,
            object: object.map(String::from),
            detail: detail.into(),
        };
        self.out.event(&e);
    }

    fn failed(reason: impl Into<String>) -> EventPhase {
        EventPhase::Failed {
            reason: reason.into(),
        }
    }

    /// Runs `task` to its end and returns the final status.
    pub fn run_task(&mut self, task: &Task) -> Status {
        self.status = Status {
            seq: self.status.seq,
            task_id: Some(task.task_id.clone()),
            ..Status::idle()
        };
        self.pause_requested = false;
        self.replan_requested = false;
        self.abort_requested = false;
        // Drain commands meant for an earlier task.
        while self.ctl.try_recv().is_ok() {}
        self.event(
            "task",
            EventPhase::Started,
            None,
            format!("{} goals", task.goals.len()),
        );
        if let Err(e) = self.world.check_task(task) {
            return self.finish(task, State::Failed, e, None);
        }
        let mut last_obs: Option<Observation> = None;
        let mut rounds = 0u32;
        loop {
            match self.round(task, &mut last_obs) {
                Ok(()) => {
                    return self.finish(
                        task,
                        State::Succeeded,
                        "every object is at its goal",
                        last_obs,
                    );
                }
                Err(Interrupt::Replan(why)) => {
                    rounds += 1;
                    self.status.replans += 1;
                    if rounds > self.cfg().retries.max_replans {
                        let msg = format!("gave up after {} replans; last: {why}", rounds - 1);
                        return self.fail_safely(task, msg, last_obs);
                    }
                    self.event("plan", EventPhase::Started, None, format!("replan: {why}"));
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
        let obs = obs.or_else(|| self.robot.observe().ok());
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
            Self::failed(msg.clone())
        };
        self.event("task", phase, None, msg.clone());
        self.set_state(state, msg);
        self.status.clone()
    }

    /// One round: observe, maybe finish, plan, execute.
    fn round(&mut self, task: &Task, last_obs: &mut Option<Observation>) -> Step<()> {
        self.checkpoint()?;
        self.set_state(State::Observing, "observing the table");
        let mut obs = self.observe()?;
        if obs.holding.is_some() {
            obs = self.put_down(&obs)?;
        }
        *last_obs = Some(obs.clone());
        let missing = self.world.not_at_goal(&obs, task);
        if missing.is_empty() {
            return Ok(());
        }
        let built = self.world.problem(&obs, task).map_err(Interrupt::Fail)?;
        let plan = self.plan(&built.instance)?;
        self.status.done = 0;
        self.status.total = plan.actions.len();
        self.set_state(State::Executing, format!("executing plan {}", self.plan_id));
        let mut belief: Vec<[f64; 2]> = obs.objects.iter().map(|o| o.position).collect();
        // Belief indexed like the observation; map planner index -> observation index.
        let obs_index: Vec<usize> = built
            .names
            .iter()
            .map(|n| {
                obs.objects
                    .iter()
                    .position(|o| &o.name == n)
                    .expect("built from obs")
            })
            .collect();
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
            self.execute_action(&name, pick, place)?;
            belief[obs_index[a.object]] = place;
            self.status.done = i + 1;
            self.publish();
        }
        self.status.current_action = None;
        self.round_after_plan(task, last_obs)
    }

    /// After a plan completes: observe once; done if every object is at goal, else replan.
    fn round_after_plan(&mut self, task: &Task, last_obs: &mut Option<Observation>) -> Step<()> {
        let obs = self.observe()?;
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
        let tol = self.cfg().tolerances.belief;
        for (o, b) in planned.objects.iter().zip(belief) {
            match now.objects.iter().find(|x| x.name == o.name) {
                None => {
                    self.status.faults_recovered += 1;
                    return Err(Interrupt::Replan(format!("`{}` is no longer seen", o.name)));
                }
                Some(x) if dist(x.position, *b) > tol => {
                    self.status.faults_recovered += 1;
                    self.event(
                        "observe",
                        Self::failed("object_moved"),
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

    fn execute_action(&mut self, name: &str, pick: [f64; 2], place: [f64; 2]) -> Step<()> {
        let base = self
            .world
            .approach(pick)
            .map_err(|e| Interrupt::Fail(e.to_string()))?;
        let at = self.navigate(&base, Some(name))?;
        let m = self.resolve(&at, name, pick)?;
        self.pick(&m)?;
        // An abort during the pick stops here: put the object down rather than carry on.
        self.drain();
        if self.abort_requested {
            let obs = self.observe()?;
            self.put_down(&obs)?;
            return Err(Interrupt::Abort);
        }
        let base2 = self
            .world
            .approach(place)
            .map_err(|e| Interrupt::Fail(e.to_string()))?;
        let at2 =
            if dist([at.x, at.y], [base2.x, base2.y]) < 0.01 && (at.yaw - base2.yaw).abs() < 0.02 {
                at
            } else {
                self.navigate(&base2, Some(name))?
            };
        let m2 = self.resolve(&at2, name, place)?;
        self.place(&m2)?;
        // Confirm the placement by observation.
        let obs = self.observe()?;
        match obs.objects.iter().find(|o| o.name == name) {
            Some(o) if dist(o.position, place) <= self.cfg().tolerances.placement => {
                self.placed.insert(name.to_string(), place);
                Ok(())
            }
            Some(o) => {
                self.status.faults_recovered += 1;
                self.event(
                    "place",
                    Self::failed("placement_not_confirmed"),
                    Some(name),
                    format!("placed at {place:?}, seen at {:?}", o.position),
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

    fn resolve(&mut self, base: &Pose2, name: &str, p: [f64; 2]) -> Step<Manipulation> {
        self.world.manipulation(base, name, p).map_err(|e| {
            Interrupt::Fail(format!(
                "`{name}` cannot be reached for an overhand grasp: {e}"
            ))
        })
    }

    /// Takes operator commands; called only between steps with nothing held.
    fn checkpoint(&mut self) -> Step<()> {
        self.drain();
        if self.abort_requested {
            return Err(Interrupt::Abort);
        }
        if self.pause_requested {
            self.pause_requested = false;
            let before = self.status.state;
            self.event("pause", EventPhase::Started, None, "paused by the operator");
            self.set_state(State::Paused, "paused by the operator");
            loop {
                match self.ctl.recv_timeout(Duration::from_millis(100)) {
                    Ok(Control::Resume) => break,
                    Ok(Control::Abort) => return Err(Interrupt::Abort),
                    Ok(Control::Replan) => self.replan_requested = true,
                    Ok(Control::Pause) => {}
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => return Err(Interrupt::Abort),
                }
            }
            self.event("pause", EventPhase::Succeeded, None, "resumed");
            self.set_state(before, "resumed");
            // The world may have changed while paused: observe and plan again.
            return Err(Interrupt::Replan("resumed after a pause".into()));
        }
        if self.replan_requested {
            self.replan_requested = false;
            return Err(Interrupt::Replan("the operator asked for a replan".into()));
        }
        Ok(())
    }

    fn drain(&mut self) {
        while let Ok(c) = self.ctl.try_recv() {
            match c {
                Control::Abort => self.abort_requested = true,
                Control::Pause => self.pause_requested = true,
                Control::Resume => self.pause_requested = false,
                Control::Replan => self.replan_requested = true,
            }
        }
    }

    /// Waits for a lost bridge; then the caller replans from a fresh observation.
    fn robot_lost(&mut self, why: &str) -> Interrupt {
        let before = self.status.state;
        self.event("wait_for_robot", EventPhase::Started, None, why.to_string());
        self.set_state(State::WaitingForRobot, format!("robot bridge lost: {why}"));
        let limit = Duration::from_secs_f64(self.cfg().timeouts.robot_lost_s);
        let t = Instant::now();
        while t.elapsed() < limit {
            self.drain();
            if self.abort_requested {
                return Interrupt::Abort;
            }
            if self.robot.wait_available(Duration::from_millis(200)) {
                self.status.faults_recovered += 1;
                self.event(
                    "wait_for_robot",
                    EventPhase::Succeeded,
                    None,
                    "robot bridge is back",
                );
                self.set_state(before, "robot bridge is back; re-observing");
                return Interrupt::Replan("robot bridge came back".into());
            }
        }
        self.event(
            "wait_for_robot",
            Self::failed("robot_lost"),
            None,
            why.to_string(),
        );
        Interrupt::Fail(format!(
            "robot bridge did not come back within {} s ({why})",
            limit.as_secs_f64()
        ))
    }

    /// Perception noise must not turn two objects placed side by side into an "overlap" the
    /// planner refuses: an object seen within `tolerances.belief` of where this executor put
    /// it is taken to be exactly there; one seen further away has been moved and is taken as
    /// seen.
    fn snap(&mut self, mut o: Observation) -> Observation {
        let tol = self.cfg().tolerances.belief;
        for x in &mut o.objects {
            match self.placed.get(&x.name) {
                Some(p) if dist(*p, x.position) <= tol => x.position = *p,
                Some(_) => {
                    self.placed.remove(&x.name);
                }
                None => {}
            }
        }
        o
    }

    fn observe(&mut self) -> Step<Observation> {
        let mut last = String::new();
        for attempt in 1..=3 {
            match self.robot.observe() {
                Ok(o) => {
                    if attempt > 1 {
                        self.status.faults_recovered += 1;
                    }
                    return Ok(self.snap(o));
                }
                Err(RobotError::Unavailable(why)) => return Err(self.robot_lost(&why)),
                Err(e) => {
                    last = e.to_string();
                    self.event(
                        "observe",
                        Self::failed("perception"),
                        None,
                        format!("attempt {attempt}: {e}"),
                    );
                    std::thread::sleep(Duration::from_millis(100 * attempt));
                }
            }
        }
        Err(Interrupt::Fail(format!(
            "perception gives no scene: {last}"
        )))
    }

    fn plan(&mut self, instance: &planner::Instance) -> Step<planner::Plan> {
        self.plan_id += 1;
        self.set_state(State::Planning, format!("planning (plan {})", self.plan_id));
        let task_id = self.status.task_id.clone().unwrap_or_default();
        let req = PlanRequest {
            v: VERSION,
            request_id: format!("{task_id}/plan-{}", self.plan_id),
            problem: instance.clone(),
            algorithm: self.cfg().planner.algorithm.clone(),
            timeout_s: self.cfg().planner.timeout_s,
            iterations: self.cfg().planner.iterations,
            seed: self.cfg().planner.seed.wrapping_add(self.plan_id),
        };
        let tries = self.cfg().retries.planner;
        let mut backoff = self.cfg().retries.planner_backoff_s;
        self.event("plan", EventPhase::Started, None, req.request_id.clone());
        for attempt in 1..=tries {
            match self.planner.plan(&req) {
                Ok(plan) => {
                    self.event(
                        "plan",
                        EventPhase::Succeeded,
                        None,
                        format!(
                            "{}: {} actions, cost {:.1}",
                            req.request_id,
                            plan.actions.len(),
                            plan.cost
                        ),
                    );
                    return Ok(plan);
                }
                Err(PlanServiceError::Refused { kind, message }) => {
                    self.event(
                        "plan",
                        Self::failed(format!("{kind:?}")),
                        None,
                        message.clone(),
                    );
                    return Err(Interrupt::Fail(format!("the planner refused: {message}")));
                }
                Err(PlanServiceError::Unavailable(why)) => {
                    self.event(
                        "plan",
                        Self::failed("planner_unavailable"),
                        None,
                        format!("attempt {attempt} of {tries}: {why}"),
                    );
                    if attempt < tries {
                        std::thread::sleep(Duration::from_secs_f64(backoff));
                        backoff *= 2.0;
                    }
                }
            }
        }
        Err(Interrupt::Fail(format!(
            "planner service unavailable after {tries} attempts"
        )))
    }

    fn navigate(&mut self, goal: &Pose2, object: Option<&str>) -> Step<Pose2> {
        let tries = self.cfg().retries.navigation;
        for attempt in 1..=tries {
            self.event(
                "navigate",
                EventPhase::Started,
                object,
                format!("to {goal:?}"),
            );
            match self.robot.navigate(goal) {
                Ok(p) => {
                    self.event(
                        "navigate",
                        EventPhase::Succeeded,
                        object,
                        format!("at {p:?}"),
                    );
                    if attempt > 1 {
                        self.status.faults_recovered += 1;
                    }
                    return Ok(p);
                }
                Err(RobotError::Unavailable(why)) => return Err(self.robot_lost(&why)),
                Err(e) => {
                    self.event(
                        "navigate",
                        Self::failed(reason(&e)),
                        object,
                        format!("attempt {attempt}: {e}"),
                    );
                }
            }
        }
        self.status.faults_recovered += 1;
        Err(Interrupt::Replan(format!(
            "navigation failed {tries} times"
        )))
    }

    fn pick(&mut self, m: &Manipulation) -> Step<()> {
        let tries = self.cfg().retries.grasp;
        for attempt in 1..=tries {
            self.event(
                "pick",
                EventPhase::Started,
                Some(&m.object),
                format!("attempt {attempt} at {:?}", m.position),
            );
            match self.robot.pick(m) {
                Ok(()) => {
                    self.event("pick", EventPhase::Succeeded, Some(&m.object), "holding");
                    if attempt > 1 {
                        self.status.faults_recovered += 1;
                    }
                    return Ok(());
                }
                Err(RobotError::Unavailable(why)) => return Err(self.robot_lost(&why)),
                Err(e) => {
                    self.event(
                        "pick",
                        Self::failed(reason(&e)),
                        Some(&m.object),
                        format!("attempt {attempt} of {tries}: {e}"),
                    );
                    if e.failure() != Some(Failure::GraspMissed) {
                        break;
                    }
                }
            }
        }
        self.status.faults_recovered += 1;
        Err(Interrupt::Replan(format!("could not pick `{}`", m.object)))
    }

    fn place(&mut self, m: &Manipulation) -> Step<()> {
        self.event(
            "place",
            EventPhase::Started,
            Some(&m.object),
            format!("at {:?}", m.position),
        );
        match self.robot.place(m) {
            Ok(()) => {
                self.event("place", EventPhase::Succeeded, Some(&m.object), "released");
                Ok(())
            }
            Err(RobotError::Unavailable(why)) => Err(self.robot_lost(&why)),
            Err(e) => {
                self.event(
                    "place",
                    Self::failed(reason(&e)),
                    Some(&m.object),
                    e.to_string(),
                );
                self.status.faults_recovered += 1;
                Err(Interrupt::Replan(match e.failure() {
                    Some(Failure::NothingHeld) => {
                        format!("`{}` was dropped in transport", m.object)
                    }
                    Some(Failure::PlacementBlocked) => {
                        format!("the place for `{}` is blocked", m.object)
                    }
                    _ => format!("placing `{}` failed: {e}", m.object),
                }))
            }
        }
    }

    /// Puts the held object down at a free spot reachable from where the base stands (its
    /// goal first if free), and returns the observation after.
    fn put_down(&mut self, obs: &Observation) -> Step<Observation> {
        let Some(held) = obs.holding.clone() else {
            return Ok(obs.clone());
        };
        let base = obs.robot;
        let spots = self.world.free_spots(obs, &base, None);
        self.event(
            "put_down",
            EventPhase::Started,
            Some(&held),
            format!("{} candidate spots", spots.len()),
        );
        let mut tried = 0;
        for p in spots {
            let Ok(m) = self.world.manipulation(&base, &held, p) else {
                continue;
            };
            tried += 1;
            match self.robot.place(&m) {
                Ok(()) => {
                    self.event(
                        "put_down",
                        EventPhase::Succeeded,
                        Some(&held),
                        format!("at {p:?}"),
                    );
                    return self.observe();
                }
                Err(RobotError::Unavailable(why)) => return Err(self.robot_lost(&why)),
                Err(e) if e.failure() == Some(Failure::NothingHeld) => {
                    self.event(
                        "put_down",
                        Self::failed("nothing_held"),
                        Some(&held),
                        e.to_string(),
                    );
                    return self.observe();
                }
                Err(e) => {
                    self.event(
                        "put_down",
                        Self::failed(reason(&e)),
                        Some(&held),
                        e.to_string(),
                    );
                    if tried >= 5 {
                        break;
                    }
                }
            }
        }
        Err(Interrupt::Fail(format!(
            "cannot put `{held}` down anywhere reachable"
        )))
    }

    fn put_down_if_holding(&mut self) -> Result<Observation, ()> {
        let obs = self.robot.observe().map_err(|_| ())?;
        if obs.holding.is_none() {
            return Ok(obs);
        }
        self.put_down(&obs).map_err(|_| ())
    }
}

fn reason(e: &RobotError) -> String {
    match e {
        RobotError::Failed { reason, .. } => serde_json::to_value(reason)
            .ok()
            .and_then(|v| v.as_str().map(String::from))
            .unwrap_or_else(|| format!("{reason:?}")),
        RobotError::Unavailable(_) => "unavailable".into(),
        RobotError::Rejected(_) => "rejected".into(),
        RobotError::Timeout(_) => "timeout".into(),
    }
}
