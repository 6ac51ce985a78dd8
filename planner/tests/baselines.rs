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

#[test]
fn orla_costs_are_real_and_never_below_strap_on_empty_dependency_graphs() {
    use planner::orla::Orla;
    use planner::strap::Strap;
    let (mut cases, mut worse) = (0, 0);
    for robot in [RobotModel::Stationary, RobotModel::Mobile] {
        for (n, seed) in [(4, 11), (5, 12), (6, 13), (7, 14), (5, 15), (6, 16)] {
            let p = separated(n, robot, seed);
            let opt = best_buffer_free(&p).expect("every order is feasible");
            let budget = Budget::timeout(std::time::Duration::from_secs(120));
            let orla = Orla {
                seed,
                ..Orla::default()
            }
            .solve(&p, &budget)
            .into_plan()
            .expect("ORLA* solves small instances");
            let o = assert_valid(&p, &orla);
            assert_eq!(orla.stats["stopped_by"], "search_complete");
            let strap = Strap {
                seed,
                ..Strap::default()
            }
            .solve(&p, &budget)
            .into_plan()
            .unwrap();
            let s = assert_valid(&p, &strap);
            assert!(
                o >= opt - 1e-6 * opt,
                "{robot} n={n}: ORLA* {o} below the optimum {opt}"
            );
            assert!(
                o >= s - 1e-6 * s,
                "{robot} n={n}: ORLA* {o} below STRAP {s}"
            );
            cases += 1;
            if o > s + 1e-6 * s {
                worse += 1;
            }
        }
    }
    // How often the missing robot pose costs ORLA* (printed for the closing note).
    eprintln!("ORLA* worse than STRAP on {worse} of {cases} empty-dependency instances");
}

#[test]
fn orla_lazily_allocated_buffers_validate() {
    use planner::orla::{Orla, OrlaConfig};
    for robot in [RobotModel::Stationary, RobotModel::Mobile] {
        for seed in 0..4 {
            // D = 0.3: dense enough that buffers are needed, sparse enough that ORLA*'s
            // single buffer per object has a pose (at D = 0.4 it often has none).
            let p = generated(7, 0.3, robot, 700 + seed);
            for ga in [false, true] {
                let plan = Orla {
                    seed,
                    config: OrlaConfig {
                        goal_attempting: ga,
                        ..OrlaConfig::default()
                    },
                }
                .solve(&p, &Budget::timeout(std::time::Duration::from_secs(60)))
                .into_plan()
                .expect("solved");
                assert_valid(&p, &plan);
                assert!(
                    plan.stats["allocations"].as_u64().unwrap() >= 1
                        || plan.stats["buffer_moves"] == 0
                );
            }
        }
    }
}
