//! The planner as a Zenoh service (`planner serve`), and the one place a plan request is
//! turned into a planner call.
//!
//! * [`answer`]: a decoded [`PlanRequest`] in, a [`PlanReply`] out, with every anytime
//!   improvement passed to a callback. Pure (no I/O), so the executor's in-process planner
//!   calls exactly what the service calls.
//! * [`error_kind`]: the one mapping from the planner library's refusals to wire kinds.
//! * [`serve`]: queryables on `rearrange/<robot>/planner/request` (any service) and on the
//!   service's own `planner/service/<name>/request` answer each request; every improvement
//!   and the final plan are also published on `planner/plans`; a liveliness token on
//!   `planner/alive` says the service is up, and its [`Load`] goes out on
//!   `planner/load/<name>` (on change and every second) so executors send each request to
//!   the least loaded service (`docs/PROTOCOL.md`, "Several services"). Requests are admitted in
//!   arrival order by the one query server (`protocol::query::QueryServer`) and planned on
//!   its pool, `workers` at once (one per core by default; more wait in arrival order): a
//!   request that is too large or does not decode gets a `bad_request` error and the service
//!   keeps serving; a repeated `request_id` gets its first answer again without planning
//!   twice (the last `ReplyCache::CAPACITY` answers are kept), and one that comes while its
//!   first is being planned waits for that answer instead of starting a second search. A
//!   queryable on `planner/cancel` stops the request it names: a running one is answered at
//!   once with its best plan so far, or `cancelled`; one still waiting for a worker starts
//!   cancelled (the ack says `cancelled: false`, as it was not running).
//!
//! A warm start (a plan the request carries) is checked with the planner's validator
//! against the request's problem: when valid, the answer is never costlier than it (the
//! warm start itself is returned when the planner found nothing cheaper, or nothing); when
//! not, it is ignored. Either way the plan's `warm_start` statistic says what happened.

use planner::algorithms::{self, AlgorithmOptions, RequestError};
use planner::{Action, Budget, Plan};
use protocol::keys::Keys;
/// A service's name (`planner serve --name`).
pub use protocol::keys::Name;
use protocol::planning::{
    LOAD_PERIOD_S, PlanCancel, PlanCancelAck, PlanErrorKind, PlanReply, PlanRequest, PlanResult,
    PlanUpdate, PlannerLoad,
};
use protocol::query::QueryServer;
use protocol::session::ZenohConfig;
use protocol::{Header, VERSION, decode, encode};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::bytes::Encoding;

/// The longest budget a request may ask for (s); longer ones are refused.
pub use protocol::limits::MAX_PLAN_TIMEOUT_S as MAX_TIMEOUT_S;
use protocol::limits::{MAX_OBJECTS, MAX_PLAN_ITERATIONS};

/// The wire kind of a planner refusal.
pub fn error_kind(e: &RequestError) -> PlanErrorKind {
    match e {
        RequestError::InvalidProblem(_) => PlanErrorKind::InvalidProblem,
        RequestError::InvalidOption(_) => PlanErrorKind::InvalidOption,
        RequestError::NoPlan(_) => PlanErrorKind::NoPlan,
        RequestError::Infeasible(_) => PlanErrorKind::Infeasible,
    }
}

/// The warm start of `req`, with its cost, if it is valid for the request's problem; else
/// why it is ignored.
fn warm_start(req: &PlanRequest) -> Option<Result<(f64, &Plan), String>> {
    let w = req.warm_start.as_ref()?;
    Some(
        planner::Problem::new(req.problem.clone())
            .map_err(|e| e.to_string())
            .and_then(|p| planner::validate::validate(&p, w).map_err(|v| v.to_string()))
            .map(|cost| (cost, w)),
    )
}

