//! Writes `bridges/tests/fixtures/arm_motions.json`: the pick and place commands the
//! executor sends for the mock bridge's own tests (`bridges/tests/test_mock.py`), resolved
//! by the executor's IK from the base poses those tests drive to, with the gripper's tip
//! in the world by this side's forward kinematics.
//!
//! The mock grasps where the commanded joints put the gripper (its forward kinematics of
//! the descent's last waypoint, as the ROS-side simulator does), so a test that picks needs
//! joints a Fetch's arm really takes; the Python side checks its own forward kinematics
//! against the tips written here (`test_arm_fixtures.py`), and `executor/tests/arm_fixtures.rs`
//! that this file is what the IK gives today.
//!
//! ```text
//! cargo run -p executor --example write_arm_fixtures
//! ```

fn main() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../bridges/tests/fixtures/arm_motions.json");
    let text = executor::fixtures::arm_motions().unwrap_or_else(|e| {
        eprintln!("write_arm_fixtures: {e}");
        std::process::exit(1)
    });
    std::fs::write(&path, text).unwrap_or_else(|e| {
        eprintln!("write_arm_fixtures: {}: {e}", path.display());
        std::process::exit(1)
    });
    println!("wrote {}", path.display());
}
