//! STRAP against TRLB on the published D = 0.2 files.
//!
//! `cargo run --release -p planner --example strap_bench [-- BUDGET_S [N_MAX]]` (defaults
//! 10 s and 60) runs STRAP (seed 0) on the pairs (2t, 2t+1), t = 0..9, for n = 10..N_MAX and
//! both robot models, on two worker threads, and prints a Markdown table: success, time to
//! first plan, mean cost relative to TRLB (same seed), mean cost over the lower bound
//! (Eq. A.2 from the start), and the mean best cost at 0.1 s, 1 s and the end of the budget
//! relative to TRLB. Every plan is validated. Costs at 0.1 s and 1 s come from the anytime
//! trace (search-time plans, before refinement); the final cost is after refinement.

use planner::instances;
use planner::strap::Strap;
use planner::trlb::Trlb;
use planner::validate::validate;
use planner::{Budget, Outcome, Planner, Problem, RobotModel};
use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Duration;

struct Row {
    n: usize,
    robot: RobotModel,
    solved: bool,
    first_ms: f64,
    vs_trlb: f64,
    over_lb: f64,
    at: [f64; 3],
}

fn run(p: &Problem, n: usize, robot: RobotModel, budget_s: f64) -> Row {
    let trlb = Trlb::default()
        .solve(p, &Budget::timeout(Duration::from_secs(10)))
        .unwrap()
        .into_plan()
        .expect("TRLB solves the D = 0.2 files");
    validate(p, &trlb).expect("valid TRLB plan");
    let mut trace = Vec::new();
    let out = Strap::default()
        .solve_with(
            p,
            &Budget::timeout(Duration::from_secs_f64(budget_s)),
            &mut |imp| trace.push((imp.elapsed.as_secs_f64(), imp.cost)),
        )
        .unwrap();
    let lb = p
        .cost_model()
        .heuristic(p.robot().start, p.start(), p.goal());
    let Outcome::Solved(plan) = out else {
        return Row {
            n,
            robot,
            solved: false,
            first_ms: f64::NAN,
            vs_trlb: f64::NAN,
            over_lb: f64::NAN,
            at: [f64::NAN; 3],
        };
    };
    validate(p, &plan).expect("valid STRAP plan");
    let cost_at = |t: f64| {
        trace
            .iter()
            .rev()
            .find(|(e, _)| *e <= t)
            .map(|(_, c)| *c)
            .unwrap_or(f64::NAN)
            / trlb.cost
    };
    Row {
        n,
        robot,
        solved: true,
        first_ms: trace[0].0 * 1e3,
        vs_trlb: plan.cost / trlb.cost,
        over_lb: plan.cost / lb,
        at: [cost_at(0.1), cost_at(1.0), plan.cost / trlb.cost],
    }
}

fn mean(v: impl Iterator<Item = f64>) -> f64 {
    let (s, c) = v.fold((0.0, 0usize), |(s, c), x| (s + x, c + 1));
    s / c.max(1) as f64
}

fn main() {
    let mut args = std::env::args().skip(1);
    let budget_s: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(10.0);
    let n_max: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(60);
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../benchmarks/trlb-disks/D=0.2");
    let mut jobs = Vec::new();
    for n in (10..=n_max).step_by(10) {
        for robot in [RobotModel::Stationary, RobotModel::Mobile] {
            for t in 0..10 {
                jobs.push((n, robot, t));
            }
        }
    }
    let jobs = Mutex::new(jobs.into_iter());
    let rows = Mutex::new(Vec::new());
    std::thread::scope(|sc| {
        for _ in 0..2 {
            sc.spawn(|| {
                loop {
                    let Some((n, robot, t)) = jobs.lock().unwrap().next() else {
                        break;
                    };
                    let d = dir.join(format!("n={n}"));
                    let p = instances::load_trlb_pair(
                        &d.join(format!("{}_{n}_0.2.json", 2 * t)),
                        &d.join(format!("{}_{n}_0.2.json", 2 * t + 1)),
                        robot,
                    )
                    .expect("benchmark file");
                    let r = run(&p, n, robot, budget_s);
                    eprintln!(
                        "n={n} {robot} pair {t}: {:.3} of TRLB, {:.3} over LB",
                        r.vs_trlb, r.over_lb
                    );
                    rows.lock().unwrap().push(r);
                }
            });
        }
    });
    let rows = rows.into_inner().unwrap();
    println!("Budget {budget_s} s per run, STRAP seed 0, TRLB seed 0, 10 pairs per row.\n");
    println!(
        "| n | robot | solved | mean first plan ms | max first plan ms | cost / TRLB | cost / LB | @0.1 s / TRLB | @1 s / TRLB | @end / TRLB |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for n in (10..=n_max).step_by(10) {
        for robot in [RobotModel::Stationary, RobotModel::Mobile] {
            let sel: Vec<&Row> = rows
                .iter()
                .filter(|r| r.n == n && r.robot == robot)
                .collect();
            let ok: Vec<&&Row> = sel.iter().filter(|r| r.solved).collect();
            let max_first = ok.iter().map(|r| r.first_ms).fold(0.0, f64::max);
            println!(
                "| {n} | {robot} | {}/{} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} | {:.3} |",
                ok.len(),
                sel.len(),
                mean(ok.iter().map(|r| r.first_ms)),
                max_first,
                mean(ok.iter().map(|r| r.vs_trlb)),
                mean(ok.iter().map(|r| r.over_lb)),
                mean(ok.iter().map(|r| r.at[0])),
                mean(ok.iter().map(|r| r.at[1])),
                mean(ok.iter().map(|r| r.at[2])),
            );
        }
    }
}
