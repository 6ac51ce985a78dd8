//! Grasp clearance: do the open fingers and the descending gripper clear the neighbouring
//! objects and the table?
//!
//! The Fetch's fingers open 10 cm around an 8 cm object: a neighbour a few centimetres away
//! along the line the fingers open on is where a finger comes down. The IK answers "can the
//! arm get there", this module answers "does the hand fit there", so the grasp yaw can be
//! chosen to clear the neighbours (the fingers come down across the gap, not into a
//! neighbour) and a grasp no yaw clears is refused with what it would hit.
//!
//! The gripper is the tip link's collision boxes (the palm) and those of the links hung on
//! it by prismatic joints (the fingers), from the URDF, with each finger opened so the gap
//! between the fingers' inner faces is the commanded opening. Objects are upright cylinders
//! standing on the table, the table a slab under its top. The motion checked is the straight
//! vertical descent from the pre-grasp to the grasp: the volume a box sweeps moving along
//! one of its own axes is a longer box, so each part is checked as that longer box, exactly.
//!
//! Geometry queries are parry's (`parry3d-f64`, built on glam); this crate speaks nalgebra,
//! so poses are converted at the calls into parry and nowhere else.

use crate::error::ModelError;
use crate::table::TableGeometry;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use parry3d_f64::math::{Pose as PPose, Rotation as PRot, Vector as PVec};
use parry3d_f64::query;
use parry3d_f64::shape::{Cuboid, Cylinder, Shape};
use std::fmt;

/// One collision box of the gripper, posed in the tip link's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct GripperPart {
    /// The URDF link it belongs to.
    pub link: String,
    pub half_extents: Vector3<f64>,
    pub pose: Isometry3<f64>,
}

/// The gripper's collision boxes, fingers open to a given width.
#[derive(Clone, Debug, PartialEq)]
pub struct Gripper {
    pub parts: Vec<GripperPart>,
}

/// What a part of the gripper would hit.
#[derive(Clone, Debug, PartialEq)]
pub enum Obstacle {
    Table,
    Object(String),
}

/// The nearest obstacle closer than allowed.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// The gripper link.
    pub part: String,
    pub obstacle: Obstacle,
    /// Distance between them (m); 0 when they touch or overlap.
    pub distance: f64,
}

impl fmt::Display for Contact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let what = match &self.obstacle {
            Obstacle::Table => "the table".to_string(),
            Obstacle::Object(n) => format!("`{n}`"),
        };
        if self.distance <= 0.0 {
            write!(f, "{} would hit {what}", self.part)
        } else {
            write!(
                f,
                "{} would pass {:.1} mm from {what}",
                self.part,
                self.distance * 1e3
            )
        }
    }
}

/// The scene a grasp must clear: the table and the objects on it (world frame).
#[derive(Clone, Copy, Debug)]
pub struct Surroundings<'a> {
    pub table: &'a TableGeometry,
    /// Objects on the table, by name and centre.
    pub objects: &'a [(&'a str, [f64; 2])],
    /// Every object is an upright cylinder of this radius and height (m).
    pub radius: f64,
    pub height: f64,
    /// The least distance (m) the gripper must keep from a neighbour and from the table.
    pub margin: f64,
    /// The object being grasped or placed, if among `objects`: the fingers close on it, so
    /// it only has to fit between them (margin 0).
    pub target: Option<&'a str>,
}

impl Gripper {
    /// The gripper of the bundled Fetch description, open `open_width` m.
    pub fn fetch(open_width: f64) -> Result<Self, ModelError> {
        Self::from_urdf_str(crate::model::FETCH_URDF, "gripper_link", open_width)
    }

    /// The collision boxes of `tip_link` and of the links jointed to it, with every
    /// prismatic (finger) joint set so that the finger's inner face is `open_width / 2`
    /// from the tip frame's origin.
    pub fn from_urdf_str(text: &str, tip_link: &str, open_width: f64) -> Result<Self, ModelError> {
        if !(open_width.is_finite() && open_width > 0.0) {
            return Err(ModelError::Config(format!(
                "the gripper opening must be positive, got {open_width}"
            )));
        }
        let robot =
            urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        let link = |name: &str| {
            robot
                .links
                .iter()
                .find(|l| l.name == name)
                .ok_or_else(|| ModelError::MissingLink(name.to_string()))
        };
        let mut parts = boxes(link(tip_link)?, &Isometry3::identity())?;
        for j in robot.joints.iter().filter(|j| j.parent.link == tip_link) {
            let origin = pose_of(&j.origin.xyz, &j.origin.rpy, &j.name)?;
            let at = match j.joint_type {
                urdf_rs::JointType::Fixed => origin,
                urdf_rs::JointType::Prismatic => {
                    let child = link(&j.child.link)?;
                    finger_pose(j, &origin, child, open_width)?
                }
                _ => continue,
            };
            parts.extend(boxes(link(&j.child.link)?, &at)?);
        }
        if parts.is_empty() {
            return Err(ModelError::BadGeometry {
                joint: tip_link.to_string(),
                field: "collision",
                reason: "the gripper has no box collision geometry".into(),
            });
        }
        Ok(Self { parts })
    }

