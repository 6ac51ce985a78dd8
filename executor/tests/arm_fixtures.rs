//! The mock bridge's tests pick with the executor's own arm commands
//! (`bridges/tests/fixtures/arm_motions.json`): the file must be what the IK resolves today,
//! or those tests would check an arm the executor no longer sends.

#[test]
fn the_mocks_arm_fixtures_are_what_the_executor_resolves_today() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../bridges/tests/fixtures/arm_motions.json");
    let on_disk = std::fs::read_to_string(&path).expect("the arm fixture file");
    let now = executor::fixtures::arm_motions().expect("every case resolves");
    assert!(
        on_disk == now,
        "{} is stale: run `cargo run -p executor --example write_arm_fixtures`",
        path.display()
    );
    let doc: serde_json::Value = serde_json::from_str(&now).expect("json");
    let motions = doc["motions"].as_array().expect("motions");
    let stands = doc["stands"].as_array().expect("stands");
    assert_eq!(motions.len(), 6);
    assert!(stands.len() >= 15, "{}", stands.len());
    // Each descent ends with the gripper over its target, at the objects' top (the
    // default table's 0.72 m and 0.06 m objects), within a millimetre.
    for m in motions.iter().chain(stands) {
        let (tip, at) = (&m["tip"], &m["command"]["position"]);
        let d = (tip[0].as_f64().unwrap() - at[0].as_f64().unwrap())
            .hypot(tip[1].as_f64().unwrap() - at[1].as_f64().unwrap());
        assert!(d < 1e-3, "{m}");
        assert!((tip[2].as_f64().unwrap() - 0.78).abs() < 1e-3, "{m}");
    }
}
