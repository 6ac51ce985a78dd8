//! STRAP's own guarantees: never worse than TRLB with the same seed, refinement never raises
//! a cost, the two pruning rules forbid exactly the moves they should, exactness against
//! brute force on small instances, ablations and budgets.

mod common;

use common::*;
use planner::geometry::Point;
use planner::plan::Action;
use planner::rng::Rng;
use planner::scene::{Scene, Table};
use planner::search::refine;
use planner::strap::{Rules, StateView, Strap, StrapConfig, successors};
use planner::trlb::Trlb;
use planner::{Budget, Outcome, Plan, Planner, Problem, RobotModel, StopReason};
use std::time::Duration;

const BOTH: [RobotModel; 2] = [RobotModel::Stationary, RobotModel::Mobile];

fn strap(config: StrapConfig, seed: u64) -> Strap {
    Strap { config, seed }
}

fn solved(p: &Problem, planner: &dyn Planner, budget: &Budget) -> Plan {
    match planner.solve(p, budget) {
        Outcome::Solved(plan) => {
            assert_valid(p, &plan);
            plan
        }
        other => panic!("{} found no plan: {other:?}", planner.name()),
    }
}

/// TRLB's plan for this seed and budget, validated.
fn trlb(p: &Problem, seed: u64, budget: &Budget) -> Plan {
    solved(
        p,
        &Trlb {
            seed,
            ..Trlb::default()
        },
        budget,
    )
}

fn stat(plan: &Plan, key: &str) -> f64 {
    plan.stats[key]
        .as_f64()
        .unwrap_or_else(|| panic!("stat {key} is not a number: {:?}", plan.stats[key]))
}

/// The first plan is held before Alg. 1 refines it: the first improvement reported is
/// TRLB's own plan for this seed (STRAP's first goal attempt is a plain TRLB run), valid,
/// and the refined one follows it. Holding it earlier changes nothing after: with the
/// switch off, the same seed and iteration budget give the same plan, whose first
/// improvement is then the refined one.
#[test]
fn the_first_plan_is_held_before_it_is_refined() {
    let budget = Budget::unlimited().with_iterations(40);
    for robot in BOTH {
        for seed in 0..3 {
            let p = generated(12, 0.35, robot, 60 + seed);
            let t = trlb(&p, seed, &budget);
            let run = |config: StrapConfig| {
                let mut seen: Vec<(f64, Vec<Action>)> = Vec::new();
                let out = strap(config, seed).solve_with(&p, &budget, &mut |imp| {
                    seen.push((imp.cost, imp.actions.to_vec()))
                });
                let Outcome::Solved(plan) = out else {
                    panic!("STRAP found no plan: {out:?}");
                };
                assert_valid(&p, &plan);
                (plan, seen)
            };
            let (plan, seen) = run(StrapConfig::default());
            let (plan_off, seen_off) = run(StrapConfig {
                offer_unrefined_first: false,
                ..StrapConfig::default()
            });
            let first = Plan {
                algorithm: "strap".into(),
                cost: seen[0].0,
                actions: seen[0].1.clone(),
                stats: Default::default(),
            };
            let cost = assert_valid(&p, &first);
            assert!(
                (cost - seen[0].0).abs() < 1e-6,
                "{robot:?} seed {seed}: {cost} reported {}",
                seen[0].0
            );
            assert_eq!(
                seen[0].1, t.actions,
                "{robot:?} seed {seed}: not TRLB's plan"
            );
            assert_eq!(plan.actions, plan_off.actions, "{robot:?} seed {seed}");
            // Off, the first plan held is the refined one: the same as the second held
            // on, unless refining did not lower it (then both hold it first).
            let on = if seen_off[0].0 < seen[0].0 {
                &seen[1..]
            } else {
                &seen[..]
            };
            assert_eq!(on, &seen_off[..], "{robot:?} seed {seed}");
        }
    }
}

