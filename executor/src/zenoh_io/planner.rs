//! The planner service over Zenoh, and which service a request goes to.
//!
//! Pinned (`planner.service`): every request goes to that service's own key and nowhere
//! else. Otherwise the executor follows the services itself: their liveliness tokens
//! (`planner/alive/**`) say which sessions live, their load publications
//! (`planner/load/<name>`) which service each session is and how busy it is; each request
//! goes to the least loaded live service's own key ([`choose`]), and to the shared key (any
//! service, as zenoh picks) while none has said its load. A service that left a request
//! unanswered is passed over for [`SUSPECT`] while another is live, so the retry reaches
//! another before its token's end arrives.

use super::{QueryError, answering};
use crate::capabilities::{PendingPlan, PlanRequest, PlanService, PlanServiceError, Ready};
use crate::config::Config;
use crate::wirelog::WireLog;
use protocol::VERSION;
use protocol::keys::{Keys, Name, Query};
use protocol::planning::{PlanCancel, PlanReply, PlanResult, PlannerLoad};
use protocol::query::{Asking, call_later};
use std::collections::{HashMap, HashSet};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::pubsub::Subscriber;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// How many services' loads are kept before loads of sessions with no live token are
/// dropped.
const MAX_SERVICES: usize = 256;

/// How long a service that left a request unanswered is passed over.
pub const SUSPECT: Duration = Duration::from_secs(5);

/// One service as the executor last heard of it.
#[derive(Clone, Debug, PartialEq)]
pub struct Heard {
    pub load: PlannerLoad,
    pub at: Instant,
}

/// What the executor knows of the planner services (module docs).
#[derive(Debug, Default)]
pub struct Services {
    /// Sessions whose liveliness token is up.
    pub live: HashSet<String>,
    /// Each service's last load publication, by name.
    pub heard: HashMap<String, Heard>,
    /// Services that left a request unanswered, and when.
    pub suspect: HashMap<String, Instant>,
}

/// The service a request goes to: among services whose token is live and whose load was
/// heard within three of its periods, those not suspect (all of them when every one is), the
/// least loaded ((running + waiting) / capacity); equal loads go by a hash of the robot id and
/// the service's name (rendezvous hashing: each robot has its own order of the services, so
/// idle robots spread over them, and a robot keeps its choice while loads stay equal).
/// `None` when no service qualifies.
pub fn choose(services: &Services, robot: &str, now: Instant) -> Option<String> {
    let fresh: Vec<(&String, &PlannerLoad)> = services
        .heard
        .iter()
        .filter(|(_, h)| services.live.contains(&h.load.session) && fresh(h, now))
        .map(|(name, h)| (name, &h.load))
        .collect();
    let trusted: Vec<_> = fresh
        .iter()
        .filter(|(name, _)| {
            services
                .suspect
                .get(*name)
                .is_none_or(|t| now.saturating_duration_since(*t) > SUSPECT)
        })
        .copied()
        .collect();
    let pool = if trusted.is_empty() { fresh } else { trusted };
    pool.into_iter()
        .min_by(|(a, la), (b, lb)| {
            // (ra / ca) against (rb / cb), in integers.
            let busy = |l: &PlannerLoad| u64::from(l.running) + u64::from(l.waiting);
            let cap = |l: &PlannerLoad| u64::from(l.capacity.max(1));
            (busy(la) * cap(lb))
                .cmp(&(busy(lb) * cap(la)))
                .then_with(|| rank(robot, b).cmp(&rank(robot, a)))
                .then_with(|| a.cmp(b))
        })
        .map(|(name, _)| name.clone())
}

/// Heard within three of its periods.
fn fresh(h: &Heard, now: Instant) -> bool {
    now.saturating_duration_since(h.at).as_secs_f64() <= 3.0 * h.load.period_s.max(0.1)
}

/// A robot's rank of a service (higher first), stable across runs and builds (FNV-1a).
fn rank(robot: &str, service: &str) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in robot.bytes().chain([0]).chain(service.bytes()) {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// The planner service over Zenoh.
pub struct ZenohPlanner {
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    margin: Duration,
    pinned: Option<Name>,
    services: Arc<Mutex<Services>>,
    _following: Option<(Subscriber<()>, Subscriber<()>)>,
}

impl std::fmt::Debug for ZenohPlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZenohPlanner")
            .field("robot", &self.keys.robot_id())
            .field("pinned", &self.pinned)
            .finish_non_exhaustive()
    }
}

