//! Planar points (from [`rearrange_types`]) and the search-side helpers on them.

pub use rearrange_types::point::{POSE_TOL, Point};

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

/// Every object of `arr` is at its place in `goal`.
pub fn all_at_goal(arr: &[Point], goal: &[Point]) -> bool {
    arr.iter().zip(goal).all(|(p, g)| p.same_place(*g))
}
