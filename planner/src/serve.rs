//! `planner serve`: the planner as a Zenoh service.
//!
//! A queryable on `rearrange/<robot>/planner/request` answers each `PlanRequest` with a
//! `PlanReply` (the plan, or a typed error); every anytime improvement and the final plan are
//! also published on `planner/plans`; a liveliness token on `planner/alive` says the service
//! is up. Requests are served one at a time in arrival order. A request that does not decode
//! gets a `bad_request` error and the service keeps serving; a repeated `request_id` gets
//! its first answer again without planning twice.

use planner::algorithms::{self, AlgorithmOptions};
use planner::{Action, Budget, Instance, Plan};
use protocol::keys::Keys;
use protocol::planning::{PlanErrorKind, PlanReply, PlanRequest, PlanResult, PlanUpdate};
use protocol::session::ZenohConfig;
use protocol::{VERSION, decode, encode};
use std::collections::VecDeque;
use std::time::Duration;
use zenoh::Wait;
use zenoh::bytes::Encoding;

/// Replies remembered for repeated request ids.
const REMEMBERED: usize = 64;

pub fn run(robot_id: &str, connect: &[String], listen: &[String]) -> Result<(), String> {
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
    let mut remembered: VecDeque<(String, Vec<u8>)> = VecDeque::new();
    while let Ok(query) = queries.recv() {
        let bytes = query
            .payload()
            .map(|p| p.to_bytes().into_owned())
            .unwrap_or_default();
        let reply = match decode::<PlanRequest<Instance>>("plan request", &bytes) {
            Err(e) => {
                // Name the request when its id is readable, so the asker can match it.
                let id = serde_json::from_slice::<serde_json::Value>(&bytes)
                    .ok()
                    .and_then(|v| v.get("request_id")?.as_str().map(String::from))
                    .unwrap_or_default();
                eprintln!("planner: refusing a request: {e}");
                encode(&PlanReply::<Plan>::error(
                    &id,
                    PlanErrorKind::BadRequest,
                    e.to_string(),
                ))
            }
            Ok(req) => {
                if let Some((_, r)) = remembered.iter().find(|(id, _)| *id == req.request_id) {
                    eprintln!(
                        "planner: repeated request {}; answering again",
                        req.request_id
                    );
                    r.clone()
                } else {
                    let r = encode(&answer(&req, &updates, &mut seq));
                    remembered.push_back((req.request_id.clone(), r.clone()));
                    if remembered.len() > REMEMBERED {
                        remembered.pop_front();
                    }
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

fn answer(
    req: &PlanRequest<Instance>,
    updates: &zenoh::pubsub::Publisher<'_>,
    seq: &mut u64,
) -> PlanReply<Plan> {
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
    let mut budget = Budget::timeout(Duration::from_secs_f64(req.timeout_s.min(3600.0)));
    budget.max_iterations = req.iterations;
    let mut publish = |cost: f64, elapsed_s: f64, is_final: bool, actions: &[Action]| {
        *seq += 1;
        let u = PlanUpdate {
            v: VERSION,
            seq: *seq,
            request_id: req.request_id.clone(),
            cost,
            elapsed_s,
            is_final,
            actions: actions.to_vec(),
        };
        if let Err(e) = updates.put(encode(&u)).wait() {
            eprintln!("planner: cannot publish an update: {e}");
        }
    };
    let t0 = std::time::Instant::now();
    let res = algorithms::solve_instance(
        req.problem.clone(),
        &req.algorithm,
        &AlgorithmOptions::seeded(req.seed),
        &budget,
        &mut |imp| publish(imp.cost, imp.elapsed.as_secs_f64(), false, imp.actions),
    );
    let result = match res {
        Ok(plan) => {
            publish(plan.cost, t0.elapsed().as_secs_f64(), true, &plan.actions);
            eprintln!(
                "planner: {} -> {} actions, cost {:.1}",
                req.request_id,
                plan.actions.len(),
                plan.cost
            );
            PlanResult::Solved { plan }
        }
        Err(e) => PlanResult::Error {
            kind: PlanErrorKind::from(&e),
            message: e.to_string(),
        },
    };
    PlanReply {
        v: VERSION,
        request_id: req.request_id.clone(),
        result,
    }
}
