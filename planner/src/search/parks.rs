//! Buffer visits added and dropped (#33): the local search's moves that change a plan's
//! actions, not only their order. The order moves ([`super::reorder`]) and the windows keep
//! every action, and the refinement ([`super::refine`]) moves a buffer but never adds or
//! drops one, so a plan whose cheapest neighbour parks an object on the way (or no longer
//! needs to) stayed where it was. On Fig. 6's instances ORLA*'s cheaper plans were often
//! the same order with one object parked where the robot passes anyway.
//!
//! * **Park early**: an object's action `k` (`p -> g`) is split; the object is picked up
//!   where it is before some earlier action `i` (after its own previous action), put down
//!   at a buffer `b`, and carried from there to `g` at `k`.
//! * **Park late**: action `k` puts the object down at `b` instead, and a new action before
//!   some later action `j` (before its own next one) carries it on to `g`.
//! * **Unpark**: an object's two consecutive actions `p -> b` and `b -> q` become one,
//!   `p -> q`, where the first was or where the second was.
//!
//! A park's cost changes by a constant plus four travel terms of `b` (in from `p`, on to the
//! pick after the new put-down, in from the place before the new pick-up, out to `g`), the
//! same four the refinement weighs; by the triangle inequality no `b` does better than
//! the two straight legs, so that bound prices every park in O(1) and only those it lets
//! pay get a pose ([`super::poses`]: near those four points, and for the mobile robot
//! from the band along the edges). A park's pose is clear of every pose held while the
//! object is parked, so the plan stays feasible; every candidate is still replayed over the
//! stretch it changes, and `costed` has the last word, as in the order sweep. One move per
//! sweep, the best found ([`sweep`]).

use super::poses;
use super::reorder::{arrangements, replays, robot_before};
use crate::budget::Budget;
use crate::geometry::Point;
use crate::plan::Action;
use crate::problem::Problem;
use crate::rng::Rng;

/// Parks priced as paying that get a pose, per sweep at most, lowest bound first.
const TRIES: usize = 32;
/// Candidate poses drawn per park.
const DRAWS: usize = 16;

/// Where a park puts its new action, and the four points its pose's travel runs to.
#[derive(Clone, Copy, Debug)]
struct Park {
    /// The plan's cost change without the pose's four terms.
    base: f64,
    /// Picked from; the pick after the put-down; the place before the pick-up; the goal.
    p1: Point,
    p3: Point,
    p2: Point,
    p4: Point,
    /// The action split.
    k: usize,
    /// Early: the new pick-up goes before action `at`; late: the new carry goes there.
    early: bool,
    at: usize,
}

impl Park {
    /// The least this park can change the cost by, whatever its pose.
    fn bound(&self, cm: &crate::cost::CostModel) -> f64 {
        self.base + cm.tc(self.p1, self.p3) + cm.tc(self.p2, self.p4)
    }
}

