//! The router's configuration: a zenoh JSON5 file layered over this project's defaults.
//!
//! Precedence, lowest first: the project's defaults (router mode, multicast and gossip
//! scouting off, listening on [`protocol::session::DEFAULT_ENDPOINT`]); then every field the
//! zenoh JSON5 file (`--config`) sets, so TLS, access control, timeouts and scouting are
//! zenoh's own settings, documented by zenoh; then the command line (`--listen` replaces
//! `listen/endpoints`). The mode is always `router`: a file that asks for another is refused.

use serde_json::Value;
use std::path::Path;

/// The key of the router's liveliness token. Routers serve every robot, so the key is not
/// under a robot's prefix.
pub fn alive_key(id: &str) -> String {
    format!("rearrange-router/{id}/alive")
}

/// Checks a router id: what a key chunk may hold.
pub fn check_id(id: &str) -> Result<(), String> {
    protocol::keys::Keys::new(id)
        .map(|_| ())
        .map_err(|e| format!("router id: {e}"))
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

/// The zenoh config: defaults, then `file` (JSON5 text, if any), then `listen` (if not
/// empty). Errors name the file's offending key.
pub fn config(file: Option<(&Path, &str)>, listen: &[String]) -> Result<zenoh::Config, String> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, k: &str, v: &Value, origin: &str| {
        c.insert_json5(k, &v.to_string())
            .map_err(|e| format!("{origin}: cannot set `{k}` to {v}: {e}"))
    };
    let defaults = serde_json::json!({
        "mode": "router",
        "listen": {"endpoints": [protocol::session::DEFAULT_ENDPOINT]},
        "scouting": {"multicast": {"enabled": false}, "gossip": {"enabled": false}},
    });
    let mut all = Vec::new();
    leaves("", &defaults, &mut all);
    for (k, v) in &all {
        set(&mut c, k, v, "defaults")?;
    }
    if let Some((path, text)) = file {
        let origin = path.display().to_string();
        let v: Value =
            json5::from_str(text).map_err(|e| format!("{origin}: not a zenoh JSON5 file: {e}"))?;
        if !v.is_object() {
            return Err(format!("{origin}: a zenoh config is a JSON5 object"));
        }
        if let Some(mode) = v.get("mode").filter(|m| m.as_str() != Some("router")) {
            return Err(format!(
                "{origin}: mode is {mode}; this process is a router (remove `mode`)"
            ));
        }
        let mut fields = Vec::new();
        leaves("", &v, &mut fields);
        for (k, v) in &fields {
            set(&mut c, k, v, &origin)?;
        }
    }
    if !listen.is_empty() {
        set(
            &mut c,
            "listen/endpoints",
            &Value::from(listen.to_vec()),
            "--listen",
        )?;
    }
    Ok(c)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(c: &zenoh::Config, k: &str) -> String {
        c.get_json(k).unwrap()
    }

    #[test]
    fn defaults_then_file_then_flags() {
        let c = config(None, &[]).unwrap();
        assert_eq!(get(&c, "mode"), "\"router\"");
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
        assert!(get(&c, "listen/endpoints").contains("127.0.0.1:7447"));
        let file = r#"{
            // zenoh's own JSON5, comments and all
            scouting: { gossip: { enabled: true } },
            listen: { endpoints: ["tcp/127.0.0.1:7500"] },
        }"#;
        let c = config(Some((Path::new("z.json5"), file)), &[]).unwrap();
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
        assert!(get(&c, "listen/endpoints").contains("7500"));
        let c = config(
            Some((Path::new("z.json5"), file)),
            &["tcp/127.0.0.1:7600".into()],
        )
        .unwrap();
        let l = get(&c, "listen/endpoints");
        assert!(
            l.contains("7600") && !l.contains("7500"),
            "the flag wins: {l}"
        );
    }

    #[test]
    fn bad_files_are_refused_by_name() {
        let e = config(Some((Path::new("z.json5"), "{ mode: 'client' }")), &[]).unwrap_err();
        assert!(e.contains("z.json5") && e.contains("router"), "{e}");
        let e = config(Some((Path::new("z.json5"), "{ nope")), &[]).unwrap_err();
        assert!(e.contains("not a zenoh JSON5 file"), "{e}");
        let e = config(Some((Path::new("z.json5"), "{ no_such_key: 1 }")), &[]).unwrap_err();
        assert!(e.contains("no_such_key"), "{e}");
        assert!(check_id("a/b").is_err());
        assert_eq!(alive_key("r1"), "rearrange-router/r1/alive");
    }
}
