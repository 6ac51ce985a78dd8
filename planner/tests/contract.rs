//! The contract every planner honours: on seeded scenes of several densities, both robot
//! models and published files, every plan validates; budgets are obeyed; the same seed
//! gives the same plan. A new algorithm joins by being listed in `algorithms::CONTRACT`;
//! what an exact (non-anytime) planner may leave unsolved is said at `algorithms::EXACT`.

mod common;

use common::*;
use planner::algorithms::{self, AlgorithmOptions};
use planner::{Budget, Outcome, RobotModel, StopReason};
use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

fn scenes() -> Vec<(String, planner::Problem)> {
    let mut v = Vec::new();
    for robot in [RobotModel::Stationary, RobotModel::Mobile] {
        for (i, d) in [0.2, 0.3, 0.4].into_iter().enumerate() {
            for n in [6, 12] {
                let seed = 100 + i as u64 * 10 + n as u64;
                v.push((
                    format!("gen n={n} D={d} {robot} seed={seed}"),
                    generated(n, d, robot, seed),
                ));
            }
        }
        v.push((format!("trlb n=10 pair 0 {robot}"), trlb_pair(10, 0, robot)));
        v.push((format!("trlb n=20 pair 3 {robot}"), trlb_pair(20, 3, robot)));
        v.push((format!("ring n=8 {robot}"), ring(8, robot)));
    }
    v
}

/// The scenes an exact planner must solve within its budget (anytime planners must solve
/// every scene): up to n = 10, and the ring (which needs a buffer where there is room for
/// only one).
fn must_solve(label: &str, n: usize) -> bool {
    n <= 10 || label.starts_with("ring")
}

/// The budget: anytime planners get 2000 iterations; the exact one (ORLA*, an iteration an
/// expansion) 100 000, which its n <= 10 scenes and the rings fit in (about 300 - 1400 at
/// n = 6, 3500 - 5000 on the rings, 33 000 - 41 000 on the published n = 10 pairs, seed 7),
/// and its n = 12 scenes (1.7 - 6.1 * 10^5, release build, seed 7) and the n = 20 pair do
/// not. The deadline only guards against a hang.
fn budget(exact: bool) -> Budget {
    let iterations = if exact { 100_000 } else { 2_000 };
    Budget::timeout(Duration::from_secs(120)).with_iterations(iterations)
}

#[test]
fn every_planner_returns_valid_plans() {
    for name in algorithms::CONTRACT {
        let exact = algorithms::EXACT.contains(name);
        let mut unsolved = 0;
        let scenes = scenes();
        for (label, problem) in &scenes {
            let (label, problem, n) = (label.as_str(), problem, problem.len());
            let planner = algorithms::by_name(name, &AlgorithmOptions::seeded(7)).unwrap();
            let budget = budget(exact);
            let mut improvements = Vec::new();
            let out = planner.solve_with(problem, &budget, &mut |imp| improvements.push(imp.cost));
            let plan = match out {
                Outcome::Solved(plan) => plan,
                // An exact planner may run out of its iterations on the larger scenes, and
                // report an exhausted search where its action model has no plan; both are
                // checked to be what they claim, never counted as solved.
                Outcome::TimedOut { stopped_by } if exact && !must_solve(label, n) => {
                    assert_eq!(stopped_by, StopReason::Iterations, "{name} on {label}");
                    assert!(
                        improvements.is_empty(),
                        "{name} on {label}: improved, no plan"
                    );
                    unsolved += 1;
                    continue;
                }
                Outcome::Infeasible { reason }
                    if exact && !must_solve(label, n) && reason.contains("exhausted") =>
                {
                    assert!(
                        improvements.is_empty(),
                        "{name} on {label}: improved, no plan"
                    );
                    unsolved += 1;
                    continue;
                }
                out => panic!("{name} found no plan on {label}: {out:?}"),
            };
            let cost = assert_valid(problem, &plan);
            assert_eq!(plan.algorithm, *name);
            assert!(
                improvements
                    .last()
                    .is_some_and(|c| (c - cost).abs() < 1e-6 * cost.max(1.0)),
                "{name} on {label}: last improvement {improvements:?} is not the plan cost {cost}"
            );
            assert!(
                improvements.windows(2).all(|w| w[1] < w[0]),
                "{name} on {label}: improvements must strictly decrease: {improvements:?}"
            );
            let lb = problem.lower_bound();
            assert!(
                cost >= lb - 1e-6,
                "{name} on {label}: cost {cost} below lower bound {lb}"
            );
        }
        // The arms above let an exact planner off only on the larger scenes; it must still
        // have solved all the others.
        let required = scenes
            .iter()
            .filter(|(l, p)| must_solve(l, p.len()))
            .count();
        assert!(
            unsolved <= scenes.len() - required,
            "{name} solved only {} of {} scenes",
            scenes.len() - unsolved,
            scenes.len()
        );
        eprintln!(
            "{name}: solved {} of {}",
            scenes.len() - unsolved,
            scenes.len()
        );
    }
}

