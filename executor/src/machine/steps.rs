//! The machine's steps against the robot and the planner: observe, plan, navigate, pick,
//! place and put down, each an event pair and a typed outcome; retried through one helper
//! ([`Executor::retry`]) whose counts come from the config.

use super::{Carry, Executor, Interrupt, Step, started};
use crate::capabilities::{
    Look, Manipulation, PlanRequest, PlanService, PlanServiceError, Recovery, Robot, RobotError,
};
use crate::machine::events::Reason;
use crate::perception::Note;
use crate::world::dist;
use protocol::VERSION;
use protocol::operator::{EventData, EventPhase, EventStep, State, Task};
use protocol::planning::PlanErrorKind;
use protocol::robot::{Failure, Observation, UnseenWhy};
use protocol::{Pose2, Xy};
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

    /// Perception noise must not turn two objects placed side by side into an "overlap" the
    /// planner refuses: an object seen within `tolerances.belief` of where this executor put
    /// it is taken to be exactly there; one seen further away has been moved and is taken as
    /// seen.
    fn snap(&mut self, mut o: Observation) -> Observation {
        let tol = self.cfg().belief_tolerance();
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

    /// The scene as the machine should take it: a raw observation through the flicker
    /// filter ([`crate::perception`]), its notes logged. While an unknown object waits for
    /// confirmation the robot looks again at once (at most `perception.confirm_after` looks
    /// in all), so persistence is decided before anything is planned from the scene.
    pub(super) fn observe(&mut self) -> Step<Observation> {
        let looks = self.cfg().perception.confirm_after;
        self.observe_until(looks, Vec::new(), |f| !f.pending())
    }

    /// Observes until `name` is really seen, not only held over by the filter (at most
    /// `perception.missing_in_a_row` looks: then the filter has dropped it).
    pub(super) fn observe_seeing(&mut self, name: &str) -> Step<Observation> {
        let looks = self.cfg().perception.missing_in_a_row;
        // Pointed at where it is believed to be (a placement is confirmed by looking at it).
        let at: Vec<Xy> = self
            .tracker
            .believed()
            .into_iter()
            .filter(|o| o.name == name)
            .map(|o| o.position)
            .collect();
        self.observe_until(looks, at, |f| !f.held_over(name))
    }

    /// Where `name` was last really seen from the stand `at` (a look whose base pose is
    /// within `tolerances.same_pose` of it), as seen, not snapped: what a grasp from `at`
    /// aims at.
    fn sighted_from(&self, name: &str, at: &Pose2) -> Option<Xy> {
        let same = self.cfg().tolerances.same_pose;
        self.sightings
            .get(name)
            .filter(|(from, _)| same.same(from, at))
            .map(|s| s.1)
    }

    /// Before the robot picks `name` (planned at `p`) from the base at `at`, it looks at it
    /// from there, unless a look from this very stand saw it: a sighting from another stand
    /// was placed on the map by another pose estimate (AMCL's corrections leave them
    /// centimetres apart), and an object held over by the filter is only believed. Seen away
    /// from `p` (beyond `tolerances.belief`), or gone, the plan's belief no longer holds (a
    /// replan); still not seen (out of view even so), the pick goes ahead on the belief.
    /// The pick then aims at this stand's sighting (`Executor::aimed`).
    pub(super) fn look_before_pick(&mut self, name: &str, p: Xy, at: &Pose2) -> Step<()> {
        let held = self.held_over.iter().any(|n| n == name);
        if !held && self.sighted_from(name, at).is_some() {
            return Ok(());
        }
        self.count(if held {
            "perception.looked_again"
        } else {
            "perception.looked_before_pick"
        });
        let obs = self.observe_seeing(name)?;
        let seen = !self.held_over.iter().any(|n| n == name);
        match obs.objects.iter().find(|o| o.name == name) {
            Some(_) if seen => {
                let o = self.sighted_from(name, at).unwrap_or(p);
                if dist(o, p) > self.cfg().belief_tolerance() {
                    return Err(Interrupt::Replan(format!(
                        "`{name}` seen at ({:.3}, {:.3}), not at ({:.3}, {:.3}) where it was \
                         believed",
                        o[0], o[1], p[0], p[1]
                    )));
                }
                Ok(())
            }
            Some(_) => Ok(()),
            None => Err(Interrupt::Replan(format!(
                "`{name}` is gone from ({:.3}, {:.3}), where it was believed",
                p[0], p[1]
            ))),
        }
    }

    /// Observes until every object `task` names is really seen, not only held over (at most
    /// `perception.missing_in_a_row` looks: then the filter has dropped the unseen ones).
    /// What a task's success is judged on.
    pub(super) fn observe_task(&mut self, task: &Task) -> Step<Observation> {
        let looks = self.cfg().perception.missing_in_a_row;
        self.observe_until(looks, Vec::new(), |f| {
            task.goals.iter().all(|g| !f.held_over(&g.name))
        })
    }

    /// Filtered observations until `settled` holds of one and (from a bridge that models its
    /// camera) every object the task names has a position, or `looks` have been taken. The
    /// first look points the camera at `first` (empty: the bridge's default view); each next
    /// one at where the objects still in question are believed to be, and over the whole
    /// table (`World::scan_points`) while one the task names has no position at all. Every
    /// look gives the bridge the believed positions, so that one modelling its camera can say
    /// which were out of view.
    fn observe_until(
        &mut self,
        looks: u32,
        first: Vec<Xy>,
        settled: impl Fn(&crate::perception::Filtered) -> bool,
    ) -> Step<Observation> {
        let mut ask = Look {
            look_at: first,
            expect: self.tracker.believed(),
        };
        let mut look = 1;
        loop {
            let raw = self.look(&ask)?;
            self.camera_modelled = raw.unseen.is_some();
            let f = self.tracker.update(&raw);
            self.note(&f.notes);
            self.held_over = f.held_over_names();
            for o in f.obs.objects.iter().filter(|o| !f.held_over(&o.name)) {
                self.sightings
                    .insert(o.name.clone(), (raw.robot, o.position));
            }
            // A bridge that does not model its camera sees the whole table in every look:
            // looking elsewhere finds nothing more.
            let unlocated = if self.camera_modelled {
                self.tracker.unlocated()
            } else {
                Vec::new()
            };
            if (settled(&f) && unlocated.is_empty()) || look >= looks.max(1) {
                return Ok(self.snapped(f.obs));
            }
            let mut at: Vec<Xy> = f
                .obs
                .objects
                .iter()
                .filter(|o| f.held_over(&o.name))
                .map(|o| o.position)
                .collect();
            if !unlocated.is_empty() {
                at.extend(self.world.scan_points());
            }
            ask = Look {
                look_at: at,
                expect: self.tracker.believed(),
            };
            look += 1;
        }
    }

    /// Looks for the objects the task names that have no position, from the other sides of
    /// the table (`World::search_stands`, nearest first), scanning the table from each,
    /// until every one is found. None found from anywhere fails the task, naming what was
    /// searched. Holding an object, the search carries it.
    pub(super) fn search(&mut self, obs: Observation) -> Step<Observation> {
        let mut obs = obs;
        let mut searched = vec![format!("({:.2}, {:.2})", obs.robot.x, obs.robot.y)];
        let looks = self.cfg().perception.missing_in_a_row;
        let stands = self.world.search_stands(&obs.robot);
        for stand in stands {
            let missing = self.tracker.unlocated();
            if missing.is_empty() {
                return Ok(obs);
            }
            self.count("perception.search");
            self.event(
                EventStep::Observe,
                Reason::ObjectMissed.failed(),
                None,
                format!(
                    "{} not found from {}: looking from ({:.2}, {:.2})",
                    missing.join(", "),
                    searched.join(", "),
                    stand.x,
                    stand.y
                ),
            );
            let held = obs.holding.clone();
            self.navigate(&stand, held.as_deref())?;
            obs = self.observe_until(looks, self.world.scan_points(), |f| !f.pending())?;
            searched.push(format!("({:.2}, {:.2})", stand.x, stand.y));
        }
        let missing = self.tracker.unlocated();
        if missing.is_empty() {
            return Ok(obs);
        }
        Err(Interrupt::Fail(format!(
            "{} not on the table: the whole table was scanned with the head camera from \
             {} stands ({}) without finding {}",
            missing.join(", "),
            searched.len(),
            searched.join(", "),
            if missing.len() == 1 { "it" } else { "them" }
        )))
    }

    /// The filtered observation snapped to where this executor put objects, kept as what
    /// the next grasp must clear.
    fn snapped(&mut self, o: Observation) -> Observation {
        let o = self.snap(o);
        self.seen = o.objects.clone();
        o
    }

    /// A pick (`picking`) or place of `object` at `p` from `base`, its grasp yaw chosen to
    /// clear what was last seen (`World::manipulation`); yaws refused for clearance are
    /// logged and every choice is counted (`grasp.yaw.<rule>`, `grasp.clearance_refused`,
    /// `grasp.blocked`).
    pub(super) fn resolve(
        &mut self,
        base: &Pose2,
        object: &str,
        p: [f64; 2],
        turn: usize,
        picking: bool,
    ) -> Result<Manipulation, robot_description::TableError> {
        let r = self
            .world
            .manipulation(base, object, p, turn, &self.seen, picking);
        let step = if picking {
            EventStep::Pick
        } else {
            EventStep::Place
        };
        match r {
            Ok((m, choice, hit)) => {
                if picking {
                    for n in hit {
                        if n != object && !self.pick_blockers.contains(&n) {
                            self.pick_blockers.push(n);
                        }
                    }
                }
                for why in &choice.refused {
                    self.count("grasp.clearance_refused");
                    self.event(step, Reason::Clearance.failed(), Some(object), why.clone());
                }
                self.count(&format!("grasp.yaw.{}", choice.rule));
                Ok(m)
            }
            Err(e) => {
                if matches!(e, robot_description::TableError::Blocked { .. }) {
                    self.count("grasp.blocked");
                }
                Err(e)
            }
        }
    }

    /// The filter's notes as events and counts.
    fn note(&mut self, notes: &[Note]) {
        let cfg = self.cfg().perception.clone();
        for n in notes {
            let (name, reason, detail, count) = match n {
                Note::HeldOver { name, in_a_row } => (
                    name,
                    Reason::ObjectMissed.failed(),
                    format!(
                        "not seen ({in_a_row} in a row, gone at {}); kept at its last position",
                        cfg.missing_in_a_row
                    ),
                    "perception.held_over",
                ),
                Note::Gone { name, in_a_row } => (
                    name,
                    Reason::ObjectMissed.failed(),
                    format!("not seen {in_a_row} times in a row; taken as gone"),
                    "perception.gone",
                ),
                Note::Unseen { name, why } => (
                    name,
                    Reason::ObjectMissed.failed(),
                    format!(
                        "not seen: {}; kept at its last position and looked for",
                        match why {
                            UnseenWhy::OutOfView => "its place was out of the camera's view",
                            UnseenWhy::Hidden => "its place was hidden from the camera",
                            UnseenWhy::NotThere => "not there",
                        }
                    ),
                    "perception.unseen",
                ),
                Note::Displaced { name, by } => (
                    name,
                    Reason::ObjectMissed.failed(),
                    format!("not seen, and `{by}` is seen where it was believed: not there"),
                    "perception.displaced",
                ),
                Note::Ignored { name, seen } => (
                    name,
                    Reason::UnknownObject.failed(),
                    format!(
                        "unknown object seen {seen} in a row, ignored until {}",
                        cfg.confirm_after
                    ),
                    "perception.ignored",
                ),
                Note::Confirmed { name } => (
                    name,
                    EventPhase::Succeeded,
                    format!(
                        "unknown object seen {} in a row: an obstacle from now on",
                        cfg.confirm_after
                    ),
                    "perception.confirmed",
                ),
            };
            if matches!(n, Note::HeldOver { .. } | Note::Ignored { .. }) {
                // A flicker absorbed without a replan.
                self.status.faults_recovered += 1;
            }
            self.count(count);
            self.event(EventStep::Observe, reason, Some(name), detail);
        }
    }

    /// One raw observation, retried with backoff.
    fn look(&mut self, ask: &Look) -> Step<Observation> {
        let tries = self.cfg().retries.observe;
        let backoff = self.cfg().retries.observe_backoff_s;
        let mut last = String::new();
        let r = self.retry(
            tries,
            true,
            |ex, _| ex.robot.observe(ask),
            |ex, attempt, e| {
                // A look is not preempted: anything but a bridge gone is tried again.
                if let Some(i) = ex.gone(&e) {
                    return Next::Stop(i);
                }
                last = e.to_string();
                ex.event(
                    EventStep::Observe,
                    Reason::Perception.failed(),
                    None,
                    format!("attempt {attempt}: {e}"),
                );
                Next::Retry(Duration::from_secs_f64(backoff * attempt as f64))
            },
        );
        match r {
            Retried::Done(o) => Ok(o),
            Retried::Stopped(i) => Err(i),
            Retried::Exhausted => Err(Interrupt::Fail(format!(
                "perception gives no scene: {last}"
            ))),
        }
    }

    /// A plan for `instance`: from the planner service (retried with backoff while it is
    /// unreachable, state `waiting_for_planner`), else from the in-process fallback
    /// (`planner.fallback`, in order). Every plan, whoever made it, is checked with the
    /// planner's validator against `instance` before the robot acts on it; a plan that
    /// fails is refused with the violation logged, like a planner failure.
    pub(super) fn plan(&mut self, instance: &planner::Instance) -> Step<planner::Plan> {
        self.plan_id += 1;
        self.set_state(State::Planning, format!("planning (plan {})", self.plan_id));
        let task_id = self.status.task_id.clone().unwrap_or_default();
        let req = PlanRequest {
            v: VERSION,
            request_id: format!("{task_id}/plan-{}", self.plan_id),
            header: protocol::Header::table(),
            problem: instance.clone(),
            algorithm: self.cfg().planner.algorithm.clone(),
            timeout_s: self.cfg().planner.timeout_s,
            iterations: self.cfg().planner.iterations,
            seed: self.cfg().planner.seed.wrapping_add(self.plan_id),
            warm_start: None,
        };
        self.event(
            EventStep::Plan,
            EventPhase::Started,
            None,
            req.request_id.clone(),
        );
        let why_not = match self.plan_from_service(&req)? {
            Ok(plan) => match check_plan(instance, &plan) {
                Ok(()) => {
                    let source = format!("service {}", req.algorithm);
                    return Ok(self.planned(&req, plan, source));
                }
                Err(why) => {
                    self.event(
                        EventStep::Plan,
                        Reason::InvalidPlan.failed(),
                        None,
                        format!("refused the service's plan: {why}"),
                    );
                    format!("its plan was invalid: {why}")
                }
            },
            Err(why) => why,
        };
        let stages = self.cfg().planner.fallback.clone();
        let mut last = why_not;
        for stage in stages {
            let r = PlanRequest {
                algorithm: stage.algorithm.clone(),
                timeout_s: stage.timeout_s,
                iterations: None,
                ..req.clone()
            };
            self.event(
                EventStep::Plan,
                EventPhase::Started,
                None,
                format!("fallback {} ({} s): {last}", r.algorithm, r.timeout_s),
            );
            match self.fallback.plan(&r) {
                Ok(plan) => match check_plan(instance, &plan) {
                    Ok(()) => {
                        let source = format!("fallback {}", r.algorithm);
                        return Ok(self.planned(&req, plan, source));
                    }
                    Err(why) => {
                        last = format!("fallback {} gave an invalid plan: {why}", r.algorithm)
                    }
                },
                Err(PlanServiceError::Refused { kind, message }) => {
                    self.event(
                        EventStep::Plan,
                        Reason::PlannerRefused(kind).failed(),
                        None,
                        format!("fallback {}: {message}", r.algorithm),
                    );
                    last = format!("fallback {}: {message}", r.algorithm);
                }
                Err(PlanServiceError::Unavailable(why)) => {
                    self.event(
                        EventStep::Plan,
                        Reason::PlannerUnavailable.failed(),
                        None,
                        format!("fallback {}: {why}", r.algorithm),
                    );
                    last = format!("fallback {}: {why}", r.algorithm);
                }
            }
        }
        Err(Interrupt::Fail(format!(
            "no planner gave a valid plan: {last}"
        )))
    }

    /// The planner service's answer: `Ok(Ok(plan))`, `Ok(Err(why))` when it gave none
    /// worth waiting for (down after every retry, or no plan), `Err` when the task must
    /// stop (the problem itself was refused, or an operator command).
    fn plan_from_service(&mut self, req: &PlanRequest) -> Step<Result<planner::Plan, String>> {
        let tries = self.cfg().retries.planner;
        let mut backoff = self.cfg().retries.planner_backoff_s;
        let mut waiting = false;
        let mut last = String::new();
        let r = self.retry(
            tries,
            false,
            |ex, _| ex.planner.plan(req),
            |ex, attempt, e| match e {
                PlanServiceError::Refused { kind, message } => {
                    ex.event(
                        EventStep::Plan,
                        Reason::PlannerRefused(kind).failed(),
                        None,
                        message.clone(),
                    );
                    if kind == PlanErrorKind::InvalidProblem {
                        Next::Stop(Interrupt::Fail(format!("the planner refused: {message}")))
                    } else {
                        last = format!("the service refused ({}): {message}", kind.name());
                        Next::GiveUp
                    }
                }
                PlanServiceError::Unavailable(why) => {
                    if !waiting {
                        waiting = true;
                        ex.event(
                            EventStep::WaitForPlanner,
                            EventPhase::Started,
                            None,
                            why.clone(),
                        );
                        ex.set_state(
                            State::WaitingForPlanner,
                            format!("planner service unreachable: {why}"),
                        );
                    }
                    ex.event(
                        EventStep::Plan,
                        Reason::PlannerUnavailable.failed(),
                        None,
                        format!("attempt {attempt} of {tries}: {why}"),
                    );
                    last = format!("the service is unreachable after {tries} attempts: {why}");
                    let wait = Duration::from_secs_f64(backoff);
                    backoff *= 2.0;
                    Next::Retry(wait)
                }
            },
        );
        if waiting {
            let (phase, detail) = match &r {
                Retried::Done(_) => (EventPhase::Succeeded, "the planner service answered"),
                _ => (
                    Reason::PlannerUnavailable.failed(),
                    "gave up on the planner service",
                ),
            };
            self.event(EventStep::WaitForPlanner, phase, None, detail);
            self.set_state(State::Planning, format!("planning (plan {})", self.plan_id));
        }
        match r {
            Retried::Done(plan) => Ok(Ok(plan)),
            Retried::Stopped(i) => Err(i),
            Retried::Exhausted => Ok(Err(last)),
        }
    }

    /// A plan accepted: announced, counted, and named in the status.
    fn planned(&mut self, req: &PlanRequest, plan: planner::Plan, source: String) -> planner::Plan {
        self.event_with(
            EventStep::Plan,
            EventPhase::Succeeded,
            None,
            format!(
                "{}: {} actions, cost {:.1} ({source})",
                req.request_id,
                plan.actions.len(),
                plan.cost
            ),
            EventData {
                cost: Some(plan.cost),
                actions: Some(plan.actions.len()),
                ..EventData::default()
            },
        );
        self.status
            .metrics
            .get_or_insert_with(Default::default)
            .plan_cost = Some(plan.cost);
        self.status.planner = Some(source);
        plan
    }

    pub(super) fn navigate(&mut self, goal: &Pose2, object: Option<&str>) -> Step<Pose2> {
        let tries = self.cfg().retries.navigation;
        let r = self.retry(
            tries,
            true,
            |ex, _| {
                ex.event_with(
                    EventStep::Navigate,
                    EventPhase::Started,
                    object,
                    format!("to {goal:?}"),
                    EventData {
                        pose: Some(*goal),
                        ..EventData::default()
                    },
                );
                let p = ex.command("navigate", object, |r, task| {
                    started(r.navigate(task, goal))
                })?;
                ex.event_with(
                    EventStep::Navigate,
                    EventPhase::Succeeded,
                    object,
                    format!("at {p:?}"),
                    EventData {
                        pose: Some(p),
                        ..EventData::default()
                    },
                );
                Ok(p)
            },
            |ex, attempt, e| {
                if let Some(i) = ex.stops(&e, Some((EventStep::Navigate, object))) {
                    return Next::Stop(i);
                }
                ex.event(
                    EventStep::Navigate,
                    Reason::of(&e).failed(),
                    object,
                    format!("attempt {attempt}: {e}"),
                );
                Next::Retry(Duration::ZERO)
            },
        );
        match r {
            Retried::Done(p) => Ok(p),
            Retried::Stopped(i) => Err(i),
            Retried::Exhausted => {
                self.status.faults_recovered += 1;
                Err(Interrupt::Unreached(format!(
                    "navigation failed {tries} times"
                )))
            }
        }
    }

    /// The pick `m` from the base at `at`, aimed at where the object was last seen from
    /// this very stand when it was (within `tolerances.belief` of `m`'s position; further,
    /// `m` stands and the look before the pick decides). A sighting and a grasp from one
    /// stand share the base pose estimate, so its error cancels out of the grasp; the
    /// plan's position (or where this executor placed the object, `snap`) may come from
    /// another stand's estimate, centimetres off this one's after AMCL's corrections.
    pub(super) fn aimed(&mut self, at: &Pose2, m: &Manipulation) -> Manipulation {
        let Some(p) = self.sighted_from(&m.object, at) else {
            return m.clone();
        };
        if p == m.position || dist(p, m.position) > self.cfg().belief_tolerance() {
            return m.clone();
        }
        match self.resolve(at, &m.object, p, 0, true) {
            Ok(aimed) => {
                self.count("grasp.aimed_at_sighting");
                aimed
            }
            Err(_) => m.clone(),
        }
    }

    /// Picks with `m` from the base at `at`; a missed grasp is retried from a fresh look at
    /// the object, with the fingers turned and the aim stepped (`Executor::regrasp`), up to
    /// `retries.grasp` attempts.
    pub(super) fn pick(&mut self, at: &Pose2, m: &Manipulation) -> Step<()> {
        let tries = self.cfg().retries.grasp;
        self.pick_blockers.clear();
        let current = std::cell::RefCell::new(m.clone());
        let r = self.retry(
            tries,
            true,
            |ex, attempt| {
                let m = current.borrow().clone();
                let m = &m;
                ex.event_with(
                    EventStep::Pick,
                    EventPhase::Started,
                    Some(&m.object),
                    format!("attempt {attempt} at {:?}", m.position),
                    EventData {
                        attempt: Some(attempt),
                        position: Some(m.position),
                        ..EventData::default()
                    },
                );
                ex.command("pick", Some(&m.object), |r, task| started(r.pick(task, m)))?;
                ex.event(
                    EventStep::Pick,
                    EventPhase::Succeeded,
                    Some(&m.object),
                    "holding",
                );
                Ok(())
            },
            |ex, attempt, e| {
                if let Some(i) = ex.stops(&e, Some((EventStep::Pick, Some(&m.object)))) {
                    return Next::Stop(i);
                }
                ex.event(
                    EventStep::Pick,
                    Reason::of(&e).failed(),
                    Some(&m.object),
                    format!("attempt {attempt} of {tries}: {e}"),
                );
                match e.failure() {
                    Some(Failure::GraspMissed) => match ex.regrasp(at, m, attempt) {
                        Ok(next) => {
                            *current.borrow_mut() = next;
                            Next::Retry(Duration::ZERO)
                        }
                        Err(i) => Next::Stop(i),
                    },
                    Some(Failure::Unreachable) => {
                        // The arm says no from where the base is: another stand may do.
                        ex.status.faults_recovered += 1;
                        Next::Stop(Interrupt::Unreached(format!("the arm cannot reach: {e}")))
                    }
                    // Only a missed grasp is worth the same motion again.
                    _ => Next::GiveUp,
                }
            },
        );
        match r {
            Retried::Done(()) => Ok(()),
            Retried::Stopped(i) => Err(i),
            Retried::Exhausted => {
                self.status.faults_recovered += 1;
                // The turned grasps the misses called for were refused because a task
                // object stands in the fingers' way: move it once (`make_room`), then pick
                // again. Another plan alone would come back to the same grasp.
                let blocker = self
                    .pick_blockers
                    .iter()
                    .find(|n| self.goals.contains_key(*n))
                    .cloned();
                match blocker {
                    Some(y) if !self.made_room_for.contains(&m.object) => {
                        self.made_room_for.push(m.object.clone());
                        Err(Interrupt::MakeRoom {
                            blocker: y,
                            why: format!("could not pick `{}`", m.object),
                        })
                    }
                    _ => Err(Interrupt::Replan(format!("could not pick `{}`", m.object))),
                }
            }
        }
    }

    /// Moves task object `blocker` out of the way of the fingers at `object`: to the free
    /// spot nearest the base that keeps `tolerances.make_room` from `object` and from its
    /// goal, picked and placed like any action; the next plan brings it to its own goal.
    /// Returns where `object` is seen once the room is made (the placement's confirming
    /// look, which `seen` keeps).
    pub(super) fn make_room(&mut self, object: &str, blocker: &str) -> Step<[f64; 2]> {
        let obs = self.observe()?;
        let at = |name: &str| {
            obs.objects
                .iter()
                .find(|o| o.name == name)
                .map(|o| o.position)
        };
        let (Some(x), Some(y)) = (at(object), at(blocker)) else {
            return Err(Interrupt::Replan(format!(
                "`{object}` or `{blocker}` is not seen: no room made"
            )));
        };
        let keep = self.cfg().tolerances.make_room;
        let goal = self.goals.get(object).copied();
        let spot = self
            .world
            .free_spots(&obs, &obs.robot, None)
            .into_iter()
            .find(|&p| dist(p, x) >= keep && goal.is_none_or(|g| dist(p, g) >= keep));
        let Some(spot) = spot else {
            return Err(Interrupt::Replan(format!(
                "no free spot {keep} m from `{object}` to move `{blocker}` to"
            )));
        };
        self.count("grasp.made_room");
        self.event(
            EventStep::Pick,
            EventPhase::Started,
            Some(object),
            format!("making room: moving `{blocker}` out of the fingers' way, to {spot:?}"),
        );
        self.execute_action(blocker, (y, None), (spot, None))?;
        self.seen
            .iter()
            .find(|o| o.name == object)
            .map(|o| o.position)
            .ok_or_else(|| Interrupt::Replan(format!("`{object}` is not seen after making room")))
    }

    /// The grasp for retry `attempt + 1` after a miss: look at the object again (it may
    /// have been nudged) and come at it with the fingers turned by the attempt's rung, aimed
    /// a step off the seen centre (`World::grasp_target`).
    fn regrasp(&mut self, at: &Pose2, m: &Manipulation, attempt: u32) -> Step<Manipulation> {
        let obs = self.observe()?;
        if obs.holding.is_some() {
            return Err(Interrupt::Replan(
                "the gripper holds an object after a missed grasp".into(),
            ));
        }
        let Some(o) = obs.objects.iter().find(|o| o.name == m.object) else {
            return Err(Interrupt::Replan(format!(
                "`{}` is no longer seen after a missed grasp",
                m.object
            )));
        };
        // Aimed at the object as this look saw it, not where it was placed (`snap`): the
        // look and the grasp share this stand's pose estimate.
        let seen = self.sighted_from(&m.object, at).unwrap_or(o.position);
        if dist(seen, m.position) > self.cfg().belief_tolerance() {
            return Err(Interrupt::Replan(format!(
                "`{}` moved to {:?} in the missed grasp",
                m.object, seen
            )));
        }
        let target = self.world.grasp_target(at, seen, attempt);
        self.count("grasp.retry_turned_and_offset");
        self.resolve(at, &m.object, target, attempt as usize, true)
            .map_err(|e| Interrupt::Replan(format!("no turned grasp of `{}`: {e}", m.object)))
    }

    pub(super) fn place(&mut self, m: &Manipulation) -> Step<()> {
        self.event_with(
            EventStep::Place,
            EventPhase::Started,
            Some(&m.object),
            format!("at {:?}", m.position),
            EventData {
                position: Some(m.position),
                ..EventData::default()
            },
        );
        match self.command("place", Some(&m.object), |r, task| {
            started(r.place(task, m))
        }) {
            Ok(()) => {
                self.event(
                    EventStep::Place,
                    EventPhase::Succeeded,
                    Some(&m.object),
                    "released",
                );
                self.tracker.placed(&m.object, m.position);
                self.sightings.remove(&m.object);
                Ok(())
            }
            Err(e) => {
                if let Some(i) = self.stops(&e, Some((EventStep::Place, Some(&m.object)))) {
                    return Err(i);
                }
                self.event(
                    EventStep::Place,
                    Reason::of(&e).failed(),
                    Some(&m.object),
                    e.to_string(),
                );
                self.status.faults_recovered += 1;
                if e.failure() == Some(Failure::Unreachable) {
                    // The place is fine, the stand is not: another stand may do.
                    return Err(Interrupt::Unreached(format!("the arm cannot reach: {e}")));
                }
                // Not this place again: a settle puts the object down elsewhere.
                if let Some(c) = self.carry.clone() {
                    self.set_carry(Some(Carry { place: None, ..c }));
                }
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

    /// Puts the held object down at a free spot reachable from where the base stands,
    /// trying at most `retries.put_down` spots; when none is reachable from there, drives to
    /// the nearest free spot's stand and puts it down there. Returns the observation after.
    /// The object's own goal, when free, is the first spot; other spots near it (within
    /// twice `tolerances.at_goal`) are not used: seen through perception noise, an object
    /// there would count as at its goal one look and not the next.
    pub(super) fn put_down(&mut self, obs: &Observation) -> Step<Observation> {
        let Some(held) = obs.holding.clone() else {
            return Ok(obs.clone());
        };
        let base = obs.robot;
        let goal = self.goals.get(&held).copied();
        let near = 2.0 * self.cfg().at_goal_tolerance();
        let mut spots = self.world.free_spots(obs, &base, goal);
        if let Some(g) = goal {
            spots.retain(|&p| p == g || dist(p, g) > near);
        }
        self.event(
            EventStep::PutDown,
            EventPhase::Started,
            Some(&held),
            format!("{} candidate spots", spots.len()),
        );
        let max_tries = self.cfg().retries.put_down;
        let mut tried = 0;
        let nearest = spots.first().copied();
        for p in spots {
            let Ok(m) = self.resolve(&base, &held, p, 0, false) else {
                continue;
            };
            tried += 1;
            if let Some(after) = self.put_down_at(&held, p, &m)? {
                return Ok(after);
            }
            if tried >= max_tries {
                break;
            }
        }
        // Nothing reachable from where the base stands (it was caught away from the table):
        // drive back to the nearest free spot and put the object down there.
        if let (0, Some(p)) = (tried, nearest) {
            self.event(
                EventStep::PutDown,
                EventPhase::Started,
                Some(&held),
                format!("no free spot reachable from {base:?}; driving back to {p:?}"),
            );
            let (_, m) = self.stand_to_work(&held, p, None, Some(&held), None)?;
            if let Some(after) = self.put_down_at(&held, p, &m)? {
                return Ok(after);
            }
        }
        Err(Interrupt::Fail(format!(
            "cannot put `{held}` down anywhere reachable"
        )))
    }

    /// One put-down of `held` at `p` with `m`: the observation after when it is done (put
    /// down, or found not held any more), `None` when this spot failed and another may be
    /// tried.
    fn put_down_at(
        &mut self,
        held: &str,
        p: [f64; 2],
        m: &Manipulation,
    ) -> Step<Option<Observation>> {
        match self.command("place", Some(&m.object), |r, task| {
            started(r.place(task, m))
        }) {
            Ok(()) => {
                self.event(
                    EventStep::PutDown,
                    EventPhase::Succeeded,
                    Some(held),
                    format!("at {p:?}"),
                );
                self.set_carry(None);
                self.tracker.placed(held, p);
                self.sightings.remove(held);
                self.observe().map(Some)
            }
            Err(e) => {
                // A put-down is not reported as preempted: the round that follows is.
                if let Some(i) = self.stops(&e, None) {
                    return Err(i);
                }
                self.event(
                    EventStep::PutDown,
                    Reason::of(&e).failed(),
                    Some(held),
                    e.to_string(),
                );
                if e.failure() == Some(Failure::NothingHeld) {
                    self.observe().map(Some)
                } else {
                    Ok(None)
                }
            }
        }
    }

    /// The interrupt a robot error is when the bridge is gone or cannot be trusted
    /// (`Recovery::Gone`: waited for, then a replan; `Recovery::Incompatible`: the task fails
    /// at once, since waiting or retrying will not change what it speaks), else None.
    fn gone(&mut self, e: &RobotError) -> Option<Interrupt> {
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
    fn stops(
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

    pub(super) fn put_down_if_holding(&mut self) -> Result<Observation, ()> {
        let obs = self.robot.observe(&Look::default()).map_err(|_| ())?;
        if obs.holding.is_none() {
            return Ok(obs);
        }
        self.put_down(&obs).map_err(|_| ())
    }
}

/// Checks a plan from anywhere against the problem it must solve, with the planner's
/// validator (object ids, picks where the objects are, no collisions, on the table, every
/// object at its goal, the cost it reports).
pub(crate) fn check_plan(instance: &planner::Instance, plan: &planner::Plan) -> Result<(), String> {
    let problem = planner::Problem::new(instance.clone()).map_err(|e| e.to_string())?;
    planner::validate::validate(&problem, plan)
        .map(|_| ())
        .map_err(|v| v.to_string())
}
