//! `planner serve` over Zenoh: another session on a private unix-socket endpoint gets plans,
//! typed errors for bad requests, and the service keeps serving. Scouting off, every await
//! bounded, readiness by liveliness.

use planner::{Instance, RobotModel};
use protocol::keys::Keys;
use protocol::planning::{PlanErrorKind, PlanReply, PlanRequest, PlanResult, PlanUpdate};
use protocol::session::ZenohConfig;
use protocol::{VERSION, decode, encode};
use std::process::{Child, Command, Stdio};
use std::time::Duration;
use tokio::time::timeout;
use zenoh::Session;
use zenoh::bytes::Encoding;

const T: Duration = Duration::from_secs(20);

struct Service(Child);
impl Drop for Service {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

async fn setup(name: &str) -> (Session, Keys, Service, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("planner-serve-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sock = dir.join("z.sock");
    let _ = std::fs::remove_file(&sock);
    let endpoint = format!("unixsock-stream/{}", sock.display());
    let z = ZenohConfig::router(std::slice::from_ref(&endpoint));
    let session = timeout(T, zenoh::open(protocol::session::zenoh_config(&z).unwrap()))
        .await
        .expect("open in time")
        .expect("open");
    let keys = Keys::new("test-bot").unwrap();
    let alive = session
        .liveliness()
        .declare_subscriber(keys.planner_alive())
        .history(true)
        .await
        .unwrap();
    let child = Command::new(env!("CARGO_BIN_EXE_planner"))
        .args(["serve", "--robot-id", "test-bot", "--connect", &endpoint])
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let service = Service(child);
    // Ready when its liveliness token appears.
    timeout(T, alive.recv_async())
        .await
        .expect("planner service came up in time")
        .unwrap();
    (session, keys, service, dir)
}

async fn ask(session: &Session, keys: &Keys, payload: Vec<u8>) -> PlanReply {
    let replies = timeout(
        T,
        session
            .get(keys.plan_request())
            .payload(payload)
            .encoding(Encoding::APPLICATION_JSON)
            .timeout(T),
    )
    .await
    .unwrap()
    .unwrap();
    let reply = timeout(T, replies.recv_async())
        .await
        .expect("a reply in time")
        .unwrap();
    decode(
        "plan reply",
        &reply.result().expect("an ok reply").payload().to_bytes(),
    )
    .unwrap()
}

fn request(id: &str, problem: Instance) -> PlanRequest {
    PlanRequest {
        v: VERSION,
        request_id: id.into(),
        header: protocol::Header::table(),
        problem,
        algorithm: "strap".into(),
        timeout_s: 0.3,
        iterations: None,
        seed: 4,
        warm_start: None,
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn serves_plans_and_typed_errors_and_keeps_serving() {
    let (session, keys, _service, _dir) = setup("main").await;
    let updates = session
        .declare_subscriber(keys.plan_updates())
        .await
        .unwrap();
    let problem = planner::instances::generate(&planner::instances::GenSpec {
        objects: 10,
        density: 0.3,
        table: planner::scene::Table {
            width: 1000.0,
            height: 1000.0,
        },
        robot: RobotModel::Mobile,
        robot_start: None,
        manipulation_cost: 1.0,
        seed: 8,
        reach: None,
        stop_cost: None,
    })
    .expect("generate");

    let r = ask(
        &session,
        &keys,
        encode(&request("r1", problem.to_instance())),
    )
    .await;
    assert_eq!(r.request_id, "r1");
    let PlanResult::Solved { plan } = r.result else {
        panic!("{r:?}")
    };
    planner::validate::validate(&problem, &plan).expect("a valid plan");
    // The final plan was also published, after at least one anytime improvement.
    let mut saw_final = false;
    while !saw_final {
        let s = timeout(T, updates.recv_async())
            .await
            .expect("updates in time")
            .unwrap();
        let u: PlanUpdate = decode("update", &s.payload().to_bytes()).unwrap();
        assert_eq!(u.request_id, "r1");
        saw_final = u.is_final;
        if saw_final {
            assert_eq!(u.actions, plan.actions);
            assert!((u.cost - plan.cost).abs() < 1e-9);
        }
    }

    // Malformed bytes: a typed error, then the service still serves.
    let r = ask(&session, &keys, b"{not json".to_vec()).await;
    assert!(
        matches!(
            r.result,
            PlanResult::Error {
                kind: PlanErrorKind::BadRequest,
                ..
            }
        ),
        "{r:?}"
    );
    // Wrong version, id still echoed.
    let mut v = serde_json::to_value(request("r2", problem.to_instance())).unwrap();
    v["v"] = 1.into();
    let r = ask(&session, &keys, serde_json::to_vec(&v).unwrap()).await;
    assert_eq!(r.request_id, "r2");
    match &r.result {
        PlanResult::Error { kind, message } => {
            assert_eq!(*kind, PlanErrorKind::BadRequest);
            assert!(
                message.contains("version 1, this build speaks 2"),
                "{message}"
            );
        }
        other => panic!("{other:?}"),
    }
    // An invalid problem (two overlapping starts) is named.
    let mut bad = problem.to_instance();
    bad.start[1] = bad.start[0];
    let r = ask(&session, &keys, encode(&request("r3", bad))).await;
    match &r.result {
        PlanResult::Error { kind, message } => {
            assert_eq!(*kind, PlanErrorKind::InvalidProblem);
            assert!(message.contains("overlap"), "{message}");
        }
        other => panic!("{other:?}"),
    }
    // Unknown algorithm.
    let mut req = request("r4", problem.to_instance());
    req.algorithm = "dijkstra".into();
    let r = ask(&session, &keys, encode(&req)).await;
    assert!(
        matches!(
            r.result,
            PlanResult::Error {
                kind: PlanErrorKind::InvalidOption,
                ..
            }
        ),
        "{r:?}"
    );

    // Still serving; a repeated id gets the same answer without planning again.
    let again = ask(
        &session,
        &keys,
        encode(&request("r1", problem.to_instance())),
    )
    .await;
    let PlanResult::Solved { plan: p2 } = again.result else {
        panic!()
    };
    assert_eq!(p2, plan);
    let fresh = ask(
        &session,
        &keys,
        encode(&request("r5", problem.to_instance())),
    )
    .await;
    assert!(matches!(fresh.result, PlanResult::Solved { .. }));
    timeout(T, session.close()).await.unwrap().unwrap();
}

/// `planner/cancel` stops the request being planned: it is answered at once (here long
/// before its 60 s budget, and within the test's bound) with its best plan so far; a cancel
/// for a request not being planned says so.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_cancel_stops_the_request_being_planned() {
    let (session, keys, _service, _dir) = setup("cancel").await;
    let updates = session
        .declare_subscriber(keys.plan_updates())
        .await
        .unwrap();
    let problem = planner::instances::generate(&planner::instances::GenSpec {
        objects: 20,
        density: 0.3,
        table: planner::scene::Table {
            width: 1000.0,
            height: 1000.0,
        },
        robot: RobotModel::Mobile,
        robot_start: None,
        manipulation_cost: 1.0,
        seed: 9,
        reach: None,
        stop_cost: None,
    })
    .expect("generate");
    let mut req = request("long", problem.to_instance());
    req.timeout_s = 60.0;
    let replies = timeout(
        T,
        session
            .get(keys.plan_request())
            .payload(encode(&req))
            .encoding(Encoding::APPLICATION_JSON)
            .timeout(Duration::from_secs(90)),
    )
    .await
    .unwrap()
    .unwrap();
    // Planning has begun once its first improvement is published.
    let s = timeout(T, updates.recv_async())
        .await
        .expect("an update")
        .unwrap();
    let u: PlanUpdate = decode("update", &s.payload().to_bytes()).unwrap();
    assert_eq!(u.request_id, "long");
    let cancel = |id: &str| protocol::planning::PlanCancel {
        v: VERSION,
        request_id: id.into(),
    };
    let ack = |bytes: Vec<u8>| {
        let session = session.clone();
        let key = keys.plan_cancel();
        async move {
            let r = timeout(T, session.get(key).payload(bytes).timeout(T))
                .await
                .unwrap()
                .unwrap();
            let reply = timeout(T, r.recv_async()).await.expect("an ack").unwrap();
            decode::<protocol::planning::PlanCancelAck>(
                "ack",
                &reply.result().expect("ok").payload().to_bytes(),
            )
            .unwrap()
        }
    };
    let a = ack(encode(&cancel("long"))).await;
    assert!(a.cancelled, "{a:?}");
    let reply = timeout(T, replies.recv_async())
        .await
        .expect("the cancelled request is answered at once")
        .unwrap();
    let r: PlanReply = decode("reply", &reply.result().unwrap().payload().to_bytes()).unwrap();
    let PlanResult::Solved { plan } = r.result else {
        panic!("{r:?}")
    };
    planner::validate::validate(&problem, &plan).expect("the best plan so far is valid");
    assert_eq!(plan.stats["stopped_by"], "cancelled", "{:?}", plan.stats);
    let a = ack(encode(&cancel("long"))).await;
    assert!(!a.cancelled, "nothing is being planned now");
    timeout(T, session.close()).await.unwrap().unwrap();
}