#[test]
fn never_costs_more_than_trlb_with_the_same_seed() {
    let mut cases = Vec::new();
    for robot in BOTH {
        for seed in 0..4 {
            cases.push(generated(12, 0.35, robot, 40 + seed));
        }
        cases.push(trlb_pair(20, 1, robot));
        cases.push(trlb_pair(40, 2, robot));
    }
    for p in &cases {
        for seed in [0, 3] {
            let t = trlb(p, seed, &Budget::unlimited());
            let s = solved(
                p,
                &strap(StrapConfig::default(), seed),
                &Budget::unlimited().with_iterations(150),
            );
            assert!(
                s.cost <= t.cost + 1e-6 * t.cost,
                "seed {seed}: STRAP {} > TRLB {}",
                s.cost,
                t.cost
            );
        }
    }
}

#[test]
fn refinement_never_raises_a_cost() {
    for robot in BOTH {
        for seed in 0..6 {
            let p = generated(16, 0.4, robot, 70 + seed);
            let t = trlb(&p, seed, &Budget::unlimited());
            let cm = p.cost_model();
            // Alg. 1 as the paper has it, and with the edges' band for a mobile robot.
            let band = planner::search::poses::Band::new(p.scene());
            for edges in [None, Some(&band)] {
                let mut rng = Rng::seed_from_u64(seed);
                let refined = refine::refine(&p, &t.actions, 128, edges, &mut rng);
                let rc = cm.plan_cost(p.robot().start, &refined);
                assert!(rc <= t.cost + 1e-9, "refined {rc} > original {}", t.cost);
                assert_valid(
                    &p,
                    &Plan {
                        algorithm: "refined-trlb".into(),
                        cost: rc,
                        actions: refined,
                        stats: Default::default(),
                    },
                );
            }
            let s = solved(
                &p,
                &strap(StrapConfig::default(), seed),
                &Budget::unlimited().with_iterations(60),
            );
            assert!(stat(&s, "cost_after_refinement") <= stat(&s, "cost_before_refinement") + 1e-9);
            assert!((stat(&s, "cost_after_refinement") - s.cost).abs() < 1e-9);
        }
    }
}

fn scene() -> Scene {
    Scene::new(
        Table {
            width: 1000.0,
            height: 1000.0,
        },
        50.0,
    )
}

const ALL_RULES: Rules = Rules {
    no_repeat: true,
    buffer_to_buffer: true,
};

#[test]
fn rule_one_never_moves_the_object_just_moved() {
    let sc = scene();
    // Object 0 was just moved to a buffer; its goal is free, so without the rule the
    // policy would move it straight back out.
    let arr = [Point::new(200.0, 200.0), Point::new(700.0, 700.0)];
    let goal = [Point::new(500.0, 500.0), Point::new(300.0, 800.0)];
    let view = StateView {
        arr: &arr,
        last_moved: Some(0),
    };
    let run = |rules| {
        successors(
            &sc,
            view,
            &goal,
            |_| None,
            20,
            rules,
            &mut Rng::seed_from_u64(1),
        )
    };
    let with = run(ALL_RULES);
    assert!(
        with.iter().all(|a| a.object != 0),
        "rule 1 allowed {with:?}"
    );
    assert!(with.iter().any(|a| a.object == 1));
    let without = run(Rules {
        no_repeat: false,
        ..ALL_RULES
    });
    assert!(without.contains(&Action::new(0, arr[0], goal[0])));
}

#[test]
fn rule_two_only_allows_buffer_moves_impossible_from_the_ancestor() {
    let sc = scene();
    // Object 0 sits in a buffer at (200, 200). When it was put there, object 1 stood at
    // (600, 300) and object 2 at (300, 700). Now object 1 has moved onto object 0's goal,
    // so object 0 must go to a buffer again.
    let ancestor = vec![
        Point::new(200.0, 200.0),
        Point::new(600.0, 300.0),
        Point::new(300.0, 700.0),
    ];
    let arr = [
        Point::new(200.0, 200.0),
        Point::new(800.0, 800.0),
        Point::new(300.0, 700.0),
    ];
    let goal = [
        Point::new(800.0, 800.0),
        Point::new(500.0, 900.0),
        Point::new(300.0, 700.0),
    ];
    let view = StateView {
        arr: &arr,
        last_moved: Some(1),
    };
    let ancestor_of = |k: usize| (k == 0).then_some(ancestor.as_slice());
    let buffer_moves = |rules| -> Vec<Action> {
        successors(
            &sc,
            view,
            &goal,
            ancestor_of,
            300,
            rules,
            &mut Rng::seed_from_u64(2),
        )
        .into_iter()
        .filter(|a| a.object == 0)
        .collect()
    };
    let blocked_in_ancestor = |p: Point| (1..3).any(|j| sc.overlaps(p, ancestor[j]));
    let with = buffer_moves(ALL_RULES);
    assert!(
        !with.is_empty(),
        "rule 2 must still allow some buffer moves"
    );
    for a in &with {
        assert_ne!(a.place, goal[0], "goal is blocked");
        assert!(
            blocked_in_ancestor(a.place),
            "rule 2 allowed {a:?}, reachable directly from the ancestor"
        );
        assert!(sc.clear_among(a.place, [arr[1], arr[2]]));
    }
    let without = buffer_moves(Rules {
        buffer_to_buffer: false,
        ..ALL_RULES
    });
    assert!(
        without.iter().any(|a| !blocked_in_ancestor(a.place)),
        "without rule 2, uniform buffers that were reachable from the ancestor appear"
    );
}

