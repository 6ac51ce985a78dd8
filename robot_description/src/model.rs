//! Loading the manipulator chain from URDF.
//!
//! urdf-rs parses the file; this module then walks from the configured tip link up to the
//! base link through parent joints, checks that the configured torso and arm joints are on
//! that path with the expected types and sane limits, and keeps the path as a list of
//! [`ChainJoint`]s (fixed joints included, folded into the kinematics as constant
//! transforms). Anything it cannot use is refused with an error naming the link or joint,
//! so a wrong file fails at start-up rather than as a strange IK answer on the robot.

use crate::config::ChainConfig;
pub use crate::error::ModelError;
use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use std::collections::HashMap;
use std::path::Path;

/// How a chain joint moves.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum JointKind {
    Fixed,
    Revolute,
    /// Revolute without position limits.
    Continuous,
    Prismatic,
}

/// One joint on the base-to-tip path.
#[derive(Clone, Debug, PartialEq)]
pub struct ChainJoint {
    pub name: String,
    pub kind: JointKind,
    /// Parent link frame to joint frame (the URDF `<origin>`).
    pub origin: Isometry3<f64>,
    pub axis: Unit<Vector3<f64>>,
    /// Position limits; infinite for continuous joints.
    pub lower: f64,
    pub upper: f64,
    pub velocity: f64,
    /// Index into the actuated joint vector, for moving joints.
    pub dof: Option<usize>,
}

impl ChainJoint {
    /// Parent link frame to child link frame at joint position `q`.
    pub fn transform(&self, q: f64) -> Isometry3<f64> {
        match self.kind {
            JointKind::Fixed => self.origin,
            JointKind::Revolute | JointKind::Continuous => {
                self.origin * UnitQuaternion::from_axis_angle(&self.axis, q)
            }
            JointKind::Prismatic => self.origin * Translation3::from(self.axis.into_inner() * q),
        }
    }
}

/// The base-to-tip chain: a prismatic torso followed by a seven-joint arm.
#[derive(Clone, Debug, PartialEq)]
pub struct Chain {
    pub config: ChainConfig,
    /// Every joint from base to tip, in order.
    pub joints: Vec<ChainJoint>,
    /// Indices into `joints` of the actuated joints: torso first, then the arm in order.
    pub actuated: Vec<usize>,
}

/// Number of actuated joints: torso + 7 arm joints (the wire's joint vectors have as many).
pub use rearrange_types::DOF;

impl Chain {
    /// Loads the chain named by `config` from a URDF file.
    pub fn from_file(path: &Path, config: &ChainConfig) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        })?;
        Self::from_urdf_str(&text, config)
    }

    /// The description shipped with this crate (`urdf/fetch.urdf`) and the Fetch chain.
    pub fn fetch() -> Self {
        Self::from_urdf_str(FETCH_URDF, &ChainConfig::fetch())
            .expect("the bundled Fetch URDF is valid (tested)")
    }

    /// Loads the chain named by `config` from URDF text.
    pub fn from_urdf_str(text: &str, config: &ChainConfig) -> Result<Self, ModelError> {
        config.check()?;
        let robot =
            urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
        for link in [&config.base_link, &config.tip_link] {
            if !robot.links.iter().any(|l| &l.name == link) {
                return Err(ModelError::MissingLink(link.clone()));
            }
        }
        let by_child: HashMap<&str, &urdf_rs::Joint> = robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j))
            .collect();
        // Walk tip -> base.
        let mut path = Vec::new();
        let mut link = config.tip_link.as_str();
        while link != config.base_link {
            let Some(j) = by_child.get(link) else {
                return Err(ModelError::Disconnected(
                    config.tip_link.clone(),
                    config.base_link.clone(),
                ));
            };
            if path.len() > robot.joints.len() {
                return Err(ModelError::Parse("the joint tree has a cycle".into()));
            }
            path.push(*j);
            link = j.parent.link.as_str();
        }
        path.reverse();
        let mut wanted: Vec<&str> = vec![config.torso_joint.as_str()];
        wanted.extend(config.arm_joints.iter().map(String::as_str));
        for w in &wanted {
            if !path.iter().any(|j| j.name == *w) {
                return Err(ModelError::MissingJoint(
                    (*w).to_string(),
                    config.base_link.clone(),
                    config.tip_link.clone(),
                ));
            }
        }
        let mut joints = Vec::with_capacity(path.len());
        let mut actuated = vec![usize::MAX; DOF];
        for j in path {
            let kind = kind_of(j)?;
            let dof = wanted.iter().position(|w| *w == j.name);
            match (dof, kind) {
                (Some(0), k) if k != JointKind::Prismatic => {
                    return Err(ModelError::WrongJointType {
                        joint: j.name.clone(),
                        found: format!("{:?}", j.joint_type).to_lowercase(),
                        expected: "prismatic (torso)",
                    });
                }
                (Some(d), JointKind::Prismatic | JointKind::Fixed) if d > 0 => {
                    return Err(ModelError::WrongJointType {
                        joint: j.name.clone(),
                        found: format!("{:?}", j.joint_type).to_lowercase(),
                        expected: "revolute or continuous (arm)",
                    });
                }
                (None, k) if k != JointKind::Fixed => {
                    return Err(ModelError::UnexpectedMovingJoint {
                        joint: j.name.clone(),
                        found: format!("{:?}", j.joint_type).to_lowercase(),
                    });
                }
                _ => {}
            }
            let cj = convert(j, kind, dof)?;
            if let Some(d) = dof {
                actuated[d] = joints.len();
            }
            joints.push(cj);
        }
        // The path order must match the configured order (torso, then arm joints in order).
        if actuated.windows(2).any(|w| w[0] >= w[1]) {
            return Err(ModelError::Config(
                "the configured joints are not in base-to-tip order along the chain".into(),
            ));
        }
        Ok(Self {
            config: config.clone(),
            joints,
            actuated,
        })
    }

    /// Lower and upper limits of actuated joint `d`.
    pub fn limits(&self, d: usize) -> (f64, f64) {
        let j = &self.joints[self.actuated[d]];
        (j.lower, j.upper)
    }

    /// The actuated joint `d`.
    /// The URDF names of the actuated joints, in joint-vector order.
    pub fn joint_names(&self) -> Vec<String> {
        (0..self.actuated.len())
            .map(|d| self.dof_joint(d).name.clone())
            .collect()
    }

    pub fn dof_joint(&self, d: usize) -> &ChainJoint {
        &self.joints[self.actuated[d]]
    }
}

