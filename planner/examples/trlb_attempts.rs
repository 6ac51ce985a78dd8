//! How many tree attempts TRLB's search takes, over generated instances and search seeds,
//! with and without leaning on progress (`TrlbConfig::long_after`): the measurement behind
//! that option (BENCHMARKS.md, #33). One line per search, then a summary per setting.
//!
//! `cargo run --release -p planner --example trlb_attempts -- N DENSITY SEEDS RUN_SEEDS`
//! (`SEEDS` and `RUN_SEEDS` comma-separated, e.g. `100 0.53 0,1,2 0,1`); each search has a
//! 30 s budget and runs twice, as published (`long_after` off) and as STRAP runs it.

use planner::instances::{GenSpec, generate};
use planner::rng::Rng;
use planner::trlb::{LONG_AFTER, Query, SearchStats, TrlbConfig, search};
use planner::{Budget, RobotModel};
use rearrange_types::table::Table;
use std::time::{Duration, Instant};

fn list(arg: &str) -> Result<Vec<u64>, String> {
    arg.split(',')
        .map(|x| x.parse().map_err(|e| format!("{x:?}: {e}")))
        .collect()
}

fn run(args: &[String]) -> Result<(), String> {
    let [n, density, seeds, run_seeds] = args else {
        return Err("usage: trlb_attempts N DENSITY SEEDS RUN_SEEDS".into());
    };
    let n: usize = n.parse().map_err(|e| format!("N: {e}"))?;
    let density: f64 = density.parse().map_err(|e| format!("DENSITY: {e}"))?;
    let (seeds, run_seeds) = (list(seeds)?, list(run_seeds)?);
    if seeds.is_empty() || run_seeds.is_empty() {
        return Err("SEEDS and RUN_SEEDS need a seed each at least".into());
    }
    for long_after in [None, Some(LONG_AFTER)] {
        let cfg = TrlbConfig {
            long_after,
            ..TrlbConfig::default()
        };
        let mut attempts = Vec::new();
        let mut seconds = 0.0;
        for &seed in &seeds {
            let p = generate(&GenSpec {
                objects: n,
                density,
                table: Table {
                    width: 1000.0,
                    height: 1000.0,
                },
                robot: RobotModel::Stationary,
                robot_start: None,
                manipulation_cost: 1.0,
                seed,
                reach: None,
                stop_cost: None,
            })
            .map_err(|e| e.to_string())?;
            for &rs in &run_seeds {
                let mut st = SearchStats::default();
                let q = Query {
                    scene: p.scene(),
                    from: p.start(),
                    target: p.goal(),
                    travel: None,
                };
                let t0 = Instant::now();
                let res = search(
                    q,
                    &cfg,
                    &mut Rng::seed_from_u64(rs),
                    &Budget::timeout(Duration::from_secs(30)),
                    &mut st,
                );
                let dt = t0.elapsed().as_secs_f64();
                let cost = res
                    .as_ref()
                    .map(|a| format!("{:.0}", p.cost_model().plan_cost(p.robot().start, a)))
                    .unwrap_or_else(|e| format!("none ({e:?})"));
                println!(
                    "instance {seed} run seed {rs} long_after {long_after:?}: {} attempts, {dt:.2} s, cost {cost}",
                    st.attempts
                );
                attempts.push(st.attempts);
                seconds += dt;
            }
        }
        attempts.sort_unstable();
        println!(
            "long_after {long_after:?}: {} searches, attempts min {} median {} max {}, {:.1} s in all",
            attempts.len(),
            attempts[0],
            attempts[attempts.len() / 2],
            attempts[attempts.len() - 1],
            seconds
        );
    }
    Ok(())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Err(e) = run(&args) {
        eprintln!("trlb_attempts: {e}");
        std::process::exit(2);
    }
}
