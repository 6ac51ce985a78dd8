//! Improvement at scale (#33, point 2's second half): exact search over windows of a plan.
//!
//! The local search over the order ([`crate::search::reorder`]) tries random moves and keeps
//! the first that pays; it stops at an order no single move improves. A window instead takes
//! `len` consecutive actions of a complete plan, fixes what lies outside them (the
//! arrangement before the window, the robot where the plan has it, and the action after
//! the window, whose pick the robot must reach next) and finds the cheapest order of those
//! actions by A*: the best order of the window, not a better one.
//!
//! * **State**: which of the window's actions are done (a bit set) and which was last (where
//!   the robot is). Which actions are done fixes where every object is, since each object's
//!   actions keep their order (a pick must be where its object is), so the arrangement is
//!   not stored.
//! * **Feasible**: an action is next when its object's earlier window actions are done and
//!   its place is clear of every other object where it then is (the strict `2R` rule, as
//!   [`reorder::feasible`]); objects outside the window do not move in it, and the plan's
//!   own order was feasible, so only the window's objects can block, which is precomputed
//!   per action and object as a mask over that object's poses.
//! * **Cost**: Eq. A.1 from the robot's pose before the window, the closing leg to the next
//!   action's pick counted when the last action is done: the plan's cost changes by exactly
//!   the difference between two window orders.
//! * **Heuristic**: the carry (`TC(pick, place) + MC`) of every action not done. Each step
//!   costs at least its own carry, so `h` never overestimates and is consistent; a popped
//!   state's `g` is optimal and the first complete state popped is the cheapest order.
//!   Open list: [`OpenList`] (ties to the larger `g`, then the earlier state).
//! * **Stands**: with a reach the window is ordered by the closest-edge costs, and the
//!   caller's costing (which chooses the stands) judges the whole plan.
//!
//! The contract: given a plan that replays from the problem's start
//! ([`reorder::feasible`]), the plan returned replays too, holds the same actions (only
//! their order inside the window changes), and costs strictly less by `costed`; it is a
//! pure function of its inputs.

use crate::budget::Budget;
use crate::geometry::Point;
use crate::hash::FastMap;
use crate::plan::Action;
use crate::problem::Problem;
use crate::search::{OpenList, reorder};

/// The most actions a window holds (the done set is a `u32`).
pub const MAX_LEN: usize = 20;

/// The window `actions[from .. from + len]` (cut at the plan's end, at most [`MAX_LEN`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Window {
    pub from: usize,
    pub len: usize,
}

/// What one window's search did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Searched {
    pub expansions: u64,
}

/// The plan with the window's actions in their cheapest order, and its cost by `costed`,
/// when that is feasible and strictly cheaper than `cost`; and what the search did.
pub fn improve(
    problem: &Problem,
    actions: &[Action],
    cost: f64,
    w: Window,
    budget: &Budget,
    costed: &dyn Fn(Vec<Action>) -> Option<(Vec<Action>, f64)>,
) -> (Option<(Vec<Action>, f64)>, Searched) {
    let end = (w.from + w.len.min(MAX_LEN)).min(actions.len());
    if end < w.from + 2 {
        return (None, Searched::default());
    }
    let inside = &actions[w.from..end];
    let robot = reorder::robot_before(problem, actions, w.from);
    let exit = actions.get(end).map(|a| a.pick);
    let mut before: Vec<Point> = problem.start().to_vec();
    for a in &actions[..w.from] {
        before[a.object] = a.place;
    }
    let search = WindowSearch::new(problem, inside, &before, robot, exit);
    let Some((order, searched)) = search.run(budget) else {
        return (None, Searched::default());
    };
    let mut candidate: Vec<Action> = actions[..w.from].to_vec();
    candidate.extend(order.iter().map(|&i| inside[i]));
    candidate.extend_from_slice(&actions[end..]);
    // Outside the window the plan is unchanged, and after it every object is where the
    // plan's own order leaves it, so the window's stretch is all there is to replay.
    if candidate == actions || !reorder::replays(problem, &mut before, &candidate[w.from..end]) {
        return (None, searched);
    }
    let better = costed(candidate).filter(|(_, c)| *c < cost - 1e-9 * cost.abs().max(1.0));
    (better, searched)
}

/// A window state: the done set and the last action done (the window's length for none).
type State = (u32, usize);

struct WindowSearch<'a> {
    problem: &'a Problem,
    inside: &'a [Action],
    robot: Point,
    exit: Option<Point>,
    /// Per action: the mask of the earlier actions of its object in the window.
    before_me: Vec<u32>,
    /// Per action: for each window object (by index into `chains`), the poses of that object
    /// (0 before the window, `t` after its `t`-th window action) its place overlaps.
    blocked_by: Vec<Vec<u32>>,
    /// Per window object: the mask of its actions.
    chains: Vec<u32>,
    /// Per action: its carry, `TC(pick, place) + MC`.
    carry: Vec<f64>,
}