fn to_completion(p: &Problem, cfg: StrapConfig, seed: u64) -> Plan {
    let plan = solved(
        p,
        &strap(cfg, seed),
        &Budget::timeout(Duration::from_secs(120)),
    );
    assert_eq!(
        plan.stats["stopped_by"], "search_complete",
        "the search must run to completion for an exactness check"
    );
    plan
}

#[test]
fn exact_on_empty_dependency_graphs() {
    for robot in BOTH {
        for (n, seed) in [(4, 1), (5, 2), (6, 3), (7, 4)] {
            let p = separated(n, robot, seed);
            let opt = best_buffer_free(&p).expect("every order is feasible");
            // The A* is exact over buffer-free plans: the paper's STRAP, which only moves
            // objects to their goals here, finds the best order.
            let plan = to_completion(&p, StrapConfig::paper(), seed);
            assert!(
                (plan.cost - opt).abs() <= 1e-6 * opt,
                "{robot} n={n}: STRAP {} vs optimal order {opt}",
                plan.cost
            );
            // Ours also parks objects on the way when that is cheaper (#33), so it is at
            // most the best order, not always equal to it.
            let ours = to_completion(&p, StrapConfig::default(), seed);
            assert!(
                ours.cost <= opt + 1e-6 * opt,
                "{robot} n={n}: STRAP {} > optimal order {opt}",
                ours.cost
            );
        }
    }
}

/// Chains along rows: object i's goal overlaps the start of the next object in its row,
/// so the dependency graph is a union of paths (acyclic, not empty).
fn chains(n: usize, robot: RobotModel, seed: u64) -> Problem {
    let mut rng = Rng::seed_from_u64(seed);
    let r = 40.0;
    let (mut start, mut goal) = (Vec::new(), Vec::new());
    let mut row = 0;
    while start.len() < n {
        let y = 100.0 + 160.0 * row as f64;
        let len = (2 + rng.below(2)).min(n - start.len());
        let dir = if rng.below(2) == 0 { 1.0 } else { -1.0 };
        let mut x = if dir > 0.0 { 120.0 } else { 880.0 } + rng.range(-20.0, 20.0);
        for _ in 0..len {
            start.push(Point::new(x, y + rng.range(-10.0, 10.0)));
            goal.push(Point::new(
                x + dir * rng.range(55.0, 70.0),
                y + rng.range(-10.0, 10.0),
            ));
            x += dir * rng.range(100.0, 110.0);
        }
        row += 1;
    }
    problem(robot, r, start, goal)
}

#[test]
fn at_most_the_best_buffer_free_order_on_acyclic_dependencies() {
    for robot in BOTH {
        for (n, seed) in [(5, 1), (6, 2), (6, 3), (7, 4), (7, 5)] {
            let p = chains(n, robot, seed);
            assert!(!separated_like(&p), "the chains make dependencies");
            let best = best_buffer_free(&p).expect("chains are acyclic");
            let plan = to_completion(&p, StrapConfig::default(), seed);
            assert!(
                plan.cost <= best + 1e-6 * best,
                "{robot} n={n} seed {seed}: STRAP {} > best buffer-free order {best}",
                plan.cost
            );
        }
    }
}

