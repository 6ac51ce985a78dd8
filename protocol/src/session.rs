//! Opening a Zenoh session the way every process of this project does: scouting as
//! configured (off by default: explicit endpoints only), waiting for a router that is not up
//! yet, reconnecting quickly after a restart, and a standard zenoh JSON5 file underneath the
//! process's own settings (TLS, authentication, access control are zenoh's; the precedence
//! is written once, on [`ZenohConfig`], and `bridges/rearrange_bridges/protocol.py` follows
//! it).

use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::path::Path;
use zenoh::{Session, Wait};

/// A process's own Zenoh settings: each field is `None` unless named (in the executor's
/// `[zenoh]` table, or by a command-line flag), so it overrides only what it names.
///
/// **Precedence**, lowest first, for every process of this project (Rust and Python):
/// 1. the defaults: this project's (multicast and gossip scouting off, a 10 s connect timeout
///    with fast retries) and the role's (the executor: a router listening on
///    [`DEFAULT_ENDPOINT`]; the planner service, operator and bridges: a client of it);
/// 2. every field the standard zenoh JSON5 file sets (`config_file`, `--zenoh-config`): TLS,
///    authentication, access control, timeouts, scouting are zenoh's own settings;
/// 3. the fields named here (the `[zenoh]` table's keys, command-line endpoints).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ZenohConfig {
    /// `peer`, `client` or `router`.
    pub mode: Option<String>,
    pub listen: Option<Vec<String>>,
    pub connect: Option<Vec<String>>,
    pub multicast_scouting: Option<bool>,
    pub gossip_scouting: Option<bool>,
    /// The executor only: open the listeners of `listen` even when `mode` is `client`.
    /// Without it a client-mode executor whose layers still name a listener (this file's
    /// router defaults, a profile file that forgets `listen`) is refused: a client that
    /// listens is a plaintext door beside the profile's TLS router.
    pub listen_as_client: Option<bool>,
    /// A standard zenoh JSON5 config file, the base the fields above override. In the
    /// executor's TOML a relative path is relative to that TOML file's directory.
    pub config_file: Option<String>,
}

/// Where the executor listens by default.
pub const DEFAULT_ENDPOINT: &str = "tcp/127.0.0.1:7447";

impl ZenohConfig {
    /// The executor's defaults: a router on [`DEFAULT_ENDPOINT`].
    pub fn router_defaults() -> Self {
        Self {
            mode: Some("router".into()),
            listen: Some(vec![DEFAULT_ENDPOINT.into()]),
            connect: Some(vec![]),
            multicast_scouting: Some(false),
            gossip_scouting: Some(false),
            listen_as_client: Some(false),
            config_file: None,
        }
    }

    /// A client of the router at `endpoints`, scouting off, every field named.
    pub fn client(endpoints: &[String]) -> Self {
        Self {
            mode: Some("client".into()),
            listen: Some(vec![]),
            connect: Some(endpoints.to_vec()),
            multicast_scouting: Some(false),
            gossip_scouting: Some(false),
            listen_as_client: None,
            config_file: None,
        }
    }

    /// A router listening on `endpoints`, scouting off, every field named.
    pub fn router(endpoints: &[String]) -> Self {
        Self {
            listen: Some(endpoints.to_vec()),
            ..Self::router_defaults()
        }
    }

    /// The named fields as zenoh config leaves (`a/b`, value).
    fn leaves(&self) -> Vec<(String, Value)> {
        let mut out = Vec::new();
        let mut put = |k: &str, v: Option<Value>| {
            if let Some(v) = v {
                out.push((k.to_string(), v));
            }
        };
        put("mode", self.mode.as_ref().map(|m| json!(m)));
        put("listen/endpoints", self.listen.as_ref().map(|l| json!(l)));
        put("connect/endpoints", self.connect.as_ref().map(|c| json!(c)));
        put(
            "scouting/multicast/enabled",
            self.multicast_scouting.map(|b| json!(b)),
        );
        put(
            "scouting/gossip/enabled",
            self.gossip_scouting.map(|b| json!(b)),
        );
        out
    }
}

/// Every leaf of a JSON object as (`a/b/c`, value); arrays are leaves (zenoh sets them
/// whole, like `listen/endpoints`).
fn leaves(prefix: &str, v: &Value, out: &mut Vec<(String, Value)>) {
    match v {
        Value::Object(m) if !m.is_empty() => {
            for (k, x) in m {
                let p = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}/{k}")
                };
                leaves(&p, x, out);
            }
        }
        _ => out.push((prefix.to_string(), v.clone())),
    }
}

/// The leaves of a zenoh JSON5 file's text; errors name the file.
pub fn file_leaves(path: &Path, text: &str) -> Result<Vec<(String, Value)>, String> {
    let origin = path.display();
    let v: Value =
        json5::from_str(text).map_err(|e| format!("{origin}: not a zenoh JSON5 file: {e}"))?;
    if !v.is_object() {
        return Err(format!("{origin}: a zenoh config is a JSON5 object"));
    }
    let mut out = Vec::new();
    leaves("", &v, &mut out);
    Ok(out)
}

