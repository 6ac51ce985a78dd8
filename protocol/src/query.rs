//! The one query client ([`ask`], with the reply-id check [`answering`]) and the one query
//! server ([`QueryServer`]) of this project.
//!
//! **The client** sends a request and takes the first reply sample that comes within the
//! timeout, decoded: a reply in another protocol version is [`QueryError::Incompatible`],
//! one that does not decode [`QueryError::Malformed`], an error reply with no sample after
//! it [`QueryError::Failed`], and no reply at all `Ok(None)`. [`answering`] then holds the
//! reply to the request it was sent for, with one error for one mismatch.
//!
//! **The server** treats a query in this order:
//!
//! 1. **size** ([`MAX_MESSAGE_BYTES`]) and **rate** (an optional [`RateLimit`]) first, on
//!    the raw bytes: what is refused here is not parsed, and the wire log only counts it
//!    ([`Tap::refused`]), so a flood costs as little as it can;
//! 2. the **wire log** ([`Tap`]) of what came in;
//! 3. **decode** (version first, then the message);
//! 4. the **reply cache**: a repeated request id gets its first answer again, and the
//!    request is not carried out twice ([`ReplyCache`]);
//! 5. the **answer**, then the wire log of what went out, then the reply.
//!
//! Refusals (too large, too many, undecodable) are replies too, made by the caller's
//! `refuse` from the request id when it can be read, so the asker can match them.

use crate::codec::MAX_MESSAGE_BYTES;
use crate::limits::RateLimit;
use crate::{CodecError, ReplyCache, decode};
use serde::de::DeserializeOwned;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::bytes::Encoding;
use zenoh::handlers::FifoChannelHandler;
use zenoh::query::{Query, Queryable};
use zenoh::{Session, Wait};

/// The queries of one or more queryables, handed over by a callback that never blocks
/// zenoh's receiving thread: past `capacity` waiting queries a new one goes to `on_full`
/// (which answers or drops it; it is told how many have found the queue full, this one
/// included) instead of waiting for room, as zenoh's own FIFO handler
/// would, stalling every other message of the session (a flood of status reads made the
/// executor's links and liveliness flap that way). Iterate it to serve; it ends when every
/// queryable is gone and every query taken.
pub struct Incoming {
    queries: std::sync::mpsc::Receiver<Query>,
    _queryables: Vec<Queryable<()>>,
    full: Arc<std::sync::atomic::AtomicU64>,
}

impl std::fmt::Debug for Incoming {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Incoming")
            .field("queryables", &self._queryables.len())
            .field("full", &self.full_count())
            .finish()
    }
}

impl Incoming {
    /// Queryables on `keys` (declared `complete` when `complete`) feeding one queue of
    /// `capacity`; errors name the key.
    pub fn declare(
        session: &Session,
        keys: &[String],
        complete: bool,
        capacity: usize,
        on_full: impl Fn(Query, u64) + Send + Sync + 'static,
    ) -> Result<Self, String> {
        let (to, queries) = std::sync::mpsc::sync_channel::<Query>(capacity.max(1));
        let full = Arc::new(std::sync::atomic::AtomicU64::new(0));
        let on_full = Arc::new(on_full);
        let mut queryables = Vec::new();
        for key in keys {
            let (to, full, on_full) = (to.clone(), full.clone(), on_full.clone());
            let q = session
                .declare_queryable(key)
                .complete(complete)
                .callback(move |q| {
                    if let Err(std::sync::mpsc::TrySendError::Full(q)) = to.try_send(q) {
                        let n = full.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1;
                        on_full(q, n);
                    }
                })
                .wait()
                .map_err(|e| format!("cannot declare the queryable on {key}: {e}"))?;
            queryables.push(q);
        }
        Ok(Self {
            queries,
            _queryables: queryables,
            full,
        })
    }

    /// How many queries found the queue full so far.
    pub fn full_count(&self) -> u64 {
        self.full.load(std::sync::atomic::Ordering::Relaxed)
    }
}

impl Iterator for Incoming {
    type Item = Query;
    fn next(&mut self) -> Option<Query> {
        self.queries.recv().ok()
    }
}