use protocol::lock;

impl ZenohPlanner {
    pub fn new(session: &Session, cfg: &Config, log: Arc<WireLog>) -> Result<Self, String> {
        let keys = Keys::new(&cfg.robot_id).map_err(|e| e.to_string())?;
        let pinned = match &cfg.planner.service {
            Some(n) => Some(Name::new(n).map_err(|e| format!("planner.service: {e}"))?),
            None => None,
        };
        let services: Arc<Mutex<Services>> = Arc::default();
        // A pinned executor asks one key and needs to follow nothing.
        let following = match pinned {
            Some(_) => None,
            None => Some(follow(session, &keys, &services)?),
        };
        Ok(Self {
            session: session.clone(),
            keys,
            log,
            margin: Duration::from_secs_f64(cfg.timeouts.plan_reply_margin_s.max(0.5)),
            pinned,
            services,
            _following: following,
        })
    }

    /// How many services [`choose`] would consider now (live, load heard lately).
    pub fn services_heard(&self, now: Instant) -> usize {
        let s = lock(&self.services);
        s.heard
            .values()
            .filter(|h| s.live.contains(&h.load.session) && fresh(h, now))
            .count()
    }

    /// The key this request goes to, and the service it names (none: the shared key).
    fn route(&self) -> (Query<PlanRequest, PlanReply>, Option<String>) {
        let typed = self.keys.typed();
        let name = match &self.pinned {
            Some(n) => Some(n.clone()),
            None => choose(&lock(&self.services), self.keys.robot_id(), Instant::now())
                .and_then(|n| Name::new(&n).ok()),
        };
        match name.and_then(|n| Some((typed.service_plan_request().one(&n)?, n))) {
            Some((key, n)) => (key, Some(n.to_string())),
            None => (typed.plan_request(), None),
        }
    }
}

/// Follows the services' tokens and loads into `services` (module docs).
fn follow(
    session: &Session,
    keys: &Keys,
    services: &Arc<Mutex<Services>>,
) -> Result<(Subscriber<()>, Subscriber<()>), String> {
    let alive = keys.planner_alive();
    let s = services.clone();
    let tokens = session
        .liveliness()
        .declare_subscriber(&alive)
        .history(true)
        .callback(move |sample| {
            let key = sample.key_expr().as_str();
            let Some(session) = key.rsplit('/').next() else {
                return;
            };
            let mut s = lock(&s);
            match sample.kind() {
                SampleKind::Put => {
                    s.live.insert(session.to_string());
                }
                SampleKind::Delete => {
                    // Gone for good (a restart is a new session): forget it, so what is kept
                    // stays as large as the services that live.
                    s.live.remove(session);
                    let gone: Vec<String> = s
                        .heard
                        .iter()
                        .filter(|(_, h)| h.load.session == session)
                        .map(|(n, _)| n.clone())
                        .collect();
                    for n in gone {
                        s.heard.remove(&n);
                        s.suspect.remove(&n);
                    }
                }
            }
        })
        .wait()
        .map_err(|e| format!("cannot follow {alive}: {e}"))?;
    let s = services.clone();
    let topic = keys.typed().planner_load();
    let loads = session
        .declare_subscriber(topic.key())
        .callback(move |sample| {
            let bytes = sample.payload().to_bytes();
            // A load that does not decode is ignored: choosing is an optimisation, and the
            // shared key still reaches a service.
            if let Ok(load) = protocol::decode::<PlannerLoad>("planner load", &bytes) {
                let heard = Heard {
                    load,
                    at: Instant::now(),
                };
                let mut s = lock(&s);
                let newer = s.heard.get(&heard.load.service).is_none_or(|h| {
                    h.load.session != heard.load.session || h.load.seq < heard.load.seq
                });
                // Bounded whatever publishes: loads of sessions with no live token are not
                // kept once there are many.
                if newer && (s.heard.len() < MAX_SERVICES || s.live.contains(&heard.load.session)) {
                    s.heard.insert(heard.load.service.clone(), heard);
                }
            }
        })
        .wait()
        .map_err(|e| format!("cannot follow {}: {e}", topic.key()))?;
    Ok((tokens, loads))
}

