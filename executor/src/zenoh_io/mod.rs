//! The capability traits over Zenoh, one adapter a module, all on zenoh's blocking API
//! (`Wait`) from plain threads: the state machine is sequential, and zenoh runs its own
//! multi-thread runtime underneath.
//!
//! * [`robot`]: the robot bridge (ROS-action-style goals, results matched on `goal_id`,
//!   stale and duplicate results dropped, liveliness loss failing a goal at once);
//! * [`planner`]: the planner service;
//! * [`operator`]: the operator command server, which asks the machine's gate;
//! * [`reporter`]: status and event publication;
//! * [`presence`]: following a liveliness token;
//! * [`heartbeat`]: the executor's heartbeat and a follower of the bridge's.

pub mod heartbeat;
pub mod operator;
pub mod planner;
pub mod presence;
pub mod reporter;
pub mod robot;

use crate::wirelog::{Dir, WireLog};
use protocol::decode;
use std::time::{Duration, Instant};
use zenoh::bytes::Encoding;
use zenoh::{Session, Wait};

pub use protocol::session::{open, zenoh_config};

/// Why a query got no usable reply.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum QueryError {
    /// The peer speaks another protocol version (the codec's message names both).
    Incompatible(String),
    /// Anything else: the query failed, the reply was an error or did not decode.
    Failed(String),
}

impl std::fmt::Display for QueryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Incompatible(m) | Self::Failed(m) => f.write_str(m),
        }
    }
}

/// A reply that names the request it answers.
pub(crate) trait Answers {
    fn answers(&self) -> &str;
}

/// The replies that name their request in a `request_id` field.
macro_rules! answers_by_request_id {
    ($($t:ty),*) => {$(
        impl Answers for $t {
            fn answers(&self) -> &str {
                &self.request_id
            }
        }
    )*};
}

answers_by_request_id!(
    protocol::planning::PlanReply,
    protocol::robot::Observation,
    protocol::robot::RobotStatus
);

/// A [`query`]'s reply held to the request it was for: a reply to another request is
/// refused here, with one error wherever it happens (`QueryError::Failed`, naming both
/// ids).
pub(crate) fn answering<T: Answers>(
    reply: Option<T>,
    what: &str,
    request_id: &str,
) -> Result<Option<T>, QueryError> {
    match reply {
        Some(r) if r.answers() != request_id => Err(QueryError::Failed(format!(
            "{what} for {} instead of {request_id}",
            r.answers()
        ))),
        r => Ok(r),
    }
}

/// Sends a query and decodes the first good reply; `Ok(None)` when nobody answered.
pub(crate) fn query<T: serde::de::DeserializeOwned>(
    session: &Session,
    log: &WireLog,
    key: &str,
    what: &'static str,
    payload: Vec<u8>,
    timeout: Duration,
) -> Result<Option<T>, QueryError> {
    log.record(Dir::Out, key, &payload);
    let replies = session
        .get(key)
        .payload(payload)
        .encoding(Encoding::APPLICATION_JSON)
        .timeout(timeout)
        .wait()
        .map_err(|e| QueryError::Failed(e.to_string()))?;
    let deadline = Instant::now() + timeout + Duration::from_millis(200);
    if let Ok(Some(reply)) =
        replies.recv_timeout(deadline.saturating_duration_since(Instant::now()))
    {
        // The first reply decides: one queryable serves each of our keys.
        match reply.result() {
            Ok(sample) => {
                let bytes = sample.payload().to_bytes();
                log.record(Dir::In, key, &bytes);
                return decode::<T>(what, &bytes).map(Some).map_err(|e| match e {
                    protocol::CodecError::Version { .. } => QueryError::Incompatible(e.to_string()),
                    e => QueryError::Failed(e.to_string()),
                });
            }
            Err(e) => {
                let bytes = e.payload().to_bytes();
                log.record(Dir::In, key, &bytes);
                return Err(QueryError::Failed(String::from_utf8_lossy(&bytes).into()));
            }
        }
    }
    Ok(None)
}
