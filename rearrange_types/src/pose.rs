//! A base pose on the floor, and when two of them are the same.

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A base pose on the floor: position (m) and heading (rad) in the world frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    pub x: f64,
    pub y: f64,
    pub yaw: f64,
}

impl Pose2 {
    pub fn new(x: f64, y: f64, yaw: f64) -> Self {
        Self { x, y, yaw }
    }

    /// A world point in this pose's frame.
    pub fn to_local(&self, p: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        let (dx, dy) = (p[0] - self.x, p[1] - self.y);
        [c * dx + s * dy, -s * dx + c * dy]
    }

    /// A point in this pose's frame in the world: the inverse of [`Pose2::to_local`].
    pub fn to_world(&self, l: [f64; 2]) -> [f64; 2] {
        let (s, c) = self.yaw.sin_cos();
        [self.x + c * l[0] - s * l[1], self.y + s * l[0] + c * l[1]]
    }

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.yaw.is_finite()
    }
}

/// Wraps an angle to (-pi, pi].
pub fn wrap_angle(a: f64) -> f64 {
    let mut x = a.rem_euclid(2.0 * PI);
    if x > PI {
        x -= 2.0 * PI;
    }
    x
}

/// When two base poses count as the same: positions closer than `position` (m) and
/// headings closer than `yaw` (rad), the headings compared modulo 2 pi (so -pi and pi are
/// the same heading).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct PoseTolerance {
    pub position: f64,
    pub yaw: f64,
}

impl PoseTolerance {
    pub fn same(&self, a: &Pose2, b: &Pose2) -> bool {
        (a.x - b.x).hypot(a.y - b.y) < self.position && wrap_angle(a.yaw - b.yaw).abs() < self.yaw
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn to_world_undoes_to_local() {
        let p = Pose2::new(1.5, -0.3, 2.2);
        for q in [[0.0, 0.0], [0.7, -1.1], [-2.0, 0.4]] {
            let back = p.to_world(p.to_local(q));
            assert!((back[0] - q[0]).abs() < 1e-12 && (back[1] - q[1]).abs() < 1e-12);
        }
        // Forward is the heading: one metre ahead of a base facing +y is +y.
        let a = Pose2::new(0.0, 0.0, PI / 2.0).to_world([1.0, 0.0]);
        assert!(a[0].abs() < 1e-12 && (a[1] - 1.0).abs() < 1e-12);
    }

    #[test]
    fn yaw_is_compared_modulo_two_pi() {
        let t = PoseTolerance {
            position: 0.01,
            yaw: 0.02,
        };
        let a = Pose2::new(1.0, 2.0, PI - 0.005);
        let b = Pose2::new(1.0, 2.0, -PI + 0.005);
        assert!(t.same(&a, &b));
        assert!(!t.same(&a, &Pose2::new(1.0, 2.0, PI - 0.05)));
        assert!(!t.same(&a, &Pose2::new(1.02, 2.0, a.yaw)));
    }

    #[test]
    fn to_local_inverts_the_pose() {
        let p = Pose2::new(1.0, -2.0, 0.7);
        let (s, c) = p.yaw.sin_cos();
        let local = [0.3, -0.4];
        let world = [
            p.x + c * local[0] - s * local[1],
            p.y + s * local[0] + c * local[1],
        ];
        let back = p.to_local(world);
        assert!((back[0] - local[0]).abs() < 1e-12 && (back[1] - local[1]).abs() < 1e-12);
        assert_eq!(wrap_angle(3.0 * PI), PI);
    }
}
