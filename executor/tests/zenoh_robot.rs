//! The executor's Zenoh robot client, driven as the machine drives it (`run_goal`), against
//! a scripted bridge on a private unix socket:
//! stale, malformed and duplicate results are ignored; a liveliness token lost for longer
//! than the heartbeat window fails the pending goal, a shorter gap does not; a goal past its deadline is cancelled and its result fetched from
//! the status query; feedback reaches the progress sink; a bridge of protocol v1 is refused
//! at its first message. Scouting off, every wait bounded, readiness by liveliness.

use executor::capabilities::{Look, Navigate, Observe, RobotError};
use executor::config::Config;
use executor::control::Inbox;
use executor::machine::goals::{NoProgress, ProgressSink, run_goal};
use executor::wirelog::WireLog;
use executor::zenoh_io::robot::ZenohRobot;
use executor::zenoh_io::zenoh_config;
use protocol::keys::Keys;
use protocol::robot::{ActionGoal, ActionResult, GoalAck, Observation, ObserveRequest, Outcome};
use protocol::session::ZenohConfig;
use protocol::{Header, VERSION, decode, encode};
use robot_description::Pose2;
use std::sync::Arc;
use std::time::Duration;
use zenoh::Wait;
use zenoh::bytes::Encoding;

const T: Duration = Duration::from_secs(20);

/// One navigation run as the machine runs it: sent unless a command already waits, then
/// waited on, its feedback shown, cancelled for a preempting command or its deadline.
fn go(
    robot: &mut ZenohRobot,
    inbox: &Inbox,
    sink: &dyn ProgressSink,
    to: &Pose2,
) -> Result<Pose2, RobotError> {
    run_goal(inbox, sink, || robot.navigate("t", to).map(Box::new))
}

/// The fake bridge's session: a router on the test's private endpoint.
fn bridge_session(endpoint: &str) -> zenoh::Session {
    zenoh::open(zenoh_config(&ZenohConfig::router(&[endpoint.to_string()])).unwrap())
        .wait()
        .unwrap()
}

/// A scripted bridge on the test's socket: its endpoint, keys for `robot_id`, its router
/// session and its liveliness token.
fn bridge(
    sock: &std::path::Path,
    robot_id: &str,
) -> (
    String,
    Keys,
    zenoh::Session,
    zenoh::liveliness::LivelinessToken,
) {
    let endpoint = format!("unixsock-stream/{}", sock.display());
    let keys = Keys::new(robot_id).unwrap();
    let router = bridge_session(&endpoint);
    let token = router
        .liveliness()
        .declare_token(Keys::token(&keys.robot_alive(), &router.zid().to_string()))
        .wait()
        .unwrap();
    (endpoint, keys, router, token)
}

/// The executor's side: a client session of the bridge's router and the robot adapter on it,
/// with the config adjusted by `tweak`.
fn robot_client(
    endpoint: &str,
    robot_id: &str,
    tweak: impl FnOnce(&mut Config),
) -> (zenoh::Session, ZenohRobot) {
    let mut cfg = Config {
        robot_id: robot_id.into(),
        zenoh: ZenohConfig::client(&[endpoint.to_string()]),
        ..Config::default()
    };
    tweak(&mut cfg);
    let client = executor::zenoh_io::open(&cfg.zenoh).unwrap();
    let robot = ZenohRobot::new(&client, &cfg, Arc::new(WireLog::disabled())).unwrap();
    (client, robot)
}