impl<'a> WindowSearch<'a> {
    fn new(
        problem: &'a Problem,
        inside: &'a [Action],
        before: &[Point],
        robot: Point,
        exit: Option<Point>,
    ) -> Self {
        let scene = problem.scene();
        let cm = problem.cost_model();
        let mut objects: Vec<usize> = inside.iter().map(|a| a.object).collect();
        objects.sort_unstable();
        objects.dedup();
        let chains: Vec<u32> = objects
            .iter()
            .map(|&o| {
                inside
                    .iter()
                    .enumerate()
                    .filter(|(_, a)| a.object == o)
                    .fold(0, |m, (i, _)| m | (1 << i))
            })
            .collect();
        // Each object's poses through the window, in its chain's order.
        let poses: Vec<Vec<Point>> = objects
            .iter()
            .map(|&o| {
                std::iter::once(before[o])
                    .chain(inside.iter().filter(|a| a.object == o).map(|a| a.place))
                    .collect()
            })
            .collect();
        let before_me = inside
            .iter()
            .enumerate()
            .map(|(i, a)| {
                let same = objects.iter().position(|&o| o == a.object);
                same.map_or(0, |k| chains[k]) & ((1u32 << i) - 1)
            })
            .collect();
        let blocked_by = inside
            .iter()
            .map(|a| {
                objects
                    .iter()
                    .zip(&poses)
                    .map(|(&o, ps)| {
                        if o == a.object {
                            return 0;
                        }
                        ps.iter()
                            .enumerate()
                            .filter(|(_, p)| scene.overlaps(a.place, **p))
                            .fold(0, |m, (t, _)| m | (1 << t))
                    })
                    .collect()
            })
            .collect();
        let carry = inside
            .iter()
            .map(|a| cm.manipulation_cost + cm.tc(a.pick, a.place))
            .collect();
        Self {
            problem,
            inside,
            robot,
            exit,
            before_me,
            blocked_by,
            chains,
            carry,
        }
    }

    fn can_do(&self, done: u32, i: usize) -> bool {
        done & (1 << i) == 0
            && done & self.before_me[i] == self.before_me[i]
            && self
                .chains
                .iter()
                .zip(&self.blocked_by[i])
                .all(|(chain, blocked)| blocked & (1 << (done & chain).count_ones()) == 0)
    }

