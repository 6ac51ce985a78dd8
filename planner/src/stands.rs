//! Where a reach-aware mobile base stands (#32's model): it stands anywhere on the table's
//! perimeter, walks along it the shorter way round, and works at any point within its reach
//! `r` of where it stands. The stands that reach a point are a union of perimeter stretches
//! ([`Table::reaching`], corners included).
//!
//! For a fixed order of work points (each action's pick, then its place) the cheapest stands
//! come from a dynamic programme over the perimeter, exact for that order ([`cheapest`]).
//! Why a finite set of candidates is enough: with every other stand fixed, the walk is a
//! sum of circular distances, piecewise linear in one stand, so its minimum over a stretch
//! lies at a stretch end or where it meets a neighbour's stand; following such meetings
//! back, every stand of some optimal walk is either the start or an end of some point's
//! stretch. Over those `K` candidates (sorted by arc) each step is a circular distance
//! transform, `g(c) = min_c' f(c') + d(c', c)`, two sweeps each way round the circle:
//! `O(K)` per step after one sort.
//!
//! A robot may also pay a fixed `stop` cost each time it walks to another stand (a
//! differential base turns to its path and back to the table whatever the walk's length:
//! the instance's `robot.stop_cost`); staying costs nothing. The candidates stay enough (the
//! stop terms only reward a stand equal to a neighbour's, which is a meeting), and a step
//! becomes `min(f(c), g(c) + stop)`: stay at `c`, or walk there and stop.

use crate::geometry::Point;
use crate::plan::Action;
use crate::scene::Table;
use rearrange_types::Pose2;
use rearrange_types::table::{Stretch, slack};

/// A base's walk along the perimeter from arc `a` to arc `b`, the shorter way round.
pub fn walk(table: &Table, a: f64, b: f64) -> f64 {
    let d = (a - b).abs().rem_euclid(table.perimeter());
    d.min(table.perimeter() - d)
}

/// The pose of a base standing at perimeter arc `arc`: its position there, facing into the
/// table (the inward normal of its edge; at a corner, the diagonal between both edges').
pub fn stand_pose(table: &Table, arc: f64) -> Pose2 {
    let p = table.at_arc(arc);
    let (w, h, tol) = (table.width, table.height, slack(table));
    let near = |a: f64, b: f64| (a - b).abs() <= tol;
    let (left, right, bottom, top) = (near(p.x, 0.0), near(p.x, w), near(p.y, 0.0), near(p.y, h));
    // Inward: up from the bottom, left from the right edge, down from the top, right from
    // the left edge; a corner sums its two.
    let nx = f64::from(u8::from(left)) - f64::from(u8::from(right));
    let ny = f64::from(u8::from(bottom)) - f64::from(u8::from(top));
    Pose2::new(p.x, p.y, ny.atan2(nx))
}

/// The stands reaching each of `points` with reach `r`; `Err(i)` names the first point no
/// stand reaches.
pub fn reach_sets(table: &Table, points: &[Point], r: f64) -> Result<Vec<Vec<Stretch>>, usize> {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let s = table.reaching(*p, r);
            if s.is_empty() { Err(i) } else { Ok(s) }
        })
        .collect()
}

