//! Iterative TRLB: the randomised TRLB search rerun until the budget ends, keeping the
//! cheapest plan under the problem's cost model (the paper's anytime TRLB baseline).
//!
//! Run 0 uses exactly the generator a single [`Trlb`](crate::trlb::Trlb) run with the same
//! seed uses, so its plan is that run's plan and iterative TRLB can only improve on it; later
//! runs use generators forked from a master seeded with the seed. One iteration of the
//! budget is one TRLB run. Each run gets the caller's deadline and cancel flag; without a
//! deadline a run is capped at [`ItrlbConfig::attempts_per_run`] tree attempts so an
//! iteration-capped call always ends.

use crate::budget::{Budget, Improvement, Outcome, Planner, StopReason};
use crate::incumbent::Incumbent;
use crate::plan::Stats;
use crate::problem::Problem;
use crate::rng::Rng;
use crate::trlb::{self, Query, SearchStats, TrlbConfig};

#[derive(Clone, Debug, PartialEq)]
pub struct ItrlbConfig {
    pub trlb: TrlbConfig,
    /// Tree attempts per run when the budget has no deadline.
    pub attempts_per_run: u64,
}

impl Default for ItrlbConfig {
    fn default() -> Self {
        Self {
            trlb: TrlbConfig::default(),
            attempts_per_run: 100_000,
        }
    }
}

#[derive(Clone, Debug, Default)]
pub struct Itrlb {
    pub config: ItrlbConfig,
    pub seed: u64,
}

impl Planner for Itrlb {
    fn name(&self) -> &'static str {
        "itrlb"
    }

    fn solve_with(
        &self,
        problem: &Problem,
        budget: &Budget,
        on_improve: &mut dyn FnMut(&Improvement<'_>),
    ) -> Outcome {
        let mut incumbent = Incumbent::new(on_improve);
        let cm = problem.cost_model();
        let robot = problem.robot().start;
        let mut master = Rng::seed_from_u64(self.seed);
        let per_run = if budget.deadline.is_some() {
            budget.sub(None)
        } else {
            budget.sub(Some(self.config.attempts_per_run))
        };
        let (mut runs, mut failed_runs, mut attempts) = (0u64, 0u64, 0u64);
        let stopped_by: StopReason = loop {
            if let Some(r) = budget.spent(runs) {
                break r;
            }
            let mut rng = if runs == 0 {
                Rng::seed_from_u64(self.seed)
            } else {
                master.fork()
            };
            runs += 1;
            let mut st = SearchStats::default();
            let q = Query {
                scene: problem.scene(),
                from: problem.start(),
                target: problem.goal(),
                travel: None,
            };
            // Run 0 is published TRLB; later runs also vary the order of independent
            // components, or on acyclic dependencies every run would pick the same order.
            let cfg = TrlbConfig {
                random_component_order: runs > 1,
                ..self.config.trlb.clone()
            };
            let res = trlb::search(q, &cfg, &mut rng, &per_run, &mut st);
            attempts += st.attempts;
            match res {
                Ok(actions) => {
                    incumbent.offer(cm.plan_cost(robot, &actions), actions);
                }
                Err(StopReason::Iterations) => failed_runs += 1,
                Err(r) => break r,
            }
        };
        let mut stats = Stats::new();
        stats.insert("runs".into(), runs.into());
        stats.insert("failed_runs".into(), failed_runs.into());
        stats.insert("attempts".into(), attempts.into());
        // Every tree attempt ends in one lazy buffer allocation of its goal order.
        stats.insert("buffer_allocations".into(), attempts.into());
        // Reruns end only at a limit: without a plan that is "no plan within the budget".
        incumbent.finish(
            self.name(),
            self.seed,
            Some(stopped_by),
            stats,
            problem.goal(),
            String::new,
        )
    }
}
