//! The wire protocol between the planner service, the executor, the robot bridge and the
//! operator. A thin crate: serde messages over the value types of [`rearrange_types`]
//! (re-exported here), zenoh only for the session setup ([`session`], feature `session`). The pieces: key expressions ([`keys`]), messages per direction ([`planning`], [`robot`],
//! [`operator`]), and the one codec ([`codec`]). `docs/PROTOCOL.md` is the prose version;
//! `protocol/fixtures/` holds one JSON file per message that the Rust tests here and the
//! Python bridge tests both round-trip.
//!
//! Every message carries `v` (the protocol major version, [`VERSION`]); a receiver refuses
//! any other version, naming both (`docs/PROTOCOL.md`, "Version policy"). Every message
//! that carries poses or positions carries a [`Header`]: the frame they are in and when the
//! sender stamped them. Messages that can arrive late or twice carry ids: requests a
//! `request_id`, robot goals a `goal_id`, publications a per-sender `seq` that only grows,
//! so a receiver recognises stale, duplicate and out-of-order messages ([`SeqFilter`]).

pub mod codec;
pub mod keys;
pub mod limits;
pub mod operator;
pub mod planning;
#[cfg(feature = "session")]
pub mod pubsub;
#[cfg(feature = "session")]
pub mod query;
pub mod robot;
#[cfg(feature = "schema")]
pub mod schema;
#[cfg(feature = "session")]
pub mod session;

pub use codec::{CodecError, decode, encode};
/// The plain value types the messages carry, from the leaf crate every peer shares.
pub use rearrange_types::{Action, Instance, JointVector, Plan, Point, Pose2};

/// Protocol major version carried in every message as `v`.
pub const VERSION: u32 = 2;

/// The world frame: robot poses, object positions, goals, in metres and radians.
pub const MAP_FRAME: &str = "map";
/// The table frame of the planner messages: origin at the table's corner
/// (`table.corner` in the executor's config), x along the width, y along the depth, in
/// planner units (`metres_per_unit` metres each).
pub const TABLE_FRAME: &str = "table";

/// A bridge publishes the terminal result of a cancelled goal within this time (s) of
/// acknowledging the cancel: `cancelled`, or the goal's real outcome if it ended first.
/// The executor waits this long for it before asking `robot/status`.
pub const CANCEL_RESULT_WITHIN_S: f64 = 2.0;

/// Where the poses and positions of a message are, and when they were true.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Header {
    /// [`MAP_FRAME`] or [`TABLE_FRAME`].
    pub frame_id: String,
    /// Seconds on the sender's clock: a bridge's is its robot's (ROS time on a robot, the
    /// mock's monotonic clock in tests); the executor's, the planner service's and the
    /// operator's are seconds since that process started ([`stamp_now`]). Receivers order
    /// by it only against the same sender.
    pub stamp: f64,
}

/// Why a message's frame was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{what} is in frame `{found}`, expected `{expected}`")]
pub struct FrameError {
    pub what: &'static str,
    pub found: String,
    pub expected: &'static str,
}

impl Header {
    /// A header in the world frame, stamped now on this process's clock.
    pub fn map() -> Self {
        Self {
            frame_id: MAP_FRAME.into(),
            stamp: stamp_now(),
        }
    }

    /// A header in the table frame, stamped now on this process's clock.
    pub fn table() -> Self {
        Self {
            frame_id: TABLE_FRAME.into(),
            stamp: stamp_now(),
        }
    }

    /// Refuses a message in another frame than `expected` (there is no transform here: a
    /// pose in an unexpected frame would be misread, not converted).
    pub fn expect(&self, what: &'static str, expected: &'static str) -> Result<(), FrameError> {
        if self.frame_id == expected {
            Ok(())
        } else {
            Err(FrameError {
                what,
                found: self.frame_id.clone(),
                expected,
            })
        }
    }
}

/// Locks `m`, taking the guard of a poisoned lock too: a panic in another holder (a
/// callback thread) must not take down every later user of the same state.
pub fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Seconds since this process first asked (the stamp clock of Rust senders).
pub fn stamp_now() -> f64 {
    static T0: std::sync::OnceLock<std::time::Instant> = std::sync::OnceLock::new();
    T0.get_or_init(std::time::Instant::now)
        .elapsed()
        .as_secs_f64()
}

