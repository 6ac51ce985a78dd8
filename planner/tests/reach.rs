//! The reach-aware mobile model (#32, first part): an instance may give the mobile robot a
//! reach; loading refuses what no stand reaches, naming it; a plan for such an instance
//! carries the stands it works from, and the validator checks reach, that stands lie on the
//! perimeter, and the cost (the walk through the stands). Every planner's plan gets the
//! cheapest stands for its order, and is never dearer than the closest-edge plan. Without a
//! reach, instances and plans are today's.

use planner::algorithms::{AlgorithmOptions, solve_instance};
use planner::instances::{GenSpec, generate};
use planner::rearrange_types::Pose2;
use planner::scene::Table;
use planner::validate::{Violation, validate};
use planner::{Budget, Instance, Point, Problem, RobotModel};

/// A generated mobile instance (MC = 100) on a `w` x `h` table, with `reach`.
fn instance_on(w: f64, h: f64, n: usize, density: f64, seed: u64, reach: Option<f64>) -> Instance {
    let mut inst = generate(&GenSpec {
        objects: n,
        density,
        table: Table {
            width: w,
            height: h,
        },
        robot: RobotModel::Mobile,
        robot_start: None,
        manipulation_cost: 100.0,
        seed,
        reach: None,
        stop_cost: None,
    })
    .expect("generate")
    .to_instance();
    inst.robot.reach = reach;
    inst
}

/// On the demo table (1200 x 800), D = 0.2.
fn demo_instance(n: usize, seed: u64, reach: Option<f64>) -> Instance {
    instance_on(1200.0, 800.0, n, 0.2, seed, reach)
}

#[test]
fn loading_refuses_what_no_stand_reaches_naming_it() {
    let mut inst = demo_instance(3, 1, Some(450.0));
    inst.radius = 40.0;
    inst.start = vec![
        Point::new(100.0, 100.0),
        Point::new(1100.0, 100.0),
        Point::new(600.0, 700.0),
    ];
    // The centre is 400 from every edge: reached at 450, not at 300.
    inst.goal = vec![
        Point::new(300.0, 100.0),
        Point::new(600.0, 400.0),
        Point::new(900.0, 700.0),
    ];
    Problem::new(inst.clone()).expect("the centre is within 450 of the bottom edge");
    inst.robot.reach = Some(300.0);
    let e = Problem::new(inst.clone()).unwrap_err().to_string();
    assert!(
        e.contains("goal[1]") && e.contains("robot.reach = 300"),
        "{e}"
    );
    inst.robot.reach = Some(-1.0);
    let e = Problem::new(inst.clone()).unwrap_err().to_string();
    assert!(e.contains("robot.reach"), "{e}");
    let mut stationary = demo_instance(3, 2, Some(400.0));
    stationary.robot.model = RobotModel::Stationary;
    let e = Problem::new(stationary).unwrap_err().to_string();
    assert!(e.contains("mobile model only"), "{e}");
}

#[test]
fn without_a_reach_the_instance_is_todays_byte_for_byte() {
    let inst = demo_instance(5, 3, None);
    let text = serde_json::to_string(&inst).unwrap();
    assert!(!text.contains("reach"), "{text}");
    let robot = serde_json::to_value(inst.robot).unwrap();
    assert_eq!(
        robot,
        serde_json::json!({"model": "mobile", "start": [600.0, 0.0]})
    );
    let back: Instance = serde_json::from_str(&text).unwrap();
    assert_eq!(back.robot.reach, None);
    let with = demo_instance(5, 3, Some(400.0));
    assert!(
        serde_json::to_string(&with)
            .unwrap()
            .contains("\"reach\":400.0")
    );
}

