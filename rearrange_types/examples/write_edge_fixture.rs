//! Writes `rearrange_types/fixtures/edge_rule.json`: the closest-edge rule's answers for a
//! fixed set of points (inside, on the boundary, outside, and at every kind of tie), which
//! the Python mock's mirror of the rule is tested against.
//!
//! `cargo run -p rearrange_types --example write_edge_fixture`

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/edge_rule.json");
    std::fs::write(&path, rearrange_types::table::edge_rule_fixture()).expect("write the fixture");
    println!("wrote {}", path.display());
}
