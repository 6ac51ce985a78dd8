//! Helpers shared by the planner's integration tests.
#![allow(dead_code)]

use planner::instances::{self, GenSpec};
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
