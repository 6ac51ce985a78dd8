//! The scene answers the geometric questions every planner asks: does a disk fit on the
//! table, do two disks collide, is a pose clear of an arrangement, where is a random free
//! pose. Planners never compute distances against `2R` themselves, so the collision
//! convention lives in one place.
//!
//! Convention: two disks collide when their centres are closer than `2R` (touching disks
//! do not collide). Given poses (start, goal) are used as they are; poses the planners
//! invent (buffers, generated instances) keep an extra [`Scene::margin`] so a validator that
//! also counts touching as a collision agrees with ours.

use crate::geometry::Point;
use crate::rng::Rng;

pub use rearrange_types::table::Table;

/// Table plus the common disk radius; for a mobile base with a reach (`robot.reach`), the
/// reach too: the poses the planners choose themselves (buffers) then lie within reach of
/// some stand on the perimeter.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scene {
    pub table: Table,
    pub radius: f64,
    min_sep2: f64,
    margin: f64,
    reach: Option<f64>,
}

impl Scene {
    /// `radius` and table sides must be positive and finite (checked by `Problem`).
    pub fn new(table: Table, radius: f64) -> Self {
        let margin = 1e-3 * radius;
        Self {
            table,
            radius,
            min_sep2: 4.0 * radius * radius,
            margin,
            reach: None,
        }
    }

    /// The same scene for a base that works within `reach` of the perimeter (`None`: any
    /// point).
    pub fn with_reach(mut self, reach: Option<f64>) -> Self {
        self.reach = reach;
        self
    }

    /// Some stand on the perimeter is within the reach of `p` (always, without a reach):
    /// [`Table::perimeter_distance`], the one rule `Problem::new` and the stands use too.
    #[inline]
    pub fn reachable(&self, p: Point) -> bool {
        self.reach
            .is_none_or(|r| self.table.perimeter_distance(p) <= r)
    }

    /// Extra clearance kept by poses the planners choose themselves.
    pub fn margin(&self) -> f64 {
        self.margin
    }

    /// Disks at `a` and `b` overlap: centres closer than `2R`.
    #[inline]
    pub fn overlaps(&self, a: Point, b: Point) -> bool {
        a.dist2(b) < self.min_sep2
    }

    /// Disks at `a` and `b` are at least `2R + margin` apart (the bar for new poses).
    #[inline]
    pub fn well_clear(&self, a: Point, b: Point) -> bool {
        let s = 2.0 * self.radius + self.margin;
        a.dist2(b) >= s * s
    }

    /// The whole disk lies on the table (centre in `[R, W - R] x [R, H - R]`).
    pub fn on_table(&self, p: Point) -> bool {
        let r = self.radius;
        p.x >= r && p.x <= self.table.width - r && p.y >= r && p.y <= self.table.height - r
    }

    /// The disk lies on the table with the planners' margin to the edges, and within reach
    /// ([`Scene::reachable`]): the bar for a pose a planner chooses.
    pub fn within_margin(&self, p: Point) -> bool {
        let lo = self.radius + self.margin;
        p.x >= lo
            && p.x <= self.table.width - lo
            && p.y >= lo
            && p.y <= self.table.height - lo
            && self.reachable(p)
    }

    /// Is `p` free of every pose in `others` (strict `2R` rule)?
    pub fn free_among(&self, p: Point, others: impl IntoIterator<Item = Point>) -> bool {
        others.into_iter().all(|q| !self.overlaps(p, q))
    }

    /// Is `p` at least `2R + margin` from every pose in `others`?
    pub fn clear_among(&self, p: Point, others: impl IntoIterator<Item = Point>) -> bool {
        others.into_iter().all(|q| self.well_clear(p, q))
    }

