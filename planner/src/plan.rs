//! Plans: the pick-and-place sequence every planner returns, and its JSON form.

use crate::geometry::Point;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One pick-and-place: take `object` from `pick` and put it at `place`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Action {
    pub object: usize,
    pub pick: Point,
    pub place: Point,
}

impl Action {
    /// The same move undone (used to turn a plan grown from the goal into one towards it).
    pub fn reversed(self) -> Self {
        Self {
            object: self.object,
            pick: self.place,
            place: self.pick,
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
        serde_json::to_string_pretty(self).expect("plan serialises")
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
        .filter(|a| {
            goal.get(a.object)
                .is_none_or(|g| g.dist(a.place) > crate::geometry::POSE_TOL)
        })
        .count()
}

/// The statistics every anytime planner reports besides its own counters.
#[derive(Clone, Debug)]
pub struct AnytimeStats {
    pub seed: u64,
    pub improvements: u64,
    pub time_to_first: Option<std::time::Duration>,
    pub time_best_s: f64,
    pub time: std::time::Duration,
    /// `None`: the search completed before any limit.
    pub stopped_by: Option<crate::budget::StopReason>,
}

impl AnytimeStats {
    /// The solved plan: `stats` (the planner's own counters) completed with these
    /// statistics and the plan's buffer moves.
    pub fn into_plan(
        self,
        algorithm: &str,
        cost: f64,
        actions: Vec<Action>,
        mut stats: Stats,
        goal: &[Point],
    ) -> Plan {
        self.fill(&mut stats, &actions, goal);
        Plan {
            algorithm: algorithm.into(),
            cost,
            actions,
            stats,
        }
    }

    /// Adds these statistics, and the plan's buffer moves, to `stats`.
    fn fill(&self, stats: &mut Stats, actions: &[Action], goal: &[Point]) {
        stats.insert("seed".into(), self.seed.into());
        stats.insert("improvements".into(), self.improvements.into());
        stats.insert(
            "time_to_first_s".into(),
            self.time_to_first.map_or(0.0, |d| d.as_secs_f64()).into(),
        );
        stats.insert("time_best_s".into(), self.time_best_s.into());
        stats.insert("time_s".into(), self.time.as_secs_f64().into());
        stats.insert(
            "buffer_moves".into(),
            count_buffer_moves(actions, goal).into(),
        );
        let stopped = match self.stopped_by {
            Some(r) => serde_json::to_value(r).unwrap_or_default(),
            None => "search_complete".into(),
        };
        stats.insert("stopped_by".into(), stopped);
    }
}