/// Solves `req` with the planner library; `on_update` gets every anytime improvement
/// (`is_final` false) and then the returned plan (`is_final` true), numbered from `seq`.
/// Setting `cancel` stops the search (the answer is then the best plan so far, or
/// `cancelled`).
pub fn answer(
    req: &PlanRequest,
    cancel: Option<Arc<AtomicBool>>,
    on_update: &mut dyn FnMut(PlanUpdate),
) -> PlanReply {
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
    let refuse = |why: String| PlanReply::error(&req.request_id, PlanErrorKind::BadRequest, why);
    if req.timeout_s > MAX_TIMEOUT_S {
        return refuse(format!(
            "timeout_s {} is over the {MAX_TIMEOUT_S} s a request may ask for",
            req.timeout_s
        ));
    }
    if let Some(n) = req.iterations.filter(|&n| n > MAX_PLAN_ITERATIONS) {
        return refuse(format!(
            "iterations {n} is over the {MAX_PLAN_ITERATIONS} a request may ask for"
        ));
    }
    if req.problem.start.len() > MAX_OBJECTS || req.problem.goal.len() > MAX_OBJECTS {
        return refuse(format!(
            "the problem has {} objects; at most {MAX_OBJECTS} a request",
            req.problem.start.len().max(req.problem.goal.len())
        ));
    }
    let mut budget = Budget::timeout(Duration::from_secs_f64(req.timeout_s));
    budget.max_iterations = req.iterations;
    if let Some(c) = &cancel {
        budget = budget.with_cancel(c.clone());
    }
    let mut update = |cost: f64, elapsed_s: f64, is_final: bool, actions: &[Action]| {
        on_update(PlanUpdate {
            v: VERSION,
            seq: 0,
            request_id: req.request_id.clone(),
            header: Header::table(),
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
    let warm = warm_start(req);
    let note = |plan: &mut Plan, text: String| {
        plan.stats.insert("warm_start".into(), text.into());
    };
    let from_warm = |cost: f64, w: &Plan, why: String| {
        let mut plan = Plan { cost, ..w.clone() };
        note(&mut plan, format!("returned: {why}"));
        plan
    };
    let planned = match (res, warm) {
        (Ok(plan), Some(Ok((wc, w)))) if wc < plan.cost => Ok(from_warm(
            wc,
            w,
            format!("{} found only cost {:.1}", req.algorithm, plan.cost),
        )),
        (Ok(mut plan), warm) => {
            match warm {
                Some(Ok((wc, _))) => note(&mut plan, format!("not better (cost {wc:.1})")),
                Some(Err(why)) => note(&mut plan, format!("ignored: {why}")),
                None => {}
            }
            Ok(plan)
        }
        (Err(e @ (RequestError::NoPlan(_) | RequestError::Infeasible(_))), Some(Ok((wc, w)))) => {
            Ok(from_warm(
                wc,
                w,
                format!("{} found none: {e}", req.algorithm),
            ))
        }
        (Err(e), _) => Err(e),
    };
    let cancelled = cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let result = match planned {
        Ok(plan) => {
            update(plan.cost, t0.elapsed().as_secs_f64(), true, &plan.actions);
            PlanResult::Solved { plan }
        }
        Err(RequestError::NoPlan(why)) if cancelled => PlanResult::Error {
            kind: PlanErrorKind::Cancelled,
            message: format!("cancelled before any plan ({why})"),
        },
        Err(e) => PlanResult::Error {
            kind: error_kind(&e),
            message: e.to_string(),
        },
    };
    PlanReply {
        v: VERSION,
        request_id: req.request_id.clone(),
        header: Header::table(),
        result,
    }
}

/// The requests being planned, by id, with their cancel flags; and the ids cancelled before
/// they started (a request queued behind busy workers), so they start cancelled.
#[derive(Debug, Default)]
struct InFlight {
    running: std::collections::HashMap<String, Arc<AtomicBool>>,
    cancelled_early: std::collections::VecDeque<String>,
}

impl InFlight {
    /// How many early cancels are remembered (a cancel for an id never sent costs nothing).
    const EARLY: usize = 64;

    /// The cancel flag of a request starting now.
    fn start(&mut self, id: &str) -> Arc<AtomicBool> {
        let early = self.cancelled_early.iter().position(|x| x == id);
        let flag = Arc::new(AtomicBool::new(early.is_some()));
        if let Some(i) = early {
            self.cancelled_early.remove(i);
        }
        self.running.insert(id.to_string(), flag.clone());
        flag
    }

    fn end(&mut self, id: &str) {
        self.running.remove(id);
    }

    /// Cancels `id`: true when it is being planned now.
    fn cancel(&mut self, id: &str) -> bool {
        match self.running.get(id) {
            Some(flag) => {
                flag.store(true, Ordering::Relaxed);
                true
            }
            None => {
                self.cancelled_early.push_back(id.to_string());
                if self.cancelled_early.len() > Self::EARLY {
                    self.cancelled_early.pop_front();
                }
                false
            }
        }
    }
}

use protocol::lock;

/// The least a request that waited for a worker is planned for (s): enough for STRAP's
/// first plan at the largest problem a request may carry.
const MIN_LEFT_S: f64 = 0.02;

/// How many requests a service plans at once by default: one per core.
pub fn default_workers() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// A service's name when `--name` is not given: this machine's host name (its key-safe
/// characters) and the process id, which tell an operator where it runs.
pub fn default_name() -> String {
    let host = std::fs::read_to_string("/proc/sys/kernel/hostname").unwrap_or_default();
    let host: String = host
        .trim()
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '-'
            }
        })
        .collect();
    let host = if host.is_empty() {
        "planner".into()
    } else {
        host
    };
    format!("{host}-{}", std::process::id())
}

