//! Helpers shared by the planner's integration tests.
#![allow(dead_code)]

use planner::geometry::Point;
use planner::instances::{self, GenSpec};
use planner::plan::Action;
use planner::problem::{Instance, Robot};
use planner::rng::Rng;
use planner::scene::Table;
use planner::validate::validate;
use planner::{Plan, Problem, RobotModel};
use std::path::PathBuf;

pub const TABLE: Table = Table {
    width: 1000.0,
    height: 1000.0,
};

pub fn generated(n: usize, density: f64, robot: RobotModel, seed: u64) -> Problem {
    instances::generate(&GenSpec {
        objects: n,
        density,
        table: TABLE,
        robot,
        robot_start: None,
        manipulation_cost: 1.0,
        seed,
        reach: None,
        stop_cost: None,
    })
    .expect("generate")
}

pub fn benchmark_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../benchmarks/trlb-disks/D=0.2")
}

/// The published pair (2t, 2t+1) for `n` objects.
pub fn trlb_pair(n: usize, t: usize, robot: RobotModel) -> Problem {
    let dir = benchmark_dir().join(format!("n={n}"));
    instances::load_trlb_pair(
        &dir.join(format!("{}_{n}_0.2.json", 2 * t)),
        &dir.join(format!("{}_{n}_0.2.json", 2 * t + 1)),
        robot,
    )
    .expect("published TRLB pair loads")
}

/// Validates `plan` on `problem`, failing the test with the violation otherwise.
pub fn assert_valid(problem: &Problem, plan: &Plan) -> f64 {
    match validate(problem, plan) {
        Ok(c) => c,
        Err(v) => panic!("{} produced an invalid plan: {v}", plan.algorithm),
    }
}

/// Starts in the left part of the table, goals in the right: no goal overlaps any start,
/// so the dependency graph is empty and every order of direct moves is feasible.
pub fn separated(n: usize, robot: RobotModel, seed: u64) -> Problem {
    let mut rng = Rng::seed_from_u64(seed);
    let r = 40.0;
    let place = |rng: &mut Rng, x0: f64, x1: f64, out: &mut Vec<Point>| loop {
        let p = Point::new(rng.range(x0, x1), rng.range(r, 1000.0 - r));
        if out.iter().all(|q| q.dist2(p) >= (2.0 * r + 1.0).powi(2)) {
            out.push(p);
            return;
        }
    };
    let (mut start, mut goal) = (Vec::new(), Vec::new());
    for _ in 0..n {
        place(&mut rng, r, 450.0 - r, &mut start);
        place(&mut rng, 550.0 + r, 1000.0 - r, &mut goal);
    }
    problem(robot, r, start, goal)
}

pub fn problem(robot: RobotModel, r: f64, start: Vec<Point>, goal: Vec<Point>) -> Problem {
    problem_on(TABLE, robot, r, start, goal)
}

/// `n` disks of radius 80 on a circle centred on a 600 x 600 table, neighbours 1% more than
/// a diameter apart; each object's goal is the next one's start. Every goal is taken, so
/// one object must go to a buffer, and one suffices (then each goal is freed in turn); the
/// only room for it is the circle's centre.
pub fn ring(n: usize, robot: RobotModel) -> Problem {
    let r = 80.0;
    let step = std::f64::consts::TAU / n as f64;
    let circle = 1.01 * r / (step / 2.0).sin();
    let start: Vec<Point> = (0..n)
        .map(|i| {
            let a = step * i as f64;
            Point::new(300.0 + circle * a.cos(), 300.0 + circle * a.sin())
        })
        .collect();
    let goal = (0..n).map(|i| start[(i + 1) % n]).collect();
    let table = Table {
        width: 600.0,
        height: 600.0,
    };
    problem_on(table, robot, r, start, goal)
}

pub fn problem_on(
    table: Table,
    robot: RobotModel,
    r: f64,
    start: Vec<Point>,
    goal: Vec<Point>,
) -> Problem {
    Problem::new(Instance {
        table,
        radius: r,
        manipulation_cost: 1.0,
        robot: Robot {
            model: robot,
            start: Point::new(table.width / 2.0, 0.0),
            reach: None,
            stop_cost: None,
        },
        start,
        goal,
    })
    .expect("valid test instance")
}

pub fn permutations(n: usize) -> Vec<Vec<usize>> {
    fn go(rest: &mut Vec<usize>, cur: &mut Vec<usize>, out: &mut Vec<Vec<usize>>) {
        if rest.is_empty() {
            out.push(cur.clone());
        }
        for i in 0..rest.len() {
            let x = rest.remove(i);
            cur.push(x);
            go(rest, cur, out);
            cur.pop();
            rest.insert(i, x);
        }
    }
    let mut out = Vec::new();
    go(&mut (0..n).collect(), &mut Vec::new(), &mut out);
    out
}

/// The cheapest order of direct moves that is feasible (each goal free when its object
/// moves), by brute force; `None` when no order is (cyclic dependencies).
pub fn best_buffer_free(p: &Problem) -> Option<f64> {
    let cm = p.cost_model();
    let sc = p.scene();
    let mut best: Option<f64> = None;
    for order in permutations(p.len()) {
        let mut arr = p.start().to_vec();
        let mut acts = Vec::new();
        let ok = order.iter().all(|&k| {
            let free = sc.free_among(
                p.goal()[k],
                (0..arr.len()).filter(|&j| j != k).map(|j| arr[j]),
            );
            acts.push(Action::new(k, arr[k], p.goal()[k]));
            arr[k] = p.goal()[k];
            free
        });
        if ok {
            let c = cm.plan_cost(p.robot().start, &acts);
            best = Some(best.map_or(c, |b: f64| b.min(c)));
        }
    }
    best
}