impl PlanService for ZenohPlanner {
    fn plan(&mut self, req: &PlanRequest) -> Result<planner::Plan, PlanServiceError> {
        let mut pending = self.send(req)?;
        let until = pending.asking.deadline;
        let answer = pending.answer_by(until);
        answer.unwrap_or_else(|| {
            Err(PlanServiceError::Unavailable(
                "no planner service answered".into(),
            ))
        })
    }

    fn start(&mut self, req: &PlanRequest) -> Box<dyn PendingPlan> {
        match self.send(req) {
            Ok(p) => Box::new(p),
            Err(e) => Box::new(Ready(Some(Err(e)))),
        }
    }
}

impl ZenohPlanner {
    fn send(&self, req: &PlanRequest) -> Result<ZenohPending, PlanServiceError> {
        let timeout = Duration::from_secs_f64(req.timeout_s) + self.margin;
        let (key, service) = self.route();
        let asking = call_later(
            &self.session,
            &key,
            "plan reply",
            req,
            timeout,
            Some(&*self.log),
        )
        .map_err(unavailable_or_refused)?;
        Ok(ZenohPending {
            asking,
            request_id: req.request_id.clone(),
            session: self.session.clone(),
            keys: self.keys.clone(),
            log: self.log.clone(),
            answered: false,
            service,
            services: self.services.clone(),
        })
    }
}

/// A plan request sent to the service, its reply not taken yet.
#[derive(Debug)]
struct ZenohPending {
    asking: Asking<PlanReply>,
    request_id: String,
    session: Session,
    keys: Keys,
    log: Arc<WireLog>,
    answered: bool,
    /// The service chosen (none: the shared key, or pinned).
    service: Option<String>,
    services: Arc<Mutex<Services>>,
}

impl PendingPlan for ZenohPending {
    fn answer_by(&mut self, until: Instant) -> Option<Result<planner::Plan, PlanServiceError>> {
        let reply = self.asking.reply_by(until, Some(&*self.log))?;
        self.answered = true;
        let reply = reply
            .and_then(|r| answering(r, "plan reply", &self.request_id))
            .map_err(unavailable_or_refused);
        if let (Some(name), Err(_) | Ok(None)) = (&self.service, &reply) {
            lock(&self.services)
                .suspect
                .insert(name.clone(), Instant::now());
        }
        Some(match reply {
            Err(e) => Err(e),
            Ok(None) => Err(PlanServiceError::Unavailable(match &self.service {
                Some(name) => format!("planner service {name} did not answer"),
                None => "no planner service answered".into(),
            })),
            Ok(Some(r)) => match r.result {
                PlanResult::Solved { plan } => Ok(plan),
                PlanResult::Error { kind, message } => {
                    Err(PlanServiceError::Refused { kind, message })
                }
            },
        })
    }

    fn cancel(&mut self) {
        // Sent and not waited for: the answer to the request itself says what came of it.
        let cancel = PlanCancel {
            v: VERSION,
            request_id: self.request_id.clone(),
        };
        let sent = call_later(
            &self.session,
            &self.keys.typed().plan_cancel(),
            "plan cancel ack",
            &cancel,
            Duration::from_secs(2),
            Some(&*self.log),
        );
        if let Err(e) = sent {
            eprintln!(
                "executor: cannot cancel plan request {}: {e}",
                self.request_id
            );
        }
    }
}

impl Drop for ZenohPending {
    fn drop(&mut self) {
        if !self.answered {
            self.cancel();
        }
    }
}

