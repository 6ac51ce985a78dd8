//! TRLB on the published D = 0.2 files and on dense generated instances.
//!
//! `cargo run --release -p planner --example trlb_bench [-- SEEDS]` prints Markdown tables:
//! per n and robot model, over the 10 pairs (2t, 2t+1) x SEEDS seeds (default 5): success,
//! median and max solve time, mean actions; then the dense instances with a 10 s budget.

use planner::instances::{self, GenSpec};
use planner::scene::Table;
use planner::trlb::Trlb;
use planner::validate::validate;
use planner::{Budget, Outcome, Planner, RobotModel};
use std::path::PathBuf;
use std::time::{Duration, Instant};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(5);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../benchmarks/trlb-disks/D=0.2");
    println!("| n | robot | solved | median ms | max ms | mean actions |");
    println!("|---|---|---|---|---|---|");
    for n in (10..=120).step_by(10) {
        for robot in [RobotModel::Stationary, RobotModel::Mobile] {
            let (mut times, mut actions, mut ok, mut runs) = (Vec::new(), 0usize, 0usize, 0usize);
            for t in 0..10 {
                let d = dir.join(format!("n={n}"));
                let p = instances::load_trlb_pair(
                    &d.join(format!("{}_{n}_0.2.json", 2 * t)),
                    &d.join(format!("{}_{n}_0.2.json", 2 * t + 1)),
                    robot,
                )
                .expect("benchmark file");
                for seed in 0..seeds {
                    runs += 1;
                    let planner = Trlb {
                        seed,
                        ..Trlb::default()
                    };
                    let t0 = Instant::now();
                    let out = planner
                        .solve(&p, &Budget::timeout(Duration::from_secs(10)))
                        .unwrap();
                    let dt = t0.elapsed().as_secs_f64() * 1e3;
                    if let Outcome::Solved(plan) = out {
                        validate(&p, &plan).expect("valid plan");
                        ok += 1;
                        actions += plan.actions.len();
                        times.push(dt);
                    }
                }
            }
            let max = times.iter().cloned().fold(0.0, f64::max);
            println!(
                "| {n} | {robot} | {ok}/{runs} | {:.3} | {:.3} | {:.1} |",
                median(&mut times),
                max,
                actions as f64 / ok.max(1) as f64
            );
        }
    }
    println!();
    println!("| n | D | seed | solved | time s | actions | buffer moves |");
    println!("|---|---|---|---|---|---|---|");
    for (n, d) in [(150, 0.4), (80, 0.5)] {
        for seed in 1..=4 {
            let p = instances::generate(&GenSpec {
                objects: n,
                density: d,
                table: Table {
                    width: 1000.0,
                    height: 1000.0,
                },
                robot: RobotModel::Stationary,
                robot_start: None,
                manipulation_cost: 1.0,
                seed,
            })
            .expect("generate");
            let t0 = Instant::now();
            let out = Trlb::default()
                .solve(&p, &Budget::timeout(Duration::from_secs(10)))
                .unwrap();
            let dt = t0.elapsed().as_secs_f64();
            match out {
                Outcome::Solved(plan) => {
                    validate(&p, &plan).expect("valid plan");
                    println!(
                        "| {n} | {d} | {seed} | yes | {dt:.3} | {} | {} |",
                        plan.actions.len(),
                        plan.buffer_moves(p.goal())
                    );
                }
                other => println!("| {n} | {d} | {seed} | no ({other:?}) | {dt:.3} | - | - |"),
            }
        }
    }
}
