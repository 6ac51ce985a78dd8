//! Anytime execution (`planning.mode = "anytime"`, the default): the robot does not wait
//! for the planner's whole budget.
//!
//! A round's first plan is asked for with a short budget (`planning.first_plan_s`), so the
//! first action starts as soon as a plan validates. While action k runs, the rest of the
//! plan is planned again from the arrangement k is expected to leave (the objects where the
//! plan puts them, the robot at k's place), warm-started with the rest of the current plan
//! and with a budget the length of the last action this task ran. When k has ended and the
//! scene has been looked at (and found as expected: `check_belief`), the new plan replaces
//! the rest only if it validates against that arrangement and is cheaper; else the rest is
//! kept. An answer not in by then is asked for at once (the service stops and answers with
//! its best plan so far) and waited for at most `planning.lookahead_wait_s`. The action in
//! flight is never changed; a round that ends (a replan, an abort, the task's end) drops
//! its pending request, which cancels it.
//!
//! With `planner.iterations` set (reproducible plans) every request runs its iterations:
//! the first plan gets the whole budget and each look-ahead answer is waited for, so the
//! same seed gives the same plans whatever the timing.

use super::*;
use crate::capabilities::{PendingPlan, PlanService, Robot};
use crate::config::PlanningMode;
use planner::{Action, Plan, Point, Problem};
use protocol::operator::{EventData, EventPhase, EventStep};
use std::time::{Duration, Instant};

/// A plan for the rest, asked for while an action runs.
#[derive(Debug)]
pub(super) struct Lookahead {
    pending: Box<dyn PendingPlan>,
    /// The arrangement the action is expected to leave, as a problem.
    expected: Problem,
    /// The rest of the current plan from there, with its cost.
    rest: Plan,
    request_id: String,
}

/// What became of a look-ahead.
#[derive(Debug, PartialEq)]
pub(super) enum Switch {
    /// The new plan for the rest: cheaper, and valid from the expected arrangement.
    To(Plan),
    /// Keep the rest of the current plan.
    Keep,
}

impl<R: Robot, P: PlanService> Executor<R, P> {
    pub(super) fn anytime(&self) -> bool {
        self.cfg().planning.mode == PlanningMode::Anytime
    }

    /// Whether requests are cut by time (no iteration cap): then the first plan is asked
    /// for with `first_plan_s` and a late look-ahead is stopped.
    fn time_cut(&self) -> bool {
        self.anytime() && self.cfg().planner.iterations.is_none()
    }

    /// The budget of a round's first plan.
    pub(super) fn first_budget(&self) -> Option<f64> {
        self.time_cut().then(|| {
            self.cfg()
                .planning
                .first_plan_s
                .min(self.cfg().planner.timeout_s)
        })
    }

    /// Starts planning the rest (`rest`, the actions after the one about to run) from
    /// `arrangement` with the robot at `robot`; `None` when there is no rest, or the
    /// arrangement is not a problem (the look-ahead is then simply not made).
    pub(super) fn look_ahead(
        &mut self,
        base: &Problem,
        arrangement: Vec<Point>,
        robot: Point,
        rest: &[Action],
    ) -> Option<Lookahead> {
        if !self.anytime() || rest.is_empty() {
            return None;
        }
        let expected = base
            .with_start(
                arrangement,
                self.world.planner_table().closest_edge(robot).point,
            )
            .ok()?;
        let cost = expected.plan_cost(rest).ok()?;
        let rest = Plan {
            algorithm: "rest".into(),
            cost,
            actions: rest.to_vec(),
            stats: Default::default(),
        };
        let budget = self
            .run
            .last_action_s
            .unwrap_or(self.cfg().planner.timeout_s)
            .clamp(0.01, self.cfg().planner.timeout_s);
        self.lookaheads += 1;
        let req = self.plan_request(
            format!("-ahead-{}", self.lookaheads),
            expected.to_instance(),
            budget,
            self.lookaheads,
            Some(rest.clone()),
        );
        let pending = self.planner.start(&req);
        Some(Lookahead {
            pending,
            expected,
            rest,
            request_id: req.request_id,
        })
    }

    /// The look-ahead's outcome, once the action it ran beside has ended (module docs).
    pub(super) fn take_look_ahead(&mut self, mut la: Lookahead) -> Switch {
        let t0 = Instant::now();
        let answer = if self.time_cut() {
            match la.pending.answer_by(t0) {
                Some(a) => Some(a),
                None => {
                    la.pending.cancel();
                    let wait = Duration::from_secs_f64(self.cfg().planning.lookahead_wait_s);
                    la.pending.answer_by(t0 + wait)
                }
            }
        } else {
            la.pending.answer_by(t0 + Duration::from_secs(3600))
        };
        self.run.plan_wait_s += t0.elapsed().as_secs_f64();
        let verdict = match answer {
            Some(Ok(plan)) => match planner::validate::validate(&la.expected, &plan) {
                Ok(cost) if cost < la.rest.cost - 1e-9 => Ok((plan, cost)),
                Ok(cost) => Err(format!("not cheaper ({cost:.1} >= {:.1})", la.rest.cost)),
                Err(v) => Err(format!("invalid from the expected arrangement: {v}")),
            },
            Some(Err(e)) => Err(e.to_string()),
            None => Err("no answer in time".into()),
        };
        match verdict {
            Ok((plan, cost)) => {
                self.count("plan.switched");
                self.event_with(
                    EventStep::Plan,
                    EventPhase::Succeeded,
                    None,
                    format!(
                        "{}: the rest replaced, cost {cost:.1} instead of {:.1} ({} actions)",
                        la.request_id,
                        la.rest.cost,
                        plan.actions.len()
                    ),
                    EventData {
                        cost: Some(cost),
                        actions: Some(plan.actions.len()),
                        ..EventData::default()
                    },
                );
                Switch::To(plan)
            }
            Err(why) => {
                self.count("plan.kept");
                eprintln!("executor: {} not used: {why}", la.request_id);
                Switch::Keep
            }
        }
    }

    /// The rest of the round replaced by a look-ahead's plan (`rest`, costing `cost`) from
    /// action `done` on: a new plan id, journaled, its cost and the action under way shown.
    pub(super) fn switched(
        &mut self,
        built: &world::Built,
        rest: &[planner::Action],
        cost: f64,
        done: usize,
    ) {
        self.plan_id += 1;
        let source = self.status.planner.clone().unwrap_or_default();
        self.journal(Record::Plan {
            plan_id: self.plan_id,
            source,
            names: built.names.clone(),
            plan: planner::Plan {
                algorithm: self.cfg().planner.algorithm.clone(),
                cost,
                actions: rest.to_vec(),
                stats: Default::default(),
            },
        });
        self.status.total = done + rest.len();
        self.status
            .metrics
            .get_or_insert_with(Default::default)
            .plan_cost = Some(cost);
        if let Some(a) = rest.first() {
            self.show_action(built, a, done);
        }
    }
}