/// Builds the zenoh config from the layers in their precedence (see [`ZenohConfig`]):
/// `defaults` (every field), then the file `named.config_file` if any, then `named`'s
/// fields. Errors name the layer and the key.
pub fn layered(defaults: &ZenohConfig, named: &ZenohConfig) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: &Value, origin: &str| {
        c.insert_json5(k, &v.to_string())
            .map_err(|e| format!("{origin}: cannot set `{k}` to {v}: {e}"))
    };
    // Wait for a router that is not up yet rather than failing at once, and reconnect fast
    // after a restart.
    let project = [
        ("connect/timeout_ms", json!(10000)),
        (
            "transport/link/rx/max_message_size",
            json!(crate::codec::MAX_LINK_MESSAGE_BYTES),
        ),
        (
            "connect/retry",
            json!({"period_init_ms": 100, "period_max_ms": 1000, "period_increase_factor": 2}),
        ),
    ];
    for (k, v) in &project {
        set(&mut c, k, v, "defaults")?;
    }
    for (k, v) in &defaults.leaves() {
        set(&mut c, k, v, "defaults")?;
    }
    if let Some(path) = &named.config_file {
        let text =
            std::fs::read_to_string(path).map_err(|e| format!("zenoh config {path}: {e}"))?;
        for (k, v) in &file_leaves(Path::new(path), &text)? {
            set(&mut c, k, v, path)?;
        }
    }
    for (k, v) in &named.leaves() {
        set(&mut c, k, v, "the process's own zenoh settings")?;
    }
    Ok(c)
}

/// The executor's zenoh config: [`ZenohConfig::router_defaults`] under the file and `z`.
/// A `client` that would still listen is refused unless `z.listen_as_client` says so.
pub fn zenoh_config(z: &ZenohConfig) -> Result<zenoh::Config, String> {
    let c = layered(&ZenohConfig::router_defaults(), z)?;
    if z.listen_as_client != Some(true) {
        refuse_client_listener(&c)?;
    }
    Ok(c)
}

/// Errs, naming the endpoints, when `c` is a client that listens.
fn refuse_client_listener(c: &zenoh::Config) -> Result<(), String> {
    let read = |k: &str| -> Value {
        c.get_json(k)
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .unwrap_or(Value::Null)
    };
    if read("mode").as_str() != Some("client") {
        return Ok(());
    }
    // zenoh keeps endpoints either as one list or per mode.
    let listen = match read("listen/endpoints") {
        Value::Object(by_mode) => by_mode.get("client").cloned().unwrap_or(Value::Null),
        v => v,
    };
    match listen.as_array() {
        Some(l) if !l.is_empty() => Err(format!(
            "zenoh mode is `client` but the config still listens on {listen}: set `listen = []` \
             in the [zenoh] table (or `listen: {{ endpoints: [] }}` in the zenoh file), or \
             `listen_as_client = true` if a client listener is meant"
        )),
        _ => Ok(()),
    }
}

/// Opens the executor's session (see [`zenoh_config`]).
pub fn open(z: &ZenohConfig) -> Result<Session, String> {
    open_config(zenoh_config(z)?)
}

/// Where `session` listens, as text (for the ready line every process prints).
pub fn locators(session: &Session) -> Vec<String> {
    session
        .info()
        .locators()
        .wait()
        .iter()
        .map(|l| l.to_string())
        .collect()
}

/// Declares `session`'s liveliness token under `alive` (an `.../alive/**` pattern of
/// [`crate::keys::Keys`]), named by the session's own id so that two instances never share
/// one: what every long-lived process of the stack does once it serves.
pub fn declare_alive(
    session: &Session,
    alive: &crate::keys::Token,
) -> Result<zenoh::liveliness::LivelinessToken, String> {
    let alive = alive.key();
    session
        .liveliness()
        .declare_token(crate::keys::Keys::token(alive, &session.zid().to_string()))
        .wait()
        .map_err(|e| format!("cannot declare the liveliness token under {alive}: {e}"))
}

/// Blocks until the process gets SIGTERM or Ctrl-C (SIGINT): how every process of the stack
/// is told to end. A runtime of its own, so the caller may be any thread.
pub fn wait_for_termination() -> Result<(), String> {
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()
        .map_err(|e| e.to_string())?;
    rt.block_on(async {
        let mut term = tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate())
            .map_err(|e| e.to_string())?;
        tokio::select! {
            _ = term.recv() => {}
            _ = tokio::signal::ctrl_c() => {}
        }
        Ok(())
    })
}