/// Where the client and the servers write what came in and what went out (the executor's
/// wire log).
pub trait Tap: Send + Sync {
    fn incoming(&self, key: &str, bytes: &[u8]);
    fn outgoing(&self, key: &str, bytes: &[u8]);
    /// A payload refused before it was read (step 1): what to keep of it is the tap's to
    /// say (the executor's wire log counts them and keeps sizes and a hash, never the
    /// bytes); by default nothing.
    fn refused(&self, _key: &str, _bytes: &[u8], _why: Refusal) {}
}

/// Why a query was refused before it was read.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Over [`MAX_MESSAGE_BYTES`].
    TooLarge,
    /// Past the server's [`RateLimit`].
    RateLimited,
}

/// Why a query got no usable reply.
#[derive(Debug, Clone, PartialEq)]
pub enum QueryError {
    /// The peer speaks another protocol version (the codec's message names both).
    Incompatible(String),
    /// A reply came and did not decode, or answers another request ([`answering`]).
    Malformed(String),
    /// The query failed, or only an error reply came.
    Failed(String),
}

impl std::fmt::Display for QueryError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Incompatible(m) | Self::Malformed(m) | Self::Failed(m) => f.write_str(m),
        }
    }
}

/// Sends `payload` on `key` and decodes the first reply sample as `what` (module docs);
/// `Ok(None)` when nobody answered within `timeout`.
pub fn ask<T: DeserializeOwned>(
    session: &Session,
    key: &str,
    what: &'static str,
    payload: Vec<u8>,
    timeout: Duration,
    tap: Option<&dyn Tap>,
) -> Result<Option<T>, QueryError> {
    let mut asking = send(session, key, what, payload, timeout, tap)?;
    let until = asking.deadline;
    match asking.reply_by(until, tap) {
        Some(r) => r,
        None => Ok(None),
    }
}

/// A query sent whose reply is taken later ([`send`], [`Asking::reply_by`]): how a caller
/// goes on (drives the robot) while a peer answers (plans).
#[derive(Debug)]
pub struct Asking<T> {
    replies: FifoChannelHandler<zenoh::query::Reply>,
    key: String,
    what: &'static str,
    /// When the query's own timeout has passed (and a little more for the reply to travel).
    pub deadline: Instant,
    error: Option<String>,
    _reply: std::marker::PhantomData<fn() -> T>,
}

/// Sends `payload` on `key` and returns at once; the reply is taken from the [`Asking`].
pub fn send<T>(
    session: &Session,
    key: &str,
    what: &'static str,
    payload: Vec<u8>,
    timeout: Duration,
    tap: Option<&dyn Tap>,
) -> Result<Asking<T>, QueryError> {
    if let Some(t) = tap {
        t.outgoing(key, &payload);
    }
    let replies = session
        .get(key)
        .payload(payload)
        .encoding(Encoding::APPLICATION_JSON)
        .timeout(timeout)
        .wait()
        .map_err(|e| QueryError::Failed(e.to_string()))?;
    Ok(Asking {
        replies,
        key: key.to_string(),
        what,
        deadline: Instant::now() + timeout + Duration::from_millis(200),
        error: None,
        _reply: std::marker::PhantomData,
    })
}

impl<T: DeserializeOwned> Asking<T> {
    /// The reply, waiting until `until` at most: `None` while it may still come, else what
    /// [`ask`] would have returned (the first reply sample decoded; the last error reply
    /// when only errors came; `Ok(None)` when nobody answered).
    pub fn reply_by(
        &mut self,
        until: Instant,
        tap: Option<&dyn Tap>,
    ) -> Option<Result<Option<T>, QueryError>> {
        loop {
            let wait = until.min(self.deadline);
            match self.replies.recv_deadline(wait) {
                Ok(Some(reply)) => match reply.result() {
                    Ok(sample) => {
                        let bytes = sample.payload().to_bytes();
                        if let Some(t) = tap {
                            t.incoming(&self.key, &bytes);
                        }
                        return Some(decode::<T>(self.what, &bytes).map(Some).map_err(
                            |e| match e {
                                CodecError::Version { .. } => {
                                    QueryError::Incompatible(e.to_string())
                                }
                                e => QueryError::Malformed(e.to_string()),
                            },
                        ));
                    }
                    Err(e) => {
                        let bytes = e.payload().to_bytes();
                        if let Some(t) = tap {
                            t.incoming(&self.key, &bytes);
                        }
                        self.error = Some(String::from_utf8_lossy(&bytes).into_owned());
                    }
                },
                // Timed out: final once the query's own deadline has passed.
                Ok(None) if Instant::now() < self.deadline => return None,
                // The query ended (every replier done) or its deadline passed.
                Ok(None) | Err(_) => {
                    return Some(
                        self.error
                            .take()
                            .map_or(Ok(None), |e| Err(QueryError::Failed(e))),
                    );
                }
            }
        }
    }
}

