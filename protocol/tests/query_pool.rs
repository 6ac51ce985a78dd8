//! The query server's pool (`QueryServer::serve_pool`): requests are answered at once, on
//! as many workers as it has; a request id asked again while it is being answered is
//! answered once, every query of it with the same reply; a refusal still comes first.

use protocol::planning::{PlanCancel, PlanCancelAck};
use protocol::query::{QueryServer, Tap, ask};
use protocol::session::{ZenohConfig, layered, open_config};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use zenoh::Wait;

fn session(z: &ZenohConfig) -> zenoh::Session {
    open_config(layered(z, &ZenohConfig::default()).unwrap()).unwrap()
}

/// A router with a pool of `workers` serving `plan cancel`-shaped requests on `key` (a
/// request type with an id; the answer is made by `answer`), and a client of it.
fn pool(
    workers: usize,
    tap: Option<Arc<dyn Tap>>,
    answer: impl Fn(PlanCancel) -> Vec<u8> + Send + Sync + 'static,
) -> (zenoh::Session, zenoh::Session, String, tempfile::TempDir) {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    let router = session(&ZenohConfig::router(std::slice::from_ref(&endpoint)));
    let key = "rearrange/pool-test/planner/cancel".to_string();
    let queryable = router.declare_queryable(key.clone()).wait().unwrap();
    let k = key.clone();
    std::thread::spawn(move || {
        let refuse = |_: &str, why: String| why.into_bytes();
        let mut server = QueryServer::new(k, "plan cancel");
        if let Some(tap) = tap {
            server = server.with_tap(tap);
        }
        server.serve_pool(
            std::iter::from_fn(|| queryable.recv().ok()),
            &refuse,
            workers,
            |req, _| answer(req),
        );
    });
    let client = session(&ZenohConfig::client(std::slice::from_ref(&endpoint)));
    (router, client, key, dir)
}

fn request(id: &str) -> Vec<u8> {
    protocol::encode(&PlanCancel {
        v: protocol::VERSION,
        request_id: id.into(),
    })
}

fn ack(id: &str, cancelled: bool) -> Vec<u8> {
    protocol::encode(&PlanCancelAck {
        v: protocol::VERSION,
        request_id: id.into(),
        cancelled,
    })
}

/// Each answer waits (bounded) until `n` answers have started: with fewer workers than
/// `n` it would wait out its bound, and says so in its reply.
fn rendezvous(n: usize) -> impl Fn(PlanCancel) -> Vec<u8> + Send + Sync + 'static {
    let started = Arc::new((Mutex::new(0usize), Condvar::new()));
    move |req: PlanCancel| {
        let (m, cv) = &*started;
        let mut g = m.lock().unwrap();
        *g += 1;
        cv.notify_all();
        let (g, waited) = cv
            .wait_timeout_while(g, Duration::from_secs(10), |k| *k < n)
            .unwrap();
        drop(g);
        ack(&req.request_id, !waited.timed_out())
    }
}

#[test]
fn two_workers_answer_two_requests_at_once() {
    let (_router, client, key, _dir) = pool(2, None, rendezvous(2));
    let asks: Vec<_> = ["a", "b"]
        .map(|id| {
            let (client, key) = (client.clone(), key.clone());
            std::thread::spawn(move || {
                ask::<PlanCancelAck>(
                    &client,
                    &key,
                    "ack",
                    request(id),
                    Duration::from_secs(20),
                    None,
                )
            })
        })
        .into_iter()
        .collect();
    for (h, id) in asks.into_iter().zip(["a", "b"]) {
        let r = h.join().unwrap().unwrap().expect("no answer");
        assert_eq!(r.request_id, id);
        assert!(r.cancelled, "request {id} did not run beside the other one");
    }
}

/// Counts the queries the server has received (its wire-log tap sees each one as it is
/// admitted, before it is looked up).
#[derive(Default)]
struct Received {
    n: Mutex<usize>,
    cv: Condvar,
}

impl Tap for Received {
    fn incoming(&self, _: &str, _: &[u8]) {
        *self.n.lock().unwrap() += 1;
        self.cv.notify_all();
    }
    fn outgoing(&self, _: &str, _: &[u8]) {}
}

#[test]
fn one_search_answers_every_query_of_one_id() {
    let calls = Arc::new(AtomicUsize::new(0));
    let received = Arc::new(Received::default());
    let (c2, r2) = (calls.clone(), received.clone());
    // The search of the first query goes on until the server has received the second one:
    // that one is then held beside the running search (or, if the search ended in between,
    // answered from the reply cache); either way there is no second search.
    let (_router, client, key, _dir) = pool(2, Some(received.clone()), move |req: PlanCancel| {
        let n = c2.fetch_add(1, Ordering::SeqCst) + 1;
        let _both = r2
            .cv
            .wait_timeout_while(r2.n.lock().unwrap(), Duration::from_secs(10), |k| *k < 2)
            .unwrap();
        ack(&req.request_id, n == 1)
    });
    let asking = |client: &zenoh::Session| {
        let (client, key) = (client.clone(), key.clone());
        std::thread::spawn(move || {
            ask::<PlanCancelAck>(
                &client,
                &key,
                "ack",
                request("x"),
                Duration::from_secs(20),
                None,
            )
        })
    };
    let first = asking(&client);
    // The second is sent once the first is being answered.
    let deadline = std::time::Instant::now() + Duration::from_secs(10);
    while calls.load(Ordering::SeqCst) == 0 {
        assert!(
            std::time::Instant::now() < deadline,
            "the first was never answered"
        );
        std::thread::yield_now();
    }
    let second = asking(&client);
    let a = first.join().unwrap().unwrap().expect("no first answer");
    let b = second.join().unwrap().unwrap().expect("no second answer");
    assert_eq!(a, b);
    assert!(a.cancelled, "the reply is the first search's");
    assert_eq!(calls.load(Ordering::SeqCst), 1, "one id, one search");
}
