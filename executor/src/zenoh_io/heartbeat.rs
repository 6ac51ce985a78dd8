//! Heartbeats: this executor's own, published every [`HEARTBEAT_PERIOD_S`] from a thread of
//! their own (so a hung state machine does not stop them, but a hung or frozen process
//! does), and a follower of a peer's, which says when the last one arrived.

use protocol::keys::Topic;
use protocol::pubsub::Delivery;
use protocol::{HEARTBEAT_PERIOD_S, Heartbeat, VERSION};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::sample::Sample;
use zenoh::{Session, Wait};

/// A running heartbeat; stops (and joins its thread) when dropped.
#[derive(Debug)]
pub struct Beat {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl Beat {
    /// Publishes a heartbeat on `topic` as `sender` every [`HEARTBEAT_PERIOD_S`].
    pub fn start(
        session: &Session,
        topic: &Topic<Heartbeat>,
        sender: &str,
    ) -> Result<Self, String> {
        let publisher = protocol::pubsub::publisher(session, topic, Delivery::Latest)?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let sender = sender.to_string();
        let thread = std::thread::spawn(move || {
            let period = Duration::from_secs_f64(HEARTBEAT_PERIOD_S);
            let mut seq = 0u64;
            while !flag.load(Ordering::Relaxed) {
                seq += 1;
                let hb = Heartbeat {
                    v: VERSION,
                    seq,
                    sender: sender.clone(),
                    period_s: HEARTBEAT_PERIOD_S,
                };
                // A lost heartbeat is replaced by the next one.
                let _ = publisher.put(&hb);
                std::thread::sleep(period);
            }
        });
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for Beat {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// When a peer's last heartbeat arrived, and whether its last one was of another protocol
/// version (the first message a bridge sends: so an incompatible bridge is refused before
/// any goal is sent to it).
#[derive(Clone, Debug)]
pub struct LastBeat {
    at: Arc<Mutex<Option<Instant>>>,
    incompatible: Arc<Mutex<Option<String>>>,
}

impl LastBeat {
    /// Follows the heartbeats on `topic`.
    pub fn follow(
        session: &Session,
        topic: &Topic<Heartbeat>,
    ) -> Result<(Self, zenoh::pubsub::Subscriber<()>), String> {
        let at = Arc::new(Mutex::new(None));
        let incompatible = Arc::new(Mutex::new(None));
        let (a2, i2) = (at.clone(), incompatible.clone());
        let key_name = topic.key().to_string();
        let name = topic.message_name();
        let sub = session
            .declare_subscriber(topic.key())
            .callback(move |s: Sample| {
                match protocol::decode::<Heartbeat>(name.clone(), &s.payload().to_bytes()) {
                    Ok(_) => {
                        i2.lock().unwrap_or_else(|p| p.into_inner()).take();
                        *a2.lock().unwrap_or_else(|p| p.into_inner()) = Some(Instant::now());
                    }
                    Err(e @ protocol::CodecError::Version { .. }) => {
                        let mut g = i2.lock().unwrap_or_else(|p| p.into_inner());
                        if g.is_none() {
                            eprintln!("executor: refusing the peer on {key_name}: {e}");
                        }
                        *g = Some(e.to_string());
                    }
                    Err(_) => {}
                }
            })
            .wait()
            .map_err(|e| e.to_string())?;
        Ok((Self { at, incompatible }, sub))
    }

    /// The version message of the peer's last heartbeat, if it was of another version.
    pub fn incompatible(&self) -> Option<String> {
        self.incompatible
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .clone()
    }

    /// Time since the last heartbeat; `None` before the first.
    pub fn age(&self) -> Option<Duration> {
        self.at
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .map(|t| t.elapsed())
    }

    /// The peer sent heartbeats and then stopped for longer than `limit`. A peer that never
    /// sent one is judged by its liveliness alone.
    pub fn stopped(&self, limit: Duration) -> bool {
        self.age().is_some_and(|a| a > limit)
    }
}