/// Asks the typed key `q` with `req` ([`ask`]): the request and the reply are the ones the
/// key is declared with (`protocol::keys`), so asking a key with the wrong message does
/// not compile. `what` names the reply in errors.
pub fn call<Req: serde::Serialize, Rep: DeserializeOwned>(
    session: &Session,
    q: &crate::keys::Query<Req, Rep>,
    what: &'static str,
    req: &Req,
    timeout: Duration,
    tap: Option<&dyn Tap>,
) -> Result<Option<Rep>, QueryError> {
    ask(session, q.key(), what, crate::encode(req), timeout, tap)
}

/// Sends `req` on the typed key `q` and returns at once ([`send`]).
pub fn call_later<Req: serde::Serialize, Rep>(
    session: &Session,
    q: &crate::keys::Query<Req, Rep>,
    what: &'static str,
    req: &Req,
    timeout: Duration,
    tap: Option<&dyn Tap>,
) -> Result<Asking<Rep>, QueryError> {
    send(session, q.key(), what, crate::encode(req), timeout, tap)
}

/// A reply that names the request it answers.
pub trait Answers {
    fn answers(&self) -> &str;
}

/// The replies that name their request in a `request_id` field.
macro_rules! answers_by_request_id {
    ($($t:ty),*) => {$(
        impl Answers for $t {
            fn answers(&self) -> &str {
                &self.request_id
            }
        }
    )*};
}

answers_by_request_id!(
    crate::planning::PlanReply,
    crate::robot::Observation,
    crate::robot::RobotStatus
);

impl Answers for crate::operator::OperatorReply {
    fn answers(&self) -> &str {
        &self.command_id
    }
}

/// An [`ask`]'s reply held to the request it was for: a reply to another request is
/// refused, with one error wherever it happens ([`QueryError::Malformed`], naming both
/// ids).
pub fn answering<T: Answers>(
    reply: Option<T>,
    what: &str,
    request_id: &str,
) -> Result<Option<T>, QueryError> {
    match reply {
        Some(r) if r.answers() != request_id => Err(QueryError::Malformed(format!(
            "{what} for {} instead of {request_id}",
            r.answers()
        ))),
        r => Ok(r),
    }
}

/// A request a [`QueryServer`] answers: known by its id when repeated.
pub trait Request: DeserializeOwned {
    fn id(&self) -> &str;
}

impl Request for crate::operator::OperatorCommand {
    fn id(&self) -> &str {
        &self.command_id
    }
}

/// The requests known by a `request_id` field.
macro_rules! requests_by_request_id {
    ($($t:ty),*) => {$(
        impl Request for $t {
            fn id(&self) -> &str {
                &self.request_id
            }
        }
    )*};
}

requests_by_request_id!(crate::planning::PlanRequest, crate::planning::PlanCancel);

/// The server of one key (module docs).
pub struct QueryServer {
    key: String,
    what: &'static str,
    limit: Option<Mutex<RateLimit>>,
    tap: Option<Arc<dyn Tap>>,
    answered: Mutex<ReplyCache>,
    queue_watch: Option<QueueWatch>,
}

/// Told how many requests wait for a worker of [`QueryServer::serve_pool`] each time that
/// changes.
pub type QueueWatch = Arc<dyn Fn(usize) + Send + Sync>;

impl std::fmt::Debug for QueryServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("QueryServer")
            .field("key", &self.key)
            .field("what", &self.what)
            .finish_non_exhaustive()
    }
}