/// One sweep of park and unpark moves over `actions` (cost `cost`), best improvement:
/// every unpark is costed; every park is priced by its bound, and parks get a pose in
/// order of their bounds (at most `TRIES`, and none whose bound cannot beat what a posed
/// one saves), then they are tried in order of what they save with their pose until
/// one replays and pays by `costed`; the cheapest of what the two kinds found is returned
/// when it beats `cost`. `costed` gives a candidate's cost (and may rewrite its stands),
/// `band` is the problem's band along the edges (asked for a mobile robot), `rng` draws
/// the park poses. Stops early when `budget` says so. One move per sweep: the
/// best, not the first in plan order, since one park can take the room another needs (a
/// cheap park of one object early in the plan had filled the corner where parking a later
/// one would have saved twenty times as much).
pub fn sweep(
    problem: &Problem,
    actions: &[Action],
    cost: f64,
    budget: &Budget,
    costed: &dyn Fn(Vec<Action>) -> Option<(Vec<Action>, f64)>,
    band: &poses::Band,
    rng: &mut Rng,
) -> Option<(Vec<Action>, f64)> {
    let eps = 1e-9 * cost.abs().max(1.0);
    let snapshots = arrangements(problem, actions);
    let len = actions.len();
    let mut best: Option<(Vec<Action>, f64)> = None;
    let below = |best: &Option<(Vec<Action>, f64)>| best.as_ref().map_or(cost - eps, |b| b.1);
    for k in 0..len {
        if budget.interrupted().is_some() {
            return best;
        }
        if let Some(found) = unpark(problem, actions, &snapshots, k, below(&best), costed) {
            best = Some(found);
        }
    }
    let cm = problem.cost_model();
    let mut parks: Vec<(f64, Park)> = (0..len)
        .flat_map(|k| parks_of(problem, actions, k))
        .map(|pk| (pk.bound(&cm), pk))
        .filter(|&(bound, _)| bound < -eps)
        .collect();
    parks.sort_by(|x, y| {
        x.0.total_cmp(&y.0)
            .then(x.1.k.cmp(&y.1.k))
            .then(x.1.at.cmp(&y.1.at))
    });
    let mut posed: Vec<(f64, Park, Point)> = Vec::new();
    // The most a posed park saves so far: a park whose bound does not beat it cannot.
    let mut most = -eps;
    for &(bound, pk) in parks.iter().take(TRIES) {
        if bound >= most {
            break;
        }
        if budget.interrupted().is_some() {
            return best;
        }
        if let Some((t, b)) = pose(problem, actions, &snapshots, pk, band, rng)
            && pk.base + t < -eps
        {
            most = most.min(pk.base + t);
            posed.push((pk.base + t, pk, b));
        }
    }
    posed.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (_, pk, b) in posed {
        let (c, from, to) = parked(actions, pk, b);
        // Before `from` and after `to` the plan does what it did.
        if !replays(problem, &mut snapshots[from].clone(), &c[from..to]) {
            continue;
        }
        if let Some((c_actions, cc)) = costed(c)
            && cc < below(&best)
        {
            best = Some((c_actions, cc));
            break;
        }
    }
    best
}

/// Every plan `actions` gives with one of its buffer visits dropped (an object's two
/// consecutive actions made one, where the first was and where the second was) that
/// replays, in plan order: the starts of a descent that can put another object in the
/// buffer instead, which no single move does when neither half pays alone.
pub fn unparked(problem: &Problem, actions: &[Action]) -> Vec<Vec<Action>> {
    let snapshots = arrangements(problem, actions);
    let mut out = Vec::new();
    for k in 0..actions.len() {
        let Some(m) = next_of(actions, k) else {
            continue;
        };
        let merged = Action::new(actions[k].object, actions[k].pick, actions[m].place);
        for at_first in [true, false] {
            let c = merge(actions, k, m, merged, at_first);
            if replays(problem, &mut snapshots[k].clone(), &c[k..m]) {
                out.push(c);
            }
        }
    }
    out
}

/// `a` with actions `k` and `m` replaced by `merged`, where `k` was or where `m` was.
fn merge(a: &[Action], k: usize, m: usize, merged: Action, at_first: bool) -> Vec<Action> {
    let mut c: Vec<Action> = a.to_vec();
    if at_first {
        c[k] = merged;
        c.remove(m);
    } else {
        c[m] = merged;
        c.remove(k);
    }
    c
}

/// The index of the next action after `k` that moves `a[k]`'s object, if any.
fn next_of(a: &[Action], k: usize) -> Option<usize> {
    (k + 1..a.len()).find(|&j| a[j].object == a[k].object)
}

/// The index of the last action before `k` that moves `a[k]`'s object, if any.
fn previous_of(a: &[Action], k: usize) -> Option<usize> {
    (0..k).rev().find(|&j| a[j].object == a[k].object)
}

/// Action `k` and its object's next one made one, where the first was or where the second
/// was: the first of the two that replays and costs below `below`.
fn unpark(
    problem: &Problem,
    a: &[Action],
    snapshots: &[Vec<Point>],
    k: usize,
    below: f64,
    costed: &dyn Fn(Vec<Action>) -> Option<(Vec<Action>, f64)>,
) -> Option<(Vec<Action>, f64)> {
    let m = next_of(a, k)?;
    let merged = Action::new(a[k].object, a[k].pick, a[m].place);
    for at_first in [true, false] {
        let c = merge(a, k, m, merged, at_first);
        // Before `k` and after the old `m` the plan is as it was.
        if !replays(problem, &mut snapshots[k].clone(), &c[k..m]) {
            continue;
        }
        if let Some((c_actions, cost)) = costed(c)
            && cost < below
        {
            return Some((c_actions, cost));
        }
    }
    None
}

