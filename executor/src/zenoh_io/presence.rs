//! Following a liveliness token.
//!
//! A peer that restarts declares a new token before the network has told everyone the old
//! one is gone (the router notices a dead session only when its link closes or its lease
//! runs out), so for a while two instances exist and the new one's `Put` can arrive before
//! the old one's `Delete`. Each session declares its token on a key of its own
//! (`protocol::keys::Keys::token`; Zenoh merges tokens on one key, so a restart would go
//! unseen), and Presence counts the instances under the pattern it follows: up while at
//! least one is present, and every new instance is a new session of the peer (its
//! generation), so a restart is seen exactly once, whichever order the samples come in.

use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

#[derive(Debug, Default)]
struct Count {
    /// Token instances present now, by key.
    instances: std::collections::BTreeSet<String>,
    /// Token instances ever seen to appear.
    generation: u64,
}

/// Follows a liveliness token (module docs).
#[derive(Clone, Debug)]
pub struct Presence {
    state: Arc<(Mutex<Count>, Condvar)>,
}

impl Presence {
    /// Subscribes (with history) to the tokens under `alive`.
    pub fn follow(
        session: &Session,
        alive: &protocol::keys::Token,
    ) -> Result<(Self, zenoh::pubsub::Subscriber<()>), String> {
        let state = Arc::new((Mutex::new(Count::default()), Condvar::new()));
        let s2 = state.clone();
        let sub = session
            .liveliness()
            .declare_subscriber(alive.key())
            .history(true)
            .callback(move |sample: Sample| {
                let (m, cv) = &*s2;
                let mut g = m.lock().unwrap_or_else(|p| p.into_inner());
                let key = sample.key_expr().as_str().to_string();
                if sample.kind() == SampleKind::Put {
                    // A put repeated for a present instance is not a new session.
                    if g.instances.insert(key) {
                        g.generation += 1;
                    }
                } else {
                    g.instances.remove(&key);
                }
                cv.notify_all();
            })
            .wait()
            .map_err(|e| e.to_string())?;
        Ok((Self { state }, sub))
    }

    fn lock(&self) -> std::sync::MutexGuard<'_, Count> {
        self.state.0.lock().unwrap_or_else(|p| p.into_inner())
    }

    pub fn is_up(&self) -> bool {
        !self.lock().instances.is_empty()
    }

    /// Token instances present now.
    pub fn instances(&self) -> usize {
        self.lock().instances.len()
    }

    /// How many token instances have appeared (a new peer session each time).
    pub fn generation(&self) -> u64 {
        self.lock().generation
    }

    /// Waits until the token is present, at most `timeout`.
    pub fn wait_up(&self, timeout: Duration) -> bool {
        let (m, cv) = &*self.state;
        let g = m.lock().unwrap_or_else(|p| p.into_inner());
        let (g, _) = cv
            .wait_timeout_while(g, timeout, |g| g.instances.is_empty())
            .unwrap_or_else(|p| p.into_inner());
        !g.instances.is_empty()
    }
}