/// Does no goal overlap any other object's start (empty dependency graph)?
fn separated_like(p: &Problem) -> bool {
    let sc = p.scene();
    (0..p.len()).all(|i| (0..p.len()).all(|j| i == j || !sc.overlaps(p.goal()[i], p.start()[j])))
}

#[test]
fn ablations_still_give_valid_plans() {
    for robot in BOTH {
        let p = generated(8, 0.35, robot, 9);
        // Pure A* (no goal attempting) needed 2970 expansions here (stationary) and 4151
        // (mobile) with the paper's buffer sampler alone; the anchored buffers change the
        // search, not the cap it must finish within.
        let budget = Budget::unlimited().with_iterations(10_000);
        let pure = solved(
            &p,
            &strap(
                StrapConfig {
                    goal_attempting: false,
                    ..StrapConfig::default()
                },
                1,
            ),
            &budget,
        );
        assert_eq!(stat(&pure, "goal_attempts"), 0.0);
        let raw = solved(
            &p,
            &strap(
                StrapConfig {
                    refinement: false,
                    ..StrapConfig::default()
                },
                1,
            ),
            &budget,
        );
        assert_eq!(
            stat(&raw, "cost_after_refinement"),
            stat(&raw, "cost_before_refinement")
        );
        solved(
            &p,
            &strap(
                StrapConfig {
                    robot_in_state: false,
                    ..StrapConfig::default()
                },
                1,
            ),
            &budget,
        );
    }
}

#[test]
fn iteration_cap_bounds_expansions_and_pins_the_plan() {
    let p = trlb_pair(30, 4, RobotModel::Mobile);
    for cap in [1, 10, 100] {
        let budget = Budget::unlimited().with_iterations(cap);
        let a = solved(&p, &strap(StrapConfig::default(), 5), &budget);
        let b = solved(&p, &strap(StrapConfig::default(), 5), &budget);
        assert!(stat(&a, "expansions") <= cap as f64);
        assert_eq!(a.stats["stopped_by"], "iterations");
        assert_eq!(a.actions, b.actions, "same seed and cap, same plan");
    }
}

#[test]
fn pure_search_with_no_time_reports_no_plan_clearly() {
    // Without goal attempting, a dense instance has no plan after one expansion.
    let p = generated(30, 0.4, RobotModel::Stationary, 3);
    let out = strap(
        StrapConfig {
            goal_attempting: false,
            ..StrapConfig::default()
        },
        0,
    )
    .solve(&p, &Budget::unlimited().with_iterations(1));
    assert!(
        matches!(
            out,
            Outcome::TimedOut {
                stopped_by: StopReason::Iterations
            }
        ),
        "{out:?}"
    );
}

/// Two objects swapping places on a table with room for no third disk: no plan exists, and
/// TRLB's attempts never end by themselves. With an iteration-only budget STRAP must still
/// return (its first goal attempt had no cap: it never did). The thread and the bounded wait
/// only detect a hang; the assertion is that an answer comes, and that it is no plan.
#[test]
fn an_iteration_budget_ends_the_first_goal_attempt_on_an_unsolvable_instance() {
    use planner::problem::{Instance, Robot};
    for robot in BOTH {
        let (a, b) = (Point::new(1.1, 1.25), Point::new(3.4, 1.25));
        let p = Problem::new(Instance {
            table: Table {
                width: 4.5,
                height: 2.5,
            },
            radius: 1.0,
            manipulation_cost: 1.0,
            robot: Robot {
                model: robot,
                start: Point::new(2.25, 0.0),
                reach: None,
                stop_cost: None,
            },
            start: vec![a, b],
            goal: vec![b, a],
        })
        .unwrap();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let out = strap(StrapConfig::default(), 1)
                .solve(&p, &Budget::unlimited().with_iterations(200));
            let _ = tx.send(out);
        });
        let out = rx
            .recv_timeout(Duration::from_secs(120))
            .unwrap_or_else(|_| panic!("{robot:?}: STRAP did not return within 120 s"));
        assert!(
            out.plan().is_none(),
            "{robot:?}: a plan for an unsolvable swap: {out:?}"
        );
    }
}