#[test]
fn same_seed_same_plan() {
    for name in algorithms::CONTRACT {
        // An exact planner solves only small scenes within a small budget.
        let (n, iterations) = if algorithms::EXACT.contains(name) {
            (6, 2_000)
        } else {
            (14, 200)
        };
        let problem = generated(n, 0.35, RobotModel::Mobile, 5);
        let run = |seed| {
            let p = algorithms::by_name(name, &AlgorithmOptions::seeded(seed)).unwrap();
            p.solve(&problem, &Budget::unlimited().with_iterations(iterations))
                .into_plan()
                .expect("solved")
        };
        let (a, b) = (run(3), run(3));
        assert_eq!(a.actions, b.actions, "{name}: same seed, different plans");
        assert_eq!(a.cost, b.cost);
    }
}

/// A scene too dense for any planner to finish in a millisecond.
fn hard_scene() -> planner::Problem {
    generated(120, 0.45, RobotModel::Stationary, 9)
}

#[test]
fn tiny_deadline_is_obeyed() {
    let problem = hard_scene();
    for name in algorithms::CONTRACT {
        let p = algorithms::by_name(name, &AlgorithmOptions::seeded(1)).unwrap();
        let t = Instant::now();
        let out = p.solve(&problem, &Budget::timeout(Duration::from_millis(1)));
        // Generous slack: this checks that the planner stops, not how fast the machine is.
        assert!(
            t.elapsed() < Duration::from_secs(2),
            "{name} ignored its deadline"
        );
        match out {
            Outcome::Solved(plan) => {
                assert_valid(&problem, &plan);
            }
            Outcome::TimedOut { stopped_by } => assert_eq!(stopped_by, StopReason::Deadline),
            Outcome::Infeasible { reason } => {
                panic!("{name}: infeasible is not a budget outcome: {reason}")
            }
        }
    }
}

#[test]
fn cancel_flag_stops_before_any_work() {
    let problem = hard_scene();
    for name in algorithms::CONTRACT {
        let p = algorithms::by_name(name, &AlgorithmOptions::seeded(1)).unwrap();
        let flag = Arc::new(AtomicBool::new(true));
        let out = p.solve(&problem, &Budget::unlimited().with_cancel(flag));
        assert!(
            matches!(
                out,
                Outcome::TimedOut {
                    stopped_by: StopReason::Cancelled
                }
            ),
            "{name}: {out:?}"
        );
    }
}

#[test]
fn unknown_algorithm_is_a_typed_error() {
    let Err(err) = algorithms::by_name("dijkstra", &AlgorithmOptions::default()) else {
        panic!("dijkstra is not an algorithm");
    };
    assert!(err.to_string().contains("dijkstra") && err.to_string().contains("trlb"));
}
