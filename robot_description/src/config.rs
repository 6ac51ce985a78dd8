//! Which links and joints form the manipulator chain, so a Fetch-class robot with other
//! link names loads without code changes.

use crate::error::ModelError;
use serde::{Deserialize, Serialize};

/// The chain: base link, prismatic torso joint, seven arm joints (base to tip) and the
/// gripper frame the grasp poses refer to.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChainConfig {
    pub base_link: String,
    pub torso_joint: String,
    pub arm_joints: Vec<String>,
    /// The frame placed at the grasp point; its x axis is the approach direction and its y
    /// axis the finger opening direction.
    pub tip_link: String,
}

impl ChainConfig {
    /// The Fetch's names.
    pub fn fetch() -> Self {
        Self {
            base_link: "base_link".into(),
            torso_joint: "torso_lift_joint".into(),
            arm_joints: [
                "shoulder_pan_joint",
                "shoulder_lift_joint",
                "upperarm_roll_joint",
                "elbow_flex_joint",
                "forearm_roll_joint",
                "wrist_flex_joint",
                "wrist_roll_joint",
            ]
            .map(String::from)
            .to_vec(),
            tip_link: "gripper_link".into(),
        }
    }

    /// Parses a JSON chain config (unknown keys refused).
    pub fn from_json(text: &str) -> Result<Self, ModelError> {
        let c: Self = serde_json::from_str(text).map_err(|e| ModelError::Config(e.to_string()))?;
        c.check()?;
        Ok(c)
    }

    pub(crate) fn check(&self) -> Result<(), ModelError> {
        if self.arm_joints.len() != 7 {
            return Err(ModelError::Config(format!(
                "arm_joints must name 7 joints, got {}",
                self.arm_joints.len()
            )));
        }
        let mut names: Vec<&String> = self.arm_joints.iter().collect();
        names.push(&self.torso_joint);
        names.sort();
        if let Some(w) = names.windows(2).find(|w| w[0] == w[1]) {
            return Err(ModelError::Config(format!(
                "joint `{}` is named twice",
                w[0]
            )));
        }
        Ok(())
    }
}

impl Default for ChainConfig {
    fn default() -> Self {
        Self::fetch()
    }
}
