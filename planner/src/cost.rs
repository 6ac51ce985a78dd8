//! Travel and plan costs (the paper's section IV-A).
//!
//! * Stationary robot: `TC(p, q)` is the end effector's Euclidean distance.
//! * Mobile robot: the base walks to the edge point closest to each pick/place location;
//!   `TC(p, q)` is the walk along the table's edge between the two edge points, the shorter
//!   way round.
//!
//! Both are metrics (symmetric, triangle inequality), which is what makes Eq. A.2 a lower
//! bound: each object not at goal needs at least `TC(p_i, g_i)` of carrying, and the robot
//! must first reach some object. New travel models (say a reach-aware base that can serve
//! several points from one stop) implement [`TravelCost`] and slot in as a new variant.

use crate::geometry::Point;
use crate::plan::Action;
use crate::scene::Table;
use rearrange_types::RobotModel;

/// A travel metric between two table points.
pub trait TravelCost {
    /// Travel cost from `a` to `b`; a metric.
    fn travel(&self, a: Point, b: Point) -> f64;
}

/// Euclidean end-effector travel.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Euclidean;

impl TravelCost for Euclidean {
    fn travel(&self, a: Point, b: Point) -> f64 {
        a.dist(b)
    }
}

/// Travel of a base that walks the perimeter of the table.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EdgeWalk {
    pub table: Table,
}

impl EdgeWalk {
    /// The edge point closest to `p`, by the one closest-edge rule
    /// ([`Table::closest_edge`]: clamped first, ties bottom, right, top, left).
    pub fn edge_point(&self, p: Point) -> Point {
        self.edge_point_and_arc(p).0
    }

    /// The closest edge point and its arc length along the perimeter, counter-clockwise from
    /// the corner (0, 0).
    pub fn edge_point_and_arc(&self, p: Point) -> (Point, f64) {
        let e = self.table.closest_edge(p);
        (e.point, e.arc)
    }

    /// Arc length along the perimeter of `p`'s edge point.
    #[inline]
    pub fn arc(&self, p: Point) -> f64 {
        self.table.arc(p)
    }
}