#[test]
fn every_planner_gets_stands_that_validate_and_cost_no_more_than_closest_edge() {
    let mut planned = 0;
    for seed in 0..4 {
        // Iteration budgets (the same plans every run), each enough for its planner's first
        // plan at n = 8.
        for (algorithm, iterations) in [
            ("trlb", 1_000),
            ("strap", 2_000),
            ("mcts", 2_000),
            ("orla", 100_000),
        ] {
            let inst = demo_instance(8, 10 + seed, Some(470.0));
            let problem = Problem::new(inst.clone()).expect("valid");
            let budget = Budget::unlimited().with_iterations(iterations);
            let opts = AlgorithmOptions::seeded(seed);
            let plan = match solve_instance(inst.clone(), algorithm, &opts, &budget, &mut |_| {}) {
                Ok(p) => p,
                // A buffer the planner chose out of every stand's reach: named, not a panic.
                Err(e) => {
                    assert!(
                        e.to_string().contains("out of every stand's reach"),
                        "{algorithm}: {e}"
                    );
                    continue;
                }
            };
            let cost = validate(&problem, &plan).unwrap_or_else(|v| panic!("{algorithm}: {v}"));
            assert!((cost - plan.cost).abs() < 1e-6);
            let closest = plan.stats["closest_edge_cost"].as_f64().unwrap();
            assert!(
                cost <= closest + 1e-6,
                "{algorithm} seed {seed}: {cost} > {closest}"
            );
            // The same order under the closest-edge model validates at that cost.
            let mut edge = inst.clone();
            edge.robot.reach = None;
            let edge_plan = planner::Plan {
                cost: closest,
                actions: plan
                    .actions
                    .iter()
                    .map(|a| planner::Action::new(a.object, a.pick, a.place))
                    .collect(),
                ..plan.clone()
            };
            validate(&Problem::new(edge).unwrap(), &edge_plan).expect("closest-edge twin");
            planned += 1;
        }
    }
    eprintln!("{planned} of 16 plans had every buffer within reach");
    assert!(
        planned >= 12,
        "{planned} of 16 plans had every buffer within reach"
    );
}

#[test]
fn the_validator_names_a_stand_out_of_reach_off_the_perimeter_or_missing() {
    let inst = demo_instance(6, 20, Some(470.0));
    let problem = Problem::new(inst.clone()).unwrap();
    let plan = solve_instance(
        inst,
        "trlb",
        &AlgorithmOptions::seeded(1),
        &Budget::unlimited().with_iterations(1_000),
        &mut |_| {},
    )
    .expect("a plan");
    validate(&problem, &plan).expect("valid");
    let mut missing = plan.clone();
    missing.actions[0].pick_from = None;
    assert!(
        matches!(validate(&problem, &missing), Err(Violation::Stand(m)) if m.contains("no pick_from"))
    );
    let mut off = plan.clone();
    let a = off.actions[0];
    off.actions[0].place_from = Some(Pose2::new(a.place.x, a.place.y, 0.0));
    let e = validate(&problem, &off).unwrap_err().to_string();
    assert!(e.contains("not on the table's perimeter"), "{e}");
    let mut far = plan.clone();
    // The corner diagonally opposite the pick's nearest is out of a 470 reach of anything
    // not within 470 of it.
    let a = far.actions[0];
    let corner = if a.pick.x < 600.0 { 1200.0 } else { 0.0 };
    let corner_y = if a.pick.y < 400.0 { 800.0 } else { 0.0 };
    far.actions[0].pick_from = Some(Pose2::new(corner, corner_y, 0.0));
    let e = validate(&problem, &far).unwrap_err().to_string();
    assert!(e.contains("beyond robot.reach"), "{e}");
    let mut dear = plan.clone();
    dear.cost += 1.0;
    assert!(matches!(
        validate(&problem, &dear),
        Err(Violation::CostMismatch { .. })
    ));
}

/// On a 1000 x 1000 table a reach of 400 leaves a 200 x 200 square in the middle that no
/// stand reaches: every planner's buffers stay out of it (the scene's samplers know the
/// reach), so every plan gets stands and validates.
#[test]
fn buffers_stay_within_reach_when_the_middle_is_out_of_it() {
    let mut planned = 0;
    let mut seed = 0;
    while planned < 12 && seed < 200 {
        seed += 1;
        let inst = instance_on(1000.0, 1000.0, 8, 0.3, seed, Some(400.0));
        // Instances with a start or goal in the middle are refused (named): not these tests'.
        let Ok(problem) = Problem::new(inst.clone()) else {
            continue;
        };
        for (algorithm, iterations) in [
            ("trlb", 1_000),
            ("strap", 2_000),
            ("mcts", 2_000),
            ("orla", 100_000),
        ] {
            let budget = Budget::unlimited().with_iterations(iterations);
            let plan = solve_instance(
                inst.clone(),
                algorithm,
                &AlgorithmOptions::seeded(seed),
                &budget,
                &mut |_| {},
            )
            .unwrap_or_else(|e| panic!("{algorithm} seed {seed}: {e}"));
            validate(&problem, &plan).unwrap_or_else(|v| panic!("{algorithm} seed {seed}: {v}"));
            for a in &plan.actions {
                assert!(problem.scene().reachable(a.place), "{algorithm}: {a:?}");
            }
        }
        planned += 1;
    }
    assert_eq!(
        planned, 12,
        "only {planned} reachable instances in {seed} seeds"
    );
}

