//! The planner service over Zenoh.

use super::{QueryError, answering, query};
use crate::capabilities::{PlanRequest, PlanService, PlanServiceError};
use crate::config::Config;
use crate::wirelog::WireLog;
use protocol::keys::Keys;
use protocol::planning::{PlanReply, PlanResult};
use std::sync::Arc;
use std::time::Duration;
use zenoh::Session;

/// The planner service over Zenoh.
#[derive(Debug)]
pub struct ZenohPlanner {
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    margin: Duration,
}

impl ZenohPlanner {
    pub fn new(session: &Session, cfg: &Config, log: Arc<WireLog>) -> Result<Self, String> {
        Ok(Self {
            session: session.clone(),
            keys: Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?,
            log,
            margin: Duration::from_secs_f64(cfg.timeouts.plan_reply_margin_s.max(0.5)),
        })
    }
}

impl PlanService for ZenohPlanner {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
        let timeout = Duration::from_secs_f64(req.timeout_s) + self.margin;
        let reply: Option<PlanReply> = query(
            &self.session,
            &self.log,
            &self.keys.typed().plan_request(),
            "plan reply",
            req,
            timeout,
        )
        .and_then(|r| answering(r, "plan reply", &req.request_id))
        .map_err(|e| match e {
            // Another protocol version will not change on a retry.
            QueryError::Incompatible(message) => PlanServiceError::Refused {
                kind: protocol::planning::PlanErrorKind::BadRequest,
                message,
            },
            QueryError::Failed(why) | QueryError::Malformed(why) => {
                PlanServiceError::Unavailable(why)
            }
        })?;
        match reply {
            None => Err(PlanServiceError::Unavailable(
                "no planner service answered".into(),
            )),
            Some(r) => match r.result {
                PlanResult::Solved { plan } => Ok(plan),
                PlanResult::Error { kind, message } => {
                    Err(PlanServiceError::Refused { kind, message })
                }
            },
        }
    }
}
