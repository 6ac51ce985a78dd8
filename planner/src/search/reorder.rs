//! Improvement at scale (#33): a local search over a plan's action order. A move takes a
//! block of one to three consecutive actions out of the order and puts it back elsewhere
//! (insertion and Or-opt), or reverses a stretch of actions (2-opt); it is kept when the
//! new order is feasible and costs strictly less, so no pass raises a cost (first
//! improvement, moves drawn at random from the pass's own generator).
//!
//! Feasible is the validator's rule, replayed: every pick is where its object then is (so a
//! move can never put an object's actions out of their order), and every place is clear of
//! every other object then on the table (the strict `2R` rule, which the validator's
//! tolerance only widens). The poses stay what the plan chose; a buffer a new order makes
//! dear is the refinement's to move ([`super::refine`], which STRAP runs on each improvement
//! it keeps).

use crate::budget::Budget;
use crate::geometry::Point;
use crate::plan::Action;
use crate::problem::Problem;
use crate::rng::Rng;

/// Longest block an Or-opt move carries.
const MAX_BLOCK: usize = 3;

/// Does `actions` replay from the problem's start: each pick where its object is, each place
/// clear of every other object (the strict `2R` rule)?
pub fn feasible(problem: &Problem, actions: &[Action]) -> bool {
    replays(problem, &mut problem.start().to_vec(), actions)
}

/// Does `actions` replay from arrangement `cur` (which it leaves where the replay stopped)?
pub fn replays(problem: &Problem, cur: &mut [Point], actions: &[Action]) -> bool {
    let scene = problem.scene();
    for a in actions {
        if a.object >= cur.len() || !cur[a.object].same_place(a.pick) {
            return false;
        }
        if cur
            .iter()
            .enumerate()
            .any(|(j, q)| j != a.object && scene.overlaps(a.place, *q))
        {
            return false;
        }
        cur[a.object] = a.place;
    }
    true
}

/// One pass: `tries` random moves from `actions` (cost `cost`, by `costed`, which gives a
/// candidate order's cost and may rewrite its stands, or `None` when it has none), each kept
/// when feasible and cheaper. Returns the best order found and its cost when it beats `cost`.
pub fn pass(
    problem: &Problem,
    actions: &[Action],
    cost: f64,
    tries: usize,
    costed: &dyn Fn(Vec<Action>) -> Option<(Vec<Action>, f64)>,
    rng: &mut Rng,
) -> Option<(Vec<Action>, f64)> {
    let len = actions.len();
    if len < 2 {
        return None;
    }
    let (mut best, mut best_cost) = (actions.to_vec(), cost);
    let mut improved = false;
    for _ in 0..tries {
        let Some(candidate) = moved(&best, rng) else {
            continue;
        };
        if !feasible(problem, &candidate) {
            continue;
        }
        if let Some((c_actions, c)) = costed(candidate)
            && c < best_cost - 1e-9 * best_cost.abs().max(1.0)
        {
            (best, best_cost) = (c_actions, c);
            improved = true;
        }
    }
    improved.then_some((best, best_cost))
}

/// Improving moves tried per block at most, cheapest first: in a dense scene most of them
/// do not replay, and each check is a replay.
const SWEEP_TRIES: usize = 16;