    /// The points of a square lattice with spacing `R / 3` over the poses whose disk lies on
    /// the table with the edge margin, shifted by `(ox, oy)` (each in `[0, R / 3)`), row by
    /// row: the fallback of the buffer samplers on dense tables, where uniform samples
    /// rarely land in the little free space left.
    pub fn lattice(&self, ox: f64, oy: f64) -> impl Iterator<Item = Point> + '_ {
        let (xs, ys) = self.lattice_axes(ox, oy);
        ys.into_iter()
            .flat_map(move |y| xs.clone().into_iter().map(move |x| Point::new(x, y)))
            .filter(move |p| self.reachable(*p))
    }

    /// The lattice's columns and rows (before the reach filter): from the margin by the
    /// edge plus the offset, in steps of `R / 3` accumulated, so that both scans meet the
    /// same coordinates to the bit.
    fn lattice_axes(&self, ox: f64, oy: f64) -> (Vec<f64>, Vec<f64>) {
        let h = self.radius / 3.0;
        let lo = self.radius + self.margin;
        let axis = |start: f64, end: f64| -> Vec<f64> {
            std::iter::successors(Some(start), |v| Some(v + h))
                .take_while(|v| *v <= end)
                .collect()
        };
        (
            axis(lo + ox, self.table.width - lo),
            axis(lo + oy, self.table.height - lo),
        )
    }

    /// The points of [`Scene::lattice`] clear of every pose of `others`, in the lattice's
    /// order: exactly `lattice(ox, oy)` filtered by [`Scene::clear_among`]. Found the other
    /// way round: each pose marks the lattice points nearer than `2R + margin` (a box of
    /// rows and columns around it, tested with the same predicate on the same
    /// coordinates), so a scan costs the few points near each pose instead of every point
    /// asking its neighbourhood. The dense tables' buffer scans, where most of TRLB's
    /// time on a dense table went to testing each of thousands of points.
    pub fn clear_lattice(&self, ox: f64, oy: f64, others: &[Point]) -> Vec<Point> {
        let h = self.radius / 3.0;
        let lo = self.radius + self.margin;
        let (xs, ys) = self.lattice_axes(ox, oy);
        let mut blocked = vec![false; xs.len() * ys.len()];
        let side = 2.0 * self.radius + self.margin;
        // Indices whose coordinate may lie within `side` of `c`: one step of slack each way
        // for the accumulated coordinates' rounding.
        let span = |c: f64, start: f64, len: usize| {
            let a = ((c - side - start) / h).floor() - 1.0;
            let b = ((c + side - start) / h).ceil() + 1.0;
            let clamp = |v: f64| (v.max(0.0) as usize).min(len);
            clamp(a)..clamp(b + 1.0)
        };
        for &q in others {
            for j in span(q.y, lo + oy, ys.len()) {
                for i in span(q.x, lo + ox, xs.len()) {
                    let k = j * xs.len() + i;
                    if !blocked[k] && !self.well_clear(Point::new(xs[i], ys[j]), q) {
                        blocked[k] = true;
                    }
                }
            }
        }
        let mut out = Vec::new();
        for (j, &y) in ys.iter().enumerate() {
            for (i, &x) in xs.iter().enumerate() {
                let p = Point::new(x, y);
                if !blocked[j * xs.len() + i] && self.reachable(p) {
                    out.push(p);
                }
            }
        }
        out
    }

    /// A uniform pose whose disk lies on the table with the margin to the edges and, with a
    /// reach, within it (uniform over that band: rejection, and after 32 draws outside it the
    /// last draw moved towards its nearest edge to the band's inner border). Without a reach
    /// it draws exactly two numbers, as it always has, so seeded plans stay the same.
    pub fn sample(&self, rng: &mut Rng) -> Point {
        let lo = self.radius + self.margin;
        let (w, h) = (self.table.width, self.table.height);
        let mut draw = || Point::new(rng.range(lo, w - lo), rng.range(lo, h - lo));
        let Some(r) = self.reach else {
            return draw();
        };
        let mut p = draw();
        for _ in 1..32 {
            if self.reachable(p) {
                return p;
            }
            p = draw();
        }
        if self.reachable(p) {
            return p;
        }
        // Onto the band: the nearest edge's coordinate set to `r` from that edge.
        use rearrange_types::table::Edge;
        // The margin inside the band, so float noise cannot put it just beyond.
        let r = (r - self.margin).max(lo);
        match self.table.closest_edge(p).edge {
            Edge::Left => Point::new(r, p.y),
            Edge::Right => Point::new(w - r, p.y),
            Edge::Bottom => Point::new(p.x, r),
            Edge::Top => Point::new(p.x, h - r),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The clear lattice is the lattice filtered by `clear_among`, point for point and in
    /// order: poses on and off the table, packed and sparse, offsets across the step, with
    /// and without a reach.
    #[test]
    fn the_clear_lattice_is_the_lattice_filtered_by_clear_among() {
        let table = Table {
            width: 1000.0,
            height: 700.0,
        };
        for (radius, reach) in [
            (15.0, None),
            (40.0, None),
            (40.0, Some(260.0)),
            (120.0, None),
        ] {
            let s = Scene::new(table, radius).with_reach(reach);
            let mut rng = Rng::seed_from_u64(radius as u64 + 7);
            for count in [0, 1, 30, 200] {
                let others: Vec<Point> = (0..count)
                    .map(|_| Point::new(rng.range(-50.0, 1050.0), rng.range(-50.0, 750.0)))
                    .collect();
                let (ox, oy) = (rng.range(0.0, radius / 3.0), rng.range(0.0, radius / 3.0));
                let want: Vec<Point> = s
                    .lattice(ox, oy)
                    .filter(|&p| s.clear_among(p, others.iter().copied()))
                    .collect();
                let got = s.clear_lattice(ox, oy, &others);
                assert_eq!(got, want, "R {radius}, reach {reach:?}, {count} poses");
                assert!(count < 200 || want.len() < s.lattice(ox, oy).count());
            }
        }
    }

    #[test]
    fn collision_convention() {
        let s = Scene::new(
            Table {
                width: 100.0,
                height: 100.0,
            },
            10.0,
        );
        assert!(s.overlaps(Point::new(0.0, 0.0), Point::new(19.99, 0.0)));
        assert!(!s.overlaps(Point::new(0.0, 0.0), Point::new(20.0, 0.0)));
        assert!(!s.well_clear(Point::new(0.0, 0.0), Point::new(20.0, 0.0)));
        assert!(s.on_table(Point::new(10.0, 90.0)));
        assert!(!s.on_table(Point::new(9.99, 50.0)));
        let mut r = Rng::seed_from_u64(3);
        for _ in 0..1000 {
            assert!(s.on_table(s.sample(&mut r)));
        }
    }

    #[test]
    fn with_a_reach_chosen_poses_stay_within_it() {
        let t = Table {
            width: 1200.0,
            height: 800.0,
        };
        let s = Scene::new(t, 40.0).with_reach(Some(250.0));
        let mut r = Rng::seed_from_u64(5);
        for _ in 0..2000 {
            let p = s.sample(&mut r);
            assert!(s.within_margin(p), "{p:?}");
        }
        assert!(!s.within_margin(Point::new(600.0, 400.0)));
        assert!(s.within_margin(Point::new(600.0, 200.0)));
        assert!(s.lattice(0.0, 0.0).all(|p| s.reachable(p)));
        assert!(s.lattice(0.0, 0.0).count() < Scene::new(t, 40.0).lattice(0.0, 0.0).count());
        // Without a reach, the same draws as before: two numbers per sample.
        let (mut a, mut b) = (Rng::seed_from_u64(9), Rng::seed_from_u64(9));
        let plain = Scene::new(t, 40.0);
        for _ in 0..100 {
            let p = plain.sample(&mut a);
            let lo = 40.0 + plain.margin();
            let q = Point::new(b.range(lo, 1200.0 - lo), b.range(lo, 800.0 - lo));
            assert_eq!(p, q);
        }
    }
}