    /// The nearest obstacle closer than allowed to the gripper posed at `tip` (world frame)
    /// and swept `sweep` m straight up (the descent from the pre-grasp), or `None` when it
    /// clears everything.
    pub fn contact(
        &self,
        tip: &Isometry3<f64>,
        sweep: f64,
        around: &Surroundings<'_>,
    ) -> Option<Contact> {
        let t = around.table;
        let slab = Cuboid::new(PVec::new(t.width / 2.0, t.depth / 2.0, 0.01));
        let c = t.to_world([t.width / 2.0, t.depth / 2.0]);
        let slab_at = Isometry3::from_parts(
            Translation3::new(c[0], c[1], t.height - 0.01),
            UnitQuaternion::from_euler_angles(0.0, 0.0, t.corner.yaw),
        );
        let can = Cylinder::new(around.height / 2.0, around.radius);
        // parry's cylinders stand along their y axis: turn it up.
        let upright = UnitQuaternion::from_euler_angles(std::f64::consts::FRAC_PI_2, 0.0, 0.0);
        let mut worst: Option<Contact> = None;
        for part in &self.parts {
            let (shape, at) = swept(part, tip, sweep);
            let mut consider = |obstacle: Obstacle, other: &dyn Shape, pose: &Isometry3<f64>| {
                let margin = match (&obstacle, around.target) {
                    (Obstacle::Object(n), Some(t)) if n == t => 0.0,
                    _ => around.margin,
                };
                // A pair parry cannot answer counts as touching: refuse rather than guess.
                let d = query::distance(&to_parry(&at), &shape, &to_parry(pose), other)
                    .map_or(0.0, |d| d.distance);
                let touching = if margin > 0.0 { d < margin } else { d <= 0.0 };
                if touching && worst.as_ref().is_none_or(|w| d < w.distance) {
                    worst = Some(Contact {
                        part: part.link.clone(),
                        obstacle,
                        distance: d.max(0.0),
                    });
                }
            };
            consider(Obstacle::Table, &slab, &slab_at);
            for (name, p) in around.objects {
                let pose = Isometry3::from_parts(
                    Translation3::new(p[0], p[1], t.height + around.height / 2.0),
                    upright,
                );
                consider(Obstacle::Object(name.to_string()), &can, &pose);
            }
        }
        worst
    }
}

/// `part` at `tip`, and the box it sweeps moving `sweep` m up the world z axis. The parts'
/// axes are the tip frame's, and an overhand tip has one axis vertical; for any other
/// orientation the longest extent is taken along the box axis nearest the vertical, which
/// over-approximates the sweep by at most the tilt.
fn swept(part: &GripperPart, tip: &Isometry3<f64>, sweep: f64) -> (Cuboid, Isometry3<f64>) {
    let at = tip * part.pose;
    let up_local = at.rotation.inverse() * Vector3::z();
    let axis = (0..3)
        .max_by(|&a, &b| up_local[a].abs().total_cmp(&up_local[b].abs()))
        .unwrap_or(2);
    let mut he = part.half_extents;
    let s = sweep.max(0.0);
    he[axis] += s / 2.0;
    let shift = at.rotation * (Vector3::ith(axis, 1.0) * up_local[axis].signum() * s / 2.0);
    let centre = Isometry3::from_parts(
        Translation3::from(at.translation.vector + shift),
        at.rotation,
    );
    (Cuboid::new(PVec::new(he.x, he.y, he.z)), centre)
}

