//! One round: observe, put down anything held, plan from the observed scene, and execute
//! the plan action by action, each from a stand the base can reach, checking the scene
//! against the plan's belief before each action.

use super::*;
use crate::capabilities::{Manipulation, PlanService, Robot};
use crate::machine::events::Reason;
use crate::world::dist;
use protocol::operator::{EventStep, ObjectAt, PlanAhead, PlannedAction, State, Task};
use protocol::robot::Observation;

impl<R: Robot, P: PlanService> Executor<R, P> {
    /// One round: observe, maybe finish, plan, execute.
    pub(super) fn round(&mut self, task: &Task, last_obs: &mut Option<Observation>) -> Step<()> {
        let Some((obs, built)) = self.survey(task, last_obs)? else {
            return Ok(());
        };
        let asked = std::time::Instant::now();
        let plan = self.plan(&built.instance);
        self.run.plan_wait_s += asked.elapsed().as_secs_f64();
        let plan = plan?;
        self.journal(Record::Plan {
            plan_id: self.plan_id,
            source: self.status.planner.clone().unwrap_or_default(),
            names: built.names.clone(),
            plan: plan.clone(),
        });
        self.execute_plan(&obs, &built, &plan, last_obs)?;
        self.round_after_plan(task, last_obs)
    }

    /// The round's look at the table (anything held put down first, a search while a task
    /// object has no position): `None` when every object is at its goal, else what was seen
    /// and the planner problem made of it.
    fn survey(
        &mut self,
        task: &Task,
        last_obs: &mut Option<Observation>,
    ) -> Step<Option<(Observation, world::Built)>> {
        self.checkpoint()?;
        self.set_state(State::Observing, "observing the table");
        let mut obs = self.observe()?;
        if obs.holding.is_some() {
            obs = self.settle(&obs)?;
        }
        if self.run.camera_modelled && !self.run.tracker.unlocated().is_empty() {
            obs = self.search(obs)?;
        }
        let mut missing = self.world.not_at_goal(&obs, task);
        if missing.is_empty()
            && self
                .run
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
            return Ok(None);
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
        if let Some(why) = &built.closest_edge_because {
            self.count("plan.closest_edge");
            self.event(
                EventStep::Plan,
                EventPhase::Started,
                None,
                format!("planning with the closest-edge model: {why}"),
            );
        }
        Ok(Some((obs, built)))
    }

    /// Carries out `plan` (made from `obs`, its objects named by `built`) action by action,
    /// the scene looked at before each and checked against what the plan expects by then.
    /// In `anytime` mode the rest is replanned while each action runs and replaced when the
    /// new plan is cheaper (`anytime`); `done` and `total` count this round's actions.
    fn execute_plan(
        &mut self,
        obs: &Observation,
        built: &world::Built,
        plan: &planner::Plan,
        last_obs: &mut Option<Observation>,
    ) -> Step<()> {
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
        let base = planner::Problem::new(built.instance.clone())
            .map_err(|e| Interrupt::Fail(format!("the round's problem: {e}")))?;
        // The same belief in the planner's frame (exactly the plan's points), and where the
        // robot is by the plan: what a look-ahead plans from.
        let mut arrangement = built.instance.start.clone();
        let mut robot_at = built.instance.robot.start;
        let mut actions = plan.actions.clone();
        let mut ahead: Option<anytime::Lookahead> = None;
        let cost_model = base.cost_model();
        // Under the reach model: where on the perimeter the base stands by the plan.
        let reach_model = base.reach_model();
        let mut stand_arc = base.table().closest_edge(robot_at).arc;
        // Where the plan has the base before action `i`: the start, then each action's
        // place stand (reach model) or place (closest edge), as the look-ahead plans from.
        let mut plan_at = robot_at;
        let models = (&cost_model, reach_model.as_ref());
        let mut i = 0;
        while i < actions.len() {
            self.checkpoint()?;
            self.status.plan = Some(self.plan_ahead(built, &actions[i..], plan_at, models));
            self.status.believed = Some(
                obs.objects
                    .iter()
                    .zip(&belief)
                    .map(|(o, p)| ObjectAt {
                        name: o.name.clone(),
                        position: *p,
                    })
                    .collect(),
            );
            self.show_action(built, &actions[i], i);
            let now = self.observe()?;
            *last_obs = Some(now.clone());
            self.check_belief(&now, obs, &belief)?;
            if let Some(la) = ahead.take()
                && let anytime::Switch::To(p) = self.take_look_ahead(la)
            {
                actions.truncate(i);
                actions.extend(p.actions.iter().copied());
                self.switched(built, &actions[i..], p.cost, i);
                self.status.plan = Some(self.plan_ahead(built, &actions[i..], plan_at, models));
                if i == actions.len() {
                    // The arrangement left is the goal already: nothing more to do.
                    break;
                }
            }
            let a = actions[i];
            let name = built.names[a.object].clone();
            let (pick, place) = (self.world.to_world(a.pick), self.world.to_world(a.place));
            let stand = |from: Option<protocol::Pose2>| -> Step<Option<protocol::Pose2>> {
                from.map(|p| {
                    self.world.stand_point(p).ok_or_else(|| {
                        Interrupt::Fail(format!("the plan's stand point {p:?} is not finite"))
                    })
                })
                .transpose()
            };
            let (pick_from, place_from) = (stand(a.pick_from)?, stand(a.place_from)?);
            let mut after = arrangement.clone();
            after[a.object] = a.place;
            // Where the base stands once this action is done: the plan's stand for the
            // place (reach model), else the place's closest edge point.
            let then_at = a
                .place_from
                .map_or(a.place, |s| planner::Point::new(s.x, s.y));
            ahead = self.look_ahead(&base, after.clone(), then_at, &actions[i + 1..]);
            let started = std::time::Instant::now();
            self.execute_action(&name, (pick, pick_from), (place, place_from))?;
            self.run.last_action_s = Some(started.elapsed().as_secs_f64());
            let cost = match &reach_model {
                Some(m) => {
                    let (c, to) = m
                        .step_cost(stand_arc, &a)
                        .map_err(|e| Interrupt::Fail(format!("the plan's stands: {e}")))?;
                    stand_arc = to;
                    c
                }
                None => cost_model.action_cost(robot_at, a.pick, a.place),
            };
            *self.run.executed_cost.get_or_insert(0.0) += cost;
            robot_at = a.place;
            plan_at = then_at;
            arrangement = after;
            belief[obs_index[a.object]] = place;
            i += 1;
            self.status.done = i;
            self.publish();
        }
        self.status.current_action = None;
        self.status.plan = None;
        self.status.believed = None;
        Ok(())
    }