impl QueryServer {
    /// A server of `key`, whose requests are `what` messages (named in refusals).
    pub fn new(key: impl Into<String>, what: &'static str) -> Self {
        Self {
            key: key.into(),
            what,
            limit: None,
            tap: None,
            answered: Mutex::default(),
            queue_watch: None,
        }
    }

    /// Tells `watch` the length of [`Self::serve_pool`]'s queue whenever it changes (a
    /// service's load: `protocol::planning::PlannerLoad`).
    pub fn with_queue_watch(mut self, watch: QueueWatch) -> Self {
        self.queue_watch = Some(watch);
        self
    }

    /// Refuses queries beyond `limit`, before they are logged or parsed.
    pub fn with_limit(mut self, limit: RateLimit) -> Self {
        self.limit = Some(Mutex::new(limit));
        self
    }

    /// Writes what came in and what went out to `tap`.
    pub fn with_tap(mut self, tap: Arc<dyn Tap>) -> Self {
        self.tap = Some(tap);
        self
    }

    pub fn key(&self) -> &str {
        &self.key
    }

    /// Steps 1-4 of the module docs for one query's payload: a reply made already (a
    /// refusal, or the first answer to a repeated id), or a fresh request to answer.
    fn admit<Req: Request>(
        &self,
        bytes: &[u8],
        refuse: &dyn Fn(&str, String) -> Vec<u8>,
    ) -> Admitted<Req> {
        if bytes.len() > MAX_MESSAGE_BYTES {
            if let Some(t) = &self.tap {
                t.refused(&self.key, bytes, Refusal::TooLarge);
            }
            return Admitted::Unlogged(refuse(
                "",
                format!(
                    "{} message of {} bytes is over the {MAX_MESSAGE_BYTES}-byte limit",
                    self.what,
                    bytes.len()
                ),
            ));
        }
        if let Some(limit) = &self.limit {
            let mut limit = lock(limit);
            if !limit.take(Instant::now()) {
                if let Some(t) = &self.tap {
                    t.refused(&self.key, bytes, Refusal::RateLimited);
                }
                return Admitted::Unlogged(refuse("", limit.refusal()));
            }
        }
        if let Some(t) = &self.tap {
            t.incoming(&self.key, bytes);
        }
        match decode::<Req>(self.what, bytes) {
            Err(e) => Admitted::Reply(refuse(&readable_id(bytes), e.to_string())),
            Ok(req) => match lock(&self.answered).get(req.id()) {
                Some(prev) => {
                    eprintln!(
                        "{}: repeated request id {}; answering again",
                        self.key,
                        req.id()
                    );
                    Admitted::Reply(prev.to_vec())
                }
                None => Admitted::Fresh(req),
            },
        }
    }

    /// Step 5: keeps `reply` as the answer to `id` (a repeat gets it again).
    fn answered(&self, id: String, reply: &[u8]) {
        lock(&self.answered).put(id, reply.to_vec());
    }

    /// Logs `reply` going out, then sends it.
    fn send(&self, query: &Query, reply: Vec<u8>) {
        if let Some(t) = &self.tap {
            t.outgoing(&self.key, &reply);
        }
        self.send_raw(query, reply);
    }

    /// The reply to one query's payload. `refuse(id, why)` makes the reply to a refused
    /// request (`id` empty when unreadable); `answer` the reply to a fresh one.
    pub fn reply_to<Req: Request>(
        &mut self,
        bytes: &[u8],
        refuse: &dyn Fn(&str, String) -> Vec<u8>,
        answer: impl FnOnce(Req) -> Vec<u8>,
    ) -> Vec<u8> {
        let reply = match self.admit::<Req>(bytes, refuse) {
            Admitted::Unlogged(r) => return r,
            Admitted::Reply(r) => r,
            Admitted::Fresh(req) => {
                let id = req.id().to_string();
                let r = answer(req);
                self.answered(id, &r);
                r
            }
        };
        if let Some(t) = &self.tap {
            t.outgoing(&self.key, &reply);
        }
        reply
    }