/// Opens a session from a built config.
pub fn open_config(c: zenoh::Config) -> Result<Session, String> {
    zenoh::open(c)
        .wait()
        .map_err(|e| format!("cannot open the zenoh session: {e}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(c: &zenoh::Config, k: &str) -> String {
        c.get_json(k).unwrap()
    }

    fn file(dir: &std::path::Path, text: &str) -> String {
        let p = dir.join("z.json5");
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    }

    /// Defaults, then the file, then the named fields: each layer wins over the one below
    /// only for what it sets.
    #[test]
    fn defaults_then_file_then_named() {
        let dir = std::env::temp_dir().join(format!("zcfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let f = file(
            &dir,
            r#"{
            // zenoh's own JSON5, comments and all
            scouting: { gossip: { enabled: true } },
            listen: { endpoints: ["tcp/127.0.0.1:7500"] },
            transport: { unicast: { max_links: 2 } },
        }"#,
        );
        let c = zenoh_config(&ZenohConfig::default()).unwrap();
        assert_eq!(get(&c, "mode"), "\"router\"");
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
        assert!(get(&c, "listen/endpoints").contains("127.0.0.1:7447"));
        let only_file = ZenohConfig {
            config_file: Some(f.clone()),
            ..ZenohConfig::default()
        };
        let c = zenoh_config(&only_file).unwrap();
        assert_eq!(
            get(&c, "scouting/gossip/enabled"),
            "true",
            "the file sets it"
        );
        assert_eq!(
            get(&c, "scouting/multicast/enabled"),
            "false",
            "the default stays"
        );
        assert_eq!(get(&c, "transport/unicast/max_links"), "2");
        assert!(
            get(&c, "listen/endpoints").contains("7500"),
            "the file's endpoint"
        );
        let named = ZenohConfig {
            listen: Some(vec!["tcp/127.0.0.1:7600".into()]),
            gossip_scouting: Some(false),
            ..only_file
        };
        let c = zenoh_config(&named).unwrap();
        let l = get(&c, "listen/endpoints");
        assert!(
            l.contains("7600") && !l.contains("7500"),
            "the named field wins: {l}"
        );
        assert_eq!(get(&c, "scouting/gossip/enabled"), "false");
        assert_eq!(
            get(&c, "transport/unicast/max_links"),
            "2",
            "the rest of the file stays"
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Every process's links refuse messages over the project's limit (zenoh: 1 GiB).
    #[test]
    fn links_refuse_messages_over_the_project_limit() {
        for c in [
            zenoh_config(&ZenohConfig::default()).unwrap(),
            layered(&ZenohConfig::client(&[]), &ZenohConfig::default()).unwrap(),
        ] {
            assert_eq!(
                get(&c, "transport/link/rx/max_message_size"),
                crate::codec::MAX_LINK_MESSAGE_BYTES.to_string()
            );
        }
    }

    /// A client-mode executor that would still listen (the router defaults' endpoint, or
    /// one named) is refused by name, unless told that a listener is meant.
    #[test]
    fn a_client_executor_that_would_listen_is_refused_unless_told() {
        let client = ZenohConfig {
            mode: Some("client".into()),
            connect: Some(vec!["tcp/127.0.0.1:7999".into()]),
            ..ZenohConfig::default()
        };
        let e = zenoh_config(&client).unwrap_err();
        assert!(
            e.contains("`client`") && e.contains("127.0.0.1:7447") && e.contains("listen = []"),
            "{e}"
        );
        let named = ZenohConfig {
            listen: Some(vec!["tcp/127.0.0.1:7600".into()]),
            ..client.clone()
        };
        assert!(zenoh_config(&named).unwrap_err().contains("7600"));
        let told = ZenohConfig {
            listen_as_client: Some(true),
            ..named
        };
        assert!(get(&zenoh_config(&told).unwrap(), "listen/endpoints").contains("7600"));
        let silent = ZenohConfig {
            listen: Some(vec![]),
            ..client
        };
        assert_eq!(
            get(&zenoh_config(&silent).unwrap(), "listen/endpoints"),
            "[]"
        );
        // A router (the default) listens as before.
        assert!(zenoh_config(&ZenohConfig::default()).is_ok());
    }

    #[test]
    fn a_bad_file_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("zcfg-bad-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        for (text, says) in [
            ("{ nope", "not a zenoh JSON5 file"),
            ("[1, 2]", "a zenoh config is a JSON5 object"),
            ("{ no_such_key: 1 }", "no_such_key"),
        ] {
            let z = ZenohConfig {
                config_file: Some(file(&dir, text)),
                ..ZenohConfig::default()
            };
            let e = zenoh_config(&z).unwrap_err();
            assert!(e.contains("z.json5") && e.contains(says), "{e}");
        }
        let z = ZenohConfig {
            config_file: Some(dir.join("absent.json5").display().to_string()),
            ..ZenohConfig::default()
        };
        assert!(zenoh_config(&z).unwrap_err().contains("absent.json5"));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
