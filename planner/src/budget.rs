//! Budgets and the one planner interface.
//!
//! Every algorithm implements [`Planner`]: `solve(&problem, &budget) -> Outcome`.
//! A [`Budget`] combines a deadline, an iteration cap and a cancel flag; whichever is hit
//! first stops the search. [`Outcome`] tells solved, out-of-budget and infeasible apart.
//! A planner cannot be handed invalid input: the [`Problem`] is valid by construction and
//! options are checked when a planner is built ([`crate::algorithms::by_name`]), so `solve`
//! has no error path. Every planner keeps its best plan in the one
//! [`Incumbent`](crate::incumbent::Incumbent).

use crate::plan::{Action, Plan};
use crate::problem::Problem;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};
use thiserror::Error;

/// Limits on one planner call. The default is unlimited; planners that can run forever
/// (the anytime ones) should be given at least one limit.
#[derive(Clone, Debug, Default)]
pub struct Budget {
    pub deadline: Option<Instant>,
    /// Planner-defined iterations (A* expansions, TRLB tree attempts, MCTS iterations).
    pub max_iterations: Option<u64>,
    pub cancel: Option<Arc<AtomicBool>>,
}

impl Budget {
    pub fn unlimited() -> Self {
        Self::default()
    }
    pub fn timeout(d: Duration) -> Self {
        Self {
            deadline: Some(Instant::now() + d),
            ..Self::default()
        }
    }
    pub fn with_iterations(mut self, n: u64) -> Self {
        self.max_iterations = Some(n);
        self
    }
    pub fn with_cancel(mut self, flag: Arc<AtomicBool>) -> Self {
        self.cancel = Some(flag);
        self
    }

    /// A budget for a sub-search: the same deadline and cancel flag, its own iteration cap.
    pub fn sub(&self, max_iterations: Option<u64>) -> Self {
        Self {
            deadline: self.deadline,
            max_iterations,
            cancel: self.cancel.clone(),
        }
    }

    /// Why the budget is spent after `iterations` iterations, if it is.
    pub fn spent(&self, iterations: u64) -> Option<StopReason> {
        if self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Some(StopReason::Cancelled);
        }
        if self.max_iterations.is_some_and(|m| iterations >= m) {
            return Some(StopReason::Iterations);
        }
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Some(StopReason::Deadline);
        }
        None
    }

    /// Only the deadline and cancel flag (for inner loops that do not count iterations).
    pub fn interrupted(&self) -> Option<StopReason> {
        if self
            .cancel
            .as_ref()
            .is_some_and(|c| c.load(Ordering::Relaxed))
        {
            return Some(StopReason::Cancelled);
        }
        if self.deadline.is_some_and(|d| Instant::now() >= d) {
            return Some(StopReason::Deadline);
        }
        None
    }
}

/// Which limit stopped a search.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StopReason {
    Deadline,
    Iterations,
    Cancelled,
}

impl StopReason {
    /// The name written into `stats.stopped_by`.
    pub fn name(self) -> &'static str {
        match self {
            Self::Deadline => "deadline",
            Self::Iterations => "iterations",
            Self::Cancelled => "cancelled",
        }
    }
}

impl std::fmt::Display for StopReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Deadline => "deadline reached",
            Self::Iterations => "iteration cap reached",
            Self::Cancelled => "cancelled",
        })
    }
}

/// What a planner call produced.
#[derive(Clone, Debug)]
pub enum Outcome {
    /// A complete plan (for anytime planners, the best one when the budget ran out or the
    /// search finished; `stats.stopped_by` says which).
    Solved(Plan),
    /// The budget ran out before any plan was found.
    TimedOut { stopped_by: StopReason },
    /// The planner exhausted its search space without a plan. Planners that sample
    /// buffers only prove infeasibility within what they sampled.
    Infeasible { reason: String },
}

impl Outcome {
    pub fn plan(&self) -> Option<&Plan> {
        match self {
            Outcome::Solved(p) => Some(p),
            _ => None,
        }
    }
    pub fn into_plan(self) -> Option<Plan> {
        match self {
            Outcome::Solved(p) => Some(p),
            _ => None,
        }
    }
}

/// An improved complete plan reported while an anytime planner runs.
#[derive(Clone, Copy, Debug)]
pub struct Improvement<'a> {
    pub cost: f64,
    pub elapsed: Duration,
    pub actions: &'a [Action],
}

/// Options a planner cannot be built with.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum SolveError {
    #[error("invalid planner option: {0}")]
    InvalidOption(String),
    #[error("unknown algorithm `{0}`; known: {1}")]
    UnknownAlgorithm(String, String),
}

/// The interface every algorithm implements.
pub trait Planner: Send + Sync {
    /// Short name written into plans (`"trlb"`, `"strap"`, ...).
    fn name(&self) -> &'static str;

    /// Solves `problem` within `budget`, calling `on_improve` for every improved complete
    /// plan (at least once, for the returned plan, when one is found).
    fn solve_with(
        &self,
        problem: &Problem,
        budget: &Budget,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) -> Outcome;

    fn solve(&self, problem: &Problem, budget: &Budget) -> Outcome {
        self.solve_with(problem, budget, &mut |_| {})
    }
}