impl EdgeWalk {
    /// The perimeter balance bound: a lower bound on the walking of every plan from `robot`
    /// and `current` that is not the carrying of an object not at goal.
    ///
    /// The argument. Lift the base's walk onto the real line (each leg the shorter way, so
    /// its length is its cost) and count, at each perimeter point `x`, the legs crossing it
    /// counter-clockwise minus clockwise. For the whole walk that is `R(x) = M + [x in the
    /// counter-clockwise arc from the start to the final stop]`, `M` its winding number. For
    /// an object `k` not at goal, its carries form one walk from its edge point `a_k` to
    /// its goal's `b_k` (it rests between them where the last carry left it), so they count
    /// `c_k(x) = m_k + [x in the counter-clockwise arc a_k -> b_k]` for some integer `m_k`.
    /// Every other leg (the approach, the transits, any carry of an object already at goal)
    /// then counts `R(x) - sum_k c_k(x)` in all, so together they cover `x` at least
    /// `|R(x) - sum_k c_k(x)|` times, and their length is at least its integral over the
    /// perimeter. The integers `M` and `m_k` enter only as one constant, so the bound
    /// minimises over that constant (a weighted median of the count) and over the final stop,
    /// which is the goal of the last object moved: some object's goal. The carries
    /// themselves are not counted here (Eq. A.2 counts them), so the two add up; the approach
    /// term of Eq. A.2 bounds the same legs and the larger of the two is kept.
    ///
    /// Computed in one sweep: the perimeter is cut at every arc end, start and candidate
    /// final stop into pieces with the objects' count on each; the candidates are taken
    /// counter-clockwise from the start, so the robot's arc only grows, each piece joining
    /// it once (its count up by one). Two Fenwick trees over the counts (which lie within
    /// `-l ..= 1` for `l` objects not at goal) hold the length and the length-weighted count
    /// at each count, so every candidate's weighted median and integral take O(log l):
    /// O((n + l) log (n + l)) in all, `n` for the candidates, which are every object's goal.
    /// The searches call it once per expansion (STRAP, with an incumbent) or per
    /// deterministic child (ORLA*).
    pub fn balance_bound(&self, robot: Point, current: &[Point], goal: &[Point]) -> f64 {
        let perimeter = self.table.perimeter();
        // A position on the perimeter, in [0, perimeter).
        let wrap = |x: f64| if x >= perimeter { x - perimeter } else { x };
        // The objects' arcs as -1/+1 steps at their ends (an arc through 0 also steps at 0).
        let mut steps: Vec<(f64, i64)> = Vec::new();
        let mut l = 0i64;
        for (p, g) in current.iter().zip(goal) {
            if !p.same_place(*g) {
                l += 1;
                let (from, to) = (wrap(self.arc(*p)), wrap(self.arc(*g)));
                steps.push((from, -1));
                steps.push((to, 1));
                if to < from {
                    steps.push((0.0, -1));
                }
            }
        }
        if steps.is_empty() {
            return 0.0;
        }
        let s0 = wrap(self.arc(robot));
        let stops: Vec<f64> = goal.iter().map(|g| wrap(self.arc(*g))).collect();
        // The cuts, and the objects' count on each piece [cuts[i], cuts[i + 1]) (the last
        // piece ends at `perimeter`).
        let mut cuts: Vec<f64> = steps.iter().map(|s| s.0).collect();
        cuts.extend_from_slice(&stops);
        cuts.push(s0);
        cuts.push(0.0);
        cuts.sort_by(f64::total_cmp);
        cuts.dedup();
        steps.sort_by(|a, b| a.0.total_cmp(&b.0));
        let m = cuts.len();
        let mut count = Vec::with_capacity(m);
        let mut len = Vec::with_capacity(m);
        let (mut c, mut k) = (0i64, 0);
        for i in 0..m {
            while k < steps.len() && steps[k].0 <= cuts[i] {
                c += steps[k].1;
                k += 1;
            }
            count.push(c);
            len.push(if i + 1 < m { cuts[i + 1] } else { perimeter } - cuts[i]);
        }
        let index = |x: f64| cuts.partition_point(|&y| y < x);
        // Counts -l ..= 1 as buckets 0 ..= l + 1.
        let mut by_len = Fenwick::new((l + 2) as usize);
        let mut by_moment = Fenwick::new((l + 2) as usize);
        let bucket = |c: i64| (c + l) as usize;
        for i in 0..m {
            by_len.add(bucket(count[i]), len[i]);
            by_moment.add(bucket(count[i]), len[i] * count[i] as f64);
        }
        // Candidates by their counter-clockwise distance (in pieces) from the start.
        let i0 = index(s0);
        let mut ahead: Vec<usize> = stops.iter().map(|&x| (index(x) + m - i0) % m).collect();
        ahead.sort_unstable();
        ahead.dedup();
        let mut best = f64::INFINITY;
        let mut covered = 0;
        for &t in &ahead {
            while covered < t {
                let i = (i0 + covered) % m;
                by_len.add(bucket(count[i]), -len[i]);
                by_moment.add(bucket(count[i]), -len[i] * count[i] as f64);
                count[i] += 1;
                by_len.add(bucket(count[i]), len[i]);
                by_moment.add(bucket(count[i]), len[i] * count[i] as f64);
                covered += 1;
            }
            // min over the constant K of the integral of |count + K|: K = -(weighted median).
            let b = by_len.first_reaching(perimeter / 2.0);
            let median = b as i64 - l;
            let (below_len, below_moment) = (by_len.prefix(b), by_moment.prefix(b));
            let (all_len, all_moment) = (
                by_len.prefix(l as usize + 1),
                by_moment.prefix(l as usize + 1),
            );
            let walk = (median as f64 * below_len - below_moment)
                + ((all_moment - below_moment) - median as f64 * (all_len - below_len));
            best = best.min(walk.max(0.0));
        }
        best
    }
}

/// A Fenwick (binary indexed) tree of sums over buckets `0..size`.
struct Fenwick {
    tree: Vec<f64>,
}

impl Fenwick {
    fn new(size: usize) -> Self {
        Self {
            tree: vec![0.0; size + 1],
        }
    }

