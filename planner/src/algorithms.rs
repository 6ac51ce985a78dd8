//! The registry behind `--algorithm`: one place maps names and options to planners.

use crate::budget::{Planner, SolveError};
use crate::itrlb::{Itrlb, ItrlbConfig};
use crate::mcts::{Mcts, MctsConfig};
use crate::orla::{Orla, OrlaConfig};
use crate::strap::{Strap, StrapConfig};
use crate::trlb::{Trlb, TrlbConfig};

/// Names accepted by [`by_name`].
pub const NAMES: &[&str] = &["trlb", "strap", "itrlb", "mcts", "orla", "orla-ga"];

/// The planners the contract test (tests/contract.rs) holds to: every plan validates,
/// budgets and the cancel flag are obeyed, the same seed gives the same plan. All of them.
pub const CONTRACT: &[&str] = NAMES;

/// Planners that return only when their search reaches the goal, with no fast completion
/// to fall back on: ORLA* without goal attempting. The contract gives them a larger
/// iteration budget and holds them to solving every scene up to n = 10 and the ring; on
/// larger ones their outcome may be "no plan within the budget" (ORLA* needs over 10^5
/// expansions at n = 12), and where the one-buffer-visit-per-object model has no plan it
/// reports its search space exhausted. Every other planner must solve every scene.
pub const EXACT: &[&str] = &["orla"];

/// Options shared by the command line and the benchmark harness.
#[derive(Clone, Debug, Default)]
pub struct AlgorithmOptions {
    pub seed: u64,
    /// STRAP ablations (see [`StrapConfig`]); refused for planners they do not apply to.
    pub ablation: Ablation,
}

impl AlgorithmOptions {
    /// Default options with this seed.
    pub fn seeded(seed: u64) -> Self {
        Self {
            seed,
            ..Self::default()
        }
    }
}

/// STRAP's ablation switches as the command line spells them; all off = full STRAP.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ablation {
    pub no_goal_attempting: bool,
    pub no_refinement: bool,
    pub no_robot_in_state: bool,
    /// For a robot with a reach: search closest-edge and choose the stands afterwards
    /// (the paper's STRAP under the reach model), not with the stand in the state.
    pub no_stand_in_state: bool,
    /// Buffer samples per blocked object and expansion (`None`: the number of objects).
    pub buffer_samples: Option<usize>,
    /// The paper's STRAP: its uniform buffer samples only (no anchored buffers,
    /// [`crate::strap::buffers`]), goal attempts serving buffers first fit, no local search
    /// over the order ([`crate::search::reorder`]).
    pub paper: bool,
}

impl Ablation {
    fn is_default(&self) -> bool {
        *self == Self::default()
    }
}

/// Builds the planner called `name`.
pub fn by_name(name: &str, opts: &AlgorithmOptions) -> Result<Box<dyn Planner>, SolveError> {
    match name {
        "trlb" | "itrlb" | "mcts" | "orla" | "orla-ga" if !opts.ablation.is_default() => {
            Err(SolveError::InvalidOption(format!(
                "the STRAP ablation flags (--no-goal-attempting, --no-refinement, \
             --no-robot-in-state, --no-stand-in-state, --buffer-samples, --paper) do not \
             apply to {name}"
            )))
        }
        "orla" => Ok(Box::new(Orla {
            config: OrlaConfig::default(),
            seed: opts.seed,
        })),
        "orla-ga" => Ok(Box::new(Orla {
            config: OrlaConfig {
                goal_attempting: true,
                ..OrlaConfig::default()
            },
            seed: opts.seed,
        })),
        "mcts" => Ok(Box::new(Mcts {
            config: MctsConfig::default(),
            seed: opts.seed,
        })),
        "itrlb" => Ok(Box::new(Itrlb {
            config: ItrlbConfig::default(),
            seed: opts.seed,
        })),
        "trlb" => Ok(Box::new(Trlb {
            config: TrlbConfig::default(),
            seed: opts.seed,
        })),
        "strap" => {
            let a = opts.ablation;
            if a.buffer_samples == Some(0) {
                return Err(SolveError::InvalidOption(
                    "--buffer-samples must be at least 1".into(),
                ));
            }
            let base = if a.paper {
                StrapConfig::paper()
            } else {
                StrapConfig::default()
            };
            Ok(Box::new(Strap {
                config: StrapConfig {
                    goal_attempting: !a.no_goal_attempting,
                    refinement: !a.no_refinement,
                    robot_in_state: !a.no_robot_in_state,
                    stand_in_state: !a.no_stand_in_state,
                    buffer_samples: a.buffer_samples.unwrap_or(0),
                    ..base
                },
                seed: opts.seed,
            }))
        }
        other => Err(SolveError::UnknownAlgorithm(other.into(), NAMES.join(", "))),
    }
}