/// One sweep of best-improvement block moves: for each block of one to `MAX_BLOCK`
/// consecutive actions, in plan order, every other place it could go is priced in O(1) by
/// the change in travel (the legs cut and the legs made, by the problem's travel, from its
/// robot start), and the cheapest moves (at most `SWEEP_TRIES`) are tried in order of
/// that change until one is feasible and cheaper by `costed` (which has the last word:
/// with a reach it chooses the stands, which the travel only estimates). A move changes
/// only the stretch between the block's old and new places, so only that stretch is
/// replayed, from the arrangement the plan has there. The random pass ([`pass`]) samples a
/// few of these moves; this one prices all of them. Stops early when `budget`'s deadline
/// or cancel flag says so. Returns the best order found and its cost when it beats `cost`.
pub fn sweep(
    problem: &Problem,
    actions: &[Action],
    cost: f64,
    budget: &Budget,
    costed: &dyn Fn(Vec<Action>) -> Option<(Vec<Action>, f64)>,
) -> Option<(Vec<Action>, f64)> {
    let (mut best, mut best_cost) = (actions.to_vec(), cost);
    let mut improved = false;
    let eps = 1e-9 * cost.abs().max(1.0);
    let mut snapshots = arrangements(problem, &best);
    // Moves keep the plan's length.
    let len = best.len();
    let mut from = 0;
    while from < len && budget.interrupted().is_none() {
        for block in (1..=MAX_BLOCK).take_while(|b| from + b <= len) {
            let moved = block_move(
                problem,
                &best,
                &snapshots,
                (from, block),
                (best_cost, eps),
                costed,
            );
            if let Some(found) = moved {
                (best, best_cost) = found;
                snapshots = arrangements(problem, &best);
                improved = true;
            }
        }
        from += 1;
    }
    improved.then_some((best, best_cost))
}

/// The sweep's step for the block `a[from..from + block]`: its cheapest moves by the change
/// in travel (at most [`SWEEP_TRIES`] of those that pay), tried in that order; the first
/// that replays (from `snapshots`, the arrangement before each action of `a`) and costs
/// less than `cost - eps` by `costed`; a move pays when it saves more than `eps`.
fn block_move(
    problem: &Problem,
    a: &[Action],
    snapshots: &[Vec<Point>],
    (from, block): (usize, usize),
    (cost, eps): (f64, f64),
    costed: &dyn Fn(Vec<Action>) -> Option<(Vec<Action>, f64)>,
) -> Option<(Vec<Action>, f64)> {
    let cm = problem.cost_model();
    let start = problem.robot().start;
    let len = a.len();
    let (first, last) = (a[from].pick, a[from + block - 1].place);
    let after = from + block;
    let came_from = robot_before(problem, a, from);
    // Taking the block out: its two legs go, the gap is bridged.
    let cut = cm.tc(came_from, first)
        + if after < len {
            cm.tc(last, a[after].pick) - cm.tc(came_from, a[after].pick)
        } else {
            0.0
        };
    // Putting it back between `rest[to - 1]` and `rest[to]` of the rest.
    let mut rest: Vec<Action> = a[..from].to_vec();
    rest.extend_from_slice(&a[after..]);
    let mut moves: Vec<(f64, usize)> = (0..=rest.len())
        .filter(|&to| to != from)
        .map(|to| {
            let x = if to == 0 { start } else { rest[to - 1].place };
            let made = cm.tc(x, first)
                + rest
                    .get(to)
                    .map_or(0.0, |y| cm.tc(last, y.pick) - cm.tc(x, y.pick));
            (made - cut, to)
        })
        .filter(|&(d, _)| d < -eps)
        .collect();
    moves.sort_by(|p, q| p.0.total_cmp(&q.0).then(p.1.cmp(&q.1)));
    for &(_, to) in moves.iter().take(SWEEP_TRIES) {
        let mut candidate = rest[..to].to_vec();
        candidate.extend_from_slice(&a[from..after]);
        candidate.extend_from_slice(&rest[to..]);
        // Before `lo` and from `hi` on the same actions are done as in the plan.
        let (lo, hi) = (from.min(to), from.max(to) + block);
        if !replays(problem, &mut snapshots[lo].clone(), &candidate[lo..hi]) {
            continue;
        }
        if let Some((c_actions, c)) = costed(candidate)
            && c < cost - eps
        {
            return Some((c_actions, c));
        }
    }
    None
}

/// Where the robot comes from before action `i` of `actions`: the previous place, or the
/// problem's robot start for the first.
pub fn robot_before(problem: &Problem, actions: &[Action], i: usize) -> Point {
    match i {
        0 => problem.robot().start,
        i => actions[i - 1].place,
    }
}

