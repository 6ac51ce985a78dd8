//! The one anytime contract: every planner keeps its best complete plan in an
//! [`Incumbent`], as OMPL gives every planner one solution-path contract.
//!
//! * **Offer**: a planner offers each complete plan it finds; the incumbent keeps it only
//!   when it is cheaper than the best so far by more than [`IMPROVEMENT_TOL`] (so float
//!   noise never counts as an improvement), reports it through the caller's improvement
//!   callback, and timestamps it. The first kept plan sets the time to first plan.
//! * **Bound**: [`Incumbent::bound`] is the cost a new plan must stay under to be kept; a
//!   search may prune every state whose admissible `f` reaches it.
//! * **Finish**: [`Incumbent::finish`] turns the best plan into the [`Plan`] the planner
//!   returns, with the statistics every planner reports besides its own counters (`seed`,
//!   `improvements`, `time_to_first_s`, `time_best_s`, `time_s`, `buffer_moves`,
//!   `stopped_by`), or into the right no-plan [`Outcome`] when there is none.

use crate::budget::{Improvement, Outcome, StopReason};
use crate::plan::{Action, Plan, Stats, count_buffer_moves};
use rearrange_types::Point;
use std::time::{Duration, Instant};

/// A plan must be cheaper than the incumbent by more than this to replace it.
pub const IMPROVEMENT_TOL: f64 = 1e-9;

/// The best complete plan so far (module docs).
pub struct Incumbent<'a> {
    t0: Instant,
    on_improve: &'a mut dyn FnMut(&Improvement<'_>),
    best: Option<(f64, Vec<Action>)>,
    first_at: Option<Duration>,
    best_at: Duration,
    improvements: u64,
}

impl std::fmt::Debug for Incumbent<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Incumbent")
            .field("cost", &self.cost())
            .field("improvements", &self.improvements)
            .finish_non_exhaustive()
    }
}

impl<'a> Incumbent<'a> {
    /// An empty incumbent whose clock starts now.
    pub fn new(on_improve: &'a mut dyn FnMut(&Improvement<'_>)) -> Self {
        Self {
            t0: Instant::now(),
            on_improve,
            best: None,
            first_at: None,
            best_at: Duration::ZERO,
            improvements: 0,
        }
    }

    /// Time since the planner started.
    pub fn elapsed(&self) -> Duration {
        self.t0.elapsed()
    }

    /// The best cost so far.
    pub fn cost(&self) -> Option<f64> {
        self.best.as_ref().map(|b| b.0)
    }

    /// The best plan's actions so far.
    pub fn actions(&self) -> Option<&[Action]> {
        self.best.as_ref().map(|b| b.1.as_slice())
    }

    /// A new plan must cost less than this to be kept (infinite before the first plan).
    pub fn bound(&self) -> f64 {
        self.cost().map_or(f64::INFINITY, |c| c - IMPROVEMENT_TOL)
    }

    /// Would a plan of this cost be kept?
    pub fn improves(&self, cost: f64) -> bool {
        cost < self.bound()
    }

    /// Offers a complete plan; keeps and reports it when it improves. Returns whether it
    /// was kept.
    pub fn offer(&mut self, cost: f64, actions: Vec<Action>) -> bool {
        if !self.improves(cost) {
            return false;
        }
        let at = self.t0.elapsed();
        (self.on_improve)(&Improvement {
            cost,
            elapsed: at,
            actions: &actions,
        });
        self.first_at.get_or_insert(at);
        self.best_at = at;
        self.improvements += 1;
        self.best = Some((cost, actions));
        true
    }

    /// The planner's result: the best plan with the common statistics added to `stats`
    /// (the planner's own counters), or, without a plan, `TimedOut` when a limit stopped
    /// the search and `Infeasible` (with `reason`) when the search completed.
    pub fn finish(
        self,
        algorithm: &str,
        seed: u64,
        stopped_by: Option<StopReason>,
        mut stats: Stats,
        goal: &[Point],
        reason: impl FnOnce() -> String,
    ) -> Outcome {
        let Some((cost, actions)) = self.best else {
            return match stopped_by {
                Some(r) => Outcome::TimedOut { stopped_by: r },
                None => Outcome::Infeasible { reason: reason() },
            };
        };
        let secs = |d: Duration| serde_json::Value::from(d.as_secs_f64());
        stats.insert("seed".into(), seed.into());
        stats.insert("improvements".into(), self.improvements.into());
        stats.insert(
            "time_to_first_s".into(),
            secs(self.first_at.unwrap_or_default()),
        );
        stats.insert("time_best_s".into(), secs(self.best_at));
        stats.insert("time_s".into(), secs(self.t0.elapsed()));
        stats.insert(
            "buffer_moves".into(),
            count_buffer_moves(&actions, goal).into(),
        );
        stats.insert(
            "stopped_by".into(),
            stopped_by
                .map_or("search_complete", StopReason::name)
                .into(),
        );
        Outcome::Solved(Plan {
            algorithm: algorithm.into(),
            cost,
            actions,
            stats,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn act(x: f64) -> Vec<Action> {
        vec![Action::new(0, Point::new(0.0, 0.0), Point::new(x, 0.0))]
    }

    #[test]
    fn keeps_only_strict_improvements_and_reports_each() {
        let mut seen = Vec::new();
        let mut cb = |i: &Improvement<'_>| seen.push(i.cost);
        let mut inc = Incumbent::new(&mut cb);
        assert_eq!(inc.bound(), f64::INFINITY);
        assert!(inc.offer(10.0, act(1.0)));
        assert!(
            !inc.offer(10.0 - 1e-12, act(2.0)),
            "float noise is no improvement"
        );
        assert!(!inc.offer(11.0, act(3.0)));
        assert!(inc.offer(9.0, act(4.0)));
        assert_eq!(inc.cost(), Some(9.0));
        let goal = [Point::new(4.0, 0.0)];
        let Outcome::Solved(plan) = inc.finish("x", 7, None, Stats::new(), &goal, String::new)
        else {
            panic!("a plan was offered");
        };
        assert_eq!(seen, vec![10.0, 9.0]);
        assert_eq!(plan.actions, act(4.0));
        assert_eq!(plan.stats["improvements"], 2);
        assert_eq!(plan.stats["seed"], 7);
        assert_eq!(plan.stats["buffer_moves"], 0);
        assert_eq!(plan.stats["stopped_by"], "search_complete");
    }

    #[test]
    fn no_plan_is_timed_out_or_infeasible() {
        let mut cb = |_: &Improvement<'_>| {};
        let inc = Incumbent::new(&mut cb);
        let out = inc.finish(
            "x",
            0,
            Some(StopReason::Deadline),
            Stats::new(),
            &[],
            String::new,
        );
        assert!(matches!(
            out,
            Outcome::TimedOut {
                stopped_by: StopReason::Deadline
            }
        ));
        let mut cb = |_: &Improvement<'_>| {};
        let out = Incumbent::new(&mut cb).finish("x", 0, None, Stats::new(), &[], || "why".into());
        assert!(matches!(out, Outcome::Infeasible { reason } if reason == "why"));
    }
}