/// Why [`solve_instance`] produced no plan.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RequestError {
    #[error("invalid problem: {0}")]
    InvalidProblem(String),
    #[error("invalid planner option: {0}")]
    InvalidOption(String),
    #[error("no plan within the budget: {0}")]
    NoPlan(String),
    #[error("infeasible: {0}")]
    Infeasible(String),
}

/// Validates `instance`, builds `algorithm` and solves: what the planner service does per
/// request, and what in-process fakes of it call.
pub fn solve_instance(
    instance: crate::Instance,
    algorithm: &str,
    opts: &AlgorithmOptions,
    budget: &crate::Budget,
    on_improve: &mut dyn FnMut(&crate::Improvement<'_>),
) -> Result<crate::Plan, RequestError> {
    let problem =
        crate::Problem::new(instance).map_err(|e| RequestError::InvalidProblem(e.to_string()))?;
    let planner =
        by_name(algorithm, opts).map_err(|e| RequestError::InvalidOption(e.to_string()))?;
    match solve_with_stands(planner.as_ref(), &problem, budget, on_improve) {
        crate::Outcome::Solved(plan) => Ok(plan),
        crate::Outcome::TimedOut { stopped_by } => {
            Err(RequestError::NoPlan(stopped_by.to_string()))
        }
        crate::Outcome::Infeasible { reason } => Err(RequestError::Infeasible(reason)),
    }
}

/// `planner.solve_with` with the plan, and every improvement on the way, as the problem's
/// robot carries them out: for a robot with a reach, with the cheapest stands for their
/// order and their reach-model cost ([`with_stands`]; a client may start on an
/// improvement); unchanged otherwise. Used by every caller that hands plans on (the
/// service, `planner solve`, the benchmark).
pub fn solve_with_stands(
    planner: &dyn crate::Planner,
    problem: &crate::Problem,
    budget: &crate::Budget,
    on_improve: &mut dyn FnMut(&crate::Improvement<'_>),
) -> crate::Outcome {
    let mut improved = |imp: &crate::Improvement<'_>| match stands_for(problem, imp.actions) {
        None => on_improve(imp),
        Some(Ok((actions, cost))) => on_improve(&crate::Improvement {
            cost,
            elapsed: imp.elapsed,
            actions: &actions,
        }),
        Some(Err(_)) => {}
    };
    match planner.solve_with(problem, budget, &mut improved) {
        crate::Outcome::Solved(plan) => match with_stands(problem, plan) {
            Ok(plan) => crate::Outcome::Solved(plan),
            Err(e) => crate::Outcome::Infeasible {
                reason: e.to_string(),
            },
        },
        other => other,
    }
}

/// A plan for a robot with a reach (`robot.reach`, [`crate::stands`]): the cheapest stands
/// for the plan's order of actions, and its cost under the reach model (never above the
/// closest-edge cost the planners searched with: the closest edge points are stands that
/// reach). Plans of other robots unchanged.
pub fn with_stands(
    problem: &crate::Problem,
    mut plan: crate::Plan,
) -> Result<crate::Plan, RequestError> {
    let Some(assigned) = stands_for(problem, &plan.actions) else {
        return Ok(plan);
    };
    let (actions, cost) = assigned?;
    // What the same order costs closest-edge (a planner may have searched either model).
    let closest_edge = problem
        .cost_model()
        .plan_cost(problem.robot().start, &plan.actions);
    plan.stats
        .insert("closest_edge_cost".into(), serde_json::json!(closest_edge));
    plan.actions = actions;
    plan.cost = cost;
    Ok(plan)
}

/// `actions` with the cheapest stands for their order and their cost, when `problem`'s
/// robot has a reach; `None` when it has none.
fn stands_for(
    problem: &crate::Problem,
    actions: &[crate::Action],
) -> Option<Result<(Vec<crate::Action>, f64), RequestError>> {
    let model = problem.reach_model()?;
    Some(model.assign(problem.robot().start, actions).map_err(|i| {
        RequestError::Infeasible(format!(
            "the {} of action {} is out of every stand's reach",
            if i % 2 == 0 { "pick" } else { "place" },
            i / 2
        ))
    }))
}
