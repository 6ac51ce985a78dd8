//! The robot's motions as steps: navigate, pick (with regrasps and making room), place and
//! put down, each an event pair and a typed outcome, retried as the config says.

use super::recovery::{Motion, Next, Retried, Rule, rule};
use super::*;
use crate::capabilities::{Look, Manipulation, PlanService, Robot};
use crate::machine::events::Reason;
use crate::readable;
use crate::world::dist;
use protocol::Pose2;
use protocol::operator::{EventData, EventPhase, EventStep};
use protocol::robot::{Failure, Observation};
use std::time::Duration;

impl<R: Robot, P: PlanService> Executor<R, P> {
    pub(super) fn navigate(&mut self, goal: &Pose2, object: Option<&str>) -> Step<Pose2> {
        let tries = self.cfg().retries.navigation;
        // The base may move whatever the outcome.
        self.run.stood = None;
        let r = self.retry(
            tries,
            true,
            |ex, _| {
                ex.event_with(
                    EventStep::Navigate,
                    EventPhase::Started,
                    object,
                    format!("to {}", readable::pose(goal)),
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
                    format!("at {}", readable::pose(&p)),
                    EventData {
                        pose: Some(p),
                        ..EventData::default()
                    },
                );
                ex.run.stood = Some((*goal, p));
                ex.base_at(p, true);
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
                match rule(Motion::Navigate, e.failure()) {
                    Rule::Again => Next::Retry(Duration::ZERO),
                    _ => Next::GiveUp,
                }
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
            .manipulation(base, object, p, turn, &self.run.seen, picking);
        let step = if picking {
            EventStep::Pick
        } else {
            EventStep::Place
        };
        match r {
            Ok((m, choice, hit)) => {
                if picking {
                    for n in hit {
                        if n != object && !self.run.pick_blockers.contains(&n) {
                            self.run.pick_blockers.push(n);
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
            Err(refused) => {
                let (e, hit) = *refused;
                if matches!(e, robot_description::TableError::Blocked { .. }) {
                    self.count("grasp.blocked");
                    self.run.grasp_blocked_by = hit;
                }
                Err(e)
            }
        }
    }

    /// Picks with `m` from the base at `at`; a missed grasp is retried from a fresh look at
    /// the object, with the fingers turned and the aim stepped (`Executor::regrasp`), up to
    /// `retries.grasp` attempts.
    pub(super) fn pick(&mut self, at: &Pose2, m: &Manipulation) -> Step<()> {
        let tries = self.cfg().retries.grasp;
        self.run.pick_blockers.clear();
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
                    format!("attempt {attempt} at {}", readable::point(m.position)),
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
                match rule(Motion::Pick, e.failure()) {
                    Rule::Regrasp => match ex.regrasp(at, m, attempt) {
                        Ok(next) => {
                            *current.borrow_mut() = next;
                            Next::Retry(Duration::ZERO)
                        }
                        Err(i) => Next::Stop(i),
                    },
                    Rule::OtherStand => {
                        ex.status.faults_recovered += 1;
                        Next::Stop(Interrupt::Unreached(format!("the arm cannot reach: {e}")))
                    }
                    _ => Next::GiveUp,
                }
            },
        );
        match r {
            Retried::Done(()) => Ok(()),
            Retried::Stopped(i) => Err(i),
            Retried::Exhausted => Err(self.pick_given_up(&m.object)),
        }
    }

    /// The pick of `object` spent its retries. When the turned grasps the misses called
    /// for were refused because a task object stands in the fingers' way, that object is
    /// moved once (`make_room`) and the pick tried again: another plan alone would come
    /// back to the same grasp. Else the round replans.
    fn pick_given_up(&mut self, object: &str) -> Interrupt {
        self.status.faults_recovered += 1;
        let blocker = self
            .run
            .pick_blockers
            .iter()
            .find(|n| self.run.goals.contains_key(*n))
            .cloned();
        self.room_once(object, blocker, format!("could not pick `{object}`"))
    }

    /// Makes room for `object` by moving `blocker`, once per object per task
    /// (`Interrupt::MakeRoom`); with no blocker, or room made for it already, a replan for
    /// `why`.
    pub(super) fn room_once(
        &mut self,
        object: &str,
        blocker: Option<String>,
        why: String,
    ) -> Interrupt {
        match blocker {
            Some(b) if !self.run.made_room_for.iter().any(|n| n == object) => {
                self.run.made_room_for.push(object.to_string());
                Interrupt::MakeRoom { blocker: b, why }
            }
            _ => Interrupt::Replan(why),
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
        let goal = self.run.goals.get(object).copied();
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
            format!(
                "making room: moving `{blocker}` out of the fingers' way, to {}",
                readable::point(spot)
            ),
        );
        self.execute_action(blocker, (y, None), (spot, None))?;
        self.run
            .seen
            .iter()
            .find(|o| o.name == object)
            .map(|o| o.position)
            .ok_or_else(|| Interrupt::Replan(format!("`{object}` is not seen after making room")))
    }

    /// The grasp for retry `attempt + 1` after a miss: look at the object again (it may
    /// have been nudged) and come at it with the fingers turned by the attempt's rung, aimed
    /// a step off the seen centre (`World::grasp_target`).
    pub(super) fn regrasp(
        &mut self,
        at: &Pose2,
        m: &Manipulation,
        attempt: u32,
    ) -> Step<Manipulation> {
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
                "`{}` moved to {} in the missed grasp",
                m.object,
                readable::point(seen)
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
            format!("at {}", readable::point(m.position)),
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
                self.run.tracker.placed(&m.object, m.position);
                self.run.sightings.remove(&m.object);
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
                let rule = rule(Motion::Place, e.failure());
                if rule == Rule::OtherStand {
                    return Err(Interrupt::Unreached(format!("the arm cannot reach: {e}")));
                }
                // Not this place again: a settle puts the object down elsewhere.
                if let Some(c) = self.run.carry.clone() {
                    self.set_carry(Some(Carry { place: None, ..c }));
                }
                Err(Interrupt::Replan(match (rule, e.failure()) {
                    (Rule::Dropped, _) => format!("`{}` was dropped in transport", m.object),
                    (_, Some(Failure::PlacementBlocked)) => {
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
        let goal = self.run.goals.get(&held).copied();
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
                format!(
                    "no free spot reachable from {}; driving back to {}",
                    readable::pose(&base),
                    readable::point(p)
                ),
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
    pub(super) fn put_down_at(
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
                    format!("at {}", readable::point(p)),
                );
                self.set_carry(None);
                self.run.tracker.placed(held, p);
                self.run.sightings.remove(held);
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
                match rule(Motion::PutDown, e.failure()) {
                    Rule::Reobserve => self.observe().map(Some),
                    _ => Ok(None),
                }
            }
        }
    }

    pub(super) fn put_down_if_holding(&mut self) -> Result<Observation, ()> {
        let obs = self.robot.observe(&Look::default()).map_err(|_| ())?;
        if obs.holding.is_none() {
            return Ok(obs);
        }
        self.put_down(&obs).map_err(|_| ())
    }
}
