//! Micro-benchmarks of the hot kernels, on the published n = 50 pair 0 (D = 0.2, mobile):
//! a collision check against an arrangement, sampling one buffer pose, one TRLB goal
//! attempt, one STRAP expansion (successor generation with its buffer samples, plus the
//! heuristic of every child, which is what the search does per expanded state), and the
//! full lower bound (with the cycle packing and the perimeter balance term, which STRAP
//! computes once per expansion once it has a plan and ORLA* per deterministic child).
//!
//! `cargo bench -p planner --bench kernels`; under `cargo test` each runs once, as a check.

use criterion::{Criterion, criterion_group, criterion_main};
use planner::budget::Budget;
use planner::cost::ChildHeuristic;
use planner::instances;
use planner::rng::Rng;
use planner::strap::{Rules, StateView, successors};
use planner::trlb::{self, Query, SearchStats, TrlbConfig};
use planner::{Problem, RobotModel};
use std::hint::black_box;
use std::path::PathBuf;

fn pair(n: usize) -> Problem {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join(format!("../benchmarks/trlb-disks/D=0.2/n={n}"));
    instances::load_trlb_pair(
        &dir.join(format!("0_{n}_0.2.json")),
        &dir.join(format!("1_{n}_0.2.json")),
        RobotModel::Mobile,
    )
    .expect("published pair loads")
}

fn kernels(c: &mut Criterion) {
    let p = pair(50);
    let scene = *p.scene();
    let (start, goal) = (p.start(), p.goal());
    let n = start.len();

    c.bench_function("collision check: goal pose against n = 50", |b| {
        let mut k = 0;
        b.iter(|| {
            k = (k + 1) % n;
            let others = (0..n).filter(|&j| j != k).map(|j| start[j]);
            black_box(scene.free_among(black_box(goal[k]), others))
        })
    });

    c.bench_function("buffer sampling: one clear pose among n = 50", |b| {
        let mut rng = Rng::seed_from_u64(1);
        b.iter(|| {
            loop {
                let q = scene.sample(&mut rng);
                if scene.clear_among(q, start.iter().copied()) {
                    break black_box(q);
                }
            }
        })
    });

    c.bench_function("TRLB goal attempt, n = 50", |b| {
        let cfg = TrlbConfig::default();
        b.iter(|| {
            let mut rng = Rng::seed_from_u64(7);
            let q = Query {
                scene: &scene,
                from: start,
                target: goal,
                travel: None,
            };
            let plan = trlb::search(
                q,
                &cfg,
                &mut rng,
                &Budget::unlimited(),
                &mut SearchStats::default(),
            );
            black_box(plan.expect("solvable"))
        })
    });

    c.bench_function("STRAP expansion (successors + child h), n = 50", |b| {
        let cm = p.cost_model();
        let rules = Rules {
            no_repeat: true,
            buffer_to_buffer: true,
        };
        let mut rng = Rng::seed_from_u64(3);
        b.iter(|| {
            let state = StateView {
                arr: start,
                last_moved: None,
            };
            let acts = successors(&scene, state, goal, |_| None, n, rules, &mut rng);
            let child_h = ChildHeuristic::new(cm, start, goal, cm.transit_per_object(scene.radius));
            let hs: f64 = acts.iter().map(|a| child_h.child(a.object, a.place)).sum();
            black_box((acts.len(), hs))
        })
    });

    c.bench_function("lower bound (cycles, perimeter balance), n = 50", |b| {
        b.iter(|| black_box(p.lower_bound_from(p.robot().start, black_box(start))))
    });
}

criterion_group!(benches, kernels);
criterion_main!(benches);
