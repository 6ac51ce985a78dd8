//! Forward and inverse kinematics of torso + 7-DOF arm, in the base frame.
//!
//! FK multiplies the chain's constant origins and joint motions. The geometric Jacobian
//! comes from the same pass (joint axes and positions in the base frame), so FK and IK can
//! never disagree about the chain.
//!
//! IK is damped least squares on the 6-D pose error (position, and rotation as the axis-
//! angle of `R_target * R^T`), with joint limits enforced by clamping after every step and
//! seeded random restarts. An answer is returned only when FK of it is within
//! [`IkOptions::position_tol`] and [`IkOptions::rotation_tol`] of the target; otherwise the
//! target is reported unreachable with the best residual seen, never approximated.

use crate::model::{Chain, DOF, JointKind};
use nalgebra::{
    Isometry3, Matrix6, SMatrix, SVector, Translation3, UnitQuaternion, Vector3, Vector6,
};
use rearrange_types::{SplitMixRng, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use thiserror::Error;

/// Joint positions: torso (m), then the seven arm joints (rad), in chain order.
pub type Joints = SVector<f64, DOF>;

type Jacobian = SMatrix<f64, 6, DOF>;

/// Overhand grasp target in the base frame: the tip frame at `position`, its approach (x)
/// axis pointing straight down, rotated by `yaw` about the vertical.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GraspTarget {
    pub position: [f64; 3],
    pub yaw: f64,
}

impl GraspTarget {
    /// The tip pose: `Rz(yaw) * Ry(pi/2)` maps the tip's x axis to -z (down) and its z axis
    /// to the horizontal direction `yaw`.
    pub fn pose(&self) -> Isometry3<f64> {
        let [x, y, z] = self.position;
        Isometry3::from_parts(
            Translation3::new(x, y, z),
            UnitQuaternion::from_euler_angles(0.0, 0.0, self.yaw)
                * UnitQuaternion::from_euler_angles(0.0, FRAC_PI_2, 0.0),
        )
    }

    /// The same target `dz` higher.
    pub fn raised(&self, dz: f64) -> Self {
        let [x, y, z] = self.position;
        Self {
            position: [x, y, z + dz],
            yaw: self.yaw,
        }
    }
}

/// What the torso may do during IK.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Torso {
    /// Held at this height (m), within its limits.
    Fixed(f64),
    /// Free within its limits.
    Free,
}

/// IK tunables.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IkOptions {
    /// Accept when FK is this close in position (m).
    pub position_tol: f64,
    /// ... and in rotation (rad).
    pub rotation_tol: f64,
    pub max_iterations: usize,
    /// Random restarts after the seeded start.
    pub restarts: usize,
    /// Damping of the least-squares step.
    pub damping: f64,
    /// Largest joint change per iteration (rad or m), for stability far from the target.
    pub max_step: f64,
    /// Seed of the restart generator; the same seed gives the same answer.
    pub seed: u64,
    /// When set, every arm joint frame from the elbow on must stay this high (m, base
    /// frame): keeps the forearm above the table top.
    pub min_joint_height: Option<f64>,
}

impl Default for IkOptions {
    fn default() -> Self {
        Self {
            position_tol: 1e-4,
            rotation_tol: 1e-3,
            max_iterations: 150,
            restarts: 24,
            damping: 0.05,
            max_step: 0.25,
            seed: 1,
            min_joint_height: None,
        }
    }
}

/// Why IK gave no answer.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum IkError {
    #[error(
        "target {target:?} is unreachable: best residual {pos_err:.4} m, {rot_err_deg:.2} deg after {tries} tries"
    )]
    Unreachable {
        target: GraspTarget,
        pos_err: f64,
        rot_err_deg: f64,
        tries: usize,
    },
    #[error("torso height {0} m is outside its limits [{1}, {2}]")]
    TorsoOutOfRange(f64, f64, f64),
    #[error("target {0:?} is not finite")]
    NotFinite(GraspTarget),
}

/// A "ready" pose to start IK from: arm forward, elbow up, wrist pointing down.
pub fn ready_pose(torso: f64) -> Joints {
    Joints::from_column_slice(&[torso, 0.0, -0.4, 0.0, 1.0, 0.0, 0.9, 0.0])
}

impl Chain {
    /// Tip pose in the base frame.
    pub fn fk(&self, q: &Joints) -> Isometry3<f64> {
        self.frames(q).1
    }

    /// (each joint's frame in the base frame after its origin, tip pose).
    fn frames(&self, q: &Joints) -> (Vec<Isometry3<f64>>, Isometry3<f64>) {
        let mut t = Isometry3::identity();
        let mut frames = Vec::with_capacity(self.joints.len());
        for j in &self.joints {
            frames.push(t * j.origin);
            let qi = j.dof.map_or(0.0, |d| q[d]);
            t *= j.transform(qi);
        }
        (frames, t)
    }

    /// Geometric Jacobian of the tip (rows: linear, angular) and the tip pose.
    pub fn jacobian(&self, q: &Joints) -> (Jacobian, Isometry3<f64>) {
        let (frames, tip) = self.frames(q);
        let p_tip = tip.translation.vector;
        let mut jac = Jacobian::zeros();
        for (j, f) in self.joints.iter().zip(&frames) {
            let Some(d) = j.dof else { continue };
            let w = f.rotation * j.axis.into_inner();
            let (lin, ang) = match j.kind {
                JointKind::Prismatic => (w, Vector3::zeros()),
                _ => (w.cross(&(p_tip - f.translation.vector)), w),
            };
            jac.fixed_view_mut::<3, 1>(0, d).copy_from(&lin);
            jac.fixed_view_mut::<3, 1>(3, d).copy_from(&ang);
        }
        (jac, tip)
    }

