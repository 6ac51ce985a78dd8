//! Planar points in planner units, and the one "same place" rule.
//!
//! Points serialise as `[x, y]` so instance and plan files stay compact and match the
//! published TRLB files.

use serde::{Deserialize, Serialize};

/// A point (or disk centre) on the table, in planner units (the table's own units).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

/// Two poses are "the same place" when closer than this (planner units). Plans copy goal
/// coordinates exactly, so this only absorbs serialisation round-off.
pub const POSE_TOL: f64 = 1e-6;

impl Point {
    pub const fn new(x: f64, y: f64) -> Self {
        Self { x, y }
    }

    pub fn dist2(self, other: Point) -> f64 {
        let dx = self.x - other.x;
        let dy = self.y - other.y;
        dx * dx + dy * dy
    }

    pub fn dist(self, other: Point) -> f64 {
        self.dist2(other).sqrt()
    }

    /// The same place: within [`POSE_TOL`] of each other. Every "is this object at its
    /// goal / where the plan picks it" question goes through here.
    #[inline]
    pub fn same_place(self, other: Point) -> bool {
        self.dist2(other) <= POSE_TOL * POSE_TOL
    }

    pub fn is_finite(self) -> bool {
        self.x.is_finite() && self.y.is_finite()
    }

    /// Bit pattern of both coordinates; used to hash arrangements exactly. `-0.0` is folded
    /// into `0.0` so equal points hash equally.
    pub fn key(self) -> (u64, u64) {
        ((self.x + 0.0).to_bits(), (self.y + 0.0).to_bits())
    }
}

impl From<[f64; 2]> for Point {
    fn from(v: [f64; 2]) -> Self {
        Self::new(v[0], v[1])
    }
}

impl From<Point> for [f64; 2] {
    fn from(p: Point) -> Self {
        [p.x, p.y]
    }
}

impl std::fmt::Display for Point {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "({:.3}, {:.3})", self.x, self.y)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_place_is_within_the_tolerance() {
        let a = Point::new(1.0, 2.0);
        assert!(a.same_place(Point::new(1.0 + 0.9e-6, 2.0)));
        assert!(!a.same_place(Point::new(1.0 + 1.1e-6, 2.0)));
        assert!(!a.same_place(Point::new(1.0, 2.0 + 1.0)));
    }
}
