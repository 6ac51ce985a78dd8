//! A precomputed reach map: for one torso height and one grasp height, the farthest
//! overhand-grasp distance along each bearing from the shoulder-pan axis.
//!
//! The map is built by bisection on the IK itself along rays, so it is only a fast, slightly
//! conservative summary of the IK: [`ReachMap::contains`] interpolates between bearings by
//! taking the smaller neighbour, and the tests check both sides of the boundary against the
//! IK. Use it to decide which table points need which base stop; use the IK for the answer.

use crate::kinematics::{GraspTarget, IkOptions, Torso, ready_pose};
use crate::model::Chain;
use serde::Serialize;

/// Reach along sampled bearings.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ReachMap {
    pub torso: f64,
    /// Grasp height in the base frame (m).
    pub z: f64,
    /// Shoulder-pan axis position in the base frame (x, y).
    pub pan_axis: [f64; 2],
    /// Sampled bearings (rad), increasing.
    pub bearings: Vec<f64>,
    /// Nearest reachable radius per bearing (m from the pan axis; close in, the arm cannot
    /// fold enough).
    pub r_min: Vec<f64>,
    /// Farthest reachable radius per bearing, `0` when nothing on the ray is reachable.
    pub r_max: Vec<f64>,
}

/// Ray scan step before bisection (m).
const SCAN: f64 = 0.02;

impl ReachMap {
    /// Builds the map for `torso` and grasp height `z` over `bearings` (increasing): each
    /// ray is scanned in 2 cm steps from 0.1 m to 1.5 m for its first reachable interval,
    /// whose ends are then bisected to 1 mm.
    pub fn build(chain: &Chain, torso: f64, z: f64, bearings: &[f64]) -> Self {
        let pan = chain.pan_axis(torso);
        let opts = IkOptions::default();
        let reach = |theta: f64, r: f64| {
            let t = GraspTarget {
                position: [pan[0] + r * theta.cos(), pan[1] + r * theta.sin(), z],
                yaw: theta,
            };
            chain
                .ik(&t, Torso::Fixed(torso), &ready_pose(torso), &opts)
                .is_ok()
        };
        let bisect = |th: f64, mut lo: f64, mut hi: f64, inner: bool| {
            // `inner`: lo unreachable, hi reachable; else lo reachable, hi not.
            while hi - lo > 1e-3 {
                let mid = 0.5 * (lo + hi);
                if reach(th, mid) != inner {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            if inner { hi } else { lo }
        };
        let (mut r_min, mut r_max) = (Vec::new(), Vec::new());
        for &th in bearings {
            let steps: Vec<f64> = (0..=70).map(|k| 0.1 + k as f64 * SCAN).collect();
            let Some(a) = steps.iter().position(|&r| reach(th, r)) else {
                r_min.push(0.0);
                r_max.push(0.0);
                continue;
            };
            let b = steps[a..]
                .iter()
                .position(|&r| !reach(th, r))
                .map_or(steps.len() - 1, |k| a + k - 1);
            let lo = if a == 0 {
                steps[0]
            } else {
                bisect(th, steps[a - 1], steps[a], true)
            };
            let hi = bisect(th, steps[b], steps[b] + SCAN, false);
            r_min.push(lo);
            r_max.push(hi);
        }
        Self {
            torso,
            z,
            pan_axis: pan,
            bearings: bearings.to_vec(),
            r_min,
            r_max,
        }
    }

    /// Reachable radii `(r_min, r_max)` (m from the pan axis) along `theta`: the narrower of
    /// the two neighbouring samples, `None` outside the sampled bearings or where a
    /// neighbour reaches nothing.
    pub fn interval_at(&self, theta: f64) -> Option<(f64, f64)> {
        let b = &self.bearings;
        if theta < b[0] - 1e-12 || theta > b[b.len() - 1] + 1e-12 {
            return None;
        }
        let i = b.partition_point(|&x| x < theta);
        let (lo, hi) = if i < b.len() && (b[i] - theta).abs() < 1e-12 {
            (self.r_min[i], self.r_max[i])
        } else {
            let i = i.clamp(1, b.len() - 1);
            (
                self.r_min[i - 1].max(self.r_min[i]),
                self.r_max[i - 1].min(self.r_max[i]),
            )
        };
        (hi > 0.0 && lo < hi).then_some((lo, hi))
    }

    /// Is the base-frame point `(x, y)` (at the map's height) inside the map?
    pub fn contains(&self, x: f64, y: f64) -> bool {
        let (dx, dy) = (x - self.pan_axis[0], y - self.pan_axis[1]);
        let r = dx.hypot(dy);
        let th = dy.atan2(dx);
        self.interval_at(th)
            .is_some_and(|(lo, hi)| r >= lo && r <= hi)
    }
}

impl Chain {
    /// Where the shoulder-pan axis meets the floor plane, in the base frame.
    pub fn pan_axis(&self, torso: f64) -> [f64; 2] {
        let mut q = crate::kinematics::ready_pose(torso);
        q[1] = 0.0;
        let mut t = nalgebra::Isometry3::identity();
        for j in &self.joints[..=self.actuated[1]] {
            let qi = j.dof.map_or(0.0, |d| q[d]);
            t *= j.transform(qi);
        }
        [t.translation.vector.x, t.translation.vector.y]
    }
}
