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

/// Table plus the common disk radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scene {
    pub table: Table,
    pub radius: f64,
    min_sep2: f64,
    margin: f64,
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
        }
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

    /// The disk lies on the table with the planners' margin to the edges.
    pub fn within_margin(&self, p: Point) -> bool {
        let lo = self.radius + self.margin;
        p.x >= lo && p.x <= self.table.width - lo && p.y >= lo && p.y <= self.table.height - lo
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
        let h = self.radius / 3.0;
        let lo = self.radius + self.margin;
        let (hx, hy) = (self.table.width - lo, self.table.height - lo);
        std::iter::successors(Some(lo + oy), move |y| Some(y + h))
            .take_while(move |y| *y <= hy)
            .flat_map(move |y| {
                std::iter::successors(Some(lo + ox), move |x| Some(x + h))
                    .take_while(move |x| *x <= hx)
                    .map(move |x| Point::new(x, y))
            })
    }

    /// A uniform pose whose disk lies on the table with the margin to the edges.
    pub fn sample(&self, rng: &mut Rng) -> Point {
        let lo = self.radius + self.margin;
        Point::new(
            rng.range(lo, self.table.width - lo),
            rng.range(lo, self.table.height - lo),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