/// The one place nalgebra poses become parry's.
fn to_parry(p: &Isometry3<f64>) -> PPose {
    let t = p.translation.vector;
    let q = p.rotation.quaternion();
    PPose::from_parts(
        PVec::new(t.x, t.y, t.z),
        PRot::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

fn pose_of(xyz: &[f64; 3], rpy: &[f64; 3], whose: &str) -> Result<Isometry3<f64>, ModelError> {
    if !xyz.iter().chain(rpy).all(|v| v.is_finite()) {
        return Err(ModelError::BadGeometry {
            joint: whose.to_string(),
            field: "origin",
            reason: format!("non-finite value in {xyz:?} {rpy:?}"),
        });
    }
    Ok(Isometry3::from_parts(
        Translation3::new(xyz[0], xyz[1], xyz[2]),
        UnitQuaternion::from_euler_angles(rpy[0], rpy[1], rpy[2]),
    ))
}

/// The link's box collision shapes, posed by `at` (link frame in the tip frame).
fn boxes(link: &urdf_rs::Link, at: &Isometry3<f64>) -> Result<Vec<GripperPart>, ModelError> {
    let mut out = Vec::new();
    for c in &link.collision {
        let urdf_rs::Geometry::Box { size } = &c.geometry else {
            return Err(ModelError::BadGeometry {
                joint: link.name.clone(),
                field: "collision",
                reason: "only box collision geometry is supported for the gripper".into(),
            });
        };
        if !size.iter().all(|s| s.is_finite() && *s > 0.0) {
            return Err(ModelError::BadGeometry {
                joint: link.name.clone(),
                field: "collision box size",
                reason: format!("{:?} must be positive", &size[..]),
            });
        }
        out.push(GripperPart {
            link: link.name.clone(),
            half_extents: Vector3::new(size[0], size[1], size[2]) / 2.0,
            pose: at * pose_of(&c.origin.xyz, &c.origin.rpy, &link.name)?,
        });
    }
    Ok(out)
}

/// A finger's link pose with its prismatic joint opened so that its inner face (the box side
/// nearest the tip axis, along the joint axis) is `open_width / 2` out.
fn finger_pose(
    j: &urdf_rs::Joint,
    origin: &Isometry3<f64>,
    child: &urdf_rs::Link,
    open_width: f64,
) -> Result<Isometry3<f64>, ModelError> {
    let a = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let n = a.norm();
    if !(n.is_finite() && n > 1e-9) {
        return Err(ModelError::BadGeometry {
            joint: j.name.clone(),
            field: "axis",
            reason: "zero-length or non-finite axis".into(),
        });
    }
    // The axis in the tip frame.
    let a_tip = origin.rotation * (a / n);
    let inner = boxes(child, &Isometry3::identity())?
        .iter()
        .map(|b| {
            // The box's extent along the axis, about its centre's offset along it.
            let r = (origin.rotation * b.pose.rotation).inverse() * a_tip;
            let e = r.x.abs() * b.half_extents.x
                + r.y.abs() * b.half_extents.y
                + r.z.abs() * b.half_extents.z;
            (origin * b.pose).translation.vector.dot(&a_tip) - e
        })
        .fold(f64::INFINITY, f64::min);
    let q = open_width / 2.0 - inner;
    let (lo, hi) = (j.limit.lower, j.limit.upper);
    if !(q >= lo - 1e-9 && q <= hi + 1e-9) {
        return Err(ModelError::Config(format!(
            "opening the gripper {open_width} m needs joint `{}` at {q:.4}, outside its \
             limits [{lo}, {hi}]",
            j.name
        )));
    }
    Ok(origin * Translation3::from(a / n * q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::GraspTarget;
    use rearrange_types::Pose2;

    fn table() -> TableGeometry {
        TableGeometry {
            corner: Pose2::new(0.0, 0.0, 0.0),
            width: 1.2,
            depth: 0.8,
            height: 0.72,
        }
    }

    /// The tip over `p` at the object's top, fingers opening across `yaw + pi/2`.
    fn tip(p: [f64; 2], yaw: f64) -> Isometry3<f64> {
        GraspTarget {
            position: [p[0], p[1], 0.72 + 0.06],
            yaw,
        }
        .pose()
    }

    fn around<'a>(t: &'a TableGeometry, objects: &'a [(&'a str, [f64; 2])]) -> Surroundings<'a> {
        Surroundings {
            table: t,
            objects,
            radius: 0.04,
            height: 0.06,
            margin: 0.005,
            target: Some("a"),
        }
    }

    #[test]
    fn the_fetch_fingers_open_to_the_commanded_gap() {
        let g = Gripper::fetch(0.10).unwrap();
        let fingers: Vec<_> = g
            .parts
            .iter()
            .filter(|p| p.link.contains("finger"))
            .collect();
        assert_eq!(fingers.len(), 2);
        for f in fingers {
            // Inner face at 5 cm from the axis: centre 5 cm + half the 1.5 cm thickness.
            let y = f.pose.translation.vector.y.abs();
            assert!((y - (0.05 + 0.0075)).abs() < 1e-9, "{y}");
        }
        let e = Gripper::fetch(0.20).unwrap_err();
        assert!(e.to_string().contains("outside its limits"), "{e}");
    }

    #[test]
    fn a_lone_object_is_clear_at_any_yaw() {
        let t = table();
        let objs = [("a", [0.6, 0.4])];
        let g = Gripper::fetch(0.10).unwrap();
        for k in 0..8 {
            let yaw = k as f64 * std::f64::consts::FRAC_PI_4;
            assert_eq!(
                g.contact(&tip([0.6, 0.4], yaw), 0.10, &around(&t, &objs)),
                None
            );
        }
    }

    #[test]
    fn a_neighbour_on_the_finger_line_blocks_and_turning_clears_it() {
        let t = table();
        // Neighbour 9 cm away along y: 1 cm gap between the disks.
        let objs = [("a", [0.6, 0.4]), ("b", [0.6, 0.49])];
        let g = Gripper::fetch(0.10).unwrap();
        // yaw 0: the fingers open along y, straight into b.
        let c = g
            .contact(&tip([0.6, 0.4], 0.0), 0.10, &around(&t, &objs))
            .expect("a finger comes down on b");
        assert_eq!(c.obstacle, Obstacle::Object("b".into()));
        assert!(c.part.contains("finger"), "{c}");
        assert!(c.to_string().contains("`b`"), "{c}");
        // Turned a quarter, the fingers open along x, past b's side.
        let turned = tip([0.6, 0.4], std::f64::consts::FRAC_PI_2);
        assert_eq!(g.contact(&turned, 0.10, &around(&t, &objs)), None);
    }

    #[test]
    fn the_target_only_has_to_fit_between_the_fingers() {
        let t = table();
        let objs = [("a", [0.6, 0.4])];
        let g = Gripper::fetch(0.10).unwrap();
        // Aimed 8 mm off the centre along the finger line: 2 mm of gap, no margin needed.
        assert_eq!(
            g.contact(&tip([0.6, 0.408], 0.0), 0.10, &around(&t, &objs)),
            None
        );
        // 1.5 cm off: a finger lands on the rim.
        let c = g.contact(&tip([0.6, 0.415], 0.0), 0.10, &around(&t, &objs));
        assert_eq!(c.map(|c| c.obstacle), Some(Obstacle::Object("a".into())));
    }

    #[test]
    fn the_descent_is_swept_and_the_table_counts() {
        let t = table();
        let g = Gripper::fetch(0.10).unwrap();
        let none: [(&str, [f64; 2]); 0] = [];
        // A grasp 1 cm above the top: the fingers (3 cm below the tip) go into the table.
        let low = GraspTarget {
            position: [0.6, 0.4, 0.72 + 0.01],
            yaw: 0.0,
        }
        .pose();
        let c = g.contact(&low, 0.0, &around(&t, &none)).unwrap();
        assert_eq!(c.obstacle, Obstacle::Table);
        // Swept 10 cm up, each box reaches from where it ends to 10 cm above where it
        // started: the vertical extent grows by the sweep, the bottom stays.
        let at = tip([0.6, 0.4], 0.3);
        for part in &g.parts {
            let z_range = |b: &Cuboid, pose: &Isometry3<f64>| {
                let r = pose.rotation.to_rotation_matrix();
                let h = (0..3)
                    .map(|i| {
                        r[(2, i)].abs() * [b.half_extents.x, b.half_extents.y, b.half_extents.z][i]
                    })
                    .sum::<f64>();
                (pose.translation.z - h, pose.translation.z + h)
            };
            let (s0, p0) = swept(part, &at, 0.0);
            let (s1, p1) = swept(part, &at, 0.10);
            let (lo0, hi0) = z_range(&s0, &p0);
            let (lo1, hi1) = z_range(&s1, &p1);
            assert!(
                (lo1 - lo0).abs() < 1e-9 && (hi1 - hi0 - 0.10).abs() < 1e-9,
                "{}",
                part.link
            );
        }
    }
}