fn strap_with(stand_in_state: bool, seed: u64) -> planner::strap::Strap {
    planner::strap::Strap {
        config: planner::strap::StrapConfig {
            stand_in_state,
            ..Default::default()
        },
        seed,
    }
}

/// STRAP searches the reach model itself: the base's stand is in its state, each child's
/// stands come from where the base stands, its bound is the reach model's. Its plans
/// validate, already carry the cheapest stands for their order, never cost less than the
/// reach model's bound, and the same seed gives the same plan.
#[test]
fn strap_searches_the_reach_model_with_the_stand_in_its_state() {
    use planner::Planner;
    for seed in 0..4 {
        let problem = Problem::new(demo_instance(8, 30 + seed, Some(417.0))).unwrap();
        let budget = Budget::unlimited().with_iterations(400);
        let solve = || match strap_with(true, seed).solve(&problem, &budget) {
            planner::Outcome::Solved(p) => p,
            other => panic!("seed {seed}: {other:?}"),
        };
        let plan = solve();
        assert_eq!(plan.stats["stand_in_state"], serde_json::json!(true));
        let cost = validate(&problem, &plan).unwrap_or_else(|v| panic!("seed {seed}: {v}"));
        assert!((cost - plan.cost).abs() < 1e-6, "seed {seed}");
        let (restood, best) = problem
            .reach_model()
            .unwrap()
            .assign(problem.robot().start, &plan.actions)
            .unwrap();
        assert!(
            (best - plan.cost).abs() < 1e-6,
            "seed {seed}: {best} != {}",
            plan.cost
        );
        assert_eq!(
            restood, plan.actions,
            "seed {seed}: not the order's cheapest stands"
        );
        assert!(
            plan.cost >= problem.lower_bound() - 1e-6,
            "seed {seed}: {} below the bound {}",
            plan.cost,
            problem.lower_bound()
        );
        assert_eq!(
            solve().actions,
            plan.actions,
            "seed {seed}: same seed, other plan"
        );
        // The paper's search (closest-edge, stands afterwards) says so too.
        let edge = strap_with(false, seed).solve(&problem, &budget);
        let planner::Outcome::Solved(edge) = edge else {
            panic!("seed {seed}: {edge:?}")
        };
        assert_eq!(edge.stats["stand_in_state"], serde_json::json!(false));
    }
}

