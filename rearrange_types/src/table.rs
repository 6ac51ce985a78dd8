//! The table rectangle and the one closest-edge rule.
//!
//! A mobile base works on a table point from the edge closest to it. Three places need
//! that rule and must agree on it to the tie: the mobile travel cost (the planner's edge
//! walk), the base's approach pose (`robot_description`) and the executor's view of where
//! the base stands. They all call [`Table::closest_edge`]; the Python mock mirrors it and is
//! checked against `protocol/fixtures/edge_rule.json`, written from this function.
//!
//! The rule: clamp the point onto the rectangle `[0, width] x [0, height]`, take the edge
//! at the smallest distance, ties going bottom (`y = 0`), right, top, left, compared
//! exactly. The arc is measured counter-clockwise along the perimeter from the corner
//! `(0, 0)`, so the bottom edge holds arcs `[0, w]`, the right `[w, w + h]`, and so on.

use crate::point::Point;
use serde::{Deserialize, Serialize};

/// A rectangular table `[0, width] x [0, height]` (in whatever unit its user works in).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Table {
    pub width: f64,
    pub height: f64,
}

/// The four table edges, in the rule's tie order.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    Bottom,
    Right,
    Top,
    Left,
}

/// The edges in the closest-edge rule's tie order.
const EDGES: [Edge; 4] = [Edge::Bottom, Edge::Right, Edge::Top, Edge::Left];

impl Edge {
    /// The outward unit normal of this edge, in the table frame.
    pub fn outward_normal(self) -> [f64; 2] {
        match self {
            Edge::Bottom => [0.0, -1.0],
            Edge::Right => [1.0, 0.0],
            Edge::Top => [0.0, 1.0],
            Edge::Left => [-1.0, 0.0],
        }
    }
}

/// Where a point meets the table's boundary under the closest-edge rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct EdgePoint {
    pub edge: Edge,
    /// The point on that edge.
    pub point: Point,
    /// Its arc length along the perimeter, counter-clockwise from the corner `(0, 0)`.
    pub arc: f64,
}

impl Table {
    pub fn perimeter(&self) -> f64 {
        2.0 * (self.width + self.height)
    }

    /// `p` clamped onto the table and its distance to each edge, in the rule's tie order
    /// (bottom, right, top, left).
    #[inline]
    fn edge_distances(&self, p: Point) -> (f64, f64, [f64; 4]) {
        let (w, h) = (self.width, self.height);
        let x = p.x.clamp(0.0, w);
        let y = p.y.clamp(0.0, h);
        (x, y, [y, w - x, h - y, x])
    }

    /// The foot of the clamped point `(x, y)` on `edge`, with its arc.
    #[inline]
    fn on_edge(&self, edge: Edge, x: f64, y: f64) -> EdgePoint {
        let (w, h) = (self.width, self.height);
        let (point, arc) = match edge {
            Edge::Bottom => (Point::new(x, 0.0), x),
            Edge::Right => (Point::new(w, y), w + y),
            Edge::Top => (Point::new(x, h), w + h + (w - x)),
            Edge::Left => (Point::new(0.0, y), 2.0 * w + h + (h - y)),
        };
        EdgePoint { edge, point, arc }
    }

    /// The closest-edge rule (module docs): the edge, edge point and arc of `p`. Ties go to
    /// the first edge in the order bottom, right, top, left.
    #[inline]
    pub fn closest_edge(&self, p: Point) -> EdgePoint {
        let (x, y, d) = self.edge_distances(p);
        let mut best = 0;
        for (i, &di) in d.iter().enumerate().skip(1) {
            if di < d[best] {
                best = i;
            }
        }
        self.on_edge(EDGES[best], x, y)
    }

    /// The arc of `p`'s closest edge point: `closest_edge(p).arc`, bit for bit (the same
    /// clamp, comparisons, tie order and sums), without building the edge point. The mobile
    /// travel is two of these per leg, and the planners' searches evaluate legs by the
    /// million; written as selects, not a `match` on the edge, so it compiles without the
    /// data-dependent branches that made it a fifth of STRAP's time at n = 5 (#33).
    #[inline]
    pub fn arc(&self, p: Point) -> f64 {
        let (w, h) = (self.width, self.height);
        let (x, y, d) = self.edge_distances(p);
        let (mut near, mut arc) = (d[0], x);
        if d[1] < near {
            (near, arc) = (d[1], w + y);
        }
        if d[2] < near {
            (near, arc) = (d[2], w + h + (w - x));
        }
        if d[3] < near {
            arc = 2.0 * w + h + (h - y);
        }
        arc
    }

