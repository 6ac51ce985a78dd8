//! Baseline-specific guarantees (the contract test covers what every planner owes).

mod common;

use common::*;
use planner::mcts::Mcts;
use planner::{Budget, Planner, RobotModel};

#[test]
fn mcts_solves_small_sparse_instances_within_its_iteration_budget() {
    for robot in [RobotModel::Stationary, RobotModel::Mobile] {
        for (n, seed) in [(5, 1), (7, 2), (9, 3), (10, 4)] {
            let p = generated(n, 0.2, robot, 300 + seed);
            let mut trace = Vec::new();
            let plan = Mcts {
                seed,
                ..Mcts::default()
            }
            .solve_with(
                &p,
                &Budget::unlimited().with_iterations(1_500),
                &mut |imp| trace.push(imp.cost),
            )
            .unwrap()
            .into_plan()
            .unwrap_or_else(|| panic!("MCTS found no plan for n={n} {robot}"));
            let cost = assert_valid(&p, &plan);
            assert!(
                trace.windows(2).all(|w| w[1] < w[0]),
                "anytime costs only fall"
            );
            assert!((trace.last().unwrap() - cost).abs() < 1e-6);
            assert!(plan.stats["iterations"].as_u64().unwrap() <= 1_500);
        }
    }
}