    /// A* from nothing done to everything done; the cheapest order (indices into the
    /// window) and the expansions, or `None` when the budget's deadline or cancel flag
    /// stops it first.
    fn run(&self, budget: &Budget) -> Option<(Vec<usize>, Searched)> {
        let cm = self.problem.cost_model();
        let k = self.inside.len();
        let all: u32 = (1 << k) - 1;
        // A state: (done, last), `last == k` for "none yet" (the robot before the window).
        let h = |done: u32| -> f64 {
            (0..k)
                .filter(|i| done & (1 << i) == 0)
                .map(|i| self.carry[i])
                .sum()
        };
        let mut best: FastMap<State, (f64, Option<State>)> = FastMap::default();
        let mut open: OpenList<State> = OpenList::default();
        best.insert((0, k), (0.0, None));
        open.push(h(0), 0.0, (0, k));
        let mut searched = Searched::default();
        while let Some(e) = open.pop() {
            let (done, last) = e.item;
            if best.get(&(done, last)).is_some_and(|(g, _)| *g < e.g) {
                continue;
            }
            if done == all {
                let mut order = Vec::with_capacity(k);
                let mut at = Some((done, last));
                while let Some((d, l)) = at {
                    if l < k {
                        order.push(l);
                    }
                    at = best.get(&(d, l)).and_then(|(_, parent)| *parent);
                }
                order.reverse();
                return Some((order, searched));
            }
            if searched.expansions % 256 == 0 && budget.interrupted().is_some() {
                return None;
            }
            searched.expansions += 1;
            let at = if last < k {
                self.inside[last].place
            } else {
                self.robot
            };
            for i in 0..k {
                if !self.can_do(done, i) {
                    continue;
                }
                let a = &self.inside[i];
                let next = done | (1 << i);
                let mut g = e.g + cm.action_cost(at, a.pick, a.place);
                if next == all {
                    g += self.exit.map_or(0.0, |p| cm.tc(a.place, p));
                }
                if best.get(&(next, i)).is_some_and(|(old, _)| *old <= g) {
                    continue;
                }
                best.insert((next, i), (g, Some((done, last))));
                open.push(g + h(next), g, (next, i));
            }
        }
        // The plan's own order is feasible, so a complete state is always reached.
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::RobotModel;
    use crate::instances::test_support::{generated, plan_costed as costed, trlb_plan, validated};
    use crate::problem::Instance;

    /// Every permutation of `items` (Heap's algorithm, iteratively).
    fn permutations(items: &[Action]) -> Vec<Vec<Action>> {
        let mut a = items.to_vec();
        let mut c = vec![0; a.len()];
        let mut out = vec![a.clone()];
        let mut i = 0;
        while i < a.len() {
            if c[i] < i {
                a.swap(if i % 2 == 0 { 0 } else { c[i] }, i);
                out.push(a.clone());
                c[i] += 1;
                i = 0;
            } else {
                c[i] = 0;
                i += 1;
            }
        }
        out
    }

    /// The cheapest feasible plan that reorders only `actions[from..from + len]`, found by
    /// trying every order: the independent expectation.
    fn brute(p: &Problem, actions: &[Action], from: usize, len: usize) -> f64 {
        let end = (from + len).min(actions.len());
        permutations(&actions[from..end])
            .into_iter()
            .map(|inner| {
                let mut cand = actions[..from].to_vec();
                cand.extend(inner);
                cand.extend_from_slice(&actions[end..]);
                cand
            })
            .filter(|cand| reorder::feasible(p, cand))
            .map(|cand| p.cost_model().plan_cost(p.robot().start, &cand))
            .fold(f64::INFINITY, f64::min)
    }

    #[test]
    fn a_window_finds_the_cheapest_order_every_order_tried_finds() {
        let (mut windows, mut improved) = (0, 0);
        for robot in [RobotModel::Stationary, RobotModel::Mobile] {
            for seed in 0..8 {
                let p = generated(7, 0.4, robot, seed);
                let plan = trlb_plan(&p, seed);
                let cost = p.cost_model().plan_cost(p.robot().start, &plan);
                let f = costed(&p);
                for len in [2, 4, 6] {
                    for from in 0..plan.len().saturating_sub(1) {
                        windows += 1;
                        let w = Window { from, len };
                        let best = brute(&p, &plan, from, len);
                        let (found, searched) =
                            improve(&p, &plan, cost, w, &Budget::unlimited(), &f);
                        assert!(searched.expansions > 0);
                        match found {
                            Some((actions, c)) => {
                                improved += 1;
                                assert!((c - best).abs() < 1e-6, "{robot} {seed} {w:?}");
                                assert!(c < cost);
                                assert!((validated(&p, &actions, c) - c).abs() < 1e-6);
                                assert_eq!(actions.len(), plan.len());
                                assert!(
                                    actions.iter().all(|x| plan.contains(x)),
                                    "the same actions"
                                );
                            }
                            None => assert!(best >= cost - 1e-6, "{robot} {seed} {w:?}"),
                        }
                    }
                }
            }
        }
        // The check above means something only if both branches ran.
        assert!(
            improved > 0 && improved < windows,
            "{improved} of {windows}"
        );
    }

    #[test]
    fn a_window_keeps_each_objects_actions_in_their_order_and_counts_the_closing_leg() {
        // A swap through a buffer: the only feasible order is the plan's.
        let p = Problem::new(
            serde_json::from_str::<Instance>(
                r#"{"table": {"width": 1000, "height": 1000}, "radius": 40,
                "robot": {"model": "stationary", "start": [500, 100]}, "manipulation_cost": 1,
                "start": [[300, 500], [700, 500], [100, 900], [900, 900]],
                "goal": [[700, 500], [300, 500], [150, 700], [850, 700]]}"#,
            )
            .unwrap(),
        )
        .unwrap();
        let (s, g) = (p.start(), p.goal());
        let park = Point::new(500.0, 300.0);
        let swap = vec![
            Action::new(0, s[0], park),
            Action::new(1, s[1], g[1]),
            Action::new(0, park, g[0]),
        ];
        let f = costed(&p);
        let b = Budget::unlimited();
        let cost = p.cost_model().plan_cost(p.robot().start, &swap);
        let (found, searched) = improve(&p, &swap, cost, Window { from: 0, len: 3 }, &b, &f);
        assert!(found.is_none() && searched.expansions >= 3);
        // Objects 2 (left) and 3 (right) after the swap, then an action that picks on the
        // left: of the window's two orders one is cheaper with the closing leg counted, so
        // exactly one of the two plans improves, to what every order tried says.
        let tail = Action::new(1, g[1], Point::new(100.0, 500.0));
        let mut improved = 0;
        for order in [[2usize, 3], [3, 2]] {
            let mut plan = swap.clone();
            plan.extend(order.iter().map(|&k| Action::new(k, s[k], g[k])));
            plan.push(tail);
            let cost = p.cost_model().plan_cost(p.robot().start, &plan);
            let best = brute(&p, &plan, 3, 2);
            let (found, _) = improve(&p, &plan, cost, Window { from: 3, len: 2 }, &b, &f);
            match found {
                Some((_, c)) => {
                    improved += 1;
                    assert!((c - best).abs() < 1e-6 && c < cost);
                }
                None => assert!(best >= cost - 1e-6),
            }
        }
        assert_eq!(improved, 1);
    }
}
