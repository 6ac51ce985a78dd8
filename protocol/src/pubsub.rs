//! Publications on typed keys ([`crate::keys::Topic`]): a [`Publisher`] that encodes its one
//! message type with the codec, and a [`Subscription`] that decodes it, so which message
//! travels on which key is the declaration's, not each caller's. Both hand back the bytes
//! too: the executor's wire log records exactly what travelled.

use crate::CodecError;
use crate::keys::Topic;
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::marker::PhantomData;
use std::time::Duration;
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// How a topic's publications travel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Delivery {
    /// Messages that must not be lost (robot results, the executor's status and events):
    /// blocking congestion control, marked reliable, so a slow link delays them rather than
    /// losing them.
    Reliable,
    /// Progress (feedback, heartbeats, anytime plan updates): zenoh's default, dropped on
    /// congestion; a newer one replaces a dropped one.
    Latest,
}

/// A publisher of `M` on its topic.
#[derive(Debug)]
pub struct Publisher<M> {
    inner: zenoh::pubsub::Publisher<'static>,
    _m: PhantomData<fn(M)>,
}

/// Declares a publisher on `topic`.
pub fn publisher<M>(
    session: &Session,
    topic: &Topic<M>,
    delivery: Delivery,
) -> Result<Publisher<M>, String> {
    use zenoh::qos::{CongestionControl, Reliability};
    let b = session
        .declare_publisher(topic.key().to_string())
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON);
    let b = match delivery {
        Delivery::Reliable => b
            .congestion_control(CongestionControl::Block)
            .reliability(Reliability::Reliable),
        Delivery::Latest => b,
    };
    b.wait()
        .map(|inner| Publisher {
            inner,
            _m: PhantomData,
        })
        .map_err(|e| format!("cannot publish on {}: {e}", topic.key()))
}

impl<M: Serialize> Publisher<M> {
    /// Encodes and publishes `m`; gives back the bytes sent (also when sending failed, so the
    /// caller can log what it tried), with the error if any.
    pub fn put(&self, m: &M) -> (Vec<u8>, Result<(), String>) {
        let bytes = crate::encode(m);
        let sent = self
            .inner
            .put(bytes.clone())
            .wait()
            .map_err(|e| e.to_string());
        (bytes, sent)
    }

    pub fn key(&self) -> &str {
        self.inner.key_expr().as_str()
    }

    /// Whether a subscriber matches the topic now (readiness without sleeping).
    pub fn matched(&self) -> bool {
        self.inner
            .matching_status()
            .wait()
            .is_ok_and(|m| m.matching())
    }
}

/// One publication received: its bytes as they came, and what they decode to.
#[derive(Debug)]
pub struct Received<M> {
    pub bytes: Vec<u8>,
    pub message: Result<M, CodecError>,
}

/// A subscription to `M` on its topic, queued until read.
#[derive(Debug)]
pub struct Subscription<M> {
    inner: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    name: String,
    _m: PhantomData<fn() -> M>,
}

/// Subscribes to `topic`.
pub fn subscribe<M>(session: &Session, topic: &Topic<M>) -> Result<Subscription<M>, String> {
    session
        .declare_subscriber(topic.key().to_string())
        .wait()
        .map(|inner| Subscription {
            inner,
            name: topic.message_name(),
            _m: PhantomData,
        })
        .map_err(|e| format!("cannot subscribe to {}: {e}", topic.key()))
}

impl<M: DeserializeOwned> Subscription<M> {
    fn received(&self, s: Sample) -> Received<M> {
        let bytes = s.payload().to_bytes().into_owned();
        let message = crate::decode(self.name.clone(), &bytes);
        Received { bytes, message }
    }

    /// The next publication already queued, if any.
    pub fn try_next(&self) -> Option<Received<M>> {
        self.inner
            .try_recv()
            .ok()
            .flatten()
            .map(|s| self.received(s))
    }

    /// The next publication, waiting at most `wait` for it.
    pub fn next_within(&self, wait: Duration) -> Option<Received<M>> {
        self.inner
            .recv_timeout(wait)
            .ok()
            .flatten()
            .map(|s| self.received(s))
    }

    pub fn key(&self) -> &str {
        self.inner.key_expr().as_str()
    }
}