    /// Every edge's foot of `p`, nearest first, ties in the rule's order: the first is
    /// [`Table::closest_edge`]. For choosing another side to stand at when the closest fails.
    pub fn edges_by_distance(&self, p: Point) -> [EdgePoint; 4] {
        let (x, y, d) = self.edge_distances(p);
        let mut order = [0, 1, 2, 3];
        // Stable: equal distances keep the rule's order.
        order.sort_by(|&a, &b| d[a].total_cmp(&d[b]));
        order.map(|i| self.on_edge(EDGES[i], x, y))
    }

    /// The shorter walk along the perimeter between the edge points of `a` and `b`.
    #[inline]
    pub fn edge_walk(&self, a: Point, b: Point) -> f64 {
        let d = (self.arc(a) - self.arc(b)).abs();
        d.min(self.perimeter() - d)
    }
}

/// A closed stretch of the perimeter, `lo <= arc <= hi`, arcs as [`EdgePoint::arc`] (in
/// `[0, perimeter]`; a stretch across the corner `(0, 0)` is two of these).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stretch {
    pub lo: f64,
    pub hi: f64,
}

impl Stretch {
    pub fn contains(&self, arc: f64) -> bool {
        self.lo <= arc && arc <= self.hi
    }
}

/// The slack (in table units, relative to the table's size) within which a point counts as
/// on the perimeter or within reach: float noise, not tolerance.
pub fn slack(table: &Table) -> f64 {
    1e-9 * table.perimeter().max(1.0)
}

impl Table {
    /// The perimeter point at `arc` (taken modulo the perimeter), counter-clockwise from the
    /// corner `(0, 0)`.
    pub fn at_arc(&self, arc: f64) -> Point {
        let (w, h) = (self.width, self.height);
        let s = arc.rem_euclid(self.perimeter());
        if s <= w {
            Point::new(s, 0.0)
        } else if s <= w + h {
            Point::new(w, s - w)
        } else if s <= 2.0 * w + h {
            Point::new(2.0 * w + h - s, h)
        } else {
            Point::new(0.0, 2.0 * (w + h) - s)
        }
    }

    /// The arc of `p` when it lies on the perimeter (within [`slack`]), else `None`.
    pub fn arc_on_perimeter(&self, p: Point) -> Option<f64> {
        let e = self.closest_edge(p);
        (e.point.dist(p) <= slack(self)).then_some(e.arc)
    }

    /// How far `p` is from the nearest perimeter point (for a point on the table, its
    /// distance to the nearest edge): a base with reach `r` can work at `p` from some stand
    /// exactly when this is at most `r` ([`Table::reaching`] is then not empty).
    pub fn perimeter_distance(&self, p: Point) -> f64 {
        self.closest_edge(p).point.dist(p)
    }

    /// Where a base may stand to work at `p` with reach `r`: the perimeter points within `r`
    /// of `p`, as disjoint stretches in increasing arc order (each edge meets the disk in one
    /// segment at most; segments that meet at a corner are one stretch). Empty when no
    /// perimeter point is within `r`.
    pub fn reaching(&self, p: Point, r: f64) -> Vec<Stretch> {
        let (w, h) = (self.width, self.height);
        // Each edge as (first arc, length, the arc offset of p's foot, p's distance to the
        // edge's line); along the edge the arc grows with `t`, the foot is at `t = foot`.
        let edges = [
            (0.0, w, p.x, p.y),
            (w, h, p.y, w - p.x),
            (w + h, w, w - p.x, h - p.y),
            (2.0 * w + h, h, h - p.y, p.x),
        ];
        let mut out: Vec<Stretch> = Vec::new();
        for (start, len, foot, off) in edges {
            let half2 = r * r - off * off;
            if half2 < 0.0 {
                continue;
            }
            let half = half2.sqrt();
            let (lo, hi) = ((foot - half).max(0.0), (foot + half).min(len));
            if lo > hi {
                continue;
            }
            let s = Stretch {
                lo: start + lo,
                hi: start + hi,
            };
            match out.last_mut() {
                Some(last) if s.lo <= last.hi + slack(self) => last.hi = last.hi.max(s.hi),
                _ => out.push(s),
            }
        }
        out
    }
}