    fn add(&mut self, bucket: usize, v: f64) {
        let mut i = bucket + 1;
        while i < self.tree.len() {
            self.tree[i] += v;
            i += i & i.wrapping_neg();
        }
    }

    /// The sum over buckets `0..=bucket`.
    fn prefix(&self, bucket: usize) -> f64 {
        let mut i = (bucket + 1).min(self.tree.len() - 1);
        let mut s = 0.0;
        while i > 0 {
            s += self.tree[i];
            i -= i & i.wrapping_neg();
        }
        s
    }

    /// The first bucket whose prefix sum reaches `target` (the last bucket if none does:
    /// rounding can leave the total a hair below it). Values must be non-negative.
    fn first_reaching(&self, target: f64) -> usize {
        let n = self.tree.len() - 1;
        let (mut pos, mut acc) = (0, 0.0);
        let mut step = n.next_power_of_two();
        while step > 0 {
            if pos + step <= n && acc + self.tree[pos + step] < target {
                pos += step;
                acc += self.tree[pos];
            }
            step /= 2;
        }
        pos.min(n - 1)
    }
}

impl TravelCost for EdgeWalk {
    fn travel(&self, a: Point, b: Point) -> f64 {
        self.table.edge_walk(a, b)
    }
}

/// The cost model of a problem: a travel metric plus a manipulation cost per action.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CostModel {
    pub travel: Travel,
    /// Cost of one pick-and-place, `MC` in the paper.
    pub manipulation_cost: f64,
}

/// The travel metrics we know.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Travel {
    Stationary(Euclidean),
    Mobile(EdgeWalk),
}

/// [`CostModel::travel_sum`]'s function.
#[derive(Clone, Debug)]
pub enum TravelSum {
    Points(Vec<Point>),
    Arcs { walk: EdgeWalk, arcs: Vec<f64> },
}

impl TravelSum {
    /// The sum of the travels between `q` and the anchors.
    #[inline]
    pub fn at(&self, q: Point) -> f64 {
        match self {
            TravelSum::Points(points) => points.iter().map(|&a| a.dist(q)).sum(),
            TravelSum::Arcs { walk, arcs } => {
                let (s, perimeter) = (walk.arc(q), walk.table.perimeter());
                arcs.iter().map(|&a| arc_walk(a, s, perimeter)).sum()
            }
        }
    }

    /// `at` at many points given by their arcs on `table` (`Table::arc`), the same bits:
    /// one pass per anchor over all of them, each point's terms added in the anchors' order
    /// from `-0.0`, as `at`'s sum adds them. `None` unless this is the edge walk on that
    /// table.
    pub fn at_arcs(&self, table: &Table, points: &[f64]) -> Option<Vec<f64>> {
        let TravelSum::Arcs { walk, arcs } = self else {
            return None;
        };
        if walk.table != *table {
            return None;
        }
        let perimeter = table.perimeter();
        let mut sums = vec![-0.0; points.len()];
        for &a in arcs {
            for (sum, &s) in sums.iter_mut().zip(points) {
                *sum += arc_walk(a, s, perimeter);
            }
        }
        Some(sums)
    }
}

/// The edge walk between arcs `a` and `s`: the shorter way round a perimeter this long.
#[inline]
fn arc_walk(a: f64, s: f64, perimeter: f64) -> f64 {
    let d = (a - s).abs();
    d.min(perimeter - d)
}

impl TravelCost for Travel {
    #[inline]
    fn travel(&self, a: Point, b: Point) -> f64 {
        match self {
            Travel::Stationary(e) => e.travel(a, b),
            Travel::Mobile(m) => m.travel(a, b),
        }
    }
}

impl CostModel {
    pub fn for_robot(model: RobotModel, table: Table, manipulation_cost: f64) -> Self {
        let travel = match model {
            RobotModel::Stationary => Travel::Stationary(Euclidean),
            RobotModel::Mobile => Travel::Mobile(EdgeWalk { table }),
        };
        Self {
            travel,
            manipulation_cost,
        }
    }

    /// Is travel the base's walk along the edge (a mobile robot), so that a pose's travel
    /// depends only on its closest edge point?
    pub fn walks_edges(&self) -> bool {
        matches!(self.travel, Travel::Mobile(_))
    }