/// The reach model's bound (`Problem::lower_bound` with a reach) is below every valid plan
/// any planner finds, and is exact for one object whose pick the base reaches from where it
/// starts (the walk is then the nearest stand that reaches the goal).
#[test]
fn the_reach_bound_is_below_every_plan_and_exact_when_the_base_reaches_the_pick() {
    let mut checked = 0;
    for seed in 0..6 {
        let inst = demo_instance(6, 50 + seed, Some(417.0));
        let problem = Problem::new(inst.clone()).unwrap();
        let lb = problem.lower_bound();
        assert!(lb >= problem.manipulation_cost() * 1.0, "seed {seed}: {lb}");
        for algorithm in ["trlb", "strap", "mcts", "itrlb"] {
            let budget = Budget::unlimited().with_iterations(300);
            let Ok(plan) = solve_instance(
                inst.clone(),
                algorithm,
                &AlgorithmOptions::seeded(seed),
                &budget,
                &mut |_| {},
            ) else {
                continue;
            };
            let cost = validate(&problem, &plan).unwrap_or_else(|v| panic!("{algorithm}: {v}"));
            assert!(
                cost >= lb - 1e-6,
                "{algorithm} seed {seed}: {cost} < bound {lb}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 20, "only {checked} plans");
    // One object, the base at the bottom edge's middle within reach of it.
    let t = Table {
        width: 1200.0,
        height: 800.0,
    };
    let one = Instance {
        table: t,
        radius: 40.0,
        manipulation_cost: 100.0,
        robot: planner::problem::Robot {
            model: RobotModel::Mobile,
            start: Point::new(600.0, 0.0),
            reach: Some(417.0),
            stop_cost: None,
        },
        start: vec![Point::new(650.0, 200.0)],
        goal: vec![Point::new(1100.0, 700.0)],
    };
    let problem = Problem::new(one).unwrap();
    let sets = [t.reaching(Point::new(1100.0, 700.0), 417.0)];
    let (_, walk) = planner::stands::cheapest(&t, 0.0, 600.0, &sets).unwrap();
    assert!(walk > 0.0);
    assert!(
        (problem.lower_bound() - (100.0 + walk)).abs() < 1e-6,
        "{} != {}",
        problem.lower_bound(),
        100.0 + walk
    );
}

/// The stands of a plan that differ from the one before (from the robot's start's edge
/// point): the stops a base makes.
fn stops(problem: &Problem, actions: &[planner::Action]) -> usize {
    let t = problem.table();
    let mut here = t.closest_edge(problem.robot().start).arc;
    let mut n = 0;
    for a in actions {
        for s in [a.pick_from, a.place_from].into_iter().flatten() {
            let arc = t.arc_on_perimeter(Point::new(s.x, s.y)).unwrap();
            if planner::stands::walk(&t, here, arc) > 0.0 {
                n += 1;
            }
            here = arc;
        }
    }
    n
}

/// A stop cost (`robot.stop_cost`): loading checks it, the validator's cost counts a stop
/// for each stand that is not the one before, the bound stays below every plan, and the
/// plans stop less than the same planners' without it, on the same instances.
#[test]
fn a_stop_cost_is_counted_by_the_validator_and_makes_plans_stop_less() {
    let mut base = demo_instance(3, 1, Some(417.0));
    base.robot.stop_cost = Some(-1.0);
    assert!(
        Problem::new(base.clone())
            .unwrap_err()
            .to_string()
            .contains("robot.stop_cost must be >= 0")
    );
    base.robot.stop_cost = Some(10.0);
    base.robot.reach = None;
    assert!(
        Problem::new(base)
            .unwrap_err()
            .to_string()
            .contains("robot.stop_cost is for a robot with a reach")
    );
    let (mut with, mut without) = (0, 0);
    let mut checked = 0;
    for seed in 0..6 {
        let plain = demo_instance(10, 70 + seed, Some(417.0));
        let mut stopping = plain.clone();
        // Three times MC: about the Fetch's 2 m a stop against 6 m a manipulation is a
        // third; here more, so that the test sees it at a small budget.
        stopping.robot.stop_cost = Some(300.0);
        let (p0, p1) = (
            Problem::new(plain.clone()).unwrap(),
            Problem::new(stopping.clone()).unwrap(),
        );
        for algorithm in ["strap", "trlb"] {
            let budget = Budget::unlimited().with_iterations(300);
            let solve = |inst: &Instance| {
                solve_instance(
                    inst.clone(),
                    algorithm,
                    &AlgorithmOptions::seeded(seed),
                    &budget,
                    &mut |_| {},
                )
                .unwrap_or_else(|e| panic!("{algorithm} seed {seed}: {e}"))
            };
            let (a, b) = (solve(&plain), solve(&stopping));
            validate(&p0, &a).unwrap_or_else(|v| panic!("{algorithm} seed {seed}: {v}"));
            let cost = validate(&p1, &b).unwrap_or_else(|v| panic!("{algorithm} seed {seed}: {v}"));
            // The validator's cost: the walk-only cost and a stop per move.
            let walk_only = p0.plan_cost(&b.actions).unwrap();
            let n = stops(&p1, &b.actions);
            assert!(
                (cost - (walk_only + 300.0 * n as f64)).abs() < 1e-6,
                "{algorithm} seed {seed}: {cost} != {walk_only} + 300 x {n}"
            );
            assert!(cost >= p1.lower_bound() - 1e-6, "{algorithm} seed {seed}");
            with += n;
            without += stops(&p0, &a.actions);
            checked += 1;
        }
    }
    assert_eq!(checked, 12);
    eprintln!("stops over 12 plans: {with} with a stop cost, {without} without");
    assert!(
        with < without,
        "plans with a stop cost stopped {with} times, without {without}"
    );
}