    /// The status's plan ahead: `rest` (the action under way first) in the world frame and
    /// named, and its cost from `at` by the plan's own model (the reach model's stands when
    /// the plan has them).
    fn plan_ahead(
        &self,
        built: &world::Built,
        rest: &[planner::Action],
        at: planner::Point,
        (cost_model, reach_model): (
            &planner::cost::CostModel,
            Option<&planner::stands::ReachModel>,
        ),
    ) -> PlanAhead {
        let remaining_cost = reach_model
            .and_then(|m| m.plan_cost(at, rest).ok())
            .unwrap_or_else(|| cost_model.plan_cost(at, rest));
        PlanAhead {
            plan_id: self.plan_id,
            remaining_cost,
            actions: rest
                .iter()
                .map(|a| PlannedAction {
                    object: built.names[a.object].clone(),
                    pick: self.world.to_world(a.pick),
                    place: self.world.to_world(a.place),
                })
                .collect(),
        }
    }

    /// Shows action `index` of the round as the one under way.
    pub(super) fn show_action(&mut self, built: &world::Built, a: &planner::Action, index: usize) {
        self.status.current_action = Some(CurrentAction {
            plan_id: self.plan_id,
            index,
            object: built.names[a.object].clone(),
            pick: self.world.to_world(a.pick),
            place: self.world.to_world(a.place),
        });
        self.publish();
    }

