//! The service over Zenoh (`serve`): requests planned at once on its workers, a cancel of a
//! request still queued behind busy workers honoured when it starts. Every plan is checked
//! with the validator. Readiness by liveliness; every wait bounded.

use planner::validate::validate;
use planner::{Problem, RobotModel};
use protocol::keys::{Keys, Name};
use protocol::planning::{
    PlanCancel, PlanCancelAck, PlanErrorKind, PlanReply, PlanRequest, PlanResult, PlannerLoad,
};
use protocol::pubsub::subscribe;
use protocol::query::call;
use protocol::session::{ZenohConfig, layered, open_config};
use protocol::{Header, VERSION};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn problem(seed: u64) -> Problem {
    planner::instances::generate(&planner::instances::GenSpec {
        objects: 10,
        density: 0.3,
        table: planner::scene::Table {
            width: 1000.0,
            height: 1000.0,
        },
        robot: RobotModel::Mobile,
        robot_start: None,
        manipulation_cost: 1.0,
        seed,
        reach: None,
        stop_cost: None,
    })
    .expect("generate")
}

fn request(id: &str, p: &Problem, timeout_s: f64) -> PlanRequest {
    PlanRequest {
        v: VERSION,
        request_id: id.into(),
        header: Header::table(),
        problem: p.to_instance(),
        // MCTS searches until its budget ends: two requests overlap only if run together.
        algorithm: "mcts".into(),
        timeout_s,
        iterations: None,
        seed: 1,
        warm_start: None,
    }
}

/// A router on a private socket, `planner serve` with `workers` connected to it, and a
/// client session once the service's token is up.
fn service(robot: &str, workers: usize) -> (zenoh::Session, zenoh::Session, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    let router = open_config(
        layered(
            &ZenohConfig::router(std::slice::from_ref(&endpoint)),
            &ZenohConfig::default(),
        )
        .unwrap(),
    )
    .unwrap();
    start(robot, &endpoint, workers, "plan-a");
    let client = open_config(
        layered(
            &ZenohConfig::client(std::slice::from_ref(&endpoint)),
            &ZenohConfig::default(),
        )
        .unwrap(),
    )
    .unwrap();
    wait_for_services(&client, robot, 1);
    (router, client, dir)
}

/// Starts a service named `name` for `robot`, a client of the router at `endpoint`.
fn start(robot: &str, endpoint: &str, workers: usize, name: &str) {
    let (r, e) = (robot.to_string(), endpoint.to_string());
    let name = Name::new(name).unwrap();
    std::thread::spawn(move || planner_service::serve_many(&[r], &[e], &[], None, workers, &name));
}

/// Waits (bounded) until `n` services' liveliness tokens are up for `robot`.
fn wait_for_services(client: &zenoh::Session, robot: &str, n: usize) {
    let alive = Keys::new(robot).unwrap().planner_alive();
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let replies = client
            .liveliness()
            .get(&alive)
            .timeout(Duration::from_millis(500))
            .wait()
            .unwrap();
        let mut up = 0;
        while let Ok(Some(_)) = replies.recv_timeout(Duration::from_millis(700)) {
            up += 1;
        }
        if up >= n {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "{up} of {n} planner services came up for {robot}"
        );
    }
}

fn plan(
    client: &zenoh::Session,
    keys: &Keys,
    req: PlanRequest,
) -> std::thread::JoinHandle<PlanReply> {
    plan_on(client, keys.typed().plan_request(), req)
}

/// `req` asked on `q` (the shared key, or one service's own), answered on a thread.
fn plan_on(
    client: &zenoh::Session,
    q: protocol::keys::Query<PlanRequest, PlanReply>,
    req: PlanRequest,
) -> std::thread::JoinHandle<PlanReply> {
    let client = client.clone();
    std::thread::spawn(move || {
        let wait = Duration::from_secs_f64(req.timeout_s + 20.0);
        call(&client, &q, "plan reply", &req, wait, None)
            .unwrap()
            .expect("no plan reply")
    })
}

#[test]
fn two_workers_plan_two_requests_at_once() {
    let (_router, client, _dir) = service("serve-two", 2);
    let keys = Keys::new("serve-two").unwrap();
    let updates = subscribe(&client, &keys.typed().plan_updates()).unwrap();
    let (pa, pb) = (problem(1), problem(2));
    let a = plan(&client, &keys, request("a", &pa, 1.5));
    let b = plan(&client, &keys, request("b", &pb, 1.5));
    for (h, p) in [(a, &pa), (b, &pb)] {
        match h.join().unwrap().result {
            PlanResult::Solved { plan } => {
                validate(p, &plan).expect("a valid plan");
            }
            other => panic!("{other:?}"),
        }
    }
    // The updates of both, in publication order: each request's first came before the
    // other's final one, so the two searches ran at the same time.
    let mut order = Vec::new();
    while let Some(u) = updates.next_within(Duration::from_secs(2)) {
        let u = u.message.unwrap();
        order.push((u.seq, u.request_id, u.is_final));
        if order.iter().filter(|x| x.2).count() == 2 {
            break;
        }
    }
    order.sort_by_key(|x| x.0);
    let first = |id: &str| order.iter().find(|x| x.1 == id).map(|x| x.0);
    let last = |id: &str| order.iter().find(|x| x.1 == id && x.2).map(|x| x.0);
    let (fa, fb, la, lb) = (first("a"), first("b"), last("a"), last("b"));
    assert!(la.is_some() && lb.is_some(), "{order:?}");
    assert!(
        fa < lb && fb < la,
        "the two searches did not overlap: {order:?}"
    );
}

