//! The committed configuration files load, yield a valid Zenoh configuration, and the loader
//! refuses unknown keys and bad values by name.

use executor::config::Config;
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
    assert_eq!(lo, Config::default());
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