    /// The sum of the travels between a point and each of `anchors`, in their order, as a
    /// function of the point (a candidate pose's travel terms); equal to summing
    /// [`CostModel::tc`] to each anchor, but for the edge walk each anchor's arc is found
    /// once, not at every candidate.
    pub fn travel_sum(&self, anchors: &[Point]) -> TravelSum {
        match self.travel {
            Travel::Stationary(_) => TravelSum::Points(anchors.to_vec()),
            Travel::Mobile(walk) => TravelSum::Arcs {
                walk,
                arcs: anchors.iter().map(|&a| walk.arc(a)).collect(),
            },
        }
    }

    #[inline]
    pub fn tc(&self, a: Point, b: Point) -> f64 {
        self.travel.travel(a, b)
    }

    /// Cost of one action performed from robot pose `from`: reach the pick, carry to the
    /// place, plus MC. The robot ends at the place location.
    #[inline]
    pub fn action_cost(&self, from: Point, pick: Point, place: Point) -> f64 {
        self.manipulation_cost + self.tc(from, pick) + self.tc(pick, place)
    }

    /// Eq. A.1: cost of a whole action sequence from the robot's start (no return trip).
    pub fn plan_cost(&self, robot_start: Point, actions: &[Action]) -> f64 {
        let mut at = robot_start;
        let mut c = 0.0;
        for a in actions {
            c += self.action_cost(at, a.pick, a.place);
            at = a.place;
        }
        c
    }

    /// Eq. A.2 plus the robot's approach: `MC * l + sum_i TC(p_i, g_i) + min_i TC(robot, p_i)`
    /// over the `l` objects not at their goal. Never overestimates the remaining cost
    /// (admissible) and is consistent, because `TC` is a metric.
    pub fn heuristic(&self, robot: Point, current: &[Point], goal: &[Point]) -> f64 {
        let mut sum = 0.0;
        let mut l = 0usize;
        for (p, g) in current.iter().zip(goal) {
            if !p.same_place(*g) {
                l += 1;
                sum += self.tc(*p, *g);
            }
        }
        match self.approach(robot, current, goal) {
            Some(approach) => self.manipulation_cost * l as f64 + sum + approach,
            None => 0.0,
        }
    }

    /// The travel from `robot` to the nearest object not at goal; `None` when every object
    /// is at its goal.
    pub fn approach(&self, robot: Point, current: &[Point], goal: &[Point]) -> Option<f64> {
        current
            .iter()
            .zip(goal)
            .filter(|(p, g)| !p.same_place(**g))
            .map(|(p, _)| self.tc(robot, *p))
            .reduce(f64::min)
    }
}

impl CostModel {
    /// A tighter lower bound than [`CostModel::heuristic`] for a stationary robot: Eq. A.2
    /// with the approach, plus `2R` for each of the other `l - 1` objects not at goal.
    ///
    /// The argument. Any valid plan from here moves each of the `l` objects not at goal at
    /// least once, so its action sequence names at least `l` distinct objects, and at least
    /// `l - 1` times an action is followed by one of a *different* object. Between those
    /// two the robot travels from the first one's place to the second one's pick, and at
    /// that moment both objects rest on the table, at those two points: their disks do not
    /// overlap, so the points are at least `2R` apart, and the end effector's travel (the
    /// Euclidean `TC`) is at least `2R`. Eq. A.2's terms count only manipulation, carrying
    /// and the first approach, none of these transits, so the sum stays a lower bound.
    /// It is also consistent: a move to a goal removes `MC + TC(p, g) + 2R` while the next
    /// approach starts from that goal, itself at least `2R` from every remaining object; a
    /// move to a buffer keeps `l` (the triangle inequality covers the carry).
    ///
    /// For the mobile robot the term does not hold (two disks `2R` apart can share their
    /// edge point, so the base need not move at all): the bound is then Eq. A.2's.
    pub fn transit_bound(
        &self,
        robot: Point,
        current: &[Point],
        goal: &[Point],
        radius: f64,
    ) -> f64 {
        let l = current
            .iter()
            .zip(goal)
            .filter(|(p, g)| !p.same_place(**g))
            .count();
        self.heuristic(robot, current, goal)
            + self.transit_per_object(radius) * l.saturating_sub(1) as f64
    }

