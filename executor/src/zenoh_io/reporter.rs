//! Status and event publication, and the wire log of both.

use crate::machine::Reporter;
use crate::wirelog::{Dir, WireLog};
use protocol::keys::Keys;
use protocol::operator::{Event, Status};
use protocol::pubsub::{Delivery, Publisher, publisher};
use std::sync::Arc;
use zenoh::Session;

/// Publishes status and events and logs them.
#[derive(Debug)]
pub struct ZenohReporter {
    status_pub: Publisher<Status>,
    events_pub: Publisher<Event>,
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
            status_pub: publisher(session, &keys.typed().status(), Delivery::Reliable)?,
            events_pub: publisher(session, &keys.typed().events(), Delivery::Reliable)?,
            log,
            echo,
        })
    }
}

impl Reporter for ZenohReporter {
    fn status(&mut self, s: &Status) {
        let (b, sent) = self.status_pub.put(s);
        self.log.record(Dir::Out, self.status_pub.key(), &b);
        if let Err(e) = sent {
            eprintln!("executor: cannot publish status: {e}");
        }
    }

    fn event(&mut self, e: &Event) {
        if self.echo {
            let obj = e.object.as_deref().unwrap_or("");
            eprintln!("[{:7.2}] {} {:?} {obj} {}", e.t, e.step, e.phase, e.detail);
        }
        let (b, sent) = self.events_pub.put(e);
        self.log.record(Dir::Out, self.events_pub.key(), &b);
        if let Err(err) = sent {
            eprintln!("executor: cannot publish an event: {err}");
        }
    }
}