/// The rule's answers for a fixed set of points on two tables, as pretty JSON: the fixture
/// the Python mock's mirror of the rule is checked against (see the module docs).
pub fn edge_rule_fixture() -> String {
    let tables = [
        Table {
            width: 1.2,
            height: 0.8,
        },
        Table {
            width: 1000.0,
            height: 600.0,
        },
    ];
    let mut cases = Vec::new();
    for t in tables {
        let (w, h) = (t.width, t.height);
        let pts = [
            // Inside, near each edge.
            (0.3 * w, 0.1 * h),
            (0.95 * w, 0.5 * h),
            (0.5 * w, 0.9 * h),
            (0.02 * w, 0.6 * h),
            // Ties: bottom-left, bottom-right, top-right, top-left corners' diagonals, the
            // centre (all four at once when square; bottom/top otherwise).
            (0.25 * h, 0.25 * h),
            (w - 0.25 * h, 0.25 * h),
            (w - 0.25 * h, 0.75 * h),
            (0.25 * h, 0.75 * h),
            (0.5 * w, 0.5 * h),
            // On the boundary and at the corners.
            (0.4 * w, 0.0),
            (w, 0.3 * h),
            (0.0, 0.0),
            (w, h),
            // Outside: clamped first.
            (-0.5 * w, 0.5 * h),
            (0.5 * w, -0.2 * h),
            (1.5 * w, 1.5 * h),
            (0.7 * w, 1.3 * h),
        ];
        for (x, y) in pts {
            let p = Point::new(x, y);
            cases.push(serde_json::json!({
                "table": t,
                "point": p,
                "closest": t.closest_edge(p),
            }));
        }
    }
    let walks: Vec<_> = cases
        .windows(2)
        .filter_map(|w| {
            let t: Table = serde_json::from_value(w[0]["table"].clone()).ok()?;
            let a: Point = serde_json::from_value(w[0]["point"].clone()).ok()?;
            let b: Point = serde_json::from_value(w[1]["point"].clone()).ok()?;
            Some(serde_json::json!({"table": t, "a": a, "b": b, "walk": t.edge_walk(a, b)}))
        })
        .collect();
    let doc = serde_json::json!({
        "rule": "clamp onto [0, width] x [0, height]; the edge at the smallest distance, \
                 ties bottom, right, top, left; arc counter-clockwise from (0, 0)",
        "cases": cases,
        "walks": walks,
    });
    serde_json::to_string_pretty(&doc).unwrap_or_default() + "\n"
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edges_by_distance_starts_with_the_closest_edge_and_grows() {
        let t = Table {
            width: 1.2,
            height: 0.8,
        };
        for i in -2..=14 {
            for j in -2..=10 {
                // Steps of 0.1 hit the ties (centre lines, diagonals) exactly.
                let p = Point::new(i as f64 * 0.1, j as f64 * 0.1);
                let all = t.edges_by_distance(p);
                assert_eq!(all[0], t.closest_edge(p), "{p:?}");
                let d = |e: &EdgePoint| {
                    (e.point.x - p.x.clamp(0.0, 1.2)).hypot(e.point.y - p.y.clamp(0.0, 0.8))
                };
                assert!(
                    all.windows(2).all(|w| d(&w[0]) <= d(&w[1]) + 1e-12),
                    "{p:?}"
                );
                let mut edges: Vec<Edge> = all.iter().map(|e| e.edge).collect();
                edges.dedup();
                assert_eq!(edges.len(), 4, "every edge once");
            }
        }
    }

    const T: Table = Table {
        width: 4.0,
        height: 2.0,
    };

    #[test]
    fn edges_ties_and_arcs() {
        let e = T.closest_edge(Point::new(1.0, 0.5));
        assert_eq!(
            (e.edge, e.point, e.arc),
            (Edge::Bottom, Point::new(1.0, 0.0), 1.0)
        );
        assert_eq!(T.closest_edge(Point::new(3.8, 1.0)).edge, Edge::Right);
        assert_eq!(T.closest_edge(Point::new(2.0, 1.9)).edge, Edge::Top);
        assert_eq!(T.closest_edge(Point::new(0.1, 1.0)).edge, Edge::Left);
        // Equidistant from bottom and left: bottom wins; from top and right: right wins.
        assert_eq!(T.closest_edge(Point::new(0.5, 0.5)).edge, Edge::Bottom);
        assert_eq!(T.closest_edge(Point::new(3.5, 1.5)).edge, Edge::Right);
        // Outside points are clamped first.
        let o = T.closest_edge(Point::new(-1.0, 1.0));
        assert_eq!(
            (o.edge, o.point, o.arc),
            (Edge::Left, Point::new(0.0, 1.0), 11.0)
        );
        assert_eq!(T.edge_walk(Point::new(1.0, 0.0), Point::new(0.0, 1.0)), 2.0);
    }

    /// `arc` is `closest_edge`'s arc bit for bit: on a grid whose steps are exact binary
    /// fractions (so the diagonals, where edges tie, are hit exactly), outside the table
    /// (clamped) and at points no grid holds.
    #[test]
    fn the_arc_alone_is_the_edge_points_arc_to_the_bit() {
        let mut ties = 0;
        for i in -8..=48 {
            for j in -8..=24 {
                let p = Point::new(i as f64 * 0.125, j as f64 * 0.125);
                assert_eq!(T.arc(p).to_bits(), T.closest_edge(p).arc.to_bits(), "{p:?}");
                let (_, _, d) = T.edge_distances(p);
                ties += usize::from((1..4).any(|k| d[..k].contains(&d[k])));
            }
        }
        assert!(ties > 50, "{ties} ties on the grid");
        let mut x = 0.37_f64;
        for _ in 0..2000 {
            // A deterministic spread of points a grid does not hold.
            x = (x * 997.0 + 0.123).fract();
            let p = Point::new(-1.0 + 6.0 * x, -1.0 + 4.0 * (x * 31.0).fract());
            assert_eq!(T.arc(p).to_bits(), T.closest_edge(p).arc.to_bits(), "{p:?}");
        }
    }
}

