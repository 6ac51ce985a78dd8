//! The router binary as a deployment uses it: two client sessions talk through it, its
//! liveliness token is seen, and after a `kill -9` and a restart on the same endpoint the
//! clients reconnect by themselves and talk again. Private unix-socket endpoint, scouting
//! off, readiness by liveliness and matching status, every wait bounded.

use protocol::session::{ZenohConfig, open};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};
use zenoh::Wait;
use zenoh::sample::SampleKind;

const T: Duration = Duration::from_secs(20);

mod common;
use common::Router;

fn start(endpoint: &str) -> Router {
    Router(
        Command::new(env!("CARGO_BIN_EXE_router"))
            .args(["--listen", endpoint, "--id", "test"])
            .stderr(Stdio::null())
            .spawn()
            .expect("the router starts"),
    )
}

/// Waits until `f` holds, at most `T`.
fn until(what: &str, mut f: impl FnMut() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < T, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn clients_talk_through_the_router_and_survive_its_restart() {
    let dir = std::env::temp_dir().join(format!("router-restart-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.join("r.sock").display());
    let mut router = start(&endpoint);
    let a = open(&ZenohConfig::client(std::slice::from_ref(&endpoint))).unwrap();
    let b = open(&ZenohConfig::client(std::slice::from_ref(&endpoint))).unwrap();
    let alive = a
        .liveliness()
        .declare_subscriber(router::alive_key("test"))
        .history(true)
        .wait()
        .unwrap();
    let sub = a.declare_subscriber("rearrange/t/ping").wait().unwrap();
    let publisher = b.declare_publisher("rearrange/t/ping").wait().unwrap();
    let up = alive.recv_timeout(T).unwrap().expect("router token seen");
    assert_eq!(up.kind(), SampleKind::Put);

    let exchange = |n: u8| {
        until("the subscriber to match", || {
            publisher.matching_status().wait().unwrap().matching()
        });
        publisher.put(vec![n]).wait().unwrap();
        let s = sub
            .recv_timeout(T)
            .unwrap()
            .expect("a message through the router");
        assert_eq!(s.payload().to_bytes().as_ref(), &[n]);
    };
    exchange(1);

    // kill -9: no goodbye; the clients notice the link is gone.
    router.0.kill().unwrap();
    router.0.wait().unwrap();
    let gone = alive
        .recv_timeout(T)
        .unwrap()
        .expect("router token dropped");
    assert_eq!(gone.kind(), SampleKind::Delete);
    until("the match to be lost", || {
        !publisher.matching_status().wait().unwrap().matching()
    });

    let _router = start(&endpoint);
    let back = alive
        .recv_timeout(T)
        .unwrap()
        .expect("router token seen again");
    assert_eq!(back.kind(), SampleKind::Put);
    exchange(2);
    let _ = std::fs::remove_dir_all(&dir);
}
