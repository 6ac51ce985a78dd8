//! The planner library in process, behind the same [`PlanService`] trait as the planner
//! service over Zenoh: what the executor's fallback ladder (`planner.fallback`) plans with
//! when the service gives no valid plan, and what the fakes answer with.

use crate::capabilities::{PlanRequest, PlanService, PlanServiceError};
use protocol::Plan;
use protocol::planning::PlanResult;

/// Answers a plan request exactly as `planner serve` does (`planner_service::answer`), on
/// the caller's thread.
#[derive(Clone, Copy, Debug, Default)]
pub struct InProcessPlanner;

impl PlanService for InProcessPlanner {
    fn plan(&mut self, req: &PlanRequest) -> Result<Plan, PlanServiceError> {
        match planner_service::answer(req, None, &mut |_| {}).result {
            PlanResult::Solved { plan } => Ok(plan),
            PlanResult::Error { kind, message } => Err(PlanServiceError::Refused { kind, message }),
        }
    }
}