/// Rule 2 draws only where a child can be: around the ancestor poses of objects that have
/// moved since, as many draws as the old sampler spent there (`samples * moved / (n - 1)`,
/// rounded up). Fifty objects on a grid far apart, object 0 in a buffer: every draw must
/// give a child, within 2R of a moved object's old pose (before, the draws went around any
/// of the 49 others and the count of children was whatever luck gave); with no object
/// moved, no rule-2 child at all.
#[test]
fn rule_two_draws_around_the_objects_moved_since() {
    let r = 10.0;
    let n = 50;
    let grid: Vec<Point> = (0..n)
        .map(|i| Point::new(60.0 + 90.0 * (i % 10) as f64, 60.0 + 90.0 * (i / 10) as f64))
        .collect();
    let mut start = grid.clone();
    start[0] = Point::new(60.0, 560.0);
    // Every goal sits on another object's pose, and object 0's on one that has not moved:
    // nothing moves straight to its goal.
    let goal: Vec<Point> = (0..n).map(|i| grid[(i + 2) % n]).collect();
    let scene = Scene::new(
        Table {
            width: 1000.0,
            height: 620.0,
        },
        r,
    );
    let ancestor = start.clone();
    let samples = 50;
    let rules = Rules {
        no_repeat: false,
        buffer_to_buffer: true,
    };
    let children = |arr: &[Point], rng: &mut Rng| -> Vec<Action> {
        successors(
            &scene,
            StateView {
                arr,
                last_moved: None,
            },
            &goal,
            |k| (k == 0).then_some(ancestor.as_slice()),
            samples,
            rules,
            rng,
        )
        .into_iter()
        .filter(|a| a.object == 0)
        .collect()
    };
    for (moved, far) in [
        (vec![1], vec![Point::new(960.0, 560.0)]),
        (
            vec![1, 7],
            vec![Point::new(960.0, 560.0), Point::new(870.0, 560.0)],
        ),
    ] {
        let mut arr = start.clone();
        for (&j, &p) in moved.iter().zip(&far) {
            arr[j] = p;
        }
        let draws = (samples * moved.len()).div_ceil(n - 1);
        for seed in 0..20 {
            let got = children(&arr, &mut Rng::seed_from_u64(seed));
            assert_eq!(got.len(), draws, "seed {seed}, moved {moved:?}: {got:?}");
            for a in &got {
                assert!(
                    moved.iter().any(|&j| a.place.dist(ancestor[j]) < 2.0 * r),
                    "{a:?} not around a moved object's old pose"
                );
                assert!(scene.clear_among(a.place, (1..n).map(|j| arr[j])));
            }
        }
    }
    let still = children(&start, &mut Rng::seed_from_u64(0));
    assert!(
        still.is_empty(),
        "rule-2 children with nothing moved: {still:?}"
    );
}

/// The local search over the order and the windows' exact search run in STRAP's loop
/// (every 32 expansions, and after the A* ends) and their plans validate; the paper's STRAP
/// runs neither.
#[test]
fn the_order_is_searched_locally_and_the_papers_strap_does_not() {
    for robot in BOTH {
        let p = generated(30, 0.4, robot, 12);
        let budget = Budget::unlimited().with_iterations(200);
        let ours = solved(&p, &strap(StrapConfig::default(), 2), &budget);
        assert!(stat(&ours, "reorder_passes") >= 6.0, "{:?}", ours.stats);
        assert!(stat(&ours, "windows") >= 6.0, "{:?}", ours.stats);
        assert!(stat(&ours, "window_expansions") >= stat(&ours, "windows"));
        assert!(stat(&ours, "park_sweeps") >= 1.0, "{:?}", ours.stats);
        let paper = solved(&p, &strap(StrapConfig::paper(), 2), &budget);
        assert_eq!(stat(&paper, "reorder_passes"), 0.0);
        assert_eq!(stat(&paper, "reordered"), 0.0);
        assert_eq!(stat(&paper, "windows"), 0.0);
        assert_eq!(stat(&paper, "kicks"), 0.0);
        for counter in ["park_sweeps", "parked", "descents", "unparks"] {
            assert_eq!(stat(&paper, counter), 0.0, "{counter}");
        }
    }
}