    /// Serves the queries of `incoming` (one [`Incoming`]) until it ends, each answered in
    /// turn by [`Self::reply_to`].
    pub fn serve<Req: Request>(
        mut self,
        incoming: impl IntoIterator<Item = Query>,
        refuse: &dyn Fn(&str, String) -> Vec<u8>,
        mut answer: impl FnMut(Req) -> Vec<u8>,
    ) {
        for query in incoming {
            let reply = self.reply_to(&payload(&query), refuse, &mut answer);
            self.send_raw(&query, reply);
        }
    }

    fn send_raw(&self, query: &Query, reply: Vec<u8>) {
        if let Err(e) = query
            .reply(query.key_expr().clone(), reply)
            .encoding(Encoding::APPLICATION_JSON)
            .wait()
        {
            eprintln!("{}: cannot reply: {e}", self.key);
        }
    }

    /// Serves the queries of `incoming` (one queryable's FIFO, or several
    /// queryables' merged) until it ends, with `workers` requests answered at once, each on
    /// a worker thread. Admission (steps 1-4) stays on the receiving thread, in arrival
    /// order; a request whose id is being answered already is not started again: its query
    /// waits for that answer, and every query of the id gets it. `answer` is given the
    /// request and when it was admitted (a request that waited for a worker has less time
    /// left).
    pub fn serve_pool<Req: Request + Send>(
        self,
        incoming: impl IntoIterator<Item = Query>,
        refuse: &dyn Fn(&str, String) -> Vec<u8>,
        workers: usize,
        answer: impl Fn(Req, Instant) -> Vec<u8> + Sync,
    ) {
        type Waiting = std::collections::HashMap<String, Vec<Query>>;
        let running: Mutex<Waiting> = Mutex::default();
        let (jobs, queue) = std::sync::mpsc::channel::<(Req, Query, Instant)>();
        let queue = Mutex::new(queue);
        let queued = std::sync::atomic::AtomicUsize::new(0);
        let queue_changed = |delta: isize| {
            use std::sync::atomic::Ordering::SeqCst;
            let n = if delta > 0 {
                queued.fetch_add(1, SeqCst) + 1
            } else {
                queued.fetch_sub(1, SeqCst).saturating_sub(1)
            };
            if let Some(w) = &self.queue_watch {
                w(n);
            }
        };
        std::thread::scope(|s| {
            for _ in 0..workers.max(1) {
                s.spawn(|| {
                    loop {
                        // One worker waits on the queue at a time; the lock is released
                        // before the request is answered.
                        let job = lock(&queue).recv();
                        let Ok((req, query, admitted)) = job else {
                            return;
                        };
                        queue_changed(-1);
                        let id = req.id().to_string();
                        let reply = answer(req, admitted);
                        // Cached and no longer running in one step (the receiving thread
                        // looks at both under the same lock), so a repeat is never planned
                        // again in between.
                        let waiting = {
                            let mut run = lock(&running);
                            self.answered(id.clone(), &reply);
                            run.remove(&id).unwrap_or_default()
                        };
                        for q in std::iter::once(&query).chain(&waiting) {
                            self.send(q, reply.clone());
                        }
                    }
                });
            }
            for query in incoming {
                match self.admit::<Req>(&payload(&query), refuse) {
                    Admitted::Unlogged(r) => self.send_raw(&query, r),
                    Admitted::Reply(r) => self.send(&query, r),
                    Admitted::Fresh(req) => {
                        let mut run = lock(&running);
                        // Answered since `admit` looked (a worker finished in between).
                        if let Some(prev) = lock(&self.answered).get(req.id()) {
                            let prev = prev.to_vec();
                            drop(run);
                            self.send(&query, prev);
                            continue;
                        }
                        if let Some(waiting) = run.get_mut(req.id()) {
                            eprintln!(
                                "{}: request id {} is being answered; this query waits for it",
                                self.key,
                                req.id()
                            );
                            waiting.push(query);
                            continue;
                        }
                        run.insert(req.id().to_string(), Vec::new());
                        drop(run);
                        queue_changed(1);
                        if jobs.send((req, query, Instant::now())).is_err() {
                            return;
                        }
                    }
                }
            }
            drop(jobs);
        });
    }
}

