//! TRLB-specific behaviour beyond the planner contract.

mod common;

use common::*;
use planner::plan::count_buffer_moves;
use planner::rng::Rng;
use planner::trlb::{Query, SearchStats, Trlb, TrlbConfig, search};
use planner::{Budget, Outcome, Plan, Planner, Problem, RobotModel, StopReason};

#[test]
fn solves_a_published_pair_for_every_n() {
    for n in (10..=120).step_by(10) {
        let p = trlb_pair(n, 1, RobotModel::Stationary);
        let plan = Trlb::default()
            .solve(&p, &Budget::unlimited().with_iterations(1_000))
            .into_plan()
            .unwrap_or_else(|| panic!("n={n} unsolved"));
        assert_valid(&p, &plan);
        assert!(plan.actions.len() >= p.len() - 1, "n={n}: too few actions");
    }
}

#[test]
fn works_from_an_arrangement_with_objects_in_buffers() {
    // Run TRLB, stop after a prefix that leaves objects in buffers, and plan again from
    // there: this is how STRAP's goal attempting calls it.
    let p = generated(40, 0.4, RobotModel::Mobile, 21);
    let full = Trlb::default()
        .solve(&p, &Budget::unlimited().with_iterations(500))
        .into_plan()
        .unwrap();
    let first_buffer = full
        .actions
        .iter()
        .position(|a| a.place != p.goal()[a.object])
        .expect("a dense scene needs a buffer");
    let mut arr = p.start().to_vec();
    for a in &full.actions[..=first_buffer] {
        arr[a.object] = a.place;
    }
    let mid = p
        .with_start(arr.clone(), full.actions[first_buffer].place)
        .unwrap();
    assert!(count_buffer_moves(&full.actions[..=first_buffer], p.goal()) >= 1);
    let mut rng = Rng::seed_from_u64(4);
    let mut st = SearchStats::default();
    let query = Query {
        scene: p.scene(),
        from: &arr,
        target: p.goal(),
        travel: None,
    };
    let rest = search(
        query,
        &TrlbConfig::default(),
        &mut rng,
        &Budget::unlimited().with_iterations(500),
        &mut st,
    )
    .unwrap();
    let cost = mid.cost_model().plan_cost(mid.robot().start, &rest);
    assert_valid(
        &mid,
        &Plan {
            algorithm: "trlb".into(),
            cost,
            actions: rest,
            stats: Default::default(),
        },
    );
}

#[test]
fn dense_instances_are_solved() {
    for (n, d, seed) in [(80, 0.5, 1), (150, 0.4, 1)] {
        let p = generated(n, d, RobotModel::Stationary, seed);
        let out = Trlb::default().solve(&p, &Budget::unlimited().with_iterations(200));
        let Outcome::Solved(plan) = out else {
            panic!("n={n} D={d}: {out:?}");
        };
        assert_valid(&p, &plan);
    }
}

#[test]
fn iteration_cap_counts_attempts() {
    let p = generated(120, 0.45, RobotModel::Stationary, 9);
    let out = Trlb::default().solve(&p, &Budget::unlimited().with_iterations(1));
    match out {
        Outcome::Solved(plan) => {
            assert_eq!(plan.stats["attempts"], 1);
            assert_valid(&p, &plan);
        }
        Outcome::TimedOut { stopped_by } => assert_eq!(stopped_by, StopReason::Iterations),
        other => panic!("{other:?}"),
    }
}

#[test]
fn already_solved_needs_no_actions() {
    let p = generated(10, 0.2, RobotModel::Stationary, 2);
    let same = p.with_start(p.goal().to_vec(), p.robot().start).unwrap();
    let plan = Trlb::default()
        .solve(&same, &Budget::unlimited())
        .into_plan()
        .unwrap();
    assert!(plan.actions.is_empty());
    assert_eq!(plan.cost, 0.0);
}

#[test]
fn iterative_trlb_never_costs_more_than_one_run_with_the_same_seed() {
    use planner::itrlb::Itrlb;
    for robot in [RobotModel::Stationary, RobotModel::Mobile] {
        for (i, p) in [generated(15, 0.35, robot, 61), trlb_pair(30, 5, robot)]
            .iter()
            .enumerate()
        {
            for seed in [0, 9] {
                let one = Trlb {
                    seed,
                    ..Trlb::default()
                }
                .solve(p, &Budget::unlimited())
                .into_plan()
                .unwrap();
                let mut trace = Vec::new();
                let it = Itrlb {
                    seed,
                    ..Itrlb::default()
                }
                .solve_with(p, &Budget::unlimited().with_iterations(25), &mut |imp| {
                    trace.push(imp.cost)
                })
                .into_plan()
                .unwrap();
                assert_valid(p, &it);
                assert!(
                    it.cost <= one.cost + 1e-9,
                    "case {i} seed {seed}: {} > {}",
                    it.cost,
                    one.cost
                );
                assert!(
                    (trace[0] - one.cost).abs() < 1e-9,
                    "run 0 is the single TRLB run"
                );
                assert_eq!(it.stats["runs"], 25);
            }
        }
    }
}

/// Leaning on progress (`TrlbConfig::long_after`): a search that ends before it is the
/// search without it, attempt for attempt; on tables where uniform picks take hundreds of
/// attempts (generated n = 30, D = 0.5: 75-740 for these seeds, 2,738 in all), leaning
/// after 32 takes at most half as many in all (431 when written), and every plan is valid.
#[test]
fn leaning_on_progress_changes_only_long_searches_and_shortens_them() {
    let run = |p: &Problem, long_after: Option<u64>| {
        let cfg = TrlbConfig {
            long_after,
            ..TrlbConfig::default()
        };
        let mut st = SearchStats::default();
        let query = Query {
            scene: p.scene(),
            from: p.start(),
            target: p.goal(),
            travel: None,
        };
        let actions = search(
            query,
            &cfg,
            &mut Rng::seed_from_u64(0),
            &Budget::unlimited().with_iterations(5_000),
            &mut st,
        )
        .unwrap_or_else(|e| panic!("long_after {long_after:?}: {e:?}"));
        let cost = p.cost_model().plan_cost(p.robot().start, &actions);
        let plan = Plan {
            algorithm: "trlb".into(),
            cost,
            actions,
            stats: Default::default(),
        };
        assert_valid(p, &plan);
        (plan.actions, st.attempts)
    };
    let (mut plain, mut leaning) = (0, 0);
    for seed in 0..8 {
        let p = generated(30, 0.5, RobotModel::Stationary, seed);
        let (actions, attempts) = run(&p, None);
        assert!(
            attempts > 32,
            "seed {seed}: a short search ({attempts} attempts)"
        );
        assert_eq!(run(&p, Some(attempts)), (actions, attempts), "seed {seed}");
        plain += attempts;
        leaning += run(&p, Some(32)).1;
    }
    assert!(
        2 * leaning <= plain,
        "leaning took {leaning} attempts, uniform picks {plain}"
    );
}