/// Every park of action `k` (module docs): early, before each action after its object's
/// previous one; late, before each action up to its object's next one (or at the end).
fn parks_of(problem: &Problem, a: &[Action], k: usize) -> Vec<Park> {
    let cm = problem.cost_model();
    let mc = problem.manipulation_cost();
    let len = a.len();
    let (p, g) = (a[k].pick, a[k].place);
    let mut out = Vec::new();
    // Early, before action `i`: the robot comes to `p` from where it was and goes on to
    // `a[i]`, and comes back for the object after `a[k - 1]`.
    if k > 0 {
        let first = previous_of(a, k).map_or(0, |e| e + 1);
        let back = a[k - 1].place;
        for i in first..k {
            let x = robot_before(problem, a, i);
            let base = mc + cm.tc(x, p) - cm.tc(x, a[i].pick) - cm.tc(back, p) - cm.tc(p, g);
            out.push(Park {
                base,
                p1: p,
                p3: a[i].pick,
                p2: back,
                p4: g,
                k,
                early: true,
                at: i,
            });
        }
    }
    // Late, before action `j` (or at the end): the robot puts the object down and goes on to
    // `a[k + 1]`, and comes back for it after `a[j - 1]`.
    if k + 1 < len {
        let last = next_of(a, k).unwrap_or(len);
        for j in k + 2..=last {
            let x = a[j - 1].place;
            let on = a
                .get(j)
                .map_or(0.0, |y| cm.tc(g, y.pick) - cm.tc(x, y.pick));
            let base = mc - cm.tc(p, g) - cm.tc(g, a[k + 1].pick) + on;
            out.push(Park {
                base,
                p1: p,
                p3: a[k + 1].pick,
                p2: x,
                p4: g,
                k,
                early: false,
                at: j,
            });
        }
    }
    out
}

/// The cheapest pose found for park `pk` and its four terms: clear of every pose another
/// object holds while this one is parked (where they are at its end, and where those moved
/// in it were picked up), from draws near the four points and, for a mobile robot, `band`.
fn pose(
    problem: &Problem,
    a: &[Action],
    snapshots: &[Vec<Point>],
    pk: Park,
    band: &poses::Band,
    rng: &mut Rng,
) -> Option<(f64, Point)> {
    let cm = problem.cost_model();
    let scene = problem.scene();
    let (o, k) = (a[pk.k].object, pk.k);
    let (lo, hi) = if pk.early { (pk.at, k) } else { (k + 1, pk.at) };
    let mut obstacles: Vec<Point> = snapshots[hi]
        .iter()
        .enumerate()
        .filter(|&(j, _)| j != o)
        .map(|(_, q)| *q)
        .collect();
    obstacles.extend(a[lo..hi].iter().map(|x| x.pick));
    let valid =
        |q: Point| scene.within_margin(q) && scene.clear_among(q, obstacles.iter().copied());
    let anchors = [pk.p1, pk.p3, pk.p2, pk.p4];
    let sum = cm.travel_sum(&anchors);
    let terms = |q: Point| sum.at(q);
    let d = poses::Draw {
        anchors: &anchors,
        spread: 4.0 * scene.radius,
        step: 2.0 * scene.radius,
        draws: DRAWS,
        keep: 1,
    };
    let mut found = poses::near(d, &valid, &terms, &|_, _| true, rng)
        .first()
        .copied();
    if cm.walks_edges()
        && let Some(e) = band.cheapest(&valid, &sum)
        && found.is_none_or(|f| e.0 < f.0)
    {
        found = Some(e);
    }
    found
}