/// The arrangement before each action of `actions` and after the last.
pub fn arrangements(problem: &Problem, actions: &[Action]) -> Vec<Vec<Point>> {
    let mut cur = problem.start().to_vec();
    let mut out = Vec::with_capacity(actions.len() + 1);
    out.push(cur.clone());
    for a in actions {
        if let Some(p) = cur.get_mut(a.object) {
            *p = a.place;
        }
        out.push(cur.clone());
    }
    out
}

/// A kick for an iterated local search: `moves` random feasible moves of [`pass`]'s kinds,
/// taken whatever they cost, so that the sweeps after it start from another order.
pub fn kick(problem: &Problem, actions: &[Action], moves: usize, rng: &mut Rng) -> Vec<Action> {
    let mut out = actions.to_vec();
    if out.len() < 2 {
        return out;
    }
    let mut done = 0;
    for _ in 0..moves * 8 {
        if done == moves {
            break;
        }
        if let Some(c) = moved(&out, rng)
            && feasible(problem, &c)
        {
            out = c;
            done += 1;
        }
    }
    out
}

/// A random neighbour of `actions`: an Or-opt move (a block of 1 to [`MAX_BLOCK`] actions to
/// another place) two times in three, else a 2-opt reversal of a stretch; `None` when the
/// draw is no change.
fn moved(actions: &[Action], rng: &mut Rng) -> Option<Vec<Action>> {
    let len = actions.len();
    if rng.below(3) < 2 {
        let block = 1 + rng.below(MAX_BLOCK.min(len - 1));
        let from = rng.below(len - block + 1);
        let mut rest: Vec<Action> = actions[..from].to_vec();
        rest.extend_from_slice(&actions[from + block..]);
        let to = rng.below(rest.len() + 1);
        if to == from {
            return None;
        }
        let mut out = rest[..to].to_vec();
        out.extend_from_slice(&actions[from..from + block]);
        out.extend_from_slice(&rest[to..]);
        Some(out)
    } else {
        let i = rng.below(len - 1);
        let j = i + 1 + rng.below(len - i - 1);
        let mut out = actions.to_vec();
        out[i..=j].reverse();
        Some(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instances::test_support::plan_costed;
    use crate::problem::Instance;

    /// Three objects on a line, each to be shifted one way; the order given is the dearest
    /// for a stationary robot that ends each action where it places.
    fn problem() -> Problem {
        let text = r#"{"table": {"width": 1000, "height": 1000}, "radius": 40,
            "robot": {"model": "stationary", "start": [0, 0]}, "manipulation_cost": 1,
            "start": [[100, 100], [500, 500], [900, 900]],
            "goal": [[100, 300], [500, 700], [900, 700]]}"#;
        Problem::new(serde_json::from_str::<Instance>(text).unwrap()).unwrap()
    }

    fn order(p: &Problem, objects: &[usize]) -> Vec<Action> {
        objects
            .iter()
            .map(|&k| Action::new(k, p.start()[k], p.goal()[k]))
            .collect()
    }

    #[test]
    fn a_pass_finds_a_cheaper_feasible_order_and_never_a_dearer_one() {
        let p = problem();
        let cm = p.cost_model();
        let start = p.robot().start;
        let costed = plan_costed(&p);
        let bad = order(&p, &[2, 0, 1]);
        let c0 = cm.plan_cost(start, &bad);
        let mut rng = Rng::seed_from_u64(1);
        let (better, c) = pass(&p, &bad, c0, 60, &costed, &mut rng).expect("an improvement");
        assert!(c < c0 && feasible(&p, &better));
        assert!((cm.plan_cost(start, &better) - c).abs() < 1e-9);
        // From the cheapest order of all six, nothing is cheaper.
        let best = [
            [0, 1, 2],
            [0, 2, 1],
            [1, 0, 2],
            [1, 2, 0],
            [2, 0, 1],
            [2, 1, 0],
        ]
        .iter()
        .map(|o| order(&p, o))
        .min_by(|a, b| cm.plan_cost(start, a).total_cmp(&cm.plan_cost(start, b)))
        .unwrap();
        let cb = cm.plan_cost(start, &best);
        assert!(pass(&p, &best, cb, 200, &costed, &mut rng).is_none());
    }

    /// Every plan one block move (1 to `MAX_BLOCK` actions to another place) away.
    fn block_moves(actions: &[Action]) -> Vec<Vec<Action>> {
        let len = actions.len();
        let mut out = Vec::new();
        for block in 1..=MAX_BLOCK.min(len) {
            for from in 0..=len - block {
                let mut rest = actions[..from].to_vec();
                rest.extend_from_slice(&actions[from + block..]);
                for to in (0..=rest.len()).filter(|&to| to != from) {
                    let mut c = rest[..to].to_vec();
                    c.extend_from_slice(&actions[from..from + block]);
                    c.extend_from_slice(&rest[to..]);
                    out.push(c);
                }
            }
        }
        out
    }

    /// The sweep finds an improvement exactly when some single feasible block move is one
    /// (every move tried by brute force is the independent expectation; the plans here are
    /// short enough that `SWEEP_TRIES` never cuts a block's moves), and what it returns
    /// replays, holds the same actions, validates and costs what it says.
    #[test]
    fn the_sweep_improves_exactly_when_some_block_move_does() {
        use crate::instances::test_support::{generated, trlb_plan, validated};
        let (mut some, mut none) = (0, 0);
        for robot in [crate::RobotModel::Stationary, crate::RobotModel::Mobile] {
            for seed in 0..10 {
                let p = generated(9, 0.35, robot, seed);
                let cm = p.cost_model();
                let start = p.robot().start;
                let costed = plan_costed(&p);
                let plan = trlb_plan(&p, seed);
                // TRLB's plan, and that plan kicked (orders a sweep has more to do on).
                let mut rng = Rng::seed_from_u64(seed);
                let kicked = kick(&p, &plan, 3, &mut rng);
                assert!(feasible(&p, &kicked));
                assert_eq!(kicked.len(), plan.len());
                assert!(kicked.iter().all(|a| plan.contains(a)));
                for actions in [plan.clone(), kicked] {
                    assert!(
                        actions.len() <= SWEEP_TRIES,
                        "the cap could cut: {}",
                        actions.len()
                    );
                    let cost = cm.plan_cost(start, &actions);
                    let best_move = block_moves(&actions)
                        .into_iter()
                        .filter(|c| feasible(&p, c))
                        .map(|c| cm.plan_cost(start, &c))
                        .fold(f64::INFINITY, f64::min);
                    match sweep(&p, &actions, cost, &Budget::unlimited(), &costed) {
                        Some((better, c)) => {
                            some += 1;
                            assert!(best_move < cost - 1e-9, "{robot} {seed}");
                            assert!(c < cost && feasible(&p, &better));
                            assert!(better.iter().all(|a| actions.contains(a)));
                            assert!((validated(&p, &better, c) - c).abs() < 1e-6);
                        }
                        None => {
                            none += 1;
                            assert!(
                                best_move >= cost - 1e-6,
                                "{robot} {seed}: {best_move} < {cost}"
                            );
                        }
                    }
                }
            }
        }
        assert!(some > 0 && none > 0, "{some} improved, {none} not");
    }

    #[test]
    fn an_order_that_breaks_an_objects_chain_or_collides_is_not_feasible() {
        let p = problem();
        // Object 0 to a buffer, then to its goal: swapped, the second pick is not where the
        // object is.
        let buffer = Point::new(300.0, 100.0);
        let chain = vec![
            Action::new(0, p.start()[0], buffer),
            Action::new(0, buffer, p.goal()[0]),
        ];
        assert!(feasible(&p, &chain));
        assert!(!feasible(&p, &[chain[1], chain[0]]));
        // Object 1 placed onto object 2's start while 2 is still there.
        let onto = vec![Action::new(1, p.start()[1], Point::new(900.0, 860.0))];
        assert!(!feasible(&p, &onto));
    }
}
