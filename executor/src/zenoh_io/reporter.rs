//! Status and event publication, and the wire log of both.

use crate::machine::Reporter;
use crate::wirelog::{Dir, WireLog};
use protocol::encode;
use protocol::keys::Keys;
use protocol::operator::{Event, Status};
use std::sync::Arc;
use zenoh::bytes::Encoding;
use zenoh::{Session, Wait};

/// Publishes status and events and logs them.
#[derive(Debug)]
pub struct ZenohReporter {
    status_pub: zenoh::pubsub::Publisher<'static>,
    events_pub: zenoh::pubsub::Publisher<'static>,
    keys: Keys,
    log: Arc<WireLog>,
    echo: bool,
}

impl ZenohReporter {
    pub fn new(
        session: &Session,
        keys: &Keys,
        log: Arc<WireLog>,
        echo: bool,
    ) -> Result<Self, String> {
        let p = |k: String| {
            session
                .declare_publisher(k)
                .encoding(Encoding::APPLICATION_JSON)
                .wait()
                .map_err(|e| e.to_string())
        };
        Ok(Self {
            status_pub: p(keys.status())?,
            events_pub: p(keys.events())?,
            keys: keys.clone(),
            log,
            echo,
        })
    }
}

impl Reporter for ZenohReporter {
    fn status(&mut self, s: &Status) {
        let b = encode(s);
        self.log.record(Dir::Out, &self.keys.status(), &b);
        if let Err(e) = self.status_pub.put(b).wait() {
            eprintln!("executor: cannot publish status: {e}");
        }
    }

    fn event(&mut self, e: &Event) {
        if self.echo {
            let obj = e.object.as_deref().unwrap_or("");
            eprintln!("[{:7.2}] {} {:?} {obj} {}", e.t, e.step, e.phase, e.detail);
        }
        let b = encode(e);
        self.log.record(Dir::Out, &self.keys.events(), &b);
        if let Err(err) = self.events_pub.put(b).wait() {
            eprintln!("executor: cannot publish an event: {err}");
        }
    }
}