/// The cheapest stands for working at `points` in order, starting from arc `start`, with
/// `stop` paid for each move to another stand: one arc per point and the stands' cost (the
/// total walk plus the stops). `None` when some point has no stand (empty set).
pub fn cheapest(
    table: &Table,
    stop: f64,
    start: f64,
    sets: &[Vec<Stretch>],
) -> Option<(Vec<f64>, f64)> {
    if sets.iter().any(|s| s.is_empty()) {
        return None;
    }
    let per = table.perimeter();
    let mut cand: Vec<f64> = std::iter::once(start.rem_euclid(per))
        .chain(sets.iter().flatten().flat_map(|s| [s.lo, s.hi]))
        .map(|a| if a >= per { a - per } else { a })
        .collect();
    cand.sort_by(f64::total_cmp);
    cand.dedup();
    let k = cand.len();
    // best[c]: the cheapest walk ending at candidate c after the steps so far; from[j][c]:
    // the candidate the step-j stand at c came from.
    let at_start = cand.iter().position(|&a| a == start.rem_euclid(per))?;
    let mut best = vec![f64::INFINITY; k];
    best[at_start] = 0.0;
    let mut from: Vec<Vec<usize>> = Vec::with_capacity(sets.len());
    let ahead: Vec<f64> = (0..k)
        .map(|i| {
            if i + 1 < k {
                cand[i + 1] - cand[i]
            } else {
                cand[0] + per - cand[i]
            }
        })
        .collect();
    for set in sets {
        let (g, mut origin) = transform(&ahead, &best);
        let mut next = vec![f64::INFINITY; k];
        for c in 0..k {
            if holds(per, set, cand[c]) {
                // Stay (no stop) unless walking here from elsewhere and stopping is cheaper.
                if best[c] <= g[c] + stop {
                    next[c] = best[c];
                    origin[c] = c;
                } else {
                    next[c] = g[c] + stop;
                }
            }
        }
        from.push(origin);
        best = next;
    }
    let (mut c, total) = best
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map(|(c, v)| (c, *v))?;
    if !total.is_finite() {
        return None;
    }
    let mut arcs = vec![0.0; sets.len()];
    for j in (0..sets.len()).rev() {
        arcs[j] = cand[c];
        c = from[j][c];
    }
    Some((arcs, total))
}

/// `g[i] = min_k f[k] + walk(x_k, x_i)` on a circle of candidates `x` (sorted), given by
/// `ahead[i]`, the arc from candidate `i` to the next one counter-clockwise (round the
/// corner (0, 0) after the last), with the `k` that gives it: the cone of each finite
/// `f[k]` carried round the circle each way, twice, so every candidate hears every other
/// along both arcs. The sweeps only step between neighbours.
fn transform(ahead: &[f64], f: &[f64]) -> (Vec<f64>, Vec<usize>) {
    let k = ahead.len();
    let mut g = f.to_vec();
    let mut origin: Vec<usize> = (0..k).collect();
    for t in 1..2 * k {
        let (prev, i) = ((t - 1) % k, t % k);
        let v = g[prev] + ahead[prev];
        if v < g[i] {
            g[i] = v;
            origin[i] = origin[prev];
        }
    }
    for t in 1..2 * k {
        let (prev, i) = ((2 * k - t) % k, (2 * k - t - 1) % k);
        let v = g[prev] + ahead[i];
        if v < g[i] {
            g[i] = v;
            origin[i] = origin[prev];
        }
    }
    (g, origin)
}

/// Whether a base standing at arc `a` is in `set` (arcs taken modulo the perimeter: a
/// stretch may end at the perimeter itself, which is the corner at arc 0).
fn holds(per: f64, set: &[Stretch], a: f64) -> bool {
    // Searches call this per child and candidate: `rem_euclid` (a libm `fmod`) only when
    // `a` is not already in range.
    let a = if (0.0..per).contains(&a) {
        a
    } else {
        a.rem_euclid(per)
    };
    set.iter()
        .any(|st| st.contains(a) || st.contains(a + per) || (a == 0.0 && st.contains(per)))
}

/// The stand of `set` nearest by walk to arc `from`, and that walk: `from` itself, at no
/// walk, when it is in the set. `None` for an empty set.
pub fn nearest(table: &Table, from: f64, set: &[Stretch]) -> Option<(f64, f64)> {
    let per = table.perimeter();
    if holds(per, set, from) {
        return Some((from.rem_euclid(per), 0.0));
    }
    // Outside every stretch, the nearest point of a stretch is one of its ends.
    set.iter()
        .flat_map(|s| [s.lo, s.hi])
        .map(|a| (a.rem_euclid(per), walk(table, from, a)))
        .min_by(|x, y| x.1.total_cmp(&y.1).then(x.0.total_cmp(&y.0)))
}

/// A lower bound on the walk of any plan that works at a point of every one of `sets` (in
/// any order), starting from arc `start`: admissible, and exact for one set.
///
/// Whatever the order, the walk covers one arc of the circle around `start`, `a` clockwise
/// and `b` counter-clockwise, and costs at least `min(2a + b, a + 2b)` (one side walked out
/// and back) or the whole perimeter's worth of travel; every set must meet that arc. For a
/// given `b` the least `a` is fixed by the sets that `b` does not reach, so the candidates
/// are `b = 0` and each set's nearest counter-clockwise offset: `O(k log k)` for `k` sets.
pub fn walk_bound(table: &Table, start: f64, sets: &[Vec<Stretch>]) -> f64 {
    walk_bound_of(table, start, sets.iter().map(Vec::as_slice))
}

