//! The wire protocol between the planner service, the executor, the robot bridge and the
//! operator. A thin crate: serde messages over the value types of [`rearrange_types`]
//! (re-exported here), zenoh only for the session setup. The pieces: key expressions ([`keys`]), messages per direction ([`planning`], [`robot`],
//! [`operator`]), and the one codec ([`codec`]). `docs/PROTOCOL.md` is the prose version;
//! `protocol/fixtures/` holds one JSON file per message that the Rust tests here and the
//! Python bridge tests both round-trip.
//!
//! Every message carries `v` (the protocol version, [`VERSION`]); a receiver refuses any
//! other version. Messages that can arrive late or twice carry ids: requests a
//! `request_id`, robot goals a `goal_id`, publications a per-sender `seq` that only grows,
//! so a receiver recognises stale, duplicate and out-of-order messages ([`SeqFilter`]).

pub mod codec;
pub mod keys;
pub mod operator;
pub mod planning;
pub mod robot;
pub mod session;

pub use codec::{CodecError, decode, encode};
/// The plain value types the messages carry, from the leaf crate every peer shares.
pub use rearrange_types::{Action, Instance, JointVector, Plan, Point, Pose2};

/// Protocol version carried in every message as `v`.
pub const VERSION: u32 = 1;

/// How often the executor and the robot bridge publish a [`Heartbeat`] (s). Liveliness says
/// a session is connected; a heartbeat says the process behind it is still running, so a
/// hung but connected peer is noticed.
pub const HEARTBEAT_PERIOD_S: f64 = 0.2;

/// Publication on `executor/heartbeat` and `robot/heartbeat`.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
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
            EventStep::WaitForRobot,
        ] {
            assert_eq!(serde_json::to_value(s).unwrap(), s.name());
        }
    }
}