/// What [`QueryServer::admit`] made of a query.
enum Admitted<Req> {
    /// Refused before the wire log (too large, too many): its refusal is not logged either.
    Unlogged(Vec<u8>),
    Reply(Vec<u8>),
    Fresh(Req),
}

fn payload(query: &Query) -> Vec<u8> {
    query
        .payload()
        .map(|p| p.to_bytes().into_owned())
        .unwrap_or_default()
}

use crate::lock;

/// The `request_id` (or `command_id`) of a request that did not decode, when its JSON
/// names one, so that a refusal can say which request it refuses. Only from a payload the
/// strict parse takes (under the size limit, checked before), so an id that is not a
/// short printable identifier is never echoed.
fn readable_id(bytes: &[u8]) -> String {
    crate::codec::strict::parse(bytes)
        .ok()
        .and_then(|v| {
            v.get("request_id")
                .or_else(|| v.get("command_id"))?
                .as_str()
                .map(String::from)
        })
        .unwrap_or_default()
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Mutex;

    #[derive(serde::Deserialize)]
    struct Ask {
        v: u32,
        request_id: String,
        n: u32,
    }
    impl Request for Ask {
        fn id(&self) -> &str {
            &self.request_id
        }
    }

    #[derive(Default)]
    struct Seen(Mutex<Vec<(bool, usize)>>);
    impl Tap for Seen {
        fn incoming(&self, _: &str, b: &[u8]) {
            self.0.lock().unwrap().push((true, b.len()));
        }
        fn outgoing(&self, _: &str, b: &[u8]) {
            self.0.lock().unwrap().push((false, b.len()));
        }
    }

    fn refuse(id: &str, why: String) -> Vec<u8> {
        format!("refused {id}: {why}").into_bytes()
    }

    fn ask(id: &str, n: u32) -> Vec<u8> {
        format!(r#"{{"v":{},"request_id":"{id}","n":{n}}}"#, crate::VERSION).into_bytes()
    }

    #[test]
    fn repeated_ids_are_answered_once_and_everything_is_tapped() {
        let seen = Arc::new(Seen::default());
        let mut s = QueryServer::new("k", "ask").with_tap(seen.clone());
        let calls = std::cell::Cell::new(0);
        let answer = |a: Ask| {
            calls.set(calls.get() + 1);
            assert_eq!(a.v, crate::VERSION);
            format!("{} x{}", a.request_id, a.n).into_bytes()
        };
        assert_eq!(s.reply_to(&ask("a", 2), &refuse, answer), b"a x2");
        assert_eq!(s.reply_to(&ask("a", 9), &refuse, answer), b"a x2");
        assert_eq!(s.reply_to(&ask("b", 3), &refuse, answer), b"b x3");
        assert_eq!(calls.get(), 2, "the repeated id was not answered again");
        let bad = br#"{"v":2,"request_id":"c","n":"x"}"#;
        let r = String::from_utf8(s.reply_to(bad, &refuse, answer)).unwrap();
        assert!(r.starts_with("refused c: malformed ask message"), "{r}");
        assert_eq!(seen.0.lock().unwrap().len(), 8, "in and out for each");
    }

    #[test]
    fn too_large_and_too_many_are_refused_before_the_log() {
        let seen = Arc::new(Seen::default());
        let mut s = QueryServer::new("k", "ask")
            .with_tap(seen.clone())
            .with_limit(RateLimit::new(0.001, 1.0));
        let huge = vec![b' '; MAX_MESSAGE_BYTES + 1];
        let never = |_: Ask| -> Vec<u8> { panic!("not answered") };
        let r = String::from_utf8(s.reply_to(&huge, &refuse, never)).unwrap();
        assert!(r.contains("over the 1048576-byte limit"), "{r}");
        assert!(seen.0.lock().unwrap().is_empty(), "nothing of it logged");
        // One token in the bucket: the first passes, the second is refused unlogged.
        assert_eq!(
            s.reply_to(&ask("a", 1), &refuse, |_: Ask| b"ok".to_vec()),
            b"ok"
        );
        let r = String::from_utf8(s.reply_to(&ask("b", 1), &refuse, never)).unwrap();
        assert!(r.starts_with("refused :"), "{r}");
        assert_eq!(seen.0.lock().unwrap().len(), 2);
    }
}
