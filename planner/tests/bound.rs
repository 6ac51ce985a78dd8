//! The lower bound (`Problem::lower_bound`, `CostModel::transit_bound`): never above the cost
//! of a valid plan (the brute-force best order on buffer-free instances, and every plan the
//! planners find), never below Eq. A.2; the transit bound consistent along every action of
//! valid plans, the cycle term admissible from every state they pass through, for both
//! robots. Every plan is checked with the validator.

mod common;

use common::*;
use planner::algorithms::{self, AlgorithmOptions};
use planner::{Budget, Plan, Point, Problem, RobotModel};
use std::time::Duration;

const BOTH: [RobotModel; 2] = [RobotModel::Stationary, RobotModel::Mobile];

fn old_bound(p: &Problem) -> f64 {
    p.cost_model()
        .heuristic(p.robot().start, p.start(), p.goal())
}

#[test]
fn the_bound_is_at_most_the_best_order_on_buffer_free_instances() {
    let mut ratios = Vec::new();
    for robot in BOTH {
        for n in 3..=7 {
            for seed in 0..3 {
                let p = separated(n, robot, 200 + 10 * n as u64 + seed);
                let opt = best_buffer_free(&p).expect("every order is feasible");
                let (lb, old) = (p.lower_bound(), old_bound(&p));
                assert!(
                    lb <= opt * (1.0 + 1e-9),
                    "{robot} n={n}: bound {lb} above {opt}"
                );
                assert!(lb >= old - 1e-9, "{robot} n={n}: below Eq. A.2");
                if robot == RobotModel::Stationary {
                    assert!(lb > old, "stationary n={n}: the transit term adds nothing");
                }
                ratios.push((robot, n, opt / old, opt / lb));
            }
        }
    }
    for (robot, n, o, t) in ratios {
        eprintln!("{robot} n={n}: best order / Eq. A.2 {o:.3}, / the bound {t:.3}");
    }
}

fn plans(p: &Problem) -> Vec<Plan> {
    ["trlb", "strap", "mcts", "itrlb"]
        .into_iter()
        .map(|name| {
            let planner = algorithms::by_name(name, &AlgorithmOptions::seeded(3)).unwrap();
            let budget = Budget::timeout(Duration::from_secs(5)).with_iterations(300);
            let plan = planner
                .solve(p, &budget)
                .into_plan()
                .unwrap_or_else(|| panic!("{name} found no plan"));
            assert_valid(p, &plan);
            plan
        })
        .collect()
}

fn scenes() -> Vec<Problem> {
    let mut v = Vec::new();
    for robot in BOTH {
        for (n, d) in [(6, 0.2), (10, 0.3), (12, 0.4)] {
            v.push(generated(n, d, robot, 300 + n as u64));
        }
        v.push(trlb_pair(10, 1, robot));
        v.push(ring(8, robot));
    }
    v
}

#[test]
fn the_bound_is_at_most_every_plan_the_planners_find() {
    for p in scenes() {
        let lb = p.lower_bound();
        for plan in plans(&p) {
            assert!(
                plan.cost >= lb - 1e-9 * lb,
                "{} on n={}: cost {} below the bound {lb}",
                plan.algorithm,
                p.len(),
                plan.cost
            );
        }
    }
}

/// Along every action of a valid plan, from every state it passes through:
/// `h(s) <= cost(a) + h(s')`, for the transit bound and for Eq. A.2.
#[test]
fn the_bounds_are_consistent_along_every_action_of_valid_plans() {
    let mut checked = 0;
    for p in scenes() {
        let cm = p.cost_model();
        for plan in plans(&p) {
            let mut arr = p.start().to_vec();
            let mut robot = p.robot().start;
            for a in &plan.actions {
                let h = p.transit_bound_from(robot, &arr);
                let h_old = cm.heuristic(robot, &arr, p.goal());
                let c = cm.action_cost(robot, a.pick, a.place);
                arr[a.object] = a.place;
                robot = a.place;
                let (h2, h2_old) = (
                    p.transit_bound_from(robot, &arr),
                    cm.heuristic(robot, &arr, p.goal()),
                );
                let tol = 1e-9 * h.max(1.0);
                assert!(
                    h <= c + h2 + tol,
                    "{}: transit bound {h} > {c} + {h2}",
                    plan.algorithm
                );
                assert!(
                    h_old <= c + h2_old + tol,
                    "{}: Eq. A.2 {h_old} > {c} + {h2_old}",
                    plan.algorithm
                );
                checked += 1;
            }
            assert_eq!(
                p.transit_bound_from(robot, &arr),
                0.0,
                "at goal, nothing remains"
            );
        }
    }
    assert!(checked > 100, "only {checked} actions checked");
}

