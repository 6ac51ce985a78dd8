//! Presence counts token instances: a restarted peer's new token arriving before the old
//! one's delete leaves the peer up, and the restart is counted exactly once.

use executor::config::ZenohConfig;
use executor::zenoh_io::presence::Presence;
use executor::zenoh_io::zenoh_config;
use std::time::{Duration, Instant};
use zenoh::Wait;

fn session(cfg: &ZenohConfig) -> zenoh::Session {
    zenoh::open(zenoh_config(cfg).unwrap()).wait().unwrap()
}

fn until(what: &str, f: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !f() {
        assert!(t0.elapsed() < Duration::from_secs(20), "timed out: {what}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_new_token_before_the_old_ones_delete_keeps_the_peer_up_and_counts_once() {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    let router = session(&ZenohConfig::router(std::slice::from_ref(&endpoint)));
    let client = || session(&ZenohConfig::client(std::slice::from_ref(&endpoint)));
    let keys = protocol::keys::Keys::new("presence-test").unwrap();
    let key = keys.robot_alive();
    let watcher = client();
    let (p, _sub) = Presence::follow(&watcher, &keys.typed().robot_alive()).unwrap();
    assert!(!p.is_up());

    let old = client();
    let token = |s: &zenoh::Session| {
        s.liveliness()
            .declare_token(protocol::keys::Keys::token(&key, &s.zid().to_string()))
            .wait()
            .unwrap()
    };
    let old_token = token(&old);
    until("the first token", || p.is_up());
    assert_eq!(p.generation(), 1);

    // The restarted peer's token comes while the old one is still there...
    let new = client();
    let _new_token = token(&new);
    until("the second instance", || p.instances() == 2);
    // ...and then the old one's delete: still up, one restart seen.
    drop(old_token);
    old.close().wait().unwrap();
    until("the old instance's delete", || p.instances() == 1);
    assert!(
        p.is_up(),
        "a late delete of the old token does not take the new one down"
    );
    assert_eq!(p.generation(), 2, "the restart counted exactly once");

    new.close().wait().unwrap();
    until("the last instance's delete", || !p.is_up());
    assert_eq!(p.generation(), 2);
    drop(router);
}