/// The bundled description, so binaries work from any directory.
pub const FETCH_URDF: &str = include_str!("../urdf/fetch.urdf");

fn kind_of(j: &urdf_rs::Joint) -> Result<JointKind, ModelError> {
    Ok(match j.joint_type {
        urdf_rs::JointType::Fixed => JointKind::Fixed,
        urdf_rs::JointType::Revolute => JointKind::Revolute,
        urdf_rs::JointType::Continuous => JointKind::Continuous,
        urdf_rs::JointType::Prismatic => JointKind::Prismatic,
        ref other => {
            return Err(ModelError::WrongJointType {
                joint: j.name.clone(),
                found: format!("{other:?}").to_lowercase(),
                expected: "fixed, revolute, continuous or prismatic",
            });
        }
    })
}

fn convert(
    j: &urdf_rs::Joint,
    kind: JointKind,
    dof: Option<usize>,
) -> Result<ChainJoint, ModelError> {
    let finite3 = |v: &[f64; 3], field: &'static str| {
        if v.iter().all(|x| x.is_finite()) {
            Ok(Vector3::new(v[0], v[1], v[2]))
        } else {
            Err(ModelError::BadGeometry {
                joint: j.name.clone(),
                field,
                reason: format!("non-finite value in {v:?}"),
            })
        }
    };
    let xyz = finite3(&j.origin.xyz, "origin xyz")?;
    let rpy = finite3(&j.origin.rpy, "origin rpy")?;
    let axis = finite3(&j.axis.xyz, "axis")?;
    let origin = Isometry3::from_parts(
        Translation3::from(xyz),
        UnitQuaternion::from_euler_angles(rpy.x, rpy.y, rpy.z),
    );
    let axis = if kind == JointKind::Fixed {
        Vector3::x_axis()
    } else {
        let n = axis.norm();
        if n < 1e-9 {
            return Err(ModelError::BadGeometry {
                joint: j.name.clone(),
                field: "axis",
                reason: "zero-length axis".into(),
            });
        }
        Unit::new_normalize(axis)
    };
    let (lower, upper) = match kind {
        // URDF 1.0 files parse a continuous joint's missing limits as 0..0: unbounded.
        JointKind::Continuous | JointKind::Fixed => (f64::NEG_INFINITY, f64::INFINITY),
        _ => {
            let (lo, hi) = (j.limit.lower, j.limit.upper);
            let bad = |reason: String| ModelError::BadLimits {
                joint: j.name.clone(),
                reason,
            };
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(bad(format!("lower {lo} and upper {hi} must be finite")));
            }
            if lo >= hi {
                return Err(bad(format!("lower {lo} is not below upper {hi}")));
            }
            (lo, hi)
        }
    };
    if dof.is_some() && !(j.limit.velocity.is_finite() && j.limit.velocity > 0.0) {
        return Err(ModelError::BadLimits {
            joint: j.name.clone(),
            reason: format!("velocity {} must be positive", j.limit.velocity),
        });
    }
    Ok(ChainJoint {
        name: j.name.clone(),
        kind,
        origin,
        axis,
        lower,
        upper,
        velocity: j.limit.velocity,
        dof,
    })
}
