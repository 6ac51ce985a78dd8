//! Following a liveliness token.

use std::sync::{Arc, Condvar, Mutex};
use std::time::Duration;
use zenoh::sample::{Sample, SampleKind};
use zenoh::{Session, Wait};

/// Follows a liveliness token: `true` while present.
#[derive(Clone, Debug)]
pub struct Presence {
    state: Arc<(Mutex<(bool, u64)>, Condvar)>,
}

impl Presence {
    /// Subscribes (with history) to `key`'s token.
    pub fn follow(
        session: &Session,
        key: &str,
    ) -> Result<(Self, zenoh::pubsub::Subscriber<()>), String> {
        let state = Arc::new((Mutex::new((false, 0u64)), Condvar::new()));
        let s2 = state.clone();
        let sub = session
            .liveliness()
            .declare_subscriber(key)
            .history(true)
            .callback(move |sample: Sample| {
                let (m, cv) = &*s2;
                let mut g = m.lock().unwrap_or_else(|p| p.into_inner());
                let up = sample.kind() == SampleKind::Put;
                if up && !g.0 {
                    g.1 += 1;
                }
                g.0 = up;
                cv.notify_all();
            })
            .wait()
            .map_err(|e| e.to_string())?;
        Ok((Self { state }, sub))
    }

    pub fn is_up(&self) -> bool {
        self.state.0.lock().unwrap_or_else(|p| p.into_inner()).0
    }

    /// How many times the token has appeared (a new bridge session each time).
    pub fn generation(&self) -> u64 {
        self.state.0.lock().unwrap_or_else(|p| p.into_inner()).1
    }

    /// Waits until the token is present, at most `timeout`.
    pub fn wait_up(&self, timeout: Duration) -> bool {
        let (m, cv) = &*self.state;
        let g = m.lock().unwrap_or_else(|p| p.into_inner());
        let (g, _) = cv
            .wait_timeout_while(g, timeout, |g| !g.0)
            .unwrap_or_else(|p| p.into_inner());
        g.0
    }
}