    /// Positions (base frame) of the joints from the elbow to the tip, for clearance checks.
    pub fn forearm_points(&self, q: &Joints) -> Vec<Vector3<f64>> {
        let (frames, tip) = self.frames(q);
        let elbow = self.actuated[4];
        frames[elbow..]
            .iter()
            .map(|f| f.translation.vector)
            .chain(std::iter::once(tip.translation.vector))
            .collect()
    }

    /// Clamps to the limits; continuous joints wrap to (-pi, pi].
    pub fn clamp(&self, q: &mut Joints) {
        for d in 0..DOF {
            let j = self.dof_joint(d);
            q[d] = match j.kind {
                JointKind::Continuous => wrap_angle(q[d]),
                _ => q[d].clamp(j.lower, j.upper),
            };
        }
    }

    /// Are all joints within their limits (continuous ones always are)?
    pub fn within_limits(&self, q: &Joints) -> bool {
        (0..DOF).all(|d| {
            let j = self.dof_joint(d);
            q[d].is_finite()
                && (j.kind == JointKind::Continuous || (j.lower..=j.upper).contains(&q[d]))
        })
    }

    /// Joints reaching `target` (see the module docs), starting from `seed` then from
    /// random restarts.
    pub fn ik(
        &self,
        target: &GraspTarget,
        torso: Torso,
        seed: &Joints,
        opts: &IkOptions,
    ) -> Result<Joints, IkError> {
        if !(target.position.iter().all(|x| x.is_finite()) && target.yaw.is_finite()) {
            return Err(IkError::NotFinite(*target));
        }
        let (tlo, thi) = self.limits(0);
        if let Torso::Fixed(h) = torso
            && !(tlo..=thi).contains(&h)
        {
            return Err(IkError::TorsoOutOfRange(h, tlo, thi));
        }
        let goal = target.pose();
        let mut rng = SplitMixRng::seed_from_u64(opts.seed);
        let mut best = (f64::INFINITY, f64::INFINITY);
        let tries = opts.restarts + 1;
        for attempt in 0..tries {
            let mut q = if attempt == 0 {
                *seed
            } else {
                self.random_joints(&mut rng)
            };
            if let Torso::Fixed(h) = torso {
                q[0] = h;
            }
            self.clamp(&mut q);
            if let Some((q, pe, re)) = self.descend(&goal, q, torso, opts) {
                if pe <= opts.position_tol && re <= opts.rotation_tol {
                    let clear = opts
                        .min_joint_height
                        .is_none_or(|h| self.forearm_points(&q).iter().all(|p| p.z >= h));
                    if clear {
                        return Ok(q);
                    }
                }
                if pe + re < best.0 + best.1 {
                    best = (pe, re);
                }
            }
        }
        Err(IkError::Unreachable {
            target: *target,
            pos_err: best.0,
            rot_err_deg: best.1.to_degrees(),
            tries,
        })
    }

    /// One damped-least-squares descent; returns the final joints and residuals.
    fn descend(
        &self,
        goal: &Isometry3<f64>,
        mut q: Joints,
        torso: Torso,
        opts: &IkOptions,
    ) -> Option<(Joints, f64, f64)> {
        let lambda2 = opts.damping * opts.damping;
        for _ in 0..opts.max_iterations {
            let (mut jac, tip) = self.jacobian(&q);
            let e = pose_error(goal, &tip);
            let (pe, re) = (e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm());
            if pe <= opts.position_tol * 0.5 && re <= opts.rotation_tol * 0.5 {
                return Some((q, pe, re));
            }
            if matches!(torso, Torso::Fixed(_)) {
                jac.column_mut(0).fill(0.0);
            }
            let jjt = jac * jac.transpose() + Matrix6::identity() * lambda2;
            let y = jjt.lu().solve(&e)?;
            let mut dq = jac.transpose() * y;
            let m = dq.amax();
            if m > opts.max_step {
                dq *= opts.max_step / m;
            }
            q += dq;
            self.clamp(&mut q);
        }
        let tip = self.fk(&q);
        let e = pose_error(goal, &tip);
        Some((q, e.fixed_rows::<3>(0).norm(), e.fixed_rows::<3>(3).norm()))
    }

    fn random_joints(&self, rng: &mut SplitMixRng) -> Joints {
        let mut q = Joints::zeros();
        for d in 0..DOF {
            let j = self.dof_joint(d);
            let (lo, hi) = if j.kind == JointKind::Continuous {
                (-PI, PI)
            } else {
                (j.lower, j.upper)
            };
            q[d] = lo + (hi - lo) * rng.f64();
        }
        q
    }
}

/// Position and rotation error from `tip` to `goal`, both in the base frame.
pub fn pose_error(goal: &Isometry3<f64>, tip: &Isometry3<f64>) -> Vector6<f64> {
    let dp = goal.translation.vector - tip.translation.vector;
    let dr = (goal.rotation * tip.rotation.inverse()).scaled_axis();
    Vector6::new(dp.x, dp.y, dp.z, dr.x, dr.y, dr.z)
}
