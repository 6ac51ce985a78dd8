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

use crate::wirelog::WireLog;
use std::time::Duration;
use zenoh::Session;

pub use protocol::session::{open, zenoh_config};

pub(crate) use protocol::query::{QueryError, answering};

/// Asks the typed key `q` with `req` through the wire log ([`protocol::query::call`]);
/// `Ok(None)` when nobody answered.
pub(crate) fn query<Req: serde::Serialize, Rep: serde::de::DeserializeOwned>(
    session: &Session,
    log: &WireLog,
    q: &protocol::keys::Query<Req, Rep>,
    what: &'static str,
    req: &Req,
    timeout: Duration,
) -> Result<Option<Rep>, QueryError> {
    protocol::query::call(session, q, what, req, timeout, Some(log))
}