/// `a` with park `pk` made at pose `b`, and the stretch `from..to` of it that differs
/// from `a` (up to the carry on to the goal).
fn parked(a: &[Action], pk: Park, b: Point) -> (Vec<Action>, usize, usize) {
    let k = pk.k;
    let (o, p, g) = (a[k].object, a[k].pick, a[k].place);
    let (down, up) = (Action::new(o, p, b), Action::new(o, b, g));
    let mut c: Vec<Action> = Vec::with_capacity(a.len() + 1);
    if pk.early {
        c.extend_from_slice(&a[..pk.at]);
        c.push(down);
        c.extend_from_slice(&a[pk.at..k]);
        c.push(up);
        c.extend_from_slice(&a[k + 1..]);
        (c, pk.at, k + 2)
    } else {
        c.extend_from_slice(&a[..k]);
        c.push(down);
        c.extend_from_slice(&a[k + 1..pk.at]);
        c.push(up);
        c.extend_from_slice(&a[pk.at..]);
        (c, k, pk.at + 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::instances::test_support::{generated, plan_costed, trlb_plan, validated};
    use crate::problem::Instance;
    use crate::search::poses::Band;

    /// The plan validates and the validator's cost is `cost`.
    fn assert_valid(p: &Problem, actions: &[Action], cost: f64) {
        let v = validated(p, actions, cost);
        assert!((v - cost).abs() < 1e-6 * cost.max(1.0), "{v} != {cost}");
    }

    /// A park's price is exact: its base plus its pose's four terms is what the plan with
    /// the park costs more than the plan without it (both by the whole plan's cost), for
    /// poses anywhere; and the bound is never above it (the triangle inequality).
    #[test]
    fn a_parks_price_is_the_plans_cost_change_and_its_bound_never_exceeds_it() {
        let mut checked = 0;
        for robot in [crate::RobotModel::Stationary, crate::RobotModel::Mobile] {
            for seed in 0..6 {
                let p = generated(9, 0.3, robot, seed);
                let cm = p.cost_model();
                let start = p.robot().start;
                let a = trlb_plan(&p, seed);
                let c0 = cm.plan_cost(start, &a);
                let mut rng = Rng::seed_from_u64(seed);
                for k in 0..a.len() {
                    for pk in parks_of(&p, &a, k) {
                        let b = p.scene().sample(&mut rng);
                        let (c, _, _) = parked(&a, pk, b);
                        let change = cm.plan_cost(start, &c) - c0;
                        let priced = pk.base + cm.travel_sum(&[pk.p1, pk.p3, pk.p2, pk.p4]).at(b);
                        assert!(
                            (change - priced).abs() < 1e-6 * c0,
                            "{robot} {seed} {k}: {change} != {priced}"
                        );
                        assert!(pk.bound(&cm) <= priced + 1e-6 * c0);
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 100, "{checked}");
    }

    /// Whatever a sweep returns replays, validates, costs what it says and less than the
    /// plan it started from, and holds the same objects' moves: each action is one of the
    /// plan's, or half of one of them split at a buffer, or two of an object's consecutive
    /// ones made one. Descents (sweeps until none pays) on TRLB's plans find some parks.
    #[test]
    fn sweeps_return_valid_cheaper_plans_of_the_same_moves() {
        let mut improved = 0;
        for robot in [crate::RobotModel::Stationary, crate::RobotModel::Mobile] {
            for seed in 0..8 {
                let p = generated(12, 0.3, robot, seed);
                let cm = p.cost_model();
                let start = p.robot().start;
                let costed = plan_costed(&p);
                let mut a = trlb_plan(&p, seed);
                let mut c = cm.plan_cost(start, &a);
                let mut rng = Rng::seed_from_u64(seed);
                for _ in 0..20 {
                    let Some((b, cb)) = sweep(
                        &p,
                        &a,
                        c,
                        &Budget::unlimited(),
                        &costed,
                        &Band::new(p.scene()),
                        &mut rng,
                    ) else {
                        break;
                    };
                    assert!(cb < c, "{robot} {seed}: {cb} >= {c}");
                    assert!(super::super::reorder::feasible(&p, &b));
                    assert_valid(&p, &b, cb);
                    assert!(b.len().abs_diff(a.len()) == 1, "one move per sweep");
                    for x in &b {
                        let known = a.iter().any(|y| {
                            y.object == x.object
                                && (y == x
                                    || y.pick.same_place(x.pick)
                                    || y.place.same_place(x.place))
                        });
                        assert!(known, "{robot} {seed}: {x:?} from nowhere");
                    }
                    (a, c) = (b, cb);
                    improved += 1;
                }
            }
        }
        assert!(improved > 0, "no sweep ever paid");
    }

    /// Fig. 6, mobile, n = 5, seed 24: the plan that moves each object straight to its goal
    /// walks the whole perimeter twice; parking object 1 on the way (where ORLA*'s plan
    /// parks it) is much cheaper, and no order move finds it. The sweep parks object 1
    /// before object 3, at a pose no dearer than ORLA*'s buffer by more than 2%.
    #[test]
    fn a_sweep_parks_an_object_where_the_robot_passes() {
        let text = r#"{"table": {"width": 1000.0, "height": 1000.0},
            "radius": 112.83791670955127, "manipulation_cost": 1.0,
            "robot": {"model": "mobile", "start": [500.0, 0.0]},
            "start": [[656.3744639926845, 330.6302130915918], [205.52499563409305, 447.5262862423343],
                      [874.0220265820553, 480.50986741535996], [553.2429526185012, 727.8899432652502],
                      [135.21056376693502, 227.5288401430802]],
            "goal": [[264.4935960588235, 665.6416161660896], [495.5076768185189, 823.9924543071774],
                     [746.5296283999062, 697.5400566257615], [524.0539298292096, 584.0720629878927],
                     [591.9677113460853, 224.0892846220383]]}"#;
        let p = Problem::new(serde_json::from_str::<Instance>(text).unwrap()).unwrap();
        let cm = p.cost_model();
        let start = p.robot().start;
        let straight = |o: usize| Action::new(o, p.start()[o], p.goal()[o]);
        let direct = vec![
            straight(0),
            straight(3),
            straight(1),
            straight(4),
            straight(2),
        ];
        let c = cm.plan_cost(start, &direct);
        // The hand-made park at ORLA*'s buffer: the independent expectation.
        let b = Point::new(362.15086241013483, 869.3779650896519);
        let by_hand = vec![
            straight(0),
            Action::new(1, p.start()[1], b),
            straight(3),
            Action::new(1, b, p.goal()[1]),
            straight(4),
            straight(2),
        ];
        let c_hand = cm.plan_cost(start, &by_hand);
        assert!(super::super::reorder::feasible(&p, &by_hand) && c_hand < 0.9 * c);
        let costed = plan_costed(&p);
        let mut rng = Rng::seed_from_u64(0);
        let (got, cg) = sweep(
            &p,
            &direct,
            c,
            &Budget::unlimited(),
            &costed,
            &Band::new(p.scene()),
            &mut rng,
        )
        .expect("a park");
        assert_valid(&p, &got, cg);
        assert_eq!(got.len(), 6);
        assert_eq!(got.iter().filter(|a| a.object == 1).count(), 2, "{got:?}");
        assert!(cg <= 1.02 * c_hand, "{cg} > {c_hand}");
    }

    /// A needless buffer visit (the object's goal was free all along) is dropped: the plan
    /// has one action fewer and the object goes straight to its goal.
    #[test]
    fn a_needless_buffer_visit_is_dropped() {
        let text = r#"{"table": {"width": 1000, "height": 1000}, "radius": 40,
            "robot": {"model": "stationary", "start": [0, 0]}, "manipulation_cost": 1,
            "start": [[100, 100], [500, 500], [900, 900]],
            "goal": [[100, 300], [500, 700], [900, 700]]}"#;
        let p = Problem::new(serde_json::from_str::<Instance>(text).unwrap()).unwrap();
        let cm = p.cost_model();
        let start = p.robot().start;
        let b = Point::new(600.0, 200.0);
        let straight = |o: usize| Action::new(o, p.start()[o], p.goal()[o]);
        let detour = vec![
            Action::new(0, p.start()[0], b),
            straight(1),
            Action::new(0, b, p.goal()[0]),
            straight(2),
        ];
        let c = cm.plan_cost(start, &detour);
        let costed = plan_costed(&p);
        let mut rng = Rng::seed_from_u64(0);
        let (got, cg) = sweep(
            &p,
            &detour,
            c,
            &Budget::unlimited(),
            &costed,
            &Band::new(p.scene()),
            &mut rng,
        )
        .expect("an unpark");
        assert_valid(&p, &got, cg);
        assert_eq!(got.len(), 3);
        assert!(got.contains(&straight(0)), "{got:?}");
        // Both ways of dropping it replay here.
        assert_eq!(unparked(&p, &detour).len(), 2);
    }
}