/// How busy one service process is, over every robot id it serves: what its
/// `planner/load/<name>` publications say ([`PlannerLoad`]).
#[derive(Debug)]
pub struct Load {
    name: Name,
    capacity: u32,
    /// (searches running, requests waiting per robot id) and a change counter, under one
    /// lock so a publication is one consistent reading.
    now: Mutex<(u32, std::collections::HashMap<String, u32>, u64)>,
    changed: std::sync::Condvar,
}

impl Load {
    /// The load of a process that runs up to `parallel` searches at once (its workers over
    /// every robot id), of which its cores run at most one each without slowing.
    pub fn new(name: Name, parallel: usize) -> Self {
        let capacity = parallel.min(default_workers()).max(1);
        Self {
            name,
            capacity: u32::try_from(capacity).unwrap_or(u32::MAX),
            now: Mutex::default(),
            changed: std::sync::Condvar::new(),
        }
    }

    fn change(&self, f: impl FnOnce(&mut (u32, std::collections::HashMap<String, u32>, u64))) {
        let mut now = lock(&self.now);
        f(&mut now);
        now.2 += 1;
        self.changed.notify_all();
    }

    fn running(&self, delta: i32) {
        self.change(|n| n.0 = n.0.saturating_add_signed(delta));
    }

    fn waiting(&self, robot: &str, queued: usize) {
        let queued = u32::try_from(queued).unwrap_or(u32::MAX);
        self.change(|n| {
            n.1.insert(robot.to_string(), queued);
        });
    }

    /// Waits until the load changes after `seen` (a change count) or `period` passes, and
    /// says it as of then: (running, waiting, change count).
    fn next(&self, seen: u64, period: Duration) -> (u32, u32, u64) {
        let now = lock(&self.now);
        let (now, _) = self
            .changed
            .wait_timeout_while(now, period, |n| n.2 == seen)
            .unwrap_or_else(|p| p.into_inner());
        (now.0, now.1.values().sum(), now.2)
    }
}

/// Serves the plan requests of several robots (a fleet on one router) from one process: one
/// session and pool per robot id, each as [`serve`], sharing one [`Load`]; returns when the
/// first ends.
pub fn serve_many(
    robot_ids: &[String],
    connect: &[String],
    listen: &[String],
    zenoh_file: Option<&str>,
    workers: usize,
    name: &Name,
) -> Result<(), String> {
    if robot_ids.is_empty() {
        return Err("no robot id to serve".into());
    }
    let load = Arc::new(Load::new(
        name.clone(),
        workers.saturating_mul(robot_ids.len()),
    ));
    if let [one] = robot_ids {
        return serve(one, connect, listen, zenoh_file, workers, &load);
    }
    for id in robot_ids {
        Keys::new(id).map_err(|e| e.to_string())?;
    }
    let (done, first) = std::sync::mpsc::channel();
    for id in robot_ids {
        let (id, connect, listen) = (id.clone(), connect.to_vec(), listen.to_vec());
        let file = zenoh_file.map(String::from);
        let (done, load) = (done.clone(), load.clone());
        std::thread::spawn(move || {
            let r = serve(&id, &connect, &listen, file.as_deref(), workers, &load);
            let _ = done.send(r.map_err(|e| format!("robot {id}: {e}")));
        });
    }
    first
        .recv()
        .unwrap_or_else(|_| Err("every service thread ended".into()))
}

