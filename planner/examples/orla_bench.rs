//! ORLA* time to solve against n, and its cost against STRAP's.
//!
//! `cargo run --release -p planner --example orla_bench [-- SEEDS [BUDGET_S]]` (defaults 5
//! seeds, 60 s): generated D = 0.2 instances, n = 5, 7, 9, 11, both robot models. For each,
//! ORLA* runs until it pops a goal state (exact costs) or the budget ends; STRAP then gets the
//! time ORLA* took (at least 0.05 s). Prints a Markdown table; every plan is validated.

use planner::instances::{self, GenSpec};
use planner::orla::Orla;
use planner::scene::Table;
use planner::strap::Strap;
use planner::validate::validate;
use planner::{Budget, Outcome, Planner, RobotModel};
use std::time::{Duration, Instant};

fn main() {
    let mut args = std::env::args().skip(1);
    let seeds: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(5);
    let budget_s: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(60.0);
    println!(
        "ORLA* budget {budget_s} s; STRAP given ORLA*'s time; D = 0.2 generated instances, seeds 1..={seeds}.\n"
    );
    println!(
        "| n | robot | ORLA* solved | median s | max s | mean expansions | ORLA* cost / STRAP cost (same time) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for n in [5, 7, 9, 11] {
        for robot in [RobotModel::Stationary, RobotModel::Mobile] {
            let (mut times, mut exps, mut ratios, mut ok) = (vec![], 0.0, vec![], 0);
            for seed in 1..=seeds {
                let p = instances::generate(&GenSpec {
                    objects: n,
                    density: 0.2,
                    table: Table {
                        width: 1000.0,
                        height: 1000.0,
                    },
                    robot,
                    robot_start: None,
                    manipulation_cost: 1.0,
                    seed,
                })
                .expect("generate");
                let t0 = Instant::now();
                let out = Orla {
                    seed,
                    ..Orla::default()
                }
                .solve(&p, &Budget::timeout(Duration::from_secs_f64(budget_s)))
                .unwrap();
                let dt = t0.elapsed().as_secs_f64();
                let Outcome::Solved(plan) = out else {
                    continue;
                };
                validate(&p, &plan).expect("valid ORLA* plan");
                if plan.stats["stopped_by"] != "search_complete" {
                    continue;
                }
                ok += 1;
                times.push(dt);
                exps += plan.stats["expansions"].as_f64().unwrap_or(0.0);
                let s = Strap {
                    seed,
                    ..Strap::default()
                }
                .solve(&p, &Budget::timeout(Duration::from_secs_f64(dt.max(0.05))))
                .unwrap()
                .into_plan()
                .expect("STRAP plans at once");
                validate(&p, &s).expect("valid STRAP plan");
                ratios.push(plan.cost / s.cost);
            }
            times.sort_by(f64::total_cmp);
            let med = times.get(times.len() / 2).copied().unwrap_or(f64::NAN);
            let max = times.last().copied().unwrap_or(f64::NAN);
            let mean_ratio = ratios.iter().sum::<f64>() / ratios.len().max(1) as f64;
            println!(
                "| {n} | {robot} | {ok}/{seeds} | {med:.3} | {max:.3} | {:.0} | {mean_ratio:.3} |",
                exps / ok.max(1) as f64
            );
        }
    }
}
