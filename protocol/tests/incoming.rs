//! `protocol::query::Incoming`: a flood of queries nobody is taking does not stall the
//! session. Past the queue's capacity each new query goes to `on_full` at once, and a
//! publication sent after the flood on the same link still arrives, which zenoh's own FIFO
//! handler (its callback blocks when full) would hold back until the queue drained.

use protocol::query::Incoming;
use protocol::session::{ZenohConfig, layered, open_config};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn session(z: &ZenohConfig) -> zenoh::Session {
    open_config(layered(z, &ZenohConfig::default()).unwrap()).unwrap()
}

#[test]
fn a_flood_past_the_queue_goes_to_on_full_and_the_session_keeps_moving() {
    const CAPACITY: usize = 4;
    const FLOOD: usize = 300;
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    let server = session(&ZenohConfig::router(std::slice::from_ref(&endpoint)));
    let key = "rearrange/incoming-test/slow".to_string();
    // How many times `on_full` ran, and the largest count it was told.
    let (refused, told) = (Arc::new(AtomicU64::new(0)), Arc::new(AtomicU64::new(0)));
    let (r, t) = (refused.clone(), told.clone());
    let mut incoming = Incoming::declare(
        &server,
        std::slice::from_ref(&key),
        true,
        CAPACITY,
        move |q, n| {
            r.fetch_add(1, Ordering::Relaxed);
            t.fetch_max(n, Ordering::Relaxed);
            let _ = q.reply_err("busy").wait();
        },
    )
    .unwrap();
    let pings = server
        .declare_subscriber("rearrange/incoming-test/ping")
        .wait()
        .unwrap();
    let client = session(&ZenohConfig::client(std::slice::from_ref(&endpoint)));
    let deadline = Instant::now() + Duration::from_secs(10);
    while !client
        .declare_querier(&key)
        .wait()
        .unwrap()
        .matching_status()
        .wait()
        .unwrap()
        .matching()
    {
        assert!(Instant::now() < deadline, "the queryable never matched");
        std::thread::sleep(Duration::from_millis(10));
    }
    let publ = client
        .declare_publisher("rearrange/incoming-test/ping")
        .wait()
        .unwrap();
    while !publ.matching_status().wait().unwrap().matching() {
        assert!(Instant::now() < deadline, "the subscriber never matched");
        std::thread::sleep(Duration::from_millis(10));
    }
    // Nobody takes a query: the flood, then one publication on the same link.
    let replies: Vec<_> = (0..FLOOD)
        .map(|_| {
            client
                .get(&key)
                .timeout(Duration::from_secs(30))
                .wait()
                .unwrap()
        })
        .collect();
    publ.put("after the flood").wait().unwrap();
    let ping = pings
        .recv_timeout(Duration::from_secs(20))
        .ok()
        .flatten()
        .expect("the publication after the flood arrived while no query was taken");
    assert_eq!(ping.payload().to_bytes().as_ref(), b"after the flood");
    assert_eq!(incoming.full_count(), (FLOOD - CAPACITY) as u64);
    assert_eq!(refused.load(Ordering::Relaxed), (FLOOD - CAPACITY) as u64);
    assert_eq!(told.load(Ordering::Relaxed), (FLOOD - CAPACITY) as u64);
    // A refused asker hears so at once; the first CAPACITY queries are still there to serve.
    let first_refused = replies[CAPACITY]
        .recv_timeout(Duration::from_secs(20))
        .ok()
        .flatten()
        .expect("a refusal");
    assert!(first_refused.result().is_err());
    for _ in 0..CAPACITY {
        incoming
            .next()
            .expect("a queued query")
            .reply(&key, "ok")
            .wait()
            .unwrap();
    }
    let served = replies[0]
        .recv_timeout(Duration::from_secs(20))
        .ok()
        .flatten()
        .expect("an answer");
    assert_eq!(
        served.result().unwrap().payload().to_bytes().as_ref(),
        b"ok"
    );
}