#[test]
fn a_request_cancelled_while_queued_starts_cancelled() {
    let (_router, client, _dir) = service("serve-queue", 1);
    let keys = Keys::new("serve-queue").unwrap();
    let updates = subscribe(&client, &keys.typed().plan_updates()).unwrap();
    let (pa, pb) = (problem(3), problem(4));
    let a = plan(&client, &keys, request("a", &pa, 30.0));
    // `a` runs (its first improvement is out) before `b` is sent, so `b` queues behind it.
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        let u = updates.next_within(Duration::from_secs(1));
        if u.is_some_and(|u| u.message.is_ok_and(|m| m.request_id == "a")) {
            break;
        }
        assert!(Instant::now() < deadline, "request a never started");
    }
    let b = plan(&client, &keys, request("b", &pb, 30.0));
    let cancel = |id: &str| -> PlanCancelAck {
        let req = PlanCancel {
            v: VERSION,
            request_id: id.into(),
        };
        call(
            &client,
            &keys.typed().plan_cancel(),
            "cancel ack",
            &req,
            Duration::from_secs(10),
            None,
        )
        .unwrap()
        .expect("no cancel ack")
    };
    // `b` is not running yet: the service says so, and remembers the cancel.
    assert!(!cancel("b").cancelled);
    assert!(cancel("a").cancelled);
    match a.join().unwrap().result {
        PlanResult::Solved { plan } => {
            validate(&pa, &plan).expect("a valid plan");
        }
        other => panic!("a: {other:?}"),
    }
    // `b` started with its cancel set: the search stops before its first iteration, with
    // no plan, instead of spending its 30 s budget.
    match b.join().unwrap().result {
        PlanResult::Error { kind, .. } => assert_eq!(kind, PlanErrorKind::Cancelled),
        other => panic!("b: {other:?}"),
    }
}

/// Two services on one router: every request is planned by exactly one of them (each
/// request's final update is published once), and each is answered.
#[test]
fn with_two_services_each_request_is_planned_once() {
    let (router, client, dir) = service("serve-pair", 2);
    // A second service on the same router, up when two tokens are.
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    start("serve-pair", &endpoint, 2, "plan-b");
    wait_for_services(&client, "serve-pair", 2);
    let keys = Keys::new("serve-pair").unwrap();
    let updates = subscribe(&client, &keys.typed().plan_updates()).unwrap();
    let problems: Vec<Problem> = (10..14).map(problem).collect();
    let asked: Vec<_> = problems
        .iter()
        .enumerate()
        .map(|(i, p)| plan(&client, &keys, request(&format!("r{i}"), p, 0.3)))
        .collect();
    for (h, p) in asked.into_iter().zip(&problems) {
        match h.join().unwrap().result {
            PlanResult::Solved { plan } => {
                validate(p, &plan).expect("a valid plan");
            }
            other => panic!("{other:?}"),
        }
    }
    let mut finals = std::collections::BTreeMap::<String, usize>::new();
    while let Some(u) = updates.next_within(Duration::from_secs(1)) {
        let u = u.message.unwrap();
        if u.is_final {
            *finals.entry(u.request_id).or_default() += 1;
        }
    }
    assert_eq!(finals.len(), 4, "{finals:?}");
    assert!(
        finals.values().all(|&n| n == 1),
        "a request planned twice: {finals:?}"
    );
    drop(router);
}

/// Two named services on one router: a request on one service's own key is planned by that
/// service (its plan says so), whichever the shared key would reach; each service says its
/// load on `planner/load/<name>`, with a search running while it plans one.
#[test]
fn a_request_on_a_services_own_key_is_planned_there_and_its_load_is_published() {
    let (router, client, dir) = service("serve-own", 1);
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    start("serve-own", &endpoint, 1, "plan-b");
    wait_for_services(&client, "serve-own", 2);
    let keys = Keys::new("serve-own").unwrap();
    let loads = subscribe(&client, &keys.typed().planner_load()).unwrap();
    let own = |name: &str| {
        keys.typed()
            .service_plan_request()
            .one(&Name::new(name).unwrap())
            .unwrap()
    };
    let p = problem(20);
    for (i, name) in ["plan-a", "plan-b", "plan-b", "plan-a"].iter().enumerate() {
        // MCTS runs its whole budget: the service is busy for 0.6 s.
        let h = plan_on(&client, own(name), request(&format!("own-{i}"), &p, 0.6));
        // While it plans, that service says one search runs.
        let deadline = Instant::now() + Duration::from_secs(10);
        let busy: PlannerLoad = loop {
            let left = deadline.saturating_duration_since(Instant::now());
            let l = loads
                .next_within(left)
                .unwrap_or_else(|| panic!("no load said {name} was busy"))
                .message
                .unwrap();
            if l.service == *name && l.running == 1 {
                break l;
            }
        };
        assert!(busy.capacity >= 1 && busy.period_s > 0.0, "{busy:?}");
        match h.join().unwrap().result {
            PlanResult::Solved { plan } => {
                validate(&p, &plan).expect("a valid plan");
                assert_eq!(
                    plan.stats.get("service").and_then(|s| s.as_str()),
                    Some(*name),
                    "{:?}",
                    plan.stats
                );
            }
            other => panic!("{other:?}"),
        }
    }
    drop(router);
}