/// Waits until `f` holds, failing the test after `T`.
fn until(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = std::time::Instant::now();
    while !f() {
        assert!(t0.elapsed() < T, "timed out waiting: {what}");
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Runs `scenario` on a fresh private unix socket, on a blocking thread, within 60 s.
async fn within_a_minute(tag: &str, scenario: fn(std::path::PathBuf)) {
    let dir = std::env::temp_dir().join(format!("zenoh-robot-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sock = dir.join("z.sock");
    let _ = std::fs::remove_file(&sock);
    let run = tokio::task::spawn_blocking(move || scenario(sock));
    tokio::time::timeout(Duration::from_secs(60), run)
        .await
        .expect("the scenario finished in time")
        .unwrap();
}

type Queries = zenoh::query::Queryable<zenoh::handlers::FifoChannelHandler<zenoh::query::Query>>;

/// A scripted bridge's goal, cancel and status queryables and its result publisher.
struct Serving {
    goals: Queries,
    cancels: Queries,
    status: Queries,
    results: zenoh::pubsub::Publisher<'static>,
}

fn serving(router: &zenoh::Session, keys: &Keys) -> Serving {
    let q = |k: String| router.declare_queryable(k).wait().unwrap();
    Serving {
        goals: q(keys.action_goal()),
        cancels: q(keys.action_cancel()),
        status: q(keys.robot_status()),
        results: router
            .declare_publisher(keys.action_result())
            .encoding(Encoding::APPLICATION_JSON)
            .wait()
            .unwrap(),
    }
}

/// The scripted bridge takes the next goal and accepts it.
fn accept_goal(goals: &Queries) -> ActionGoal {
    let q = goals.recv_timeout(T).unwrap().expect("a goal in time");
    let g: ActionGoal = decode("goal", &q.payload().unwrap().to_bytes()).unwrap();
    let ack = GoalAck {
        v: VERSION,
        goal_id: g.goal_id,
        accepted: true,
        reason: None,
    };
    q.reply(q.key_expr().clone(), encode(&ack)).wait().unwrap();
    g
}

/// The scripted bridge takes the next cancel and acknowledges it as `cancelled`.
fn answer_cancel(cancels: &Queries, cancelled: bool) -> protocol::robot::CancelRequest {
    let q = cancels.recv_timeout(T).unwrap().expect("a cancel in time");
    let c: protocol::robot::CancelRequest =
        decode("cancel", &q.payload().unwrap().to_bytes()).unwrap();
    let a = protocol::robot::CancelAck {
        v: VERSION,
        goal_id: c.goal_id,
        cancelled,
    };
    q.reply(q.key_expr().clone(), encode(&a)).wait().unwrap();
    c
}

/// The scripted bridge's answer to a status query: its goal in flight and its last result.
fn status_reply(
    request_id: String,
    goal: Option<protocol::robot::GoalInFlight>,
    last_result: Option<ActionResult>,
) -> protocol::robot::RobotStatus {
    protocol::robot::RobotStatus {
        v: VERSION,
        request_id,
        bridge: "test-bridge 1".into(),
        goal,
        holding: None,
        emergency_stop: false,
        last_result,
        clock_offset_s: None,
    }
}

fn result(goal_id: u64, seq: u64, pose: Pose2) -> Vec<u8> {
    encode(&ActionResult {
        v: VERSION,
        seq,
        goal_id,
        header: Header {
            frame_id: protocol::MAP_FRAME.into(),
            stamp: seq as f64,
        },
        outcome: Outcome::Succeeded,
        robot: pose,
        holding: None,
    })
}

fn scenario(sock: std::path::PathBuf) {
    // The "bridge": a router session with the bridge's entities.
    let (endpoint, keys, router, token) = bridge(&sock, "zr-test");
    let goals = router.declare_queryable(keys.action_goal()).wait().unwrap();
    let observe = router.declare_queryable(keys.observe()).wait().unwrap();
    let results = router
        .declare_publisher(keys.action_result())
        .encoding(Encoding::APPLICATION_JSON)
        .wait()
        .unwrap();

    let (client, mut robot) = robot_client(&endpoint, "zr-test", |c| {
        c.timeouts.action_s = 10.0;
    });
    use executor::capabilities::Robot;
    assert!(robot.wait_available(T), "bridge liveliness seen");
    // The result subscriber must be known to the router before results are published.
    until("result subscriber matched", || {
        results.matching_status().wait().unwrap().matching()
    });

    let target = Pose2::new(0.4, -0.35, 1.0);
    let bridge = std::thread::scope(|sc| {
        let h = sc.spawn(|| {
            // Goal 1: stale, malformed and out-of-order results before the real one.
            let q = goals.recv_timeout(T).unwrap().expect("a goal in time");
            let g: ActionGoal = decode("goal", &q.payload().unwrap().to_bytes()).unwrap();
            assert_eq!(g.task_id, "t", "the task id travels with the command");
            let ack = GoalAck {
                v: VERSION,
                goal_id: g.goal_id,
                accepted: true,
                reason: None,
            };
            q.reply(q.key_expr().clone(), encode(&ack)).wait().unwrap();
            drop(q);
            let wrong = Pose2::new(9.0, 9.0, 0.0);
            results.put(result(g.goal_id - 1, 1, wrong)).wait().unwrap();
            results
                .put(b"{\"v\":2,\"garbage\":true}".to_vec())
                .wait()
                .unwrap();
            results.put(result(g.goal_id, 5, target)).wait().unwrap();
            results.put(result(g.goal_id, 5, wrong)).wait().unwrap();
            // Goal 2: a duplicate seq, then a fresh one.
            let q = goals
                .recv_timeout(T)
                .unwrap()
                .expect("a second goal in time");
            let g2: ActionGoal = decode("goal", &q.payload().unwrap().to_bytes()).unwrap();
            assert!(g2.goal_id > g.goal_id, "goal ids only grow");
            let ack = GoalAck {
                goal_id: g2.goal_id,
                ..ack
            };
            q.reply(q.key_expr().clone(), encode(&ack)).wait().unwrap();
            drop(q);
            results.put(result(g2.goal_id, 4, wrong)).wait().unwrap();
            results.put(result(g2.goal_id, 6, target)).wait().unwrap();
            // An observation for another request id is not taken.
            let q = observe.recv_timeout(T).unwrap().expect("an observe query");
            let r: ObserveRequest = decode("obs", &q.payload().unwrap().to_bytes()).unwrap();
            let o = Observation {
                v: VERSION,
                request_id: format!("{}-other", r.request_id),
                seq: 7,
                header: Header::map(),
                robot: target,
                objects: vec![],
                holding: None,
                unseen: None,
            };
            q.reply(q.key_expr().clone(), encode(&o)).wait().unwrap();
            drop(q);
            // Goal 3: accepted, then the bridge dies.
            let q = goals.recv_timeout(T).unwrap().expect("a third goal");
            let g3: ActionGoal = decode("goal", &q.payload().unwrap().to_bytes()).unwrap();
            let ack = GoalAck {
                goal_id: g3.goal_id,
                ..ack
            };
            q.reply(q.key_expr().clone(), encode(&ack)).wait().unwrap();
            drop(q);
            std::thread::sleep(Duration::from_millis(200));
            token.undeclare().wait().unwrap();
        });
        let (_tx, rx) = std::sync::mpsc::channel();
        let inbox = executor::control::Inbox::new(rx);
        let sink: &dyn ProgressSink = &NoProgress;
        let first = go(&mut robot, &inbox, sink, &target).unwrap();
        assert_eq!(
            first, target,
            "the stale, malformed and duplicate results were ignored"
        );
        let second = go(&mut robot, &inbox, sink, &target).unwrap();
        assert_eq!(second, target);
        let e = robot.observe(&Look::default()).unwrap_err();
        assert!(e.to_string().contains("instead of"), "{e}");
        // Unavailable (not Timeout): the lost token ended the wait, not the 10 s limit.
        let e = go(&mut robot, &inbox, sink, &target).unwrap_err();
        assert!(matches!(e, RobotError::Unavailable(_)), "{e}");
        h.join()
    });
    bridge.unwrap();
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn results_are_filtered_and_liveliness_loss_fails_fast() {
    within_a_minute("results", scenario).await;
}

/// The status query: the adapter asks, the bridge answers with its goal in flight and its
/// last result, and the adapter hands both back unchanged (a reply for another request is
/// refused).
fn status_scenario(sock: std::path::PathBuf) {
    use protocol::robot::{GoalInFlight, GoalState, RobotStatusRequest};
    let (endpoint, keys, router, _token) = bridge(&sock, "zr-status");
    let status = router
        .declare_queryable(keys.robot_status())
        .wait()
        .unwrap();
    let pose = Pose2::new(1.0, -0.4, 0.5);
    let answer = move |request_id: String| {
        status_reply(
            request_id,
            Some(GoalInFlight {
                goal_id: 44,
                task_id: "t".into(),
                kind: "pick".into(),
                state: GoalState::Running,
            }),
            Some(decode("result", &result(43, 9, pose)).unwrap()),
        )
    };
    let (client, mut robot) = robot_client(&endpoint, "zr-status", |c| {
        c.timeouts.accept_s = 5.0;
    });
    std::thread::scope(|s| {
        let bridge = s.spawn(|| {
            for wrong in [false, true] {
                let q = status.recv_timeout(T).unwrap().expect("a status query");
                let req: RobotStatusRequest =
                    decode("status request", &q.payload().unwrap().to_bytes()).unwrap();
                let id = if wrong {
                    "someone-else".to_string()
                } else {
                    req.request_id
                };
                q.reply(q.key_expr().clone(), encode(&answer(id)))
                    .wait()
                    .unwrap();
            }
        });
        use executor::capabilities::Robot;
        // Ready when the bridge's token is seen: its queryable was declared before it.
        assert!(robot.wait_available(T), "bridge liveliness seen");
        let got = robot.status().unwrap();
        assert_eq!(got.goal.as_ref().map(|g| g.goal_id), Some(44));
        assert_eq!(
            got.last_result.as_ref().map(|r| (r.goal_id, r.seq)),
            Some((43, 9))
        );
        assert_eq!(got, answer(got.request_id.clone()), "handed back unchanged");
        let e = robot.status().unwrap_err();
        assert!(e.to_string().contains("instead of"), "{e}");
        bridge.join().unwrap();
    });
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_status_query_returns_the_goal_in_flight_and_the_last_result() {
    within_a_minute("status", status_scenario).await;
}

/// A bridge that keeps its liveliness token but stops its heartbeats (a hung process) is
/// taken as gone, and as back when they resume.
fn heartbeat_scenario(sock: std::path::PathBuf) {
    use executor::capabilities::Robot;
    use std::sync::atomic::{AtomicBool, Ordering};
    let (endpoint, keys, router, _token) = bridge(&sock, "zr-beat");
    let beats = router
        .declare_publisher(keys.robot_heartbeat())
        .wait()
        .unwrap();
    let (client, mut robot) = robot_client(&endpoint, "zr-beat", |c| {
        c.timeouts.heartbeat_miss_s = 0.5;
    });
    let beating = AtomicBool::new(true);
    let done = AtomicBool::new(false);
    // Stops the heartbeat thread however the scope ends, so a failed assertion fails the
    // test instead of leaving the scope waiting for that thread.
    struct Stop<'a>(&'a AtomicBool);
    impl Drop for Stop<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    std::thread::scope(|s| {
        let _stop = Stop(&done);
        s.spawn(|| {
            let mut seq = 0;
            while !done.load(Ordering::Relaxed) {
                if beating.load(Ordering::Relaxed) {
                    seq += 1;
                    let hb = protocol::Heartbeat {
                        v: VERSION,
                        seq,
                        sender: "test".into(),
                        period_s: 0.05,
                    };
                    beats.put(encode(&hb)).wait().unwrap();
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        // Heartbeats arrive once the subscriber has matched; wait for them to be seen.
        until("the heartbeat subscriber matched", || {
            beats.matching_status().wait().unwrap().matching()
        });
        assert!(robot.wait_available(T), "token seen");
        until("a heartbeat arrived", || robot.heartbeat_age().is_some());
        beating.store(false, Ordering::Relaxed);
        // The token stays; the missing heartbeats alone make the bridge unavailable.
        let t0 = std::time::Instant::now();
        let e = loop {
            match robot.observe(&Look::default()) {
                Err(e @ RobotError::Unavailable(_)) => break e,
                _ => {
                    assert!(t0.elapsed() < T, "the stopped heartbeats were noticed");
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        };
        assert!(e.to_string().contains("heartbeats stopped"), "{e}");
        assert!(!robot.wait_available(Duration::from_millis(200)));
        beating.store(true, Ordering::Relaxed);
        assert!(robot.wait_available(T), "back once the heartbeats resume");
        done.store(true, Ordering::Relaxed);
    });
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_bridge_whose_heartbeats_stop_is_taken_as_gone() {
    within_a_minute("beat", heartbeat_scenario).await;
}

/// Records the progress a command reports.
#[derive(Default)]
struct Recorder(std::sync::Mutex<Vec<protocol::operator::GoalProgress>>);

impl ProgressSink for Recorder {
    fn progress(&self, p: protocol::operator::GoalProgress) {
        self.0.lock().unwrap().push(p);
    }
}

/// The goal carries its deadline and frame; feedback is handed to the progress sink; the
/// goal outlives its deadline, so the driver cancels it, and when no result is published
/// after the cancel it takes the result the bridge's status query still holds.
fn deadline_scenario(sock: std::path::PathBuf) {
    use protocol::robot::{ActionFeedback, Failure};
    let (endpoint, keys, router, _token) = bridge(&sock, "zr-deadline");
    let goals = router.declare_queryable(keys.action_goal()).wait().unwrap();
    let cancels = router
        .declare_queryable(keys.action_cancel())
        .wait()
        .unwrap();
    let status = router
        .declare_queryable(keys.robot_status())
        .wait()
        .unwrap();
    let feedback = router
        .declare_publisher(keys.action_feedback())
        .wait()
        .unwrap();
    let (client, mut robot) = robot_client(&endpoint, "zr-deadline", |c| {
        c.timeouts.action_s = 0.5;
    });
    use executor::capabilities::Robot;
    assert!(robot.wait_available(T));
    until("feedback subscriber matched", || {
        feedback.matching_status().wait().unwrap().matching()
    });
    let pose = Pose2::new(0.4, -0.35, 1.0);
    let rec = Recorder::default();
    std::thread::scope(|sc| {
        let bridge = sc.spawn(|| {
            let g = accept_goal(&goals);
            assert_eq!(
                g.deadline_s, 0.5,
                "the configured deadline travels with the goal"
            );
            assert_eq!(g.header.frame_id, "map");
            for (seq, phase) in [(1, "navigating"), (2, "docking")] {
                let f = ActionFeedback {
                    v: VERSION,
                    seq,
                    goal_id: g.goal_id,
                    header: Header::map(),
                    phase: phase.into(),
                    progress: 0.5,
                    robot: pose,
                };
                feedback.put(encode(&f)).wait().unwrap();
            }
            // No result: the executor's cancel comes; acknowledged, but the result is
            // "lost" (never published), so it must be fetched from the status.
            let c = answer_cancel(&cancels, true);
            assert_eq!(c.goal_id, g.goal_id);
            let q = status.recv_timeout(T).unwrap().expect("a status query");
            let req: protocol::robot::RobotStatusRequest =
                decode("req", &q.payload().unwrap().to_bytes()).unwrap();
            let mut last: ActionResult = decode("r", &result(g.goal_id, 3, pose)).unwrap();
            last.outcome = Outcome::Failed {
                reason: Failure::Timeout,
                message: "stopped at its deadline".into(),
            };
            let st = status_reply(req.request_id, None, Some(last));
            q.reply(q.key_expr().clone(), encode(&st)).wait().unwrap();
        });
        let (_tx, rx) = std::sync::mpsc::channel();
        let inbox = executor::control::Inbox::new(rx);
        let sink: &dyn ProgressSink = &rec;
        let e = go(&mut robot, &inbox, sink, &pose).unwrap_err();
        assert_eq!(
            e.failure(),
            Some(Failure::Timeout),
            "the result from the status query: {e}"
        );
        bridge.join().unwrap();
    });
    let shown = rec.0.lock().unwrap();
    let phases: Vec<&str> = shown.iter().map(|p| p.phase.as_str()).collect();
    assert_eq!(phases, ["navigating", "docking"], "each new phase is shown");
    assert!(
        shown
            .iter()
            .all(|p| p.kind == "navigate" && p.robot == pose)
    );
    drop(shown);
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_overdue_goal_is_cancelled_and_its_result_fetched_again() {
    within_a_minute("deadline", deadline_scenario).await;
}

/// A bridge of protocol version 1 is refused at its first message (a heartbeat), naming
/// both versions, before any goal is sent; an observation of version 1 is refused the same
/// way.
fn old_bridge_scenario(sock: std::path::PathBuf) {
    let (endpoint, keys, router, _token) = bridge(&sock, "zr-v1");
    let beats = router
        .declare_publisher(keys.robot_heartbeat())
        .wait()
        .unwrap();
    let observe = router.declare_queryable(keys.observe()).wait().unwrap();
    let (client, mut robot) = robot_client(&endpoint, "zr-v1", |_| {});
    use executor::capabilities::Robot;
    assert!(robot.wait_available(T));
    until("heartbeat subscriber matched", || {
        beats.matching_status().wait().unwrap().matching()
    });
    let v1_beat = b"{\"v\":1,\"seq\":1,\"sender\":\"old-bridge\",\"period_s\":0.2}";
    beats.put(v1_beat.to_vec()).wait().unwrap();
    let (_tx, rx) = std::sync::mpsc::channel();
    let inbox = executor::control::Inbox::new(rx);
    let sink: &dyn ProgressSink = &NoProgress;
    let t0 = std::time::Instant::now();
    let e = loop {
        match go(&mut robot, &inbox, sink, &Pose2::new(0.0, 0.0, 0.0)) {
            Err(e @ RobotError::Incompatible(_)) => break e,
            other => {
                assert!(t0.elapsed() < T, "the v1 heartbeat was noticed: {other:?}");
                std::thread::sleep(Duration::from_millis(20));
            }
        }
    };
    assert!(
        e.to_string().contains("version 1, this build speaks 2"),
        "{e}"
    );
    // A v1 reply is refused the same way, and not retried as a timeout.
    std::thread::scope(|sc| {
        sc.spawn(|| {
            let q = observe.recv_timeout(T).unwrap().expect("an observe query");
            let r = b"{\"v\":1,\"request_id\":\"x\",\"seq\":1,\"stamp\":0.0}";
            q.reply(q.key_expr().clone(), r.to_vec()).wait().unwrap();
        });
        // The heartbeat check comes first; a v2 heartbeat clears it, leaving the reply.
        let hb = protocol::Heartbeat {
            v: VERSION,
            seq: 2,
            sender: "bridge".into(),
            period_s: 0.2,
        };
        beats.put(encode(&hb)).wait().unwrap();
        until("the v2 heartbeat was seen", || {
            robot.heartbeat_age().is_some()
        });
        let e = robot.observe(&Look::default()).unwrap_err();
        assert!(matches!(e, RobotError::Incompatible(_)), "{e}");
        assert!(
            e.to_string().contains("version 1, this build speaks 2"),
            "{e}"
        );
    });
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_version_1_bridge_is_refused_naming_both_versions() {
    within_a_minute("v1", old_bridge_scenario).await;
}

/// An operator command during a goal cancels it at once: the bridge gets the cancel, its
/// `cancelled` result ends the command as preempted (the command stays in the inbox for
/// the machine); a goal that had already succeeded keeps its outcome.
fn preempt_scenario(sock: std::path::PathBuf) {
    use executor::control::{Control, Inbox};
    let (endpoint, keys, router, _token) = bridge(&sock, "zr-preempt");
    let goals = router.declare_queryable(keys.action_goal()).wait().unwrap();
    let cancels = router
        .declare_queryable(keys.action_cancel())
        .wait()
        .unwrap();
    let results = router
        .declare_publisher(keys.action_result())
        .wait()
        .unwrap();
    let (client, mut robot) = robot_client(&endpoint, "zr-preempt", |_| {});
    use executor::capabilities::Robot;
    assert!(robot.wait_available(T));
    until("result subscriber matched", || {
        results.matching_status().wait().unwrap().matching()
    });
    let pose = Pose2::new(0.4, -0.35, 1.0);
    let (tx, rx) = std::sync::mpsc::channel();
    let inbox = Inbox::new(rx);
    std::thread::scope(|sc| {
        let bridge = sc.spawn(|| {
            for finish_first in [false, true] {
                let g = accept_goal(&goals);
                tx.send(Control::Abort).unwrap();
                let c = answer_cancel(&cancels, !finish_first);
                assert_eq!(c.goal_id, g.goal_id);
                let mut r: ActionResult = decode("r", &result(g.goal_id, 10, pose)).unwrap();
                r.seq = if finish_first { 12 } else { 11 };
                if !finish_first {
                    r.outcome = Outcome::Cancelled;
                }
                results.put(encode(&r)).wait().unwrap();
            }
        });
        let sink: &dyn ProgressSink = &NoProgress;
        let e = go(&mut robot, &inbox, sink, &pose).unwrap_err();
        assert!(matches!(e, RobotError::Preempted(_)), "{e}");
        assert_eq!(
            inbox.try_take(),
            Some(Control::Abort),
            "left for the machine"
        );
        // A command already waiting is not sent to the bridge at all...
        let (tx2, rx2) = std::sync::mpsc::channel();
        let waiting = Inbox::new(rx2);
        tx2.send(Control::Pause).unwrap();
        let e = go(&mut robot, &waiting, sink, &pose).unwrap_err();
        assert!(e.to_string().contains("before the goal was sent"), "{e}");
        // ...and a goal that succeeded before its cancel keeps its success.
        assert_eq!(go(&mut robot, &inbox, sink, &pose).unwrap(), pose);
        bridge.join().unwrap();
    });
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_operator_command_cancels_the_goal_in_flight() {
    within_a_minute("preempt", preempt_scenario).await;
}

/// A blip: the bridge's token goes mid-goal and comes back with the goal still running on
/// the bridge (a link that dropped and reconnected, not a restart). The goal given up on is
/// ended before the next is sent: a bridge refuses every goal as busy while one runs, and
/// before this every later goal of the task was refused (seen in the secure e2e tests under
/// load: all four approach poses refused, the task failed).
fn orphan_scenario(sock: std::path::PathBuf) {
    use protocol::robot::{CancelAck, CancelRequest, GoalInFlight, GoalState, RobotStatusRequest};
    let (endpoint, keys, router, token) = bridge(&sock, "zr-orphan");
    let Serving {
        goals,
        cancels,
        status,
        results,
    } = serving(&router, &keys);
    let (client, mut robot) = robot_client(&endpoint, "zr-orphan", |c| {
        c.timeouts.action_s = 10.0;
        c.timeouts.accept_s = 5.0;
        // The token's 300 ms gap below is longer than this window: the bridge is taken as
        // gone (a shorter gap is waited out: `a_token_gap_shorter_than_the_heartbeat_window...`).
        c.timeouts.heartbeat_miss_s = 0.2;
    });
    use executor::capabilities::Robot;
    assert!(robot.wait_available(T), "bridge liveliness seen");
    until("result subscriber matched", || {
        results.matching_status().wait().unwrap().matching()
    });
    let target = Pose2::new(0.4, -0.35, 1.0);
    let (refused, cancelled, _back) = std::thread::scope(|sc| {
        let h = sc.spawn(|| {
            let a = accept_goal(&goals).goal_id;
            std::thread::sleep(Duration::from_millis(200));
            token.undeclare().wait().unwrap();
            std::thread::sleep(Duration::from_millis(300));
            let back = router
                .liveliness()
                .declare_token(Keys::token(&keys.robot_alive(), &router.zid().to_string()))
                .wait()
                .unwrap();
            // The bridge as it is: goal `a` runs until cancelled; a goal meanwhile is busy.
            let (mut running, mut refused, mut cancelled) = (true, 0, false);
            let t0 = std::time::Instant::now();
            loop {
                assert!(t0.elapsed() < T, "the bridge's script timed out");
                if let Ok(Some(q)) = status.try_recv() {
                    let r: RobotStatusRequest =
                        decode("status", &q.payload().unwrap().to_bytes()).unwrap();
                    let goal = running.then(|| GoalInFlight {
                        goal_id: a,
                        task_id: "t".into(),
                        kind: "navigate".into(),
                        state: GoalState::Running,
                    });
                    let s = status_reply(r.request_id, goal, None);
                    q.reply(q.key_expr().clone(), encode(&s)).wait().unwrap();
                }
                if let Ok(Some(q)) = cancels.try_recv() {
                    let c: CancelRequest =
                        decode("cancel", &q.payload().unwrap().to_bytes()).unwrap();
                    let ok = running && c.goal_id == a;
                    let ack = CancelAck {
                        v: VERSION,
                        goal_id: c.goal_id,
                        cancelled: ok,
                    };
                    q.reply(q.key_expr().clone(), encode(&ack)).wait().unwrap();
                    drop(q);
                    if ok {
                        running = false;
                        cancelled = true;
                        let mut r: ActionResult = decode("r", &result(a, 10, target)).unwrap();
                        r.outcome = Outcome::Cancelled;
                        results.put(encode(&r)).wait().unwrap();
                    }
                }
                if let Ok(Some(q)) = goals.try_recv() {
                    let g: ActionGoal = decode("goal", &q.payload().unwrap().to_bytes()).unwrap();
                    let ack = GoalAck {
                        v: VERSION,
                        goal_id: g.goal_id,
                        accepted: !running,
                        reason: running.then(|| format!("busy with goal {a}")),
                    };
                    q.reply(q.key_expr().clone(), encode(&ack)).wait().unwrap();
                    drop(q);
                    if running {
                        refused += 1;
                    } else {
                        results.put(result(g.goal_id, 11, target)).wait().unwrap();
                        // The token stays until the executor has read the result.
                        return (refused, cancelled, back);
                    }
                }
                std::thread::sleep(Duration::from_millis(2));
            }
        });
        let (_tx, rx) = std::sync::mpsc::channel();
        let inbox = executor::control::Inbox::new(rx);
        let sink: &dyn ProgressSink = &NoProgress;
        let e = go(&mut robot, &inbox, sink, &target).unwrap_err();
        assert!(matches!(e, RobotError::Unavailable(_)), "{e}");
        until("the bridge's token back", || robot.wait_available(T));
        let after = go(&mut robot, &inbox, sink, &target);
        let seen = h.join().unwrap();
        assert_eq!(after.unwrap(), target, "the next goal ran");
        seen
    });
    assert!(
        cancelled,
        "the orphaned goal was cancelled before the next was sent"
    );
    assert_eq!(refused, 0, "no goal was sent while the orphan still ran");
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_goal_orphaned_by_a_liveliness_blip_is_ended_before_the_next() {
    within_a_minute("orphan", orphan_scenario).await;
}

/// The bridge's token goes and comes back within the heartbeat window while its
/// heartbeats keep coming (what a query flood did to it): the goal is not dropped. Back, the
/// executor asks the bridge's status: goal 1 still runs there, so it waits on and takes its
/// result; goal 2 ended during the gap and its result was lost, so its end is the status's
/// last result. No cancel is sent, no goal is refused as busy.
fn blip_scenario(sock: std::path::PathBuf) {
    use protocol::robot::{GoalInFlight, GoalState, RobotStatusRequest};
    use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
    let (endpoint, keys, router, token) = bridge(&sock, "zr-blip");
    let Serving {
        goals,
        cancels,
        status,
        results,
    } = serving(&router, &keys);
    let beats = router
        .declare_publisher(keys.robot_heartbeat())
        .wait()
        .unwrap();
    let (client, mut robot) = robot_client(&endpoint, "zr-blip", |c| {
        c.timeouts.action_s = 10.0;
        c.timeouts.accept_s = 5.0;
        c.timeouts.heartbeat_miss_s = 1.0;
    });
    use executor::capabilities::Robot;
    let done = AtomicBool::new(false);
    let asked = AtomicU32::new(0);
    struct Stop<'a>(&'a AtomicBool);
    impl Drop for Stop<'_> {
        fn drop(&mut self) {
            self.0.store(true, Ordering::Relaxed);
        }
    }
    let target = Pose2::new(0.4, -0.35, 1.0);
    std::thread::scope(|sc| {
        let _stop = Stop(&done);
        sc.spawn(|| {
            let mut seq = 0;
            while !done.load(Ordering::Relaxed) {
                seq += 1;
                let hb = protocol::Heartbeat {
                    v: VERSION,
                    seq,
                    sender: "test".into(),
                    period_s: 0.05,
                };
                beats.put(encode(&hb)).wait().unwrap();
                std::thread::sleep(Duration::from_millis(50));
            }
        });
        assert!(robot.wait_available(T), "bridge liveliness seen");
        until("result subscriber matched", || {
            results.matching_status().wait().unwrap().matching()
        });
        until("a heartbeat arrived", || robot.heartbeat_age().is_some());
        let bridge = sc.spawn(|| {
            let mut token = Some(token);
            for lost_result in [false, true] {
                let a = accept_goal(&goals).goal_id;
                token.take().unwrap().undeclare().wait().unwrap();
                std::thread::sleep(Duration::from_millis(150));
                token = Some(
                    router
                        .liveliness()
                        .declare_token(Keys::token(&keys.robot_alive(), &router.zid().to_string()))
                        .wait()
                        .unwrap(),
                );
                let q = status
                    .recv_timeout(T)
                    .unwrap()
                    .expect("a status query in time");
                asked.fetch_add(1, Ordering::Relaxed);
                let r: RobotStatusRequest =
                    decode("status", &q.payload().unwrap().to_bytes()).unwrap();
                let s = if lost_result {
                    let last: ActionResult = decode("r", &result(a, a, target)).unwrap();
                    status_reply(r.request_id, None, Some(last))
                } else {
                    let running = GoalInFlight {
                        goal_id: a,
                        task_id: "t".into(),
                        kind: "navigate".into(),
                        state: GoalState::Running,
                    };
                    status_reply(r.request_id, Some(running), None)
                };
                q.reply(q.key_expr().clone(), encode(&s)).wait().unwrap();
                drop(q);
                if !lost_result {
                    results.put(result(a, a, target)).wait().unwrap();
                }
            }
            assert!(
                cancels.try_recv().ok().flatten().is_none(),
                "no cancel was sent"
            );
            token
        });
        let (_tx, rx) = std::sync::mpsc::channel();
        let inbox = executor::control::Inbox::new(rx);
        let sink: &dyn ProgressSink = &NoProgress;
        for which in ["still running", "ended in the gap"] {
            let got = go(&mut robot, &inbox, sink, &target);
            assert_eq!(got.unwrap(), target, "the goal {which} was kept");
        }
        let _token = bridge.join().unwrap();
        assert_eq!(
            asked.load(Ordering::Relaxed),
            2,
            "the status was asked after each gap"
        );
        done.store(true, Ordering::Relaxed);
    });
    client.close().wait().unwrap();
    router.close().wait().unwrap();
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_token_gap_shorter_than_the_heartbeat_window_keeps_the_goal() {
    within_a_minute("blip", blip_scenario).await;
}