    /// What the perimeter balance bound ([`EdgeWalk::balance_bound`]) adds to
    /// [`CostModel::transit_bound`], which already charges the approach for the same legs:
    /// the excess of the balance over the approach, mobile robot only (0 stationary).
    pub fn balance_excess(&self, robot: Point, current: &[Point], goal: &[Point]) -> f64 {
        let Travel::Mobile(walk) = self.travel else {
            return 0.0;
        };
        let Some(approach) = self.approach(robot, current, goal) else {
            return 0.0;
        };
        (walk.balance_bound(robot, current, goal) - approach).max(0.0)
    }

    /// What each cycle of a [`crate::deps::CyclePacking`] adds to
    /// [`CostModel::transit_bound`] ([`crate::Problem::lower_bound_from`]): the extra action
    /// its first-moved object needs, `MC`, and the transit before that action,
    /// [`CostModel::transit_per_object`]. With `c` packed cycles a plan makes at least
    /// `l + c` actions, and the argument of [`CostModel::transit_bound`] then finds at least
    /// `l + c - 1` transits between different objects: an optimal plan never moves one
    /// object twice in a row (one direct move costs no more, by the triangle inequality, and
    /// keeps the plan valid), and every plan costs at least an optimal one.
    pub fn cycle_charge(&self, radius: f64) -> f64 {
        self.manipulation_cost + self.transit_per_object(radius)
    }

    /// The transit [`CostModel::transit_bound`] charges for each object not at goal after
    /// the first: `2R` for the stationary robot, nothing for the mobile one.
    pub fn transit_per_object(&self, radius: f64) -> f64 {
        match self.travel {
            Travel::Stationary(_) => 2.0 * radius,
            Travel::Mobile(_) => 0.0,
        }
    }
}

/// Eq. A.2 (with the approach term) for the children of one state, each of which moves one
/// object: the sum term is updated in O(1) per child, and the approach term is free for a
/// child that leaves its object in a buffer (the robot stands on an object not at goal) and
/// one O(n) pass for a child that places at a goal. A* generates about `n` buffer children
/// per blocked object and at most `n` goal children, so a state's children cost O(n^2)
/// instead of O(n) each. Gives exactly [`CostModel::transit_bound`] of the child (up to
/// floating-point rounding of the updated sum), with `transit` =
/// [`CostModel::transit_per_object`] (0: Eq. A.2 itself).
#[derive(Clone, Debug)]
pub struct ChildHeuristic<'a> {
    cm: CostModel,
    arr: &'a [Point],
    goal: &'a [Point],
    /// `TC(p_i, g_i)` summed over the objects not at goal, and their number.
    sum: f64,
    open: usize,
    transit: f64,
}

fn at_goal(p: Point, g: Point) -> bool {
    p.same_place(g)
}

impl<'a> ChildHeuristic<'a> {
    pub fn new(cm: CostModel, arr: &'a [Point], goal: &'a [Point], transit: f64) -> Self {
        let (mut sum, mut open) = (0.0, 0);
        for (p, g) in arr.iter().zip(goal) {
            if !at_goal(*p, *g) {
                sum += cm.tc(*p, *g);
                open += 1;
            }
        }
        Self {
            cm,
            arr,
            goal,
            sum,
            open,
            transit,
        }
    }

