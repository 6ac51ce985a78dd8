//! The instance file: a table, equal disks, where they are and where they should go.
//!
//! Only the format lives here; the planner's `Problem` validates it.

use crate::point::Point;
use crate::table::Table;
use serde::{Deserialize, Serialize};

/// How the robot moves, which decides the travel cost.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(rename_all = "lowercase")]
pub enum RobotModel {
    /// A fixed arm: travel is the end effector's Euclidean path.
    Stationary,
    /// A mobile base that walks the table's edge to the point closest to each pick/place.
    Mobile,
}

impl std::str::FromStr for RobotModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "stationary" => Ok(Self::Stationary),
            "mobile" => Ok(Self::Mobile),
            other => Err(format!(
                "unknown robot model `{other}`, expected `stationary` or `mobile`"
            )),
        }
    }
}

impl std::fmt::Display for RobotModel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Stationary => "stationary",
            Self::Mobile => "mobile",
        })
    }
}

#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Robot {
    pub model: RobotModel,
    /// Where the end effector (stationary) or the base's reference point (mobile) starts.
    pub start: Point,
    /// A mobile base's reach (planner units): it works at any point within `reach` of where
    /// it stands on the perimeter, and a plan says where it stands for each pick and place
    /// (`Action::pick_from`, `place_from`). Absent: the closest-edge model.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<f64>,
    /// With a reach: what each walk to another stand costs beside the walk (planner units,
    /// at least 0; a differential base turns to its path and back to the table whatever
    /// the walk's length). Absent: 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stop_cost: Option<f64>,
}

fn default_mc() -> f64 {
    1.0
}

/// The instance file as it is on disk. Extra fields are allowed (and ignored) so files can
/// carry provenance such as a generator seed.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Instance {
    pub table: Table,
    pub radius: f64,
    #[serde(default = "default_mc")]
    pub manipulation_cost: f64,
    pub robot: Robot,
    pub start: Vec<Point>,
    pub goal: Vec<Point>,
}