/// From every state a valid plan passes through, the full bound (with the cycle term) is
/// at most what the rest of the plan costs; and the cycle term does count cycles there.
#[test]
fn the_cycle_bound_is_at_most_the_rest_of_every_valid_plan() {
    let (mut checked, mut with_cycles) = (0, 0);
    for p in scenes() {
        let cm = p.cost_model();
        for plan in plans(&p) {
            let mut arr = p.start().to_vec();
            let mut robot = p.robot().start;
            let mut rest = plan.cost;
            for a in &plan.actions {
                let h = p.lower_bound_from(robot, &arr);
                assert!(
                    h <= rest + 1e-9 * rest.max(1.0),
                    "{} on n={}: bound {h} above the rest of the plan, {rest}",
                    plan.algorithm,
                    p.len()
                );
                if h > p.transit_bound_from(robot, &arr) + 1e-9 {
                    with_cycles += 1;
                }
                rest -= cm.action_cost(robot, a.pick, a.place);
                arr[a.object] = a.place;
                robot = a.place;
                checked += 1;
            }
            assert!(
                rest.abs() < 1e-6 * plan.cost,
                "the actions' costs sum to the plan's"
            );
        }
    }
    assert!(
        checked > 100 && with_cycles > 10,
        "{checked} states checked, {with_cycles} with a cycle counted"
    );
}

/// A swap and the ring: one cycle each, so every plan has an action more than it has
/// objects, and the bound says so (`MC`, and `2R` of transit for the stationary robot).
#[test]
fn a_cycle_adds_an_action_to_the_bound() {
    for robot in BOTH {
        let (a, b) = (Point::new(300.0, 500.0), Point::new(420.0, 500.0));
        let swap = problem(robot, 50.0, vec![a, b], vec![b, a]);
        for p in [swap, ring(8, robot)] {
            let transit = p.transit_bound_from(p.robot().start, p.start());
            let charge = p.cost_model().manipulation_cost
                + match robot {
                    RobotModel::Stationary => 2.0 * p.scene().radius,
                    RobotModel::Mobile => 0.0,
                };
            let lb = p.lower_bound();
            // The mobile balance term is the other part of the bound; only the cycle's share
            // is checked here (it is 0 on these instances today, which this does not rely on).
            let balance = p
                .cost_model()
                .balance_excess(p.robot().start, p.start(), p.goal());
            assert!(
                (lb - transit - balance - charge).abs() < 1e-9 * lb,
                "{robot} n={}: bound {lb}, transit bound {transit}, balance {balance}, \
                 one cycle {charge}",
                p.len()
            );
            for plan in plans(&p) {
                assert!(plan.actions.len() > p.len(), "{}", plan.algorithm);
                assert!(plan.cost >= lb - 1e-9 * lb, "{}", plan.algorithm);
            }
        }
    }
}

/// Objects near the bottom edge whose goals are up the right edge: every carry walks the
/// base counter-clockwise, so between carries it must walk back (or all the way round).
/// Eq. A.2 and the transit bound charge none of that walk for the mobile robot; the
/// perimeter balance bound charges most of it, and stays below the best order.
#[test]
fn the_mobile_bound_charges_the_walk_back_of_one_way_carries() {
    let start: Vec<Point> = (0..4)
        .map(|i| Point::new(150.0 + 120.0 * i as f64, 60.0))
        .collect();
    let goal: Vec<Point> = (0..4)
        .map(|i| Point::new(940.0, 350.0 + 120.0 * i as f64))
        .collect();
    let p = problem(RobotModel::Mobile, 50.0, start, goal);
    let opt = best_buffer_free(&p).expect("no goal overlaps a start");
    let (lb, transit) = (
        p.lower_bound(),
        p.transit_bound_from(p.robot().start, p.start()),
    );
    // Each of the three walks back is about 1000 long (arc 1350-1710 back to 150-510).
    assert!(
        lb >= transit + 2500.0,
        "bound {lb} adds too little to the transit bound {transit} (best order {opt})"
    );
    assert!(
        lb <= opt * (1.0 + 1e-9),
        "bound {lb} above the best order {opt}"
    );
    for plan in plans(&p) {
        assert!(
            plan.cost >= lb - 1e-9 * lb,
            "{}: {} below {lb}",
            plan.algorithm,
            plan.cost
        );
    }
    eprintln!("best order {opt:.1}, bound {lb:.1}, transit bound {transit:.1}");
}
