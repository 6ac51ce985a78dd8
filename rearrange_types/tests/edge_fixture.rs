//! The committed edge-rule fixture is what the rule answers today: a change to the rule
//! must regenerate it (`cargo run -p rearrange_types --example write_edge_fixture`), and
//! with it the Python mock's test sees the change.

#[test]
fn committed_edge_fixture_is_current() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/edge_rule.json");
    let committed = std::fs::read_to_string(&path).expect("the fixture is committed");
    assert_eq!(
        committed,
        rearrange_types::table::edge_rule_fixture(),
        "regenerate with `cargo run -p rearrange_types --example write_edge_fixture`"
    );
}
