//! Plans: the pick-and-place sequence every planner returns, and its JSON form.

use crate::point::Point;
use crate::pose::Pose2;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One pick-and-place: take `object` from `pick` and put it at `place`.
///
/// A plan for a robot with a reach (`robot.reach`) also says where the base stands for
/// each (`pick_from`, `place_from`: points on the table's perimeter in the table frame,
/// planner units, with the heading into the table); the executor stands the base off the
/// table there instead of at its own approach pose. Plans for a robot without a reach leave
/// both out (the closest-edge rule places the base).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Action {
    pub object: usize,
    pub pick: Point,
    pub place: Point,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pick_from: Option<Pose2>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub place_from: Option<Pose2>,
}

impl Action {
    /// A pick-and-place with no stand points.
    pub fn new(object: usize, pick: Point, place: Point) -> Self {
        Self {
            object,
            pick,
            place,
            pick_from: None,
            place_from: None,
        }
    }

    /// The same move undone (used to turn a plan grown from the goal into one towards it).
    pub fn reversed(self) -> Self {
        Self {
            object: self.object,
            pick: self.place,
            place: self.pick,
            pick_from: self.place_from,
            place_from: self.pick_from,
        }
    }
}

/// Reverses a sequence of actions: applying the result from the arrangement the original
/// reached brings the objects back to where the original started.
pub fn reverse_actions(actions: &[Action]) -> Vec<Action> {
    actions.iter().rev().map(|a| a.reversed()).collect()
}

/// Planner statistics; free-form per algorithm, ordered for stable output.
pub type Stats = BTreeMap<String, serde_json::Value>;

/// A plan as written to disk.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
pub struct Plan {
    pub algorithm: String,
    /// Eq. A.1 under the problem's cost model.
    pub cost: f64,
    pub actions: Vec<Action>,
    #[serde(default)]
    pub stats: Stats,
}

impl Plan {
    pub fn from_json(text: &str) -> Result<Self, String> {
        serde_json::from_str(text).map_err(|e| format!("malformed plan JSON: {e}"))
    }

    pub fn to_json(&self) -> String {
        // A Plan is strings, finite-or-not floats and maps with string keys: serde_json
        // cannot fail on it (non-finite floats become `null`).
        serde_json::to_string_pretty(self).unwrap_or_default()
    }

    /// Number of actions whose place is not the moved object's goal.
    pub fn buffer_moves(&self, goal: &[Point]) -> usize {
        count_buffer_moves(&self.actions, goal)
    }
}

/// Actions that put an object somewhere other than its goal.
pub fn count_buffer_moves(actions: &[Action], goal: &[Point]) -> usize {
    actions
        .iter()
        .filter(|a| goal.get(a.object).is_none_or(|g| !g.same_place(a.place)))
        .count()
}