/// [`walk_bound`] over borrowed sets (a search builds a child's sets from its parent's
/// without copying them).
pub fn walk_bound_of<'a>(
    table: &Table,
    start: f64,
    sets: impl IntoIterator<Item = &'a [Stretch]>,
) -> f64 {
    let per = table.perimeter();
    let s = start.rem_euclid(per);
    // Arcs of stretches lie in [0, per], so one wrap is enough (no `fmod` per set).
    let off = |x: f64| {
        let d = x - s;
        if d < 0.0 {
            d + per
        } else if d >= per {
            d - per
        } else {
            d
        }
    };
    // Per set: the smallest counter-clockwise offset of its points, and how far clockwise
    // its nearest point is (0 for a set holding the start).
    let mut need: Vec<(f64, f64)> = Vec::new();
    for set in sets {
        if set.is_empty() {
            continue;
        }
        if holds(per, set, s) {
            need.push((0.0, 0.0));
            continue;
        }
        let ccw = set
            .iter()
            .map(|st| off(st.lo))
            .fold(f64::INFINITY, f64::min);
        let cw = set
            .iter()
            .map(|st| per - off(st.hi))
            .fold(f64::INFINITY, f64::min);
        need.push((ccw, cw));
    }
    need.sort_by(|x, y| x.0.total_cmp(&y.0));
    // Sweep b over 0 and each set's ccw offset (ascending): the sets beyond b need a.
    let mut suffix = vec![0.0f64; need.len() + 1];
    for i in (0..need.len()).rev() {
        suffix[i] = suffix[i + 1].max(need[i].1);
    }
    let cost = |a: f64, b: f64| (2.0 * a + b).min(a + 2.0 * b);
    let mut best = cost(suffix[0], 0.0);
    for (i, &(b, _)) in need.iter().enumerate() {
        best = best.min(cost(suffix[i + 1], b));
    }
    best
}

/// The reach model: the table, the reach, what a pick-and-place costs and what a stop at
/// another stand costs. A search uses it for one step's stands and cost and for the bound;
/// a plan's stands and cost come from it ([`ReachModel::assign`], [`ReachModel::plan_cost`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachModel {
    pub table: Table,
    pub reach: f64,
    pub manipulation_cost: f64,
    /// Paid for each walk to another stand, beside the walk (0: walking alone).
    pub stop_cost: f64,
}

/// One action's stands chosen from where the base stands ([`ReachModel::step`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Step {
    pub pick_arc: f64,
    pub place_arc: f64,
    /// `MC` plus the walk and its stops.
    pub cost: f64,
}

impl ReachModel {
    /// The stands reaching `p`.
    pub fn sets(&self, p: Point) -> Vec<Stretch> {
        self.table.reaching(p, self.reach)
    }

    /// One pick-and-place from a base standing at arc `from`, its pick reached from the
    /// stands `pick` and its place from `place` ([`ReachModel::sets`]): the pick from where
    /// the base stands when that reaches, else from the nearest stand that does; the place
    /// likewise from the pick's stand. Greedy, so along a whole order it may walk more than
    /// [`cheapest`] (which a finished plan's stands come from); `None` for an empty set.
    pub fn step(&self, from: f64, pick: &[Stretch], place: &[Stretch]) -> Option<Step> {
        let (pick_arc, w1) = nearest(&self.table, from, pick)?;
        let (place_arc, w2) = nearest(&self.table, pick_arc, place)?;
        Some(Step {
            pick_arc,
            place_arc,
            cost: self.manipulation_cost + self.moved(w1) + self.moved(w2),
        })
    }

    /// What a walk of `w` costs: the walk, and a stop when the base moved at all.
    pub fn moved(&self, w: f64) -> f64 {
        if w > 0.0 { w + self.stop_cost } else { 0.0 }
    }