#[cfg(test)]
mod reach_tests {
    use super::*;

    const T: Table = Table {
        width: 1200.0,
        height: 800.0,
    };

    /// Brute force: which of many evenly spaced perimeter points are within `r` of `p`.
    fn sampled(p: Point, r: f64) -> Vec<(f64, bool)> {
        let n = 4000;
        (0..n)
            .map(|i| {
                let arc = T.perimeter() * i as f64 / n as f64;
                (arc, T.at_arc(arc).dist(p) <= r)
            })
            .collect()
    }

    #[test]
    fn arcs_and_points_convert_both_ways() {
        for arc in [0.0, 300.0, 1200.0, 1500.0, 2000.0, 2500.0, 3900.0] {
            let p = T.at_arc(arc);
            assert!((T.arc_on_perimeter(p).unwrap() - arc).abs() < 1e-9, "{arc}");
        }
        assert_eq!(T.at_arc(4000.0 + 10.0), Point::new(10.0, 0.0));
        assert!(T.arc_on_perimeter(Point::new(600.0, 400.0)).is_none());
    }

    #[test]
    fn the_stretches_reaching_a_point_are_exactly_the_perimeter_within_reach() {
        let cases = [
            (Point::new(600.0, 100.0), 300.0),  // one edge
            (Point::new(100.0, 100.0), 300.0),  // a corner: bottom and left, across arc 0
            (Point::new(1150.0, 750.0), 200.0), // the far corner
            (Point::new(600.0, 400.0), 450.0),  // top and bottom, not the sides
            (Point::new(600.0, 400.0), 300.0),  // nothing
            (Point::new(600.0, 400.0), 2000.0), // everything
        ];
        for (p, r) in cases {
            let st = T.reaching(p, r);
            for w in st.windows(2) {
                assert!(w[0].hi < w[1].lo, "{p:?} {r}: {st:?}");
            }
            for (arc, near) in sampled(p, r) {
                let inside = st.iter().any(|s| s.contains(arc));
                assert_eq!(inside, near, "{p:?} r {r}: arc {arc}, {st:?}");
            }
        }
        // Reached at all exactly when the perimeter is within reach.
        for (p, r) in cases {
            assert_eq!(
                !T.reaching(p, r).is_empty(),
                T.perimeter_distance(p) <= r,
                "{p:?}"
            );
        }
        // The corner case is two stretches meeting at arc 0 / the perimeter.
        let corner = T.reaching(Point::new(100.0, 100.0), 300.0);
        assert_eq!(corner.len(), 2, "{corner:?}");
        assert_eq!(corner[0].lo, 0.0);
        assert_eq!(corner[1].hi, T.perimeter());
    }
}
