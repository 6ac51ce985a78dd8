//! The committed configuration files load, yield a valid Zenoh configuration, and the loader
//! refuses unknown keys and bad values by name.

use executor::config::{Config, ZenohConfig};
use std::path::PathBuf;

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("config")
}

#[test]
fn committed_configs_load_and_build_zenoh_configs() {
    let mut n = 0;
    for e in std::fs::read_dir(dir()).unwrap() {
        let p = e.unwrap().path();
        let c = Config::from_file(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        executor::zenoh_io::zenoh_config(&c.zenoh)
            .unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        n += 1;
    }
    assert!(n >= 2);
    // The loopback file is the default, spelled out.
    let mut lo = Config::from_file(&dir().join("loopback.toml")).unwrap();
    lo.log.clear();
    lo.journal = None;
    // Its [zenoh] table names what the defaults would be (a default names nothing).
    assert_eq!(lo.zenoh, ZenohConfig::router_defaults());
    lo.zenoh = ZenohConfig::default();
    assert_eq!(lo, Config::default());
}

/// The zenoh JSON5 file is under the `[zenoh]` table: a key the table names wins, a key it
/// does not name is the file's, and the rest of the file stays (protocol::session's order).
#[test]
fn the_zenoh_file_is_under_the_keys_the_table_names() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("z.json5");
    std::fs::write(
        &file,
        r#"{ mode: "client", connect: { endpoints: ["tcp/127.0.0.1:7501"] }, listen: { endpoints: [] },
             scouting: { gossip: { enabled: true } }, transport: { unicast: { max_links: 3 } } }"#,
    )
    .unwrap();
    let get = |toml: &str, key: &str| {
        let c = Config::from_toml(toml, "t.toml").unwrap();
        executor::zenoh_io::zenoh_config(&c.zenoh)
            .unwrap()
            .get_json(key)
            .unwrap()
    };
    let only_file = format!("[zenoh]\nconfig_file = {:?}\n", file.display().to_string());
    assert_eq!(
        get(&only_file, "mode"),
        "\"client\"",
        "the file's, over the default"
    );
    assert!(get(&only_file, "connect/endpoints").contains("7501"));
    assert_eq!(get(&only_file, "scouting/gossip/enabled"), "true");
    let named = format!("{only_file}mode = \"peer\"\ngossip_scouting = false\n");
    assert_eq!(
        get(&named, "mode"),
        "\"peer\"",
        "the table's, over the file"
    );
    assert_eq!(get(&named, "scouting/gossip/enabled"), "false");
    assert!(
        get(&named, "connect/endpoints").contains("7501"),
        "not named: the file's"
    );
    assert_eq!(get(&named, "transport/unicast/max_links"), "3");
}

#[test]
fn the_journal_is_on_by_default_and_off_when_empty() {
    let mut c = Config::default();
    if let Some(p) = c.journal_path() {
        assert!(
            p.ends_with("rearrange/fetch.journal.jsonl"),
            "{}",
            p.display()
        );
    }
    c.journal = Some(String::new());
    assert_eq!(c.journal_path(), None);
    c.journal = Some("/var/lib/x.jsonl".into());
    assert_eq!(c.journal_path(), Some("/var/lib/x.jsonl".into()));
}

#[test]
fn unknown_keys_and_bad_values_are_refused_by_name() {
    let e = Config::from_toml("robot_id = \"x\"\ncolour = \"red\"\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("unknown field `colour`"), "{e}");
    let e = Config::from_toml("[retries]\ngrasp = 3\nspeed = 2\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("unknown field `speed`"), "{e}");
    let e = Config::from_toml("robot_id = \"a/b\"\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("robot id"), "{e}");
    let e = Config::from_toml("[objects]\nradius = -1.0\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("objects.radius"), "{e}");
    let e = Config::from_toml("[zenoh]\nmode = \"satellite\"\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("satellite"), "{e}");
    let e = Config::from_toml("[planner]\nservice = \"a b\"\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("planner.service"), "{e}");
    let pinned = Config::from_toml("[planner]\nservice = \"plan-a\"\n", "t.toml").unwrap();
    assert_eq!(pinned.planner.service.as_deref(), Some("plan-a"));
    let table = "[table]\nwidth = 0.0\ndepth = 0.8\nheight = 0.7\ncorner = { x = 0.0, y = 0.0, yaw = 0.0 }\n";
    let e = Config::from_toml(table, "t.toml").unwrap_err();
    assert!(e.to_string().contains("table width"), "{e}");
    // A table must be given whole: a missing field is named.
    let e = Config::from_toml("[table]\nwidth = 1.0\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("missing field"), "{e}");
    assert_eq!(
        Config::from_toml("", "empty.toml").unwrap(),
        Config::default()
    );
}

/// The tolerances that judge the robot's work come from its noise, worked out by hand here:
/// a placement seen from its own stand is two sightings' perception error, 3 sqrt2 x 3 mm;
/// an object seen from any stand adds both stands' localisation, 5 mm per axis and 5 mrad at
/// 0.8 m: 3 sqrt(2 (25 + 16 + 9)) mm = 30 mm. A tolerance given wins; bad noise is refused.
#[test]
fn tolerances_come_from_the_robots_noise_unless_given() {
    let c = Config::default();
    assert!((c.placement_tolerance() - 0.012_727_9).abs() < 1e-6);
    assert!((c.at_goal_tolerance() - 0.030).abs() < 1e-9);
    assert!((c.belief_tolerance() - 0.030).abs() < 1e-9);
    let loose = Config::from_toml("[noise]\nlocalisation = 0.02\n", "t.toml").unwrap();
    assert!(
        loose.at_goal_tolerance() > 0.08,
        "{}",
        loose.at_goal_tolerance()
    );
    assert_eq!(loose.placement_tolerance(), c.placement_tolerance());
    let given = Config::from_toml("[tolerances]\nat_goal = 0.01\n", "t.toml").unwrap();
    assert_eq!(given.at_goal_tolerance(), 0.01);
    assert_eq!(given.belief_tolerance(), c.belief_tolerance());
    let e = Config::from_toml("[noise]\nperception = -0.001\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("noise.perception"), "{e}");
    let e = Config::from_toml("[noise]\nperception = 0.0\n", "t.toml").unwrap_err();
    assert!(e.to_string().contains("tolerances.placement"), "{e}");
}

/// The robot's config uses the secure profile: its relative `config_file` is found beside
/// the TOML (wherever the executor starts), and brings mutual TLS with the executor's
/// certificate.
#[test]
fn the_robot_config_runs_under_the_secure_profile() {
    let c = Config::from_file(&dir().join("robot-zenohd.toml")).unwrap();
    let file = PathBuf::from(c.zenoh.config_file.clone().unwrap());
    assert!(
        file.is_absolute() || file.starts_with(dir()),
        "{}",
        file.display()
    );
    assert_eq!(
        std::fs::canonicalize(&file).unwrap(),
        std::fs::canonicalize(dir().join("../../config/secure/executor.json5")).unwrap()
    );
    let z = executor::zenoh_io::zenoh_config(&c.zenoh).unwrap();
    assert_eq!(
        z.get_json("transport/link/tls/enable_mtls").unwrap(),
        "true"
    );
    assert_eq!(
        z.get_json("transport/link/tls/connect_certificate")
            .unwrap(),
        "\"/etc/rearrange/certs/executor.crt\""
    );
    assert_eq!(
        z.get_json("connect/endpoints").unwrap(),
        r#"["tls/localhost:7447"]"#
    );
}
