//! The planner service over Zenoh.

use super::{QueryError, answering};
use crate::capabilities::{PendingPlan, PlanRequest, PlanService, PlanServiceError, Ready};
use crate::config::Config;
use crate::wirelog::WireLog;
use protocol::VERSION;
use protocol::keys::Keys;
use protocol::planning::{PlanCancel, PlanReply, PlanResult};
use protocol::query::{Asking, call_later};
use std::sync::Arc;
use std::time::{Duration, Instant};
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
        let mut pending = self.send(req)?;
        let until = pending.asking.deadline;
        let answer = pending.answer_by(until);
        answer.unwrap_or_else(|| {
            Err(PlanServiceError::Unavailable(
                "no planner service answered".into(),
            ))
        })
    }

    fn start(&mut self, req: &PlanRequest) -> Box<dyn PendingPlan> {
        match self.send(req) {
            Ok(p) => Box::new(p),
            Err(e) => Box::new(Ready(Some(Err(e)))),
        }
    }
}

impl ZenohPlanner {
    fn send(&self, req: &PlanRequest) -> Result<ZenohPending, PlanServiceError> {
        let timeout = Duration::from_secs_f64(req.timeout_s) + self.margin;
        let asking = call_later(
            &self.session,
            &self.keys.typed().plan_request(),
            "plan reply",
            req,
            timeout,
            Some(&*self.log),
        )
        .map_err(unavailable_or_refused)?;
        Ok(ZenohPending {
            asking,
            request_id: req.request_id.clone(),
            session: self.session.clone(),
            keys: self.keys.clone(),
            log: self.log.clone(),
            answered: false,
        })
    }
}

/// A plan request sent to the service, its reply not taken yet.
#[derive(Debug)]
struct ZenohPending {
    asking: Asking<PlanReply>,
    request_id: String,
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    answered: bool,
}

impl PendingPlan for ZenohPending {
    fn answer_by(&mut self, until: Instant) -> Option<Result<planner::Plan, PlanServiceError>> {
        let reply = self.asking.reply_by(until, Some(&*self.log))?;
        self.answered = true;
        let reply = reply
            .and_then(|r| answering(r, "plan reply", &self.request_id))
            .map_err(unavailable_or_refused);
        Some(match reply {
            Err(e) => Err(e),
            Ok(None) => Err(PlanServiceError::Unavailable(
                "no planner service answered".into(),
            )),
            Ok(Some(r)) => match r.result {
                PlanResult::Solved { plan } => Ok(plan),
                PlanResult::Error { kind, message } => {
                    Err(PlanServiceError::Refused { kind, message })
                }
            },
        })
    }

    fn cancel(&mut self) {
        // Sent and not waited for: the answer to the request itself says what came of it.
        let cancel = PlanCancel {
            v: VERSION,
            request_id: self.request_id.clone(),
        };
        let sent = call_later(
            &self.session,
            &self.keys.typed().plan_cancel(),
            "plan cancel ack",
            &cancel,
            Duration::from_secs(2),
            Some(&*self.log),
        );
        if let Err(e) = sent {
            eprintln!(
                "executor: cannot cancel plan request {}: {e}",
                self.request_id
            );
        }
    }
}

impl Drop for ZenohPending {
    fn drop(&mut self) {
        if !self.answered {
            self.cancel();
        }
    }
}

/// What a failed query means for planning.
fn unavailable_or_refused(e: QueryError) -> PlanServiceError {
    match e {
        // Another protocol version will not change on a retry.
        QueryError::Incompatible(message) => PlanServiceError::Refused {
            kind: protocol::planning::PlanErrorKind::BadRequest,
            message,
        },
        QueryError::Failed(why) | QueryError::Malformed(why) => PlanServiceError::Unavailable(why),
    }
}