/// How often the executor and the robot bridge publish a [`Heartbeat`] (s). Liveliness says
/// a session is connected; a heartbeat says the process behind it is still running, so a
/// hung but connected peer is noticed.
pub const HEARTBEAT_PERIOD_S: f64 = 0.2;

/// Publication on `executor/heartbeat` and `robot/heartbeat`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct Heartbeat {
    pub v: u32,
    /// Per sender session, strictly increasing.
    pub seq: u64,
    /// `executor` or the bridge's name.
    pub sender: String,
    /// The sender's period (s).
    pub period_s: f64,
}

/// A 2-D world point (m).
pub type Xy = [f64; 2];

/// The answers to the last [`ReplyCache::CAPACITY`] requests, by request id, so a repeated
/// request (a retry whose first answer was lost) is answered again without being executed
/// twice; older answers are forgotten, so memory stays bounded however long a peer runs.
#[derive(Clone, Debug, Default)]
pub struct ReplyCache {
    entries: std::collections::VecDeque<(String, Vec<u8>)>,
}

impl ReplyCache {
    pub const CAPACITY: usize = 64;

    pub fn get(&self, id: &str) -> Option<&[u8]> {
        self.entries
            .iter()
            .find(|(k, _)| k == id)
            .map(|(_, r)| r.as_slice())
    }

    pub fn put(&mut self, id: String, reply: Vec<u8>) {
        self.entries.push_back((id, reply));
        if self.entries.len() > Self::CAPACITY {
            self.entries.pop_front();
        }
    }

    pub fn len(&self) -> usize {
        self.entries.len()
    }

    pub fn is_empty(&self) -> bool {
        self.entries.is_empty()
    }
}

/// Per-sender sequence filter: accepts each `seq` once and only in increasing order.
#[derive(Clone, Debug, Default)]
pub struct SeqFilter {
    last: Option<u64>,
}

/// Why a message was not accepted by a [`SeqFilter`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SeqVerdict {
    Fresh,
    Duplicate,
    Stale,
}

impl SeqFilter {
    /// Judges `seq`; only [`SeqVerdict::Fresh`] moves the filter on.
    pub fn judge(&mut self, seq: u64) -> SeqVerdict {
        match self.last {
            Some(l) if seq == l => SeqVerdict::Duplicate,
            Some(l) if seq < l => SeqVerdict::Stale,
            _ => {
                self.last = Some(seq);
                SeqVerdict::Fresh
            }
        }
    }

    /// Forgets the sender's history (it restarted: a new session starts its seq at 0).
    pub fn reset(&mut self) {
        self.last = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reply_cache_is_bounded_and_forgets_the_oldest() {
        let mut c = ReplyCache::default();
        for i in 0..ReplyCache::CAPACITY + 5 {
            c.put(format!("r{i}"), vec![i as u8]);
        }
        assert_eq!(c.len(), ReplyCache::CAPACITY);
        assert!(c.get("r0").is_none());
        let last = ReplyCache::CAPACITY + 4;
        assert_eq!(c.get(&format!("r{last}")), Some(&[last as u8][..]));
    }

    #[test]
    fn names_match_the_serde_names() {
        use crate::operator::EventStep;
        use crate::robot::Failure;
        for f in Failure::KNOWN {
            assert_eq!(serde_json::to_value(&f).unwrap(), f.name());
        }
        use crate::planning::PlanErrorKind;
        for k in [
            PlanErrorKind::BadRequest,
            PlanErrorKind::InvalidProblem,
            PlanErrorKind::InvalidOption,
            PlanErrorKind::NoPlan,
            PlanErrorKind::Infeasible,
            PlanErrorKind::Cancelled,
        ] {
            assert_eq!(serde_json::to_value(k).unwrap(), k.name());
        }
        for s in [
            EventStep::Task,
            EventStep::Observe,
            EventStep::Plan,
            EventStep::Navigate,
            EventStep::Pick,
            EventStep::Place,
            EventStep::PutDown,
            EventStep::Pause,
            EventStep::Stop,
            EventStep::Resume,
            EventStep::WaitForRobot,
            EventStep::WaitForPlanner,
        ] {
            assert_eq!(serde_json::to_value(s).unwrap(), s.name());
        }
    }
}
