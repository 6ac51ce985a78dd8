//! What any peer may ask of another, at most: defence in depth behind zenoh's access control
//! (docs/SECURITY.md). Every limit is checked where the request arrives and refused with a
//! message naming it; none is a silent cut.

/// Objects in one task or one plan request. An 8 cm disk covers 50 cm^2: a 1.2 x 0.8 m
/// table holds fewer than 190 even packed edge to edge, so 100 refuses only nonsense.
pub const MAX_OBJECTS: usize = 100;

/// The longest planner budget a request may ask for (s).
pub const MAX_PLAN_TIMEOUT_S: f64 = 60.0;

/// The most search iterations a plan request may ask for.
pub const MAX_PLAN_ITERATIONS: u64 = 10_000_000;

/// Operator commands answered per second, sustained, on `executor/command` ...
pub const OPERATOR_COMMANDS_PER_S: f64 = 20.0;
/// ... and at once after a quiet spell.
pub const OPERATOR_BURST: f64 = 40.0;

/// Status reads answered per second, sustained, on `executor/view` (cheap: a snapshot, no
/// work for the machine) ... It bounds what every client together may ask; the secure
/// profile's router also cuts each client to `STATUS_READS_PER_CLIENT_S`
/// (`config/secure/router.json5`), so a flooding client is stopped before the executor and
/// up to `STATUS_READS_PER_S / STATUS_READS_PER_CLIENT_S` flooding clients still leave room.
pub const STATUS_READS_PER_S: f64 = 100.0;
/// ... and at once after a quiet spell.
pub const STATUS_READS_BURST: f64 = 100.0;
/// One client's status reads a second under the secure profile's router.
pub const STATUS_READS_PER_CLIENT_S: f64 = 5.0;
// Four clients flooding at their cap (the attack suite's) are all answered.
const _: () = assert!(STATUS_READS_PER_S >= 4.0 * STATUS_READS_PER_CLIENT_S);

/// A token bucket: `burst` at once, refilled at `per_s` a second. The clock is passed in,
/// so the rule is tested without waiting.
#[derive(Clone, Debug)]
pub struct RateLimit {
    per_s: f64,
    burst: f64,
    tokens: f64,
    last: Option<std::time::Instant>,
}

impl RateLimit {
    pub fn new(per_s: f64, burst: f64) -> Self {
        Self {
            per_s,
            burst,
            tokens: burst,
            last: None,
        }
    }

    /// The operator commands' limit.
    pub fn operator() -> Self {
        Self::new(OPERATOR_COMMANDS_PER_S, OPERATOR_BURST)
    }

    /// The status reads' limit (`executor/view`).
    pub fn status_reads() -> Self {
        Self::new(STATUS_READS_PER_S, STATUS_READS_BURST)
    }

    /// Whether one more request may go through at `now` (and counts it if so).
    pub fn take(&mut self, now: std::time::Instant) -> bool {
        if let Some(last) = self.last {
            let dt = now.saturating_duration_since(last).as_secs_f64();
            self.tokens = (self.tokens + dt * self.per_s).min(self.burst);
        }
        self.last = Some(now);
        if self.tokens >= 1.0 {
            self.tokens -= 1.0;
            true
        } else {
            false
        }
    }

    /// The refusal text.
    pub fn refusal(&self) -> String {
        format!(
            "rate limited: at most {} requests a second ({} at once)",
            self.per_s, self.burst
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::time::{Duration, Instant};

    #[test]
    fn a_burst_then_the_sustained_rate() {
        let mut r = RateLimit::new(10.0, 3.0);
        let t = Instant::now();
        assert!((0..3).all(|_| r.take(t)), "the burst goes through");
        assert!(!r.take(t), "the fourth at once does not");
        assert!(
            !r.take(t + Duration::from_millis(50)),
            "half a token is not one"
        );
        assert!(
            r.take(t + Duration::from_millis(110)),
            "one token after 0.1 s"
        );
        assert!(!r.take(t + Duration::from_millis(110)));
        // A long quiet spell refills to the burst, not beyond.
        let later = t + Duration::from_secs(60);
        assert!((0..3).all(|_| r.take(later)) && !r.take(later));
        assert!(r.refusal().contains("at most 10 requests a second"));
    }
}
