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

/// The endpoints of `key` in a profile file, as strings.
fn endpoints(leaves: &[(String, Value)], key: &str) -> Vec<String> {
    leaf(leaves, key)
        .and_then(Value::as_array)
        .unwrap_or_else(|| panic!("no {key}"))
        .iter()
        .map(|e| e.as_str().unwrap().to_owned())
        .collect()
}

#[test]
fn the_python_bridges_connect_over_quic_and_the_router_listens_for_both_links() {
    // The eclipse-zenoh wheel's TLS link is the released, unsound one (vendor/README.md):
    // the robot bridges, the only Python processes of the stack, use QUIC.
    let (_, robot) = profile("robot");
    let robot = endpoints(&robot, "connect/endpoints");
    assert!(
        !robot.is_empty() && robot.iter().all(|e| e.starts_with("quic/")),
        "{robot:?}"
    );
    for name in ["executor", "planner", "operator", "viewer"] {
        let (_, l) = profile(name);
        let e = endpoints(&l, "connect/endpoints");
        assert!(e.iter().all(|e| e.starts_with("tls/")), "{name}: {e:?}");
    }
    let (_, router) = profile("router");
    let listen = endpoints(&router, "listen/endpoints");
    let port = |proto: &str| {
        listen
            .iter()
            .find_map(|e| e.strip_prefix(proto))
            .and_then(|a| a.rsplit_once(':'))
            .map(|(_, p)| p.to_owned())
    };
    assert!(
        port("tls/").is_some() && port("tls/") == port("quic/"),
        "{listen:?}"
    );
}

#[test]
fn members_may_not_ask_the_robot_anything() {
    // Only the executor asks the bridge: a member's flood of robot/status would otherwise
    // reach it, and the router's per-client cut cannot tell it from the executor's queries.
    let (_, l) = profile("router");
    let acl = |k: &str| leaf(&l, &format!("access_control/{k}")).and_then(Value::as_array);
    let rules = acl("rules").expect("rules");
    let policies = acl("policies").expect("policies");
    for role in ["operator", "viewer"] {
        let policy = policies
            .iter()
            .find(|p| p["subjects"] == json!([role]))
            .unwrap_or_else(|| panic!("no policy for {role}"));
        for id in policy["rules"].as_array().unwrap() {
            let rule = rules.iter().find(|r| &r["id"] == id).unwrap();
            if rule["flows"] != json!(["ingress"]) {
                continue;
            }
            let asks = rule["messages"]
                .as_array()
                .unwrap()
                .contains(&json!("query"));
            for key in rule["key_exprs"].as_array().unwrap() {
                let key = key.as_str().unwrap();
                assert!(
                    !(asks && key.contains("/robot/")),
                    "{role} may query {key} (rule {id})"
                );
            }
        }
    }
}
