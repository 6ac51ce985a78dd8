//! Opening a Zenoh session the way every process of this project does: scouting as
//! configured (off by default: explicit endpoints only), waiting for a router that is not up
//! yet, reconnecting quickly after a restart.

use serde::{Deserialize, Serialize};
use zenoh::{Session, Wait};

/// The Zenoh session. The default is the executor's: a router on loopback that the planner
/// service, the robot bridge and the operator connect to as clients ([`ZenohConfig::client`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohConfig {
    /// `peer`, `client` or `router`.
    pub mode: String,
    pub listen: Vec<String>,
    pub connect: Vec<String>,
    pub multicast_scouting: bool,
    pub gossip_scouting: bool,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            mode: "router".into(),
            listen: vec![DEFAULT_ENDPOINT.into()],
            connect: vec![],
            multicast_scouting: false,
            gossip_scouting: false,
        }
    }
}

/// Where the executor listens by default.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

impl ZenohConfig {
    /// A client of the router at `endpoints`, scouting off.
    pub fn client(endpoints: &[String]) -> Self {
        Self {
            mode: "client".into(),
            listen: vec![],
            connect: endpoints.to_vec(),
            multicast_scouting: false,
            gossip_scouting: false,
        }
    }
}

/// Builds a zenoh config from ours (scouting as configured, normally off).
pub fn zenoh_config(z: &ZenohConfig) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let j = |v: &dyn erased::Json| v.json();
    let set = |c: &mut zenoh::Config, k: &str, v: String| {
        c.insert_json5(k, &v)
            .map_err(|e| format!("zenoh config {k} = {v}: {e}"))
    };
    set(&mut c, "mode", j(&z.mode))?;
    set(&mut c, "listen/endpoints", j(&z.listen))?;
    set(&mut c, "connect/endpoints", j(&z.connect))?;
    set(
        &mut c,
        "scouting/multicast/enabled",
        j(&z.multicast_scouting),
    )?;
    set(&mut c, "scouting/gossip/enabled", j(&z.gossip_scouting))?;
    // Wait for a router that is not up yet rather than failing at once, and reconnect fast
    // after a restart.
    set(&mut c, "connect/timeout_ms", "10000".into())?;
    set(
        &mut c,
        "connect/retry",
        "{period_init_ms: 100, period_max_ms: 1000, period_increase_factor: 2}".into(),
    )?;
    Ok(c)
}

mod erased {
    pub trait Json {
        fn json(&self) -> String;
    }
    impl<T: serde::Serialize> Json for T {
        fn json(&self) -> String {
            serde_json::to_string(self).expect("config values serialise")
        }
    }
}

/// A publisher for messages that must not be lost: robot results, the executor's status and
/// events. Zenoh's default for publications is to drop on congestion; these block instead
/// (and are marked reliable), so a slow link delays them rather than losing them. Progress
/// (feedback, anytime plan updates) keeps the default: a newer one replaces a dropped one.
pub fn reliable_publisher(
    session: &Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, String> {
    use zenoh::qos::{CongestionControl, Reliability};
    session
        .declare_publisher(key)
        .encoding(zenoh::bytes::Encoding::APPLICATION_JSON)
        .congestion_control(CongestionControl::Block)
        .reliability(Reliability::Reliable)
        .wait()
        .map_err(|e| e.to_string())
}

pub fn open(z: &ZenohConfig) -> Result<Session, String> {
    let c = zenoh_config(z)?;
    zenoh::open(c)
        .wait()
        .map_err(|e| format!("cannot open the zenoh session: {e}"))
}