    /// A lower bound on every plan's cost from a base at arc `from` with `current` to go to
    /// `goal`: `MC` for each object not at goal and for each of `cycles` disjoint
    /// dependency cycles (each forces one move more, as in [`crate::Problem::lower_bound`]),
    /// plus [`walk_bound_of`] over the stands that reach each such object and its goal (every
    /// completion picks at the one and places at the other), `sets` holding both for each,
    /// and one stop when that walk is not zero (some set misses where the base stands, so
    /// every completion moves at least once). Admissible; not consistent (the cycle term,
    /// and a walk bound that may fall by more than a step walks), so a search pathmaxes it.
    pub fn bound<'a>(
        &self,
        from: f64,
        away: usize,
        cycles: usize,
        sets: impl IntoIterator<Item = &'a [Stretch]>,
    ) -> f64 {
        let walked = walk_bound_of(&self.table, from, sets);
        self.manipulation_cost * (away + cycles) as f64 + self.moved(walked)
    }

    /// The cheapest stands for a work order from arc `start` ([`cheapest`] with this
    /// model's stop cost).
    pub fn cheapest(&self, start: f64, sets: &[Vec<Stretch>]) -> Option<(Vec<f64>, f64)> {
        cheapest(&self.table, self.stop_cost, start, sets)
    }

    /// `actions` with the cheapest stands for their order (`pick_from`, `place_from`), and
    /// the plan's cost: `MC` per action plus the walk and its stops. `Err(i)` names the
    /// first work point (the `i / 2`-th action's pick for even `i`, its place for odd) no
    /// stand reaches.
    pub fn assign(&self, start: Point, actions: &[Action]) -> Result<(Vec<Action>, f64), usize> {
        let table = &self.table;
        let points: Vec<Point> = actions.iter().flat_map(|a| [a.pick, a.place]).collect();
        let sets = reach_sets(table, &points, self.reach)?;
        let start_arc = table.closest_edge(start).arc;
        let (arcs, walked) = self.cheapest(start_arc, &sets).ok_or(0usize)?;
        let out = actions
            .iter()
            .zip(arcs.chunks(2))
            .map(|(a, s)| Action {
                pick_from: Some(stand_pose(table, s[0])),
                place_from: Some(stand_pose(table, s[1])),
                ..*a
            })
            .collect();
        Ok((out, self.manipulation_cost * actions.len() as f64 + walked))
    }

    /// The cost of `actions` whose stands are given: `MC` per action plus the walk from
    /// `start`'s edge point through every stand in order and a stop at each stand that is
    /// not the one before; `Err` names the first action whose stand is missing or off the
    /// perimeter.
    pub fn plan_cost(&self, start: Point, actions: &[Action]) -> Result<f64, String> {
        let mut here = self.table.closest_edge(start).arc;
        let mut total = 0.0;
        for (i, a) in actions.iter().enumerate() {
            let (c, to) = self
                .step_cost(here, a)
                .map_err(|e| format!("action {i}: {e}"))?;
            total += c;
            here = to;
        }
        Ok(total)
    }

    /// One action's share of [`ReachModel::plan_cost`] from perimeter arc `from`: `MC` plus
    /// the walk (and stop) to its `pick_from` and on to its `place_from`, and the arc it
    /// ends at.
    pub fn step_cost(&self, from: f64, a: &Action) -> Result<(f64, f64), String> {
        let mut here = from;
        let mut cost = self.manipulation_cost;
        for (what, stand) in [("pick_from", a.pick_from), ("place_from", a.place_from)] {
            let s = stand.ok_or_else(|| format!("no {what}"))?;
            let arc = self
                .table
                .arc_on_perimeter(Point::new(s.x, s.y))
                .ok_or_else(|| {
                    format!("{what} ({}, {}) is not on the table's perimeter", s.x, s.y)
                })?;
            cost += self.moved(walk(&self.table, here, arc));
            here = arc;
        }
        Ok((cost, here))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: Table = Table {
        width: 1200.0,
        height: 800.0,
    };

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut s = seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1;
        move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A seeded case: `n` points on `T` (an object's radius in), a start arc, a reach in
    /// `[r_lo, 500)`, and the points' stand sets; `None` when some point has none.
    #[allow(clippy::type_complexity)]
    fn case(seed: u64, n: usize, r_lo: f64) -> Option<(Vec<Point>, f64, f64, Vec<Vec<Stretch>>)> {
        let mut u = rng(seed);
        let r = r_lo + (500.0 - r_lo) * u();
        let pts: Vec<Point> = (0..n)
            .map(|_| Point::new(40.0 + 1120.0 * u(), 40.0 + 720.0 * u()))
            .collect();
        let start = T.perimeter() * u();
        let sets = reach_sets(&T, &pts, r).ok()?;
        Some((pts, start, r, sets))
    }

    /// Brute force over every choice of stands from a fine grid of the perimeter (plus the
    /// start), for two or three points, without and with a stop cost: the programme is
    /// never dearer, and its stands reach.
    #[test]
    fn the_programme_is_no_dearer_than_any_stands_on_a_fine_grid() {
        let grid: Vec<f64> = (0..400).map(|i| T.perimeter() * i as f64 / 400.0).collect();
        let mut checked = 0;
        let mut stayed = 0;
        for seed in 0..80 {
            let n = 2 + (seed as usize % 2);
            // Half the cases pay 150 a stop: about a fifth of the table's width.
            let stop = if seed % 4 < 2 { 0.0 } else { 150.0 };
            let moved = |w: f64| if w > 0.0 { w + stop } else { 0.0 };
            let Some((pts, start, r, sets)) = case(seed, n, 250.0) else {
                continue;
            };
            let (arcs, cost) = cheapest(&T, stop, start, &sets).expect("reachable");
            for (a, p) in arcs.iter().zip(&pts) {
                assert!(
                    T.at_arc(*a).dist(*p) <= r + 1e-6,
                    "seed {seed}: stand out of reach"
                );
            }
            let mut recomputed = 0.0;
            let mut here = start;
            for a in &arcs {
                recomputed += moved(walk(&T, here, *a));
                here = *a;
            }
            assert!((recomputed - cost).abs() < 1e-6, "seed {seed}");
            if stop > 0.0 && arcs.windows(2).any(|w| w[0] == w[1]) {
                stayed += 1;
            }
            // Every grid combination that reaches.
            let ok: Vec<Vec<f64>> = pts
                .iter()
                .map(|p| {
                    grid.iter()
                        .copied()
                        .filter(|a| T.at_arc(*a).dist(*p) <= r)
                        .collect()
                })
                .collect();
            let mut brute = f64::INFINITY;
            let mut idx = vec![0usize; n];
            if ok.iter().any(|o| o.is_empty()) {
                continue;
            }
            loop {
                let mut c = 0.0;
                let mut here = start;
                for (j, i) in idx.iter().enumerate() {
                    c += moved(walk(&T, here, ok[j][*i]));
                    here = ok[j][*i];
                }
                brute = brute.min(c);
                let mut j = 0;
                loop {
                    idx[j] += 1;
                    if idx[j] < ok[j].len() {
                        break;
                    }
                    idx[j] = 0;
                    j += 1;
                    if j == n {
                        break;
                    }
                }
                if j == n {
                    break;
                }
            }
            assert!(cost <= brute + 1e-6, "seed {seed}: {cost} > grid {brute}");
            // The grid's best is within one grid step per stand of the exact one (and a
            // stop per stand: a shared stretch narrower than a step holds no grid point).
            assert!(
                brute <= cost + 2.0 * n as f64 * 10.0 + n as f64 * stop,
                "seed {seed}: {cost} << {brute}"
            );
            checked += 1;
        }
        assert!(checked >= 40, "only {checked} of 80 cases reachable");
        // The stop cost is not idle: it keeps the base where it stands in some cases.
        assert!(
            stayed >= 3,
            "a stop cost kept the stand in only {stayed} cases"
        );
    }

    /// The covering bound is never above the exact cheapest walk of any order of the
    /// points (brute force over every permutation, each solved by the programme), and is
    /// that walk for one point.
    #[test]
    fn the_walk_bound_never_exceeds_the_cheapest_walk_of_any_order() {
        fn perms(k: usize) -> Vec<Vec<usize>> {
            if k == 0 {
                return vec![vec![]];
            }
            let mut out = Vec::new();
            for p in perms(k - 1) {
                for i in 0..=p.len() {
                    let mut q = p.clone();
                    q.insert(i, k - 1);
                    out.push(q);
                }
            }
            out
        }
        let mut checked = 0;
        let mut tight = 0;
        for seed in 1000..1060 {
            let n = 1 + (seed as usize % 5);
            let Some((_, start, _, sets)) = case(seed, n, 200.0) else {
                continue;
            };
            let lb = walk_bound(&T, start, &sets);
            let exact = perms(n)
                .iter()
                .map(|o| {
                    let s: Vec<Vec<Stretch>> = o.iter().map(|&i| sets[i].clone()).collect();
                    cheapest(&T, 0.0, start, &s).unwrap().1
                })
                .fold(f64::INFINITY, f64::min);
            assert!(lb <= exact + 1e-6, "seed {seed}: bound {lb} > walk {exact}");
            if n == 1 {
                assert!(
                    (lb - exact).abs() < 1e-6,
                    "seed {seed}: one point, {lb} != {exact}"
                );
            }
            if (lb - exact).abs() < 1e-6 {
                tight += 1;
            }
            checked += 1;
        }
        assert!(checked >= 40, "only {checked} reachable cases");
        // Not a trivial zero: it is the walk itself in many cases.
        assert!(tight >= checked / 3, "tight in only {tight} of {checked}");
    }

    #[test]
    fn a_point_reachable_from_where_the_base_stands_costs_no_walk() {
        let start = 600.0; // (600, 0), the bottom edge's middle
        let pts = [Point::new(600.0, 200.0), Point::new(700.0, 150.0)];
        let sets = reach_sets(&T, &pts, 300.0).unwrap();
        let (arcs, cost) = cheapest(&T, 0.0, start, &sets).unwrap();
        assert_eq!(cost, 0.0);
        assert_eq!(arcs, vec![600.0, 600.0]);
        // Out of reach: the walk to the nearest stand that reaches.
        let far = reach_sets(&T, &[Point::new(600.0, 400.0)], 450.0).unwrap();
        let (_, c) = cheapest(&T, 0.0, 0.0, &far).unwrap();
        let want = 600.0 - (450f64.powi(2) - 400f64.powi(2)).sqrt();
        assert!((c - want).abs() < 1e-6, "{c} != {want}");
        // Nothing reaches the centre with a short arm.
        assert_eq!(reach_sets(&T, &[Point::new(600.0, 400.0)], 300.0), Err(0));
    }

    #[test]
    fn stand_poses_face_into_the_table_and_costs_follow_the_stands() {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_4, PI};
        assert!((stand_pose(&T, 300.0).yaw - FRAC_PI_2).abs() < 1e-12);
        assert!((stand_pose(&T, 1400.0).yaw - PI).abs() < 1e-12);
        assert!((stand_pose(&T, 0.0).yaw - FRAC_PI_4).abs() < 1e-12);
        let acts = [Action::new(
            0,
            Point::new(600.0, 200.0),
            Point::new(1000.0, 600.0),
        )];
        let m = ReachModel {
            table: T,
            reach: 300.0,
            manipulation_cost: 10.0,
            stop_cost: 0.0,
        };
        let (with, cost) = m.assign(Point::new(600.0, 0.0), &acts).unwrap();
        assert_eq!(m.plan_cost(Point::new(600.0, 0.0), &with), Ok(cost));
        // With a stop cost the same stands cost a stop more per move (walking alone, the
        // programme may move for the pick at no extra walk: a tie).
        let stopping = ReachModel {
            stop_cost: 70.0,
            ..m
        };
        let start = stand_pose(&T, 600.0);
        let moves = [
            start,
            with[0].pick_from.unwrap(),
            with[0].place_from.unwrap(),
        ]
        .windows(2)
        .filter(|w| w[0] != w[1])
        .count();
        assert!(moves >= 1);
        assert_eq!(
            stopping.plan_cost(Point::new(600.0, 0.0), &with),
            Ok(cost + 70.0 * moves as f64)
        );
        // Its own stands: the pick from where the base starts (it reaches), one stop for
        // the place, and the same walk.
        let (own, c) = stopping.assign(Point::new(600.0, 0.0), &acts).unwrap();
        assert_eq!(own[0].pick_from, Some(start));
        assert!((c - (cost + 70.0)).abs() < 1e-9, "{c} != {cost} + 70");
        let mut off = with.clone();
        off[0].place_from = Some(Pose2::new(600.0, 400.0, 0.0));
        assert!(
            m.plan_cost(Point::new(600.0, 0.0), &off)
                .unwrap_err()
                .contains("not on the table's perimeter")
        );
    }
}