    /// After a plan completes: observe, every task object really seen; done if every object
    /// is at goal, else replan.
    pub(super) fn round_after_plan(
        &mut self,
        task: &Task,
        last_obs: &mut Option<Observation>,
    ) -> Step<()> {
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
    pub(super) fn check_belief(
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
                        format!(
                            "expected at {}, seen at {}",
                            crate::readable::point(*b),
                            crate::readable::point(x.position)
                        ),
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
    pub(super) fn execute_action(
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
                    format!(
                        "placed at {}, seen at {}",
                        crate::readable::point(place),
                        crate::readable::point(seen)
                    ),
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

    /// Stands to work on `p` ([`Executor::stand_to_work`]) and does `act` there; when the
    /// robot answers `act` with `unreachable` (its arm cannot reach from where the base
    /// truly is, whatever the IK said), moves on to the next approach pose and acts again,
    /// and after the last one replans. Returns where the base stood.
    pub(super) fn work_at(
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
    pub(super) fn stand_to_work(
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
    /// A stand the base reached from which no grasp of `name` at `p` works (`e`, from the
    /// IK and the clearance check): an event, and what it means if no later stand does
    /// better (out of reach: the task fails; blocked by neighbours: a replan, since
    /// objects move).
    fn unreachable_from(
        &mut self,
        name: &str,
        p: [f64; 2],
        at: &protocol::Pose2,
        e: &robot_description::TableError,
        next: &str,
        n: usize,
    ) -> Interrupt {
        let blocked = matches!(e, robot_description::TableError::Blocked { .. });
        let detail = if blocked {
            format!("{e}{next}")
        } else {
            format!(
                "{} out of reach from {}: {e}{next}",
                crate::readable::point(p),
                crate::readable::pose(at)
            )
        };
        self.event(
            EventStep::Navigate,
            Reason::Robot(protocol::robot::Failure::Unreachable).failed(),
            Some(name),
            detail,
        );
        if blocked {
            // The hand does not fit: another stand may come at it from a side that clears,
            // else moving a neighbour out of the way (`Executor::blocked`, once no stand
            // is left).
            Interrupt::Replan(format!(
                "no grasp of `{name}` clears its neighbours from any of {n} approach poses: {e}"
            ))
        } else {
            Interrupt::Fail(format!(
                "`{name}` cannot be reached for an overhand grasp from any of {n} approach \
                 poses: {e}"
            ))
        }
    }

    /// No stand gave a grasp of `name` at `p` that clears its neighbours (`why`, the last
    /// refusal). When picking, and room has not been made for it yet, the neighbour nearest
    /// `p` that a refused yaw would have touched and that is a task object is moved out of
    /// the way (`Interrupt::MakeRoom`): the planner's disks may stand 2R apart, closer than
    /// the open fingers need, and another plan from the same arrangement would come back to
    /// the same grasp. Else a replan.
    fn blocked(
        &mut self,
        name: &str,
        p: [f64; 2],
        n: usize,
        why: &str,
        picking: bool,
    ) -> Interrupt {
        let seen_at = |x: &str| {
            self.run
                .seen
                .iter()
                .find(|o| o.name == x)
                .map(|o| o.position)
        };
        let blocker = self
            .run
            .grasp_blocked_by
            .iter()
            .filter(|b| picking && *b != name && self.run.goals.contains_key(*b))
            .filter_map(|b| seen_at(b).map(|q| (b.clone(), dist(p, q))))
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(b, _)| b);
        let why = format!(
            "no grasp of `{name}` clears its neighbours from any of {n} approach poses: {why}"
        );
        self.room_once(name, blocker, why)
    }

    pub(super) fn stand_to_work_from(
        &mut self,
        name: &str,
        p: [f64; 2],
        from: Option<protocol::Pose2>,
        held: Option<&str>,
        here: Option<protocol::Pose2>,
        skip: usize,
    ) -> Step<(protocol::Pose2, Manipulation, usize, usize)> {
        // The plan's stand first; after it, recovery's own approach poses.
        let same = self.cfg().tolerances.same_pose;
        let mut cands: Vec<protocol::Pose2> = from.into_iter().collect();
        for c in self
            .world
            .approach_candidates(p)
            .map_err(|e| Interrupt::Fail(e.to_string()))?
        {
            if !cands.iter().any(|k| same.same(k, &c)) {
                cands.push(c);
            }
        }
        if skip >= cands.len() {
            return Err(Interrupt::Replan(format!(
                "no approach pose for `{name}` left to try"
            )));
        }
        let n = cands.len();
        // Where the base stands now, if that is this stand: it drove there and has not
        // moved since (compared as goals, since move_base stops within its tolerance), or
        // the caller says it stands there.
        let stood = self
            .run
            .stood
            .filter(|(goal, _)| same.same(goal, &cands[0]))
            .map(|(_, at)| at);
        let from_here = stood
            .or(here.filter(|h| same.same(h, &cands[0])))
            .filter(|_| skip == 0)
            .and_then(|h| {
                self.resolve(&h, name, p, 0, held.is_none())
                    .ok()
                    .map(|m| (h, m, 1, n))
            });
        if let Some(hm) = from_here {
            return Ok(hm);
        }
        let mut last = None;
        // A stand that reached the object but whose grasps all hit neighbours: the object is
        // within reach, so a later stand out of reach must not make the task fail.
        let mut blocked = None;
        // A stand the base could not drive to: it may reach the object, so a later stand
        // out of reach must not make the task fail either.
        let mut not_driven_to = false;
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
                        if matches!(e, robot_description::TableError::Blocked { .. }) {
                            blocked = Some(e.to_string());
                        }
                        last = Some(self.unreachable_from(name, p, &at, &e, &next, n));
                    }
                },
                Err(Interrupt::Unreached(why)) if k + 1 < n => {
                    not_driven_to = true;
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
        if let Some(why) = blocked {
            return Err(self.blocked(name, p, n, &why, held.is_none()));
        }
        match last {
            // Earlier stands reached by the IK were refused by the robot, or could not be
            // driven to: what the IK says of the rest does not make the object unreachable;
            // the next plan starts afresh.
            Some(Interrupt::Fail(why)) if skip > 0 || not_driven_to => Err(Interrupt::Replan(why)),
            Some(i) => Err(i),
            None => Err(Interrupt::Fail(format!("no approach pose for `{name}`"))),
        }
    }
}