    /// `h` of the state reached by moving object `k` to `place` (the robot ends there).
    pub fn child(&self, k: usize, place: Point) -> f64 {
        let (cm, g) = (&self.cm, self.goal[k]);
        let (mut sum, mut open) = (self.sum, self.open);
        if !at_goal(self.arr[k], g) {
            sum -= cm.tc(self.arr[k], g);
            open -= 1;
        }
        let approach = if at_goal(place, g) {
            (0..self.arr.len())
                .filter(|&j| j != k && !at_goal(self.arr[j], self.goal[j]))
                .map(|j| cm.tc(place, self.arr[j]))
                .fold(f64::INFINITY, f64::min)
        } else {
            sum += cm.tc(place, g);
            open += 1;
            0.0 // the robot stands on `k`, which is not at its goal
        };
        if open == 0 {
            0.0
        } else {
            cm.manipulation_cost * open as f64
                + sum.max(0.0)
                + approach
                + self.transit * (open - 1) as f64
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// `travel_sum` is the sum of `tc` to each anchor, in their order, to the bit.
        #[test]
        fn a_travel_sum_is_the_sum_of_the_travels(
            mobile: bool,
            pts in proptest::collection::vec((-50.0f64..1050.0, -50.0f64..850.0), 1..6),
            q in (-50.0f64..1050.0, -50.0f64..850.0),
        ) {
            let table = Table { width: 1000.0, height: 800.0 };
            let model = if mobile { RobotModel::Mobile } else { RobotModel::Stationary };
            let cm = CostModel::for_robot(model, table, 1.0);
            let anchors: Vec<Point> = pts.iter().map(|&(x, y)| Point::new(x, y)).collect();
            let q = Point::new(q.0, q.1);
            let by_tc = anchors.iter().fold(0.0, |s, &a| s + cm.tc(a, q));
            prop_assert_eq!(cm.travel_sum(&anchors).at(q), by_tc);
            prop_assert_eq!(cm.walks_edges(), mobile);
        }
    }

    /// `x` on the counter-clockwise arc from `from` to `to` (half-open; empty if equal).
    fn on_arc(x: f64, from: f64, to: f64) -> bool {
        if from <= to {
            from <= x && x < to
        } else {
            x >= from || x < to
        }
    }

    /// The balance bound from its definition: at the middle of every piece between all arc
    /// ends, the robot's arc minus the objects' arcs, read off directly; the integral of
    /// its magnitude shifted by every constant in a range wide enough, minimised with the
    /// final stop over every object's goal.
    fn balance_by_brute_force(
        w: &EdgeWalk,
        robot: Point,
        current: &[Point],
        goal: &[Point],
    ) -> f64 {
        let per = w.table.perimeter();
        let arcs: Vec<(f64, f64)> = current
            .iter()
            .zip(goal)
            .filter(|(p, g)| !p.same_place(**g))
            .map(|(p, g)| (w.arc(*p), w.arc(*g)))
            .collect();
        if arcs.is_empty() {
            return 0.0;
        }
        let s0 = w.arc(robot);
        let l = arcs.len() as i64;
        let mut best = f64::INFINITY;
        for g in goal {
            let sf = w.arc(*g);
            let mut xs: Vec<f64> = arcs.iter().flat_map(|&(a, b)| [a, b]).collect();
            xs.extend([0.0, per, s0, sf]);
            xs.sort_by(f64::total_cmp);
            for k in -(l + 2)..=(l + 2) {
                let mut total = 0.0;
                for p in xs.windows(2) {
                    let x = (p[0] + p[1]) / 2.0;
                    let r = i64::from(on_arc(x, s0, sf));
                    let c = arcs.iter().filter(|&&(a, b)| on_arc(x, a, b)).count() as i64;
                    total += (p[1] - p[0]) * (r - c + k).abs() as f64;
                }
                best = best.min(total);
            }
        }
        best
    }

    fn pt() -> impl Strategy<Value = Point> {
        (0.0..300.0f64, 0.0..200.0f64).prop_map(|(x, y)| Point::new(x, y))
    }

    proptest! {
        #[test]
        fn balance_bound_is_its_definition(
            robot in pt(),
            moves in prop::collection::vec((pt(), pt(), any::<bool>()), 1..9),
        ) {
            let w = EdgeWalk { table: Table { width: 300.0, height: 200.0 } };
            // Some objects already at goal.
            let current: Vec<Point> = moves.iter().map(|m| m.0).collect();
            let goal: Vec<Point> = moves.iter().map(|m| if m.2 { m.0 } else { m.1 }).collect();
            let fast = w.balance_bound(robot, &current, &goal);
            let slow = balance_by_brute_force(&w, robot, &current, &goal);
            prop_assert!((fast - slow).abs() <= 1e-9 * (1.0 + slow), "{fast} against {slow}");
        }
    }
}