/// What a failed query means for planning.
fn unavailable_or_refused(e: QueryError) -> PlanServiceError {
    match e {
        // Another protocol version will not change on a retry.
        QueryError::Incompatible(message) => PlanServiceError::Refused {
            kind: protocol::planning::PlanErrorKind::BadRequest,
            message,
        },
        QueryError::Failed(why) | QueryError::Malformed(why) => PlanServiceError::Unavailable(why),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn load(service: &str, session: &str, running: u32, capacity: u32) -> PlannerLoad {
        PlannerLoad {
            v: VERSION,
            seq: 1,
            service: service.into(),
            session: session.into(),
            running,
            waiting: 0,
            capacity,
            period_s: 1.0,
        }
    }

    fn services(loads: &[PlannerLoad], at: Instant) -> Services {
        Services {
            live: loads.iter().map(|l| l.session.clone()).collect(),
            heard: loads
                .iter()
                .map(|l| {
                    (
                        l.service.clone(),
                        Heard {
                            load: l.clone(),
                            at,
                        },
                    )
                })
                .collect(),
            suspect: HashMap::new(),
        }
    }

    #[test]
    fn the_least_loaded_live_service_is_chosen() {
        let now = Instant::now();
        let mut s = services(&[load("a", "za", 2, 2), load("b", "zb", 1, 2)], now);
        assert_eq!(choose(&s, "r", now).as_deref(), Some("b"));
        // Load is relative to capacity: 2 of 8 is less than 1 of 2.
        s.heard.get_mut("a").unwrap().load.capacity = 8;
        assert_eq!(choose(&s, "r", now).as_deref(), Some("a"));
        // Waiting requests count as load.
        s.heard.get_mut("a").unwrap().load.waiting = 6;
        assert_eq!(choose(&s, "r", now).as_deref(), Some("b"));
    }

    #[test]
    fn a_service_whose_token_went_or_who_fell_silent_is_not_chosen() {
        let now = Instant::now();
        let mut s = services(&[load("a", "za", 0, 2), load("b", "zb", 1, 2)], now);
        assert_eq!(choose(&s, "r", now).as_deref(), Some("a"));
        s.live.remove("za");
        assert_eq!(choose(&s, "r", now).as_deref(), Some("b"));
        // Silent for over three periods: as good as gone.
        let later = now + Duration::from_secs_f64(3.5);
        assert_eq!(choose(&s, "r", later), None);
        s.live.clear();
        assert_eq!(choose(&s, "r", now), None);
    }

    #[test]
    fn a_suspect_service_is_passed_over_while_another_is_live() {
        let now = Instant::now();
        let mut s = services(&[load("a", "za", 0, 2), load("b", "zb", 2, 2)], now);
        s.suspect.insert("a".into(), now);
        assert_eq!(choose(&s, "r", now).as_deref(), Some("b"));
        // The only one left: asked anyway.
        s.live.remove("zb");
        assert_eq!(choose(&s, "r", now).as_deref(), Some("a"));
        // Suspicion ends.
        s.live.insert("zb".into());
        let later = now + SUSPECT + Duration::from_millis(10);
        let mut fresh = s;
        for h in fresh.heard.values_mut() {
            h.at = later;
        }
        assert_eq!(choose(&fresh, "r", later).as_deref(), Some("a"));
    }

    #[test]
    fn idle_robots_spread_over_idle_services_and_each_keeps_its_choice() {
        let now = Instant::now();
        let s = services(
            &[load("plan-a", "za", 0, 2), load("plan-b", "zb", 0, 2)],
            now,
        );
        let chosen: Vec<String> = (0..16)
            .map(|i| choose(&s, &format!("robot-{i}"), now).unwrap())
            .collect();
        let a = chosen.iter().filter(|c| *c == "plan-a").count();
        assert!((4..=12).contains(&a), "{a} of 16 chose plan-a: {chosen:?}");
        for (i, first) in chosen.iter().enumerate() {
            assert_eq!(&choose(&s, &format!("robot-{i}"), now).unwrap(), first);
        }
    }

    /// The end-to-end test of load-aware choice (`tests/e2e/test_fleet.py`) relies on this:
    /// idle, robot `fleet-a` prefers `plan-0`, so a request of it planned by `plan-1` was
    /// sent there by load.
    #[test]
    fn robot_fleet_a_prefers_plan_0_when_both_are_idle() {
        let now = Instant::now();
        let s = services(
            &[load("plan-0", "z0", 0, 2), load("plan-1", "z1", 0, 2)],
            now,
        );
        assert_eq!(choose(&s, "fleet-a", now).as_deref(), Some("plan-0"));
        let mut busy = s;
        busy.heard.get_mut("plan-0").unwrap().load.running = 1;
        assert_eq!(choose(&busy, "fleet-a", now).as_deref(), Some("plan-1"));
    }
}
