//! The router's record of access-control denials. Zenoh drops a message its access control
//! denies without telling the sender, and traces the decision only at `trace` level, among
//! every allowed one. This layer listens to zenoh's access-control target alone and prints
//! each denial on stderr as `router: access denied: ...` (and each connection that matches
//! no subject, so that everything it sends is denied, as `router: access: ...`), at most
//! [`LINES_PER_S`] a second so that a denied flood cannot flood the log; the lines it holds
//! back are counted in the next one.
//!
//! Zenoh also traces decisions it only precomputes: when a key is first declared it works
//! out, on the same thread, every kind of message for that key (`caching permissions for
//! ...`), most of them denied and none of them sent. Those are not denials of anything and
//! are left out ([`Filter`]).

use protocol::limits::RateLimit;
use std::fmt::Write as _;
use std::sync::Mutex;
use tracing::field::{Field, Visit};
use tracing_subscriber::layer::{Context, Layer, SubscriberExt as _};

/// Where zenoh's access control traces its decisions.
pub const ACL_TARGET: &str = "zenoh::net::routing::interceptor";

/// Denials printed per second, sustained (and at once).
pub const LINES_PER_S: f64 = 20.0;

const CACHED: &str = "Using cached result: ";

/// What to print for one of zenoh's access-control messages, if it is a denial.
pub fn denial(message: &str) -> Option<String> {
    let m = message.trim_start_matches(CACHED);
    if m.contains("did not match any configured ACL subject") {
        return Some(format!("access: {m}"));
    }
    m.contains(" is unauthorized to ")
        .then(|| format!("access denied: {m}"))
}

/// Tells the decisions zenoh precomputes from those it makes for a message, one thread's
/// access-control messages at a time, in order: after `caching permissions for `K``, the
/// uncached decisions on `K` are the precomputation, until any other message.
#[derive(Debug, Default)]
pub struct Filter {
    caching: Option<String>,
}

impl Filter {
    /// Whether `message` is a decision made for a message that was sent.
    pub fn is_real(&mut self, message: &str) -> bool {
        if let Some(rest) = message
            .split_once("caching permissions for `")
            .map(|(_, r)| r)
        {
            self.caching = rest.split_once('`').map(|(k, _)| k.to_string());
            return false;
        }
        let precomputed = !message.starts_with(CACHED)
            && self
                .caching
                .as_deref()
                .is_some_and(|k| message.ends_with(&format!(" on {k}")));
        if !precomputed {
            self.caching = None;
        }
        !precomputed
    }
}

thread_local! {
    static FILTER: std::cell::RefCell<Filter> = std::cell::RefCell::default();
}

#[derive(Default)]
struct Message(String);

impl Visit for Message {
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.0, "{value:?}");
        }
    }
}

struct Denials {
    limit: Mutex<(RateLimit, u64)>,
}

impl<S: tracing::Subscriber> Layer<S> for Denials {
    fn on_event(&self, event: &tracing::Event<'_>, _: Context<'_, S>) {
        let mut m = Message::default();
        event.record(&mut m);
        if !FILTER.with(|f| f.borrow_mut().is_real(&m.0)) {
            return;
        }
        let Some(line) = denial(&m.0) else { return };
        let mut g = self.limit.lock().unwrap_or_else(|p| p.into_inner());
        let (limit, held) = &mut *g;
        if limit.take(std::time::Instant::now()) {
            if *held > 0 {
                eprintln!("router: ({held} denials not printed)");
                *held = 0;
            }
            eprintln!("router: {line}");
        } else {
            *held += 1;
        }
    }
}

/// Installs the layer as the process's tracing subscriber (once, before the session opens).
pub fn install() -> Result<(), String> {
    let layer = Denials {
        limit: Mutex::new((RateLimit::new(LINES_PER_S, LINES_PER_S), 0)),
    }
    .with_filter(tracing_subscriber::filter::filter_fn(|m| {
        m.target().starts_with(ACL_TARGET)
    }));
    tracing::subscriber::set_global_default(tracing_subscriber::registry().with(layer))
        .map_err(|e| format!("cannot install the denial log: {e}"))
}

#[cfg(test)]
mod tests {
    use super::{Filter, denial};

    #[test]
    fn precomputed_decisions_are_not_denials() {
        let mut f = Filter::default();
        assert!(
            !f.is_real("ACL (ingress): caching permissions for `rearrange/f/robot/observe` ...")
        );
        assert!(!f.is_real(
            "z1 on robot is unauthorized to Query (ingress) on rearrange/f/robot/observe"
        ));
        assert!(
            !f.is_real("z1 on robot is authorized to Reply (ingress) on rearrange/f/robot/observe")
        );
        // The declaration itself, decided from the cache, was sent.
        assert!(f.is_real("Using cached result: z1 is unauthorized to Declare/Undeclare Queryable (ingress) on rearrange/f/robot/observe"));
        // And once the precomputation is over, a decision on the same key is real.
        assert!(f.is_real(
            "z1 on robot is unauthorized to Query (ingress) on rearrange/f/robot/observe"
        ));
        assert!(!f.is_real("ACL (egress): caching permissions for `rearrange/f/a` ..."));
        assert!(f.is_real("z2 on viewer is unauthorized to Put (ingress) on rearrange/f/b"));
    }

    #[test]
    fn denials_are_told_from_grants() {
        // zenoh 1.10's texts (interceptor/access_control.rs).
        let d = denial(
            "a1b2 on viewer is unauthorized to Query (ingress) on rearrange/f/executor/command",
        );
        assert_eq!(
            d.as_deref(),
            Some(
                "access denied: a1b2 on viewer is unauthorized to Query (ingress) on rearrange/f/executor/command"
            )
        );
        let cached =
            denial("Using cached result: a1b2 is unauthorized to Put (ingress) on rearrange/f/x");
        assert_eq!(
            cached.as_deref(),
            Some("access denied: a1b2 is unauthorized to Put (ingress) on rearrange/f/x")
        );
        assert!(
            denial(
                "c3 did not match any configured ACL subject. Default permission `Deny` will be applied on all messages"
            )
            .is_some()
        );
        assert_eq!(
            denial("a1b2 on robot is authorized to Put (ingress) on rearrange/f/x"),
            None
        );
        assert_eq!(denial("Access control is enabled"), None);
    }
}
