//! Planning: the planner service (retried while unreachable), then the fallback ladder,
//! every plan checked with the planner's validator before the robot acts on it.

use super::recovery::{Next, Retried};
use super::*;
use crate::capabilities::{PlanRequest, PlanService, PlanServiceError, Robot};
use crate::machine::events::Reason;
use protocol::VERSION;
use protocol::operator::{EventData, EventPhase, EventStep, State};
use protocol::planning::PlanErrorKind;
use std::time::Duration;

impl<R: Robot, P: PlanService> Executor<R, P> {
    /// A plan for `instance`: from the planner service (retried with backoff while it is
    /// unreachable, state `waiting_for_planner`), else from the in-process fallback
    /// (`planner.fallback`, in order). Every plan, whoever made it, is checked with the
    /// planner's validator against `instance` before the robot acts on it; a plan that
    /// fails is refused with the violation logged, like a planner failure.
    pub(super) fn plan(&mut self, instance: &planner::Instance) -> Step<planner::Plan> {
        self.plan_id += 1;
        self.set_state(State::Planning, format!("planning (plan {})", self.plan_id));
        let req = self.plan_request(
            String::new(),
            instance.clone(),
            self.cfg().planner.timeout_s,
            self.plan_id,
            None,
        );
        self.event(
            EventStep::Plan,
            EventPhase::Started,
            None,
            req.request_id.clone(),
        );
        if let Some(first) = self.first_budget() {
            // Anytime: a plan now, improved while the robot carries it out; the whole
            // budget only when none comes within this one.
            // Its own request id: the service answers a repeated id from its reply cache,
            // so the whole-budget request below must not share it.
            let quick = PlanRequest {
                request_id: format!("{}-first", req.request_id),
                timeout_s: first,
                ..req.clone()
            };
            match self.planner.plan(&quick) {
                Ok(plan) if check_plan(instance, &plan).is_ok() => {
                    let source = from_service(&req, &plan);
                    return Ok(self.planned(&req, plan, source));
                }
                Ok(_) => eprintln!("executor: no valid first plan in {first} s; the whole budget"),
                Err(e) => eprintln!("executor: no first plan in {first} s ({e}); the whole budget"),
            }
        }
        let why_not = match self.plan_from_service(&req)? {
            Ok(plan) => match check_plan(instance, &plan) {
                Ok(()) => {
                    let source = from_service(&req, &plan);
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
        self.plan_fallback(instance, &req, why_not)
    }

    /// A request for `problem` as this executor asks the service: its id
    /// `<task>/plan-<plan id><suffix>`, the configured algorithm and iteration cap, the seed
    /// `planner.seed + seed_offset`.
    pub(super) fn plan_request(
        &self,
        suffix: String,
        problem: planner::Instance,
        timeout_s: f64,
        seed_offset: u64,
        warm_start: Option<planner::Plan>,
    ) -> PlanRequest {
        let task_id = self.status.task_id.as_deref().unwrap_or_default();
        PlanRequest {
            v: VERSION,
            request_id: format!("{task_id}/plan-{}{suffix}", self.plan_id),
            header: protocol::Header::table(),
            problem,
            algorithm: self.cfg().planner.algorithm.clone(),
            timeout_s,
            iterations: self.cfg().planner.iterations,
            seed: self.cfg().planner.seed.wrapping_add(seed_offset),
            warm_start,
        }
    }

    /// The fallback ladder (`planner.fallback`, in order) after the service gave no valid
    /// plan (`why_not`): the first valid plan, else the task fails naming the last reason.
    fn plan_fallback(
        &mut self,
        instance: &planner::Instance,
        req: &PlanRequest,
        why_not: String,
    ) -> Step<planner::Plan> {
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
                        return Ok(self.planned(req, plan, source));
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
    pub(super) fn plan_from_service(
        &mut self,
        req: &PlanRequest,
    ) -> Step<Result<planner::Plan, String>> {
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
    pub(super) fn planned(
        &mut self,
        req: &PlanRequest,
        plan: planner::Plan,
        source: String,
    ) -> planner::Plan {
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
        self.run.first_plan_cost.get_or_insert(plan.cost);
        plan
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

/// Where a service's plan came from, as the status names it: `service strap`, and `on
/// <name>` when the service said its name (`planner serve --name`).
fn from_service(req: &PlanRequest, plan: &planner::Plan) -> String {
    match plan.stats.get("service").and_then(|s| s.as_str()) {
        Some(name) => format!("service {} on {name}", req.algorithm),
        None => format!("service {}", req.algorithm),
    }
}
