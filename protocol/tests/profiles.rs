//! The shipped secure profile's zenoh files (`config/secure/`, docs/SECURITY.md) say what
//! the security review asked of them: every client opens no listener, every link refuses
//! messages over [`MAX_LINK_MESSAGE_BYTES`], and the router bounds its sessions and drops
//! payloads over the codec's limit for every message kind that carries one.

use protocol::codec::{MAX_LINK_MESSAGE_BYTES, MAX_MESSAGE_BYTES};
use protocol::limits::STATUS_READS_PER_CLIENT_S;
use protocol::session::{ZenohConfig, file_leaves, zenoh_config};
use serde_json::{Value, json};
use std::path::PathBuf;

const CLIENTS: [&str; 5] = ["executor", "robot", "planner", "operator", "viewer"];

fn profile(name: &str) -> (PathBuf, Vec<(String, Value)>) {
    let p =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("../config/secure/{name}.json5"));
    let text = std::fs::read_to_string(&p).unwrap();
    let leaves = file_leaves(&p, &text).unwrap();
    (p, leaves)
}

fn leaf<'a>(leaves: &'a [(String, Value)], key: &str) -> Option<&'a Value> {
    leaves.iter().find(|(k, _)| k == key).map(|(_, v)| v)
}

#[test]
fn every_client_file_listens_nowhere_and_bounds_its_links() {
    for name in CLIENTS {
        let (path, l) = profile(name);
        assert_eq!(leaf(&l, "mode"), Some(&json!("client")), "{name}");
        assert_eq!(leaf(&l, "listen/endpoints"), Some(&json!([])), "{name}");
        assert_eq!(
            leaf(&l, "transport/link/rx/max_message_size"),
            Some(&json!(MAX_LINK_MESSAGE_BYTES)),
            "{name}"
        );
        // As the executor's own file: accepted as it stands, no listener left over from the
        // executor's router defaults.
        let z = ZenohConfig {
            config_file: Some(path.display().to_string()),
            ..ZenohConfig::default()
        };
        let c = zenoh_config(&z).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(c.get_json("listen/endpoints").unwrap(), "[]", "{name}");
    }
}

#[test]
fn the_router_file_bounds_sessions_and_filters_payloads_over_the_codec_limit() {
    let (_, l) = profile("router");
    assert_eq!(leaf(&l, "mode"), Some(&json!("router")));
    assert_eq!(
        leaf(&l, "transport/link/rx/max_message_size"),
        Some(&json!(MAX_LINK_MESSAGE_BYTES))
    );
    let sessions = leaf(&l, "transport/unicast/max_sessions")
        .and_then(Value::as_u64)
        .expect("max_sessions set");
    assert!((8..1000).contains(&sessions), "{sessions}");
    let filters = leaf(&l, "low_pass_filter")
        .and_then(Value::as_array)
        .expect("a low-pass filter");
    let covers = |kind: &str| {
        filters.iter().any(|f| {
            f["size_limit"] == json!(MAX_MESSAGE_BYTES)
                && f["messages"].as_array().unwrap().contains(&json!(kind))
                && f["key_exprs"]
                    .as_array()
                    .unwrap()
                    .contains(&json!("rearrange/**"))
                && f.get("flows").is_none()
        })
    };
    for kind in ["put", "delete", "query", "reply"] {
        assert!(
            covers(kind),
            "{kind} is not filtered at the codec's limit both ways"
        );
    }
    // Each client's status reads are cut at the router, before the executor, to the rate
    // the executor's own limit leaves room for several flooding clients at.
    let ds = leaf(&l, "downsampling")
        .and_then(Value::as_array)
        .expect("a per-client downsampling");
    let status = ds
        .iter()
        .find(|d| d["messages"] == json!(["query"]) && d["flows"] == json!(["ingress"]))
        .expect("queries downsampled on ingress");
    let rule = status["rules"]
        .as_array()
        .and_then(|r| {
            r.iter()
                .find(|r| r["key_expr"] == json!("rearrange/*/executor/view"))
        })
        .expect("a rule for executor/view");
    assert_eq!(rule["freq"], json!(STATUS_READS_PER_CLIENT_S));
    assert!(
        ds.iter().all(
            |d| d["rules"].as_array().unwrap().iter().all(|r| !r["key_expr"]
                .as_str()
                .unwrap()
                .contains("robot/")
                && !r["key_expr"].as_str().unwrap().contains("planner/"))
        ),
        "the executor's own queries of the robot and the planner are never downsampled"
    );
}
