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

/// The planner's reach (`robot.reach` of an instance, #32): the radius of the disk around a
/// stand's foot on the table's perimeter within which an overhand grasp always works from
/// the base standing there.
///
/// The base stands `base_radius + clearance` out from the foot, facing into the table
/// ([`crate::TableGeometry::stand_pose`]): straight out from a point of an edge, and
/// diagonally out from a corner. The disk is measured with the full reach test the executor
/// resolves every grasp with ([`crate::TableGeometry::overhand_grasp`]: pre-grasp above,
/// the forearm above the table, the torso free), over the table points an object's centre
/// can be at (at least `min_depth`, an object's radius, in from every edge; the point at
/// the foot itself is too close under the shoulder to reach). Probes run from the foot into
/// the table: rays 5 degrees apart and the lines `min_depth` in along each edge, from a
/// straight edge and from a corner. Each probe is walked out in 1 cm steps to its first
/// refused point, bisected to 1 mm; the disk is the nearest refusal's distance from the foot
/// over all probes (capped at 1.5 m). A caller takes a safety margin off it for the probes'
/// gaps and the base's arrival error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct ReachDisk {
    /// The disk's radius (m).
    pub radius: f64,
    /// Where the nearest refusal was: `"edge"` or `"corner"`, and the table-frame point
    /// (m, the foot at the origin, the table at y >= 0, and x >= 0 for a corner).
    pub limited_by: (&'static str, [f64; 2]),
}

/// Builds the [`ReachDisk`] for a table top at `height` (m), objects `object_height` tall
/// whose centres are at least `min_depth` in from an edge, pre-grasps `pregrasp_height`
/// above them, and the base's `approach`.
pub fn reach_disk(
    chain: &Chain,
    height: f64,
    object_height: f64,
    pregrasp_height: f64,
    min_depth: f64,
    approach: &crate::Approach,
) -> ReachDisk {
    const CAP: f64 = 1.5;
    const STEP: f64 = 0.01;
    // A table large enough that no probe leaves it before the arm gives out; the edge's
    // foot in the middle of its bottom edge, the corner's at the origin.
    let size = 2.0 * CAP + 1.0;
    let table = crate::TableGeometry {
        corner: crate::Pose2::new(0.0, 0.0, 0.0),
        width: size,
        depth: size,
        height,
    };
    let opts = IkOptions::default();
    let m = min_depth.max(0.0);
    let deg = |k: usize| (k as f64 * 5.0).to_radians();
    // Probes as (start, direction), both relative to the foot.
    // Straight in first: usually the limit, it bounds every later probe's walk.
    let mut edge: Vec<([f64; 2], [f64; 2])> = std::iter::once(18)
        .chain((1..36).filter(|&k| k != 18))
        .map(|k| {
            let (s, c) = deg(k).sin_cos();
            ([c * m / s, m], [c, s])
        })
        .collect();
    edge.extend([([0.0, m], [1.0, 0.0]), ([0.0, m], [-1.0, 0.0])]);
    let mut corner: Vec<([f64; 2], [f64; 2])> = (1..18)
        .map(|k| {
            let (s, c) = deg(k).sin_cos();
            let t = m / s.min(c);
            ([c * t, s * t], [c, s])
        })
        .collect();
    corner.extend([([m, m], [1.0, 0.0]), ([m, m], [0.0, 1.0])]);
    let feet: [(&'static str, [f64; 2], f64, Vec<_>); 2] = [
        ("edge", [size / 2.0, 0.0], std::f64::consts::FRAC_PI_2, edge),
        ("corner", [0.0, 0.0], std::f64::consts::FRAC_PI_4, corner),
    ];
    let mut best = ReachDisk {
        radius: CAP,
        limited_by: ("edge", [0.0, CAP]),
    };
    for (what, foot, inward, probes) in feet {
        let base = table.stand_pose(foot, inward, approach);
        let ok = |p: [f64; 2]| {
            table
                .overhand_grasp(
                    chain,
                    &base,
                    [foot[0] + p[0], foot[1] + p[1]],
                    object_height,
                    pregrasp_height,
                    &opts,
                )
                .is_ok()
        };
        for (s, d) in probes {
            let at = |t: f64| [s[0] + t * d[0], s[1] + t * d[1]];
            // Only a refusal nearer the foot than the best so far can shrink the disk, and
            // refusals are the IK's slow answers (every restart fails): stop there.
            let near = best.radius;
            let Some(bad) = (0..=(CAP / STEP) as usize)
                .map(|i| i as f64 * STEP)
                .take_while(|&t| at(t)[0].hypot(at(t)[1]) < near)
                .find(|&t| !ok(at(t)))
            else {
                continue;
            };
            let mut hi = bad;
            if bad > 0.0 {
                let mut lo = bad - STEP;
                while hi - lo > 1e-3 {
                    let mid = 0.5 * (lo + hi);
                    if ok(at(mid)) {
                        lo = mid;
                    } else {
                        hi = mid;
                    }
                }
            }
            let p = at(hi);
            let r = p[0].hypot(p[1]);
            if r < best.radius {
                best = ReachDisk {
                    radius: r,
                    limited_by: (what, p),
                };
            }
        }
    }
    best
}
