//! Why a robot description was refused: one error type for the URDF, the chain and the
//! chain config, so loading reports every problem the same way.

use thiserror::Error;

/// Why a robot description was refused.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ModelError {
    #[error("cannot read URDF {path}: {reason}")]
    Io { path: String, reason: String },
    #[error("malformed URDF: {0}")]
    Parse(String),
    #[error("link `{0}` named in the chain config is not in the URDF")]
    MissingLink(String),
    #[error("joint `{0}` named in the chain config is not on the path from `{1}` to `{2}`")]
    MissingJoint(String, String, String),
    #[error("link `{0}` is not connected to the base link `{1}` (no parent joint)")]
    Disconnected(String, String),
    #[error("joint `{joint}` is {found}, the chain config needs {expected}")]
    WrongJointType {
        joint: String,
        found: String,
        expected: &'static str,
    },
    #[error("joint `{joint}` on the chain path is {found}; only the configured joints may move")]
    UnexpectedMovingJoint { joint: String, found: String },
    #[error("joint `{joint}` has bad limits: {reason}")]
    BadLimits { joint: String, reason: String },
    #[error("joint `{joint}` has a bad {field}: {reason}")]
    BadGeometry {
        joint: String,
        field: &'static str,
        reason: String,
    },
    #[error("bad chain config: {0}")]
    Config(String),
}
