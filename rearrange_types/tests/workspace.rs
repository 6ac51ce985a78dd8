//! ARCHITECTURE.md's crate list and crate table against the workspace as cargo sees it
//! (`cargo metadata`): every member has its line and its row, each row names exactly the
//! crate's normal dependencies, each line exactly its workspace dependencies, every arrow
//! points to a line below, and the binaries in parentheses are the crate's own. It lives
//! here because every crate depends on `rearrange_types`, and the workspace is its subject,
//! not any one crate.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;
use std::process::Command;

use serde_json::Value;

struct Member {
    deps: BTreeSet<String>,
    bins: BTreeSet<String>,
}

fn workspace() -> BTreeMap<String, Member> {
    let manifest = Path::new(env!("CARGO_MANIFEST_DIR")).join("../Cargo.toml");
    let out = Command::new(env!("CARGO"))
        .args([
            "metadata",
            "--format-version",
            "1",
            "--no-deps",
            "--offline",
        ])
        .arg("--manifest-path")
        .arg(&manifest)
        .output()
        .expect("cargo metadata runs");
    assert!(
        out.status.success(),
        "cargo metadata: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let meta: Value = serde_json::from_slice(&out.stdout).expect("cargo metadata's JSON");
    let mut members = BTreeMap::new();
    for p in meta["packages"].as_array().expect("packages") {
        let names = |v: &Value, keep: &dyn Fn(&Value) -> bool| -> BTreeSet<String> {
            v.as_array()
                .expect("an array")
                .iter()
                .filter(|x| keep(x))
                .map(|x| x["name"].as_str().expect("a name").to_string())
                .collect()
        };
        members.insert(
            p["name"].as_str().expect("a package name").to_string(),
            Member {
                deps: names(&p["dependencies"], &|d| d["kind"].is_null()),
                bins: names(&p["targets"], &|t| {
                    t["kind"]
                        .as_array()
                        .is_some_and(|k| k.contains(&"bin".into()))
                }),
            },
        );
    }
    members
}

fn architecture() -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../ARCHITECTURE.md"))
        .expect("ARCHITECTURE.md")
}

fn list(cell: &str) -> BTreeSet<String> {
    cell.split(',')
        .map(|s| s.trim().trim_matches('`').to_string())
        .filter(|s| !s.is_empty())
        .collect()
}

/// The crate table's rows: crate -> the dependencies its third column names.
fn table(doc: &str) -> BTreeMap<String, BTreeSet<String>> {
    let start = doc
        .find("<!-- crate table")
        .expect("the crate table's start marker");
    let end = doc
        .find("<!-- end of crate table -->")
        .expect("its end marker");
    doc[start..end]
        .lines()
        .filter(|l| l.starts_with("| `"))
        .map(|l| {
            let cells: Vec<&str> = l.trim_matches('|').split(" | ").collect();
            assert_eq!(cells.len(), 3, "a row of three cells: {l}");
            (
                cells[0].trim().trim_matches('`').to_string(),
                list(cells[2]),
            )
        })
        .collect()
}

/// The crate list, in its order: (crate, binaries, workspace dependencies).
fn arrows(doc: &str) -> Vec<(String, BTreeSet<String>, BTreeSet<String>)> {
    let start = doc
        .find("Top to bottom, each crate")
        .expect("the crate list's lead-in");
    let block = &doc[start..];
    let open = block.find("```\n").expect("the crate list's block") + 4;
    let close = open + block[open..].find("```").expect("its end");
    block[open..close]
        .lines()
        .map(|l| {
            let (head, to) = l.split_once("->").unwrap_or((l, ""));
            let (name, bins) = head.split_once('(').unwrap_or((head, ""));
            let bins = list(&bins.replace(')', ""));
            (name.trim().to_string(), bins, list(to))
        })
        .collect()
}

#[test]
fn the_crate_table_is_the_workspace() {
    let ws = workspace();
    let rows = table(&architecture());
    let names: BTreeSet<&String> = ws.keys().collect();
    let listed: BTreeSet<&String> = rows.keys().collect();
    assert_eq!(
        listed, names,
        "ARCHITECTURE.md's crate table against the workspace"
    );
    for (name, deps) in &rows {
        assert_eq!(
            deps, &ws[name].deps,
            "ARCHITECTURE.md's row for `{name}` against its normal dependencies"
        );
    }
}

#[test]
fn the_crate_list_is_the_dependency_graph_and_points_down() {
    let ws = workspace();
    let lines = arrows(&architecture());
    let names: BTreeSet<&String> = ws.keys().collect();
    let listed: BTreeSet<&String> = lines.iter().map(|l| &l.0).collect();
    assert_eq!(
        listed, names,
        "ARCHITECTURE.md's crate list against the workspace"
    );
    assert_eq!(lines.len(), names.len(), "each crate listed once");
    for (i, (name, bins, to)) in lines.iter().enumerate() {
        let inside: BTreeSet<String> = ws[name]
            .deps
            .iter()
            .filter(|d| ws.contains_key(*d))
            .cloned()
            .collect();
        assert_eq!(to, &inside, "the arrows of `{name}`");
        assert_eq!(bins, &ws[name].bins, "the binaries of `{name}`");
        for d in to {
            let j = lines.iter().position(|l| &l.0 == d).expect("listed");
            assert!(j > i, "`{name}` points up, to `{d}`");
        }
    }
}
