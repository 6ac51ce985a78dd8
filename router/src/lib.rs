//! The router's configuration: a zenoh JSON5 file layered over this project's defaults.
//!
//! Precedence, lowest first: the project's defaults (router mode, multicast and gossip
//! scouting off, listening on [`protocol::session::DEFAULT_ENDPOINT`]); then every field the
//! zenoh JSON5 file (`--config`) sets, so TLS, access control, timeouts and scouting are
//! zenoh's own settings, documented by zenoh; then the command line (`--listen` replaces
//! `listen/endpoints`). The mode is always `router`: a file that asks for another is refused.

pub mod denials;

use protocol::session::ZenohConfig;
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

/// The zenoh config: the router's defaults (router mode, scouting off, listening on
/// [`protocol::session::DEFAULT_ENDPOINT`]), then `file` (a zenoh JSON5 file, if any), then
/// `listen` (if not empty), by the one precedence of `protocol::session`. The mode is always
/// `router`: a file that asks for another is refused.
pub fn config(file: Option<&Path>, listen: &[String]) -> Result<zenoh::Config, String> {
    if let Some(path) = file {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let fields = protocol::session::file_leaves(path, &text)?;
        if let Some((_, mode)) = fields
            .iter()
            .find(|(k, v)| k == "mode" && v.as_str() != Some("router"))
        {
            return Err(format!(
                "{}: mode is {mode}; this process is a router (remove `mode`)",
                path.display()
            ));
        }
    }
    let named = ZenohConfig {
        mode: Some("router".into()),
        listen: (!listen.is_empty()).then(|| listen.to_vec()),
        config_file: file.map(|p| p.display().to_string()),
        ..ZenohConfig::default()
    };
    protocol::session::layered(&ZenohConfig::router_defaults(), &named)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn get(c: &zenoh::Config, k: &str) -> String {
        c.get_json(k).unwrap()
    }

    fn write(name: &str, text: &str) -> std::path::PathBuf {
        let dir = std::env::temp_dir().join(format!("router-cfg-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    }

    #[test]
    fn defaults_then_file_then_flags() {
        let c = config(None, &[]).unwrap();
        assert_eq!(get(&c, "mode"), "\"router\"");
        assert_eq!(get(&c, "scouting/multicast/enabled"), "false");
        assert!(get(&c, "listen/endpoints").contains("127.0.0.1:7447"));
        let file = write(
            "z.json5",
            r#"{
            // zenoh's own JSON5, comments and all
            scouting: { gossip: { enabled: true } },
            listen: { endpoints: ["tcp/127.0.0.1:7500"] },
        }"#,
        );
        // The layering itself is protocol::session's (tested there); here, the router's part.
        let c = config(Some(&file), &[]).unwrap();
        assert!(get(&c, "listen/endpoints").contains("7500"));
        let c = config(Some(&file), &["tcp/127.0.0.1:7600".into()]).unwrap();
        let l = get(&c, "listen/endpoints");
        assert!(
            l.contains("7600") && !l.contains("7500"),
            "the flag wins: {l}"
        );
    }

    #[test]
    fn bad_files_are_refused_by_name() {
        let e = config(Some(&write("m.json5", "{ mode: 'client' }")), &[]).unwrap_err();
        assert!(e.contains("m.json5") && e.contains("router"), "{e}");
        let e = config(Some(&write("n.json5", "{ nope")), &[]).unwrap_err();
        assert!(e.contains("not a zenoh JSON5 file"), "{e}");
        let e = config(Some(&write("k.json5", "{ no_such_key: 1 }")), &[]).unwrap_err();
        assert!(e.contains("no_such_key"), "{e}");
        assert!(check_id("a/b").is_err());
        assert_eq!(alive_key("r1"), "rearrange-router/r1/alive");
    }
}
