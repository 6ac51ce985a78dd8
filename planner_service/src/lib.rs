//! The planner as a Zenoh service (`planner serve`), and the one place a plan request is
//! turned into a planner call.
//!
//! * [`answer`]: a decoded [`PlanRequest`] in, a [`PlanReply`] out, with every anytime
//!   improvement passed to a callback. Pure (no I/O), so the executor's in-process planner
//!   calls exactly what the service calls.
//! * [`error_kind`]: the one mapping from the planner library's refusals to wire kinds.
//! * [`serve`]: a queryable on `rearrange/<robot>/planner/request` answers each request;
//!   every improvement and the final plan are also published on `planner/plans`; a
//!   liveliness token on `planner/alive` says the service is up. Requests are served one at
//!   a time in arrival order. A request that does not decode gets a `bad_request` error and
//!   the service keeps serving; a repeated `request_id` gets its first answer again without
//!   planning twice (the last [`ReplyCache::CAPACITY`] answers are kept).

use planner::algorithms::{self, AlgorithmOptions, RequestError};
use planner::{Action, Budget};
use protocol::keys::Keys;
use protocol::planning::{PlanErrorKind, PlanReply, PlanRequest, PlanResult, PlanUpdate};
use protocol::session::ZenohConfig;
use protocol::{ReplyCache, VERSION, decode, encode};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::bytes::Encoding;

/// The longest budget a request may ask for (s); longer ones are cut to this.
pub const MAX_TIMEOUT_S: f64 = 3600.0;

/// The wire kind of a planner refusal.
pub fn error_kind(e: &RequestError) -> PlanErrorKind {
    match e {
        RequestError::InvalidProblem(_) => PlanErrorKind::InvalidProblem,
        RequestError::InvalidOption(_) => PlanErrorKind::InvalidOption,
        RequestError::NoPlan(_) => PlanErrorKind::NoPlan,
        RequestError::Infeasible(_) => PlanErrorKind::Infeasible,
    }
}

/// Solves `req` with the planner library; `on_update` gets every anytime improvement
/// (`is_final` false) and then the returned plan (`is_final` true), numbered from `seq`.
pub fn answer(req: &PlanRequest, on_update: &mut dyn FnMut(PlanUpdate)) -> PlanReply {
    if !(req.timeout_s.is_finite() && req.timeout_s > 0.0) {
        return PlanReply::error(
            &req.request_id,
            PlanErrorKind::BadRequest,
            format!(
                "timeout_s must be a positive number of seconds, got {}",
                req.timeout_s
            ),
        );
    }
    let mut budget = Budget::timeout(Duration::from_secs_f64(req.timeout_s.min(MAX_TIMEOUT_S)));
    budget.max_iterations = req.iterations;
    let mut update = |cost: f64, elapsed_s: f64, is_final: bool, actions: &[Action]| {
        on_update(PlanUpdate {
            v: VERSION,
            seq: 0,
            request_id: req.request_id.clone(),
            cost,
            elapsed_s,
            is_final,
            actions: actions.to_vec(),
        })
    };
    let t0 = Instant::now();
    let res = algorithms::solve_instance(
        req.problem.clone(),
        &req.algorithm,
        &AlgorithmOptions::seeded(req.seed),
        &budget,
        &mut |imp| update(imp.cost, imp.elapsed.as_secs_f64(), false, imp.actions),
    );
    let result = match res {
        Ok(plan) => {
            update(plan.cost, t0.elapsed().as_secs_f64(), true, &plan.actions);
            PlanResult::Solved { plan }
        }
        Err(e) => PlanResult::Error {
            kind: error_kind(&e),
            message: e.to_string(),
        },
    };
    PlanReply {
        v: VERSION,
        request_id: req.request_id.clone(),
        result,
    }
}

/// Serves plan requests until the session ends (module docs).
pub fn serve(robot_id: &str, connect: &[String], listen: &[String]) -> Result<(), String> {
    let keys = Keys::new(robot_id).map_err(|e| e.to_string())?;
    let mut z = if connect.is_empty() {
        ZenohConfig {
            mode: "peer".into(),
            ..ZenohConfig::client(&[])
        }
    } else {
        ZenohConfig::client(connect)
    };
    z.listen = listen.to_vec();
    let session = protocol::session::open(&z)?;
    let err = |e: zenoh::Error| e.to_string();
    let updates = session
        .declare_publisher(keys.plan_updates())
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
        .map_err(err)?;
    let queries = session
        .declare_queryable(keys.plan_request())
        .wait()
        .map_err(err)?;
    let _token = session
        .liveliness()
        .declare_token(keys.planner_alive())
        .wait()
        .map_err(err)?;
    eprintln!("planner: serving {} ", keys.plan_request());
    let mut seq = 0u64;
    let mut remembered = ReplyCache::default();
    while let Ok(query) = queries.recv() {
        let bytes = query
            .payload()
            .map(|p| p.to_bytes().into_owned())
            .unwrap_or_default();
        let reply = match decode::<PlanRequest>("plan request", &bytes) {
            Err(e) => {
                // Name the request when its id is readable, so the asker can match it.
                let id = serde_json::from_slice::<serde_json::Value>(&bytes)
                    .ok()
                    .and_then(|v| v.get("request_id")?.as_str().map(String::from))
                    .unwrap_or_default();
                eprintln!("planner: refusing a request: {e}");
                encode(&PlanReply::error(
                    &id,
                    PlanErrorKind::BadRequest,
                    e.to_string(),
                ))
            }
            Ok(req) => {
                if let Some(r) = remembered.get(&req.request_id) {
                    eprintln!(
                        "planner: repeated request {}; answering again",
                        req.request_id
                    );
                    r.to_vec()
                } else {
                    let reply = answer(&req, &mut |mut u| {
                        seq += 1;
                        u.seq = seq;
                        if let Err(e) = updates.put(encode(&u)).wait() {
                            eprintln!("planner: cannot publish an update: {e}");
                        }
                    });
                    if let PlanResult::Solved { plan } = &reply.result {
                        eprintln!(
                            "planner: {} -> {} actions, cost {:.1}",
                            req.request_id,
                            plan.actions.len(),
                            plan.cost
                        );
                    }
                    let r = encode(&reply);
                    remembered.put(req.request_id.clone(), r.clone());
                    r
                }
            }
        };
        if let Err(e) = query
            .reply(query.key_expr().clone(), reply)
            .encoding(Encoding::APPLICATION_JSON)
            .wait()
        {
            eprintln!("planner: cannot reply: {e}");
        }
    }
    session.close().wait().map_err(err)
}
