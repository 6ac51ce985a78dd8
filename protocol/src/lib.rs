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

/// A 2-D world point (m).
pub type Xy = [f64; 2];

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
