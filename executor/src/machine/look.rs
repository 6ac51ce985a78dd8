//! Looking: observations through the flicker filter, snapped to where the executor put
//! objects down, pointed where the objects in question are believed to be, and the look
//! before a pick from its own stand, and the looks that confirm a placement.

use super::recovery::{Next, Retried};
use super::*;
use crate::capabilities::{Look, PlanService, Robot};
use crate::machine::events::Reason;
use crate::perception::Note;
use crate::world::dist;
use protocol::operator::{EventPhase, EventStep, Task};
use protocol::robot::{Observation, UnseenWhy};
use protocol::{Pose2, Xy};
use std::time::Duration;

impl<R: Robot, P: PlanService> Executor<R, P> {
    /// Perception noise must not turn two objects placed side by side into an "overlap" the
    /// planner refuses: an object seen within `tolerances.belief` of where this executor put
    /// it is taken to be exactly there; one seen further away has been moved and is taken as
    /// seen.
    ///
    /// Snapping never makes two objects overlap that the look saw apart: the one put down
    /// sits where it was put in the frame of the stand it was placed from, its neighbour as
    /// seen from this stand, and the two stands' pose estimates differ by centimetres (a
    /// 12-object ROS run failed on a pair seen 88 mm apart and snapped to 71 mm). Such a pair
    /// keeps what the look saw ([`keep_seen_apart`]).
    pub(super) fn snap(&mut self, mut o: Observation) -> Observation {
        let tol = self.cfg().belief_tolerance();
        let seen: Vec<Xy> = o.objects.iter().map(|x| x.position).collect();
        for x in &mut o.objects {
            match self.placed.get(&x.name) {
                Some(p) if dist(*p, x.position) <= tol => x.position = *p,
                Some(_) => {
                    self.placed.remove(&x.name);
                }
                None => {}
            }
        }
        let mut at: Vec<Xy> = o.objects.iter().map(|x| x.position).collect();
        keep_seen_apart(&seen, &mut at, 2.0 * self.cfg().objects.radius);
        for (x, p) in o.objects.iter_mut().zip(at) {
            x.position = p;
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
            .run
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
    pub(super) fn sighted_from(&self, name: &str, at: &Pose2) -> Option<Xy> {
        let same = self.cfg().tolerances.same_pose;
        self.run
            .sightings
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
        let held = self.run.held_over.iter().any(|n| n == name);
        if !held && self.sighted_from(name, at).is_some() {
            return Ok(());
        }
        self.count(if held {
            "perception.looked_again"
        } else {
            "perception.looked_before_pick"
        });
        let obs = self.observe_seeing(name)?;
        let seen = !self.run.held_over.iter().any(|n| n == name);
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
    pub(super) fn observe_until(
        &mut self,
        looks: u32,
        first: Vec<Xy>,
        settled: impl Fn(&crate::perception::Filtered) -> bool,
    ) -> Step<Observation> {
        let mut ask = Look {
            look_at: first,
            expect: self.run.tracker.believed(),
        };
        let mut look = 1;
        loop {
            let raw = self.look(&ask)?;
            self.run.camera_modelled = raw.unseen.is_some();
            let f = self.run.tracker.update(&raw);
            self.note(&f.notes);
            self.run.held_over = f.held_over_names();
            for o in f.obs.objects.iter().filter(|o| !f.held_over(&o.name)) {
                self.run
                    .sightings
                    .insert(o.name.clone(), (raw.robot, o.position));
            }
            // A bridge that does not model its camera sees the whole table in every look:
            // looking elsewhere finds nothing more.
            let unlocated = if self.run.camera_modelled {
                self.run.tracker.unlocated()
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
                expect: self.run.tracker.believed(),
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
            let missing = self.run.tracker.unlocated();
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
        let missing = self.run.tracker.unlocated();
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
    pub(super) fn snapped(&mut self, o: Observation) -> Observation {
        let o = self.snap(o);
        self.run.seen = o.objects.clone();
        o
    }

    /// The filter's notes as events and counts.
    pub(super) fn note(&mut self, notes: &[Note]) {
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
    pub(super) fn look(&mut self, ask: &Look) -> Step<Observation> {
        let tries = self.cfg().retries.observe;
        let backoff = self.cfg().retries.observe_backoff_s;
        let mut last = String::new();
        let t0 = std::time::Instant::now();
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
        self.spent("observe", t0);
        match r {
            Retried::Done(o) => {
                self.base_at(o.robot, false);
                Ok(o)
            }
            Retried::Stopped(i) => Err(i),
            Retried::Exhausted => Err(Interrupt::Fail(format!(
                "perception gives no scene: {last}"
            ))),
        }
    }

    /// Where `name`, just placed at `place`, is seen from the stand it was placed from: one
    /// look, and while the mean of the sightings so far is beyond
    /// [`Config::placement_tolerance`], more looks, up to `perception.placement_looks` in
    /// all. One noisy look does not fail a placement; an object truly off stays off in the
    /// mean. `None` when no look saw it.
    pub(super) fn sighted_placement(&mut self, name: &str, place: Xy) -> Step<Option<Xy>> {
        let tol = self.cfg().placement_tolerance();
        let mut sightings: Vec<Xy> = Vec::new();
        for k in 0..self.cfg().perception.placement_looks {
            if k > 0 {
                self.count("perception.placement_looked_again");
            }
            let obs = self.observe_seeing(name)?;
            let seen = !self.run.held_over.iter().any(|n| n == name);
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

    /// The scene could not be made a planner problem (`why`): look again up to
    /// `retries.unplannable` times; if it persists, push shallow overlaps apart as
    /// perception noise (a logged warning) rather than fail the task.
    pub(super) fn plannable(
        &mut self,
        task: &Task,
        why: String,
    ) -> Step<(Observation, world::Built)> {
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
                "warning: {} seen overlapping or over the table's edge; pushed apart and onto \
                 the table as perception noise ({why})",
                moved.join(", ")
            ),
        );
        Ok((snapped, b))
    }
}

/// Every pair closer than `min` in `at` (snapped) but not in `seen` (the same objects as one
/// look saw them) goes back to what the look saw, until no such pair is left (each pass
/// reverts at least one pair for good, so it ends).
fn keep_seen_apart(seen: &[Xy], at: &mut [Xy], min: f64) {
    loop {
        let mut reverted = false;
        for i in 0..at.len() {
            for j in i + 1..at.len() {
                if dist(at[i], at[j]) < min && dist(seen[i], seen[j]) >= min {
                    for k in [i, j] {
                        if at[k] != seen[k] {
                            at[k] = seen[k];
                            reverted = true;
                        }
                    }
                }
            }
        }
        if !reverted {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::keep_seen_apart;

    #[test]
    fn snapping_never_makes_a_pair_overlap_that_the_look_saw_apart() {
        // The ROS run's pair: seen 88 mm apart, the first snapped to 71 mm of the second.
        let seen = [[0.786, 0.172], [0.738, 0.101], [0.3, 0.3]];
        let mut at = [[0.780, 0.165], [0.738, 0.101], [0.3, 0.3]];
        keep_seen_apart(&seen, &mut at, 0.08);
        assert_eq!(at, seen);
        // Apart after snapping too: the snap stands.
        let mut at = [[0.790, 0.180], [0.738, 0.101], [0.3, 0.3]];
        keep_seen_apart(&seen, &mut at, 0.08);
        assert_eq!(at[0], [0.790, 0.180]);
        // A pair the look itself saw overlapping is the scene's (the planner says so), not
        // the snap's.
        let seen = [[0.5, 0.5], [0.56, 0.5]];
        let mut at = [[0.5, 0.5], [0.55, 0.5]];
        keep_seen_apart(&seen, &mut at, 0.08);
        assert_eq!(at[1], [0.55, 0.5]);
    }
}