/// Serves plan requests until the session ends (module docs).
/// `zenoh_file` is a standard zenoh JSON5 file under the endpoints given (the precedence of
/// `protocol::session::ZenohConfig`).
pub fn serve(
    robot_id: &str,
    connect: &[String],
    listen: &[String],
    zenoh_file: Option<&str>,
    workers: usize,
    load: &Arc<Load>,
) -> Result<(), String> {
    if workers == 0 {
        return Err("--workers must be at least 1".into());
    }
    let keys = Keys::new(robot_id).map_err(|e| e.to_string())?;
    // Defaults: a client of the executor's router; with --listen and no --connect, a peer.
    let defaults = if connect.is_empty() && !listen.is_empty() {
        ZenohConfig {
            mode: Some("peer".into()),
            ..ZenohConfig::client(&[])
        }
    } else {
        ZenohConfig::client(&[protocol::session::DEFAULT_ENDPOINT.to_string()])
    };
    let named = ZenohConfig {
        connect: (!connect.is_empty()).then(|| connect.to_vec()),
        listen: (!listen.is_empty()).then(|| listen.to_vec()),
        config_file: zenoh_file.map(String::from),
        ..ZenohConfig::default()
    };
    let session = protocol::session::open_config(protocol::session::layered(&defaults, &named)?)?;
    let err = |e: zenoh::Error| e.to_string();
    // Anytime improvements: a newer one replaces one dropped on congestion.
    let updates = protocol::pubsub::publisher(
        &session,
        &keys.typed().plan_updates(),
        protocol::pubsub::Delivery::Latest,
    )?;
    // Two queryables, one pool: the shared key (any service) and this service's own
    // (`planner/service/<name>/request`: an executor pinned to it, or one that chose it as
    // the least loaded). Both complete: a query with zenoh's default target (best matching)
    // goes to exactly one complete queryable, so with several services on a router each
    // request is planned once; when that service goes, its queryables go with it and the
    // executor's retry reaches another. (Not complete, every service would plan every
    // request sent to the shared key.)
    let own = keys
        .typed()
        .service_plan_request()
        .one(&load.name)
        .ok_or("the service request key has no `*` for the service's name")?;
    // Never blocks zenoh's receiving thread: a full queue is a busy service.
    let incoming = protocol::query::Incoming::declare(
        &session,
        &[keys.plan_request(), own.key().to_string()],
        true,
        QUEUE,
        |q, _| {
            let _ = q
                .reply_err("the planner service is busy: its queue is full")
                .wait();
        },
    )?;
    let in_flight: Arc<Mutex<InFlight>> = Arc::default();
    let cancels = in_flight.clone();
    let _cancels = session
        .declare_queryable(keys.plan_cancel())
        .callback(move |q| {
            let bytes = q
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            let reply = match decode::<PlanCancel>("plan cancel", &bytes) {
                Err(e) => {
                    let _ = q.reply_err(e.to_string()).wait();
                    return;
                }
                Ok(c) => {
                    let hit = lock(&cancels).cancel(&c.request_id);
                    eprintln!("planner: cancel {} ({hit})", c.request_id);
                    PlanCancelAck {
                        v: VERSION,
                        request_id: c.request_id,
                        cancelled: hit,
                    }
                }
            };
            let _ = q
                .reply(q.key_expr().clone(), encode(&reply))
                .encoding(Encoding::APPLICATION_JSON)
                .wait();
        })
        .wait()
        .map_err(err)?;
    let _token = protocol::session::declare_alive(&session, &keys.typed().planner_alive())?;
    let load_key = keys
        .typed()
        .planner_load()
        .one(&load.name)
        .ok_or("the load key has no `*` for the service's name")?;
    let loads =
        protocol::pubsub::publisher(&session, &load_key, protocol::pubsub::Delivery::Latest)?;
    let publishing = Arc::new(AtomicBool::new(true));
    let _publisher = {
        let (load, publishing) = (load.clone(), publishing.clone());
        let session_id = session.zid().to_string();
        std::thread::spawn(move || {
            let (mut seen, mut seq) = (u64::MAX, 0);
            let period = Duration::from_secs_f64(LOAD_PERIOD_S);
            while publishing.load(Ordering::Relaxed) {
                let (running, waiting, count) = load.next(seen, period);
                if !publishing.load(Ordering::Relaxed) {
                    break;
                }
                seen = count;
                seq += 1;
                let said = PlannerLoad {
                    v: VERSION,
                    seq,
                    service: load.name.to_string(),
                    session: session_id.clone(),
                    running,
                    waiting,
                    capacity: load.capacity,
                    period_s: LOAD_PERIOD_S,
                };
                if let (_, Err(e)) = loads.put(&said) {
                    eprintln!("planner: cannot publish the load: {e}");
                }
            }
        })
    };
    eprintln!(
        "planner: {} serving {} and {} with {workers} worker(s)",
        load.name,
        keys.plan_request(),
        own.key()
    );
    let seq = std::sync::atomic::AtomicU64::new(0);
    let updates_order = Mutex::new(());
    let refuse = |id: &str, why: String| {
        eprintln!("planner: refusing a request: {why}");
        encode(&PlanReply::error(id, PlanErrorKind::BadRequest, why))
    };
    let watch = {
        let (load, robot) = (load.clone(), robot_id.to_string());
        Arc::new(move |queued: usize| load.waiting(&robot, queued))
    };
    QueryServer::new(keys.plan_request(), "plan request")
        .with_queue_watch(watch)
        .serve_pool(
            incoming,
            &refuse,
            workers,
            |mut req: PlanRequest, admitted: Instant| {
                // The budget runs from when the request came: one that waited for a worker
                // plans for what is left of it (at least a first plan's worth), so a loaded
                // service answers on time rather than late.
                let waited = admitted.elapsed().as_secs_f64();
                if waited > 0.0 && req.timeout_s.is_finite() && req.timeout_s > 0.0 {
                    req.timeout_s = (req.timeout_s - waited).max(MIN_LEFT_S.min(req.timeout_s));
                }
                eprintln!(
                    "planner: {robot_id} {} planning ({:.2} s)",
                    req.request_id, req.timeout_s
                );
                let flag = lock(&in_flight).start(&req.request_id);
                load.running(1);
                let mut reply = answer(&req, Some(flag), &mut |mut u| {
                    // One sequence over every request's updates: receivers filter by sender.
                    // The update is numbered and sent under the lock so numbers go out in order.
                    let _order = lock(&updates_order);
                    u.seq = seq.fetch_add(1, Ordering::Relaxed) + 1;
                    if let (_, Err(e)) = updates.put(&u) {
                        eprintln!("planner: cannot publish an update: {e}");
                    }
                });
                lock(&in_flight).end(&req.request_id);
                load.running(-1);
                if let PlanResult::Solved { plan } = &mut reply.result {
                    // Which service planned it, for the executor's events and the operator.
                    plan.stats
                        .insert("service".into(), load.name.to_string().into());
                    eprintln!(
                        "planner: {robot_id} {} -> {} actions, cost {:.1}",
                        req.request_id,
                        plan.actions.len(),
                        plan.cost
                    );
                }
                encode(&reply)
            },
        );
    publishing.store(false, Ordering::Relaxed);
    session.close().wait().map_err(err)
}

/// How many queries wait for admission before the service says it is busy.
const QUEUE: usize = 256;
