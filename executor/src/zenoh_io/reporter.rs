//! Status and event publication, and the wire log of both.

use crate::machine::Reporter;
use crate::wirelog::{Dir, WireLog};
use protocol::encode;
use protocol::keys::Keys;
use protocol::operator::{Event, Status};
use protocol::session::reliable_publisher;
use std::sync::Arc;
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
        Ok(Self {
            status_pub: reliable_publisher(session, keys.status())?,
            events_pub: reliable_publisher(session, keys.events())?,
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
