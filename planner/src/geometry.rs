//! Planar points and the few geometric helpers every other module shares.
//!
//! Points serialise as `[x, y]` so instance and plan files stay compact and match the
//! published TRLB files.

use serde::{Deserialize, Serialize};

/// A point (or disk centre) on the table, in planner units (the table's own units).
#[derive(Clone, Copy, Debug, PartialEq, Default, Serialize, Deserialize)]
#[serde(from = "[f64; 2]", into = "[f64; 2]")]
pub struct Point {
    pub x: f64,
    pub y: f64,
}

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

/// Two poses are "the same place" when closer than this (planner units). Plans copy goal
/// coordinates exactly, so this only absorbs serialisation round-off.
pub const POSE_TOL: f64 = 1e-6;

/// Exact-bit hash key of a whole arrangement (optionally with the robot pose), for duplicate
/// detection in searches. Only equality matters, never order, so any hasher is fine.
pub fn arrangement_key(arr: &[Point], robot: Option<Point>) -> Vec<u64> {
    let mut k = Vec::with_capacity(arr.len() * 2 + 2);
    for p in arr.iter().copied().chain(robot) {
        let (a, b) = p.key();
        k.push(a);
        k.push(b);
    }
    k
}
