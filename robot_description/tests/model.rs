//! Loading, refusals and the urdf-rs round trip.

use robot_description::model::{FETCH_URDF, JointKind};
use robot_description::{Chain, ChainConfig, ModelError};

fn load(text: &str) -> Result<Chain, ModelError> {
    Chain::from_urdf_str(text, &ChainConfig::fetch())
}

#[test]
fn bundled_file_loads_from_disk_with_the_fetch_chain() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("urdf/fetch.urdf");
    let c = Chain::from_file(&path, &ChainConfig::fetch()).unwrap();
    assert_eq!(c, Chain::fetch());
    let names: Vec<&str> = (0..8).map(|d| c.dof_joint(d).name.as_str()).collect();
    assert_eq!(names[0], "torso_lift_joint");
    assert_eq!(names[7], "wrist_roll_joint");
    assert_eq!(c.limits(0), (0.0, 0.38615));
    assert_eq!(c.limits(1), (-1.6056, 1.6056));
    assert_eq!(c.dof_joint(2).kind, JointKind::Revolute);
    assert_eq!(c.dof_joint(3).kind, JointKind::Continuous);
    assert_eq!(c.dof_joint(3).lower, f64::NEG_INFINITY);
    // gripper_axis is the fixed joint folded into the chain.
    assert_eq!(c.joints.last().unwrap().name, "gripper_axis");
}

#[test]
fn urdf_round_trips_through_urdf_rs() {
    let a = urdf_rs::read_from_string(FETCH_URDF).unwrap();
    let text = urdf_rs::write_to_string(&a).unwrap();
    let b = urdf_rs::read_from_string(&text).unwrap();
    assert_eq!(a.links.len(), b.links.len());
    assert_eq!(a.joints.len(), b.joints.len());
    for (x, y) in a.joints.iter().zip(&b.joints) {
        assert_eq!(x.name, y.name);
        assert_eq!(x.joint_type, y.joint_type);
        assert_eq!(x.parent.link, y.parent.link);
        assert_eq!(x.child.link, y.child.link);
        assert_eq!(*x.origin.xyz, *y.origin.xyz);
        assert_eq!(*x.origin.rpy, *y.origin.rpy);
        assert_eq!(*x.axis.xyz, *y.axis.xyz);
        assert_eq!(x.limit, y.limit);
    }
    assert_eq!(load(&text).unwrap(), Chain::fetch());
}

#[test]
fn malformed_files_are_refused() {
    let e = load("<robot name='x'><link name='a'>").unwrap_err();
    assert!(matches!(e, ModelError::Parse(_)), "{e}");
    let e = load("not xml at all").unwrap_err();
    assert!(matches!(e, ModelError::Parse(_)), "{e}");
}

#[test]
fn missing_links_and_joints_are_named() {
    let cfg = ChainConfig {
        tip_link: "hand_link".into(),
        ..ChainConfig::fetch()
    };
    let e = Chain::from_urdf_str(FETCH_URDF, &cfg).unwrap_err();
    assert_eq!(e, ModelError::MissingLink("hand_link".into()));
    assert!(e.to_string().contains("hand_link"));

    let mut cfg = ChainConfig::fetch();
    cfg.arm_joints[3] = "elbow_joint".into();
    let e = Chain::from_urdf_str(FETCH_URDF, &cfg).unwrap_err();
    assert!(
        matches!(&e, ModelError::MissingJoint(j, ..) if j == "elbow_joint"),
        "{e}"
    );

    // Cut the chain: rename the elbow joint's child so the tip no longer reaches the base.
    let cut = FETCH_URDF.replace(
        "<child link=\"elbow_flex_link\"/>",
        "<child link=\"elbow_flex_link_detached\"/>",
    );
    let cut = cut.replace(
        "<link name=\"gripper_link\">",
        "<link name=\"elbow_flex_link_detached\"/>\n  <link name=\"gripper_link\">",
    );
    let e = load(&cut).unwrap_err();
    assert!(matches!(e, ModelError::Disconnected(..)), "{e}");
}

#[test]
fn bad_limits_and_types_are_refused() {
    let swapped = FETCH_URDF.replace(
        "lower=\"-2.251\" upper=\"2.251\"",
        "lower=\"2.251\" upper=\"-2.251\"",
    );
    let e = load(&swapped).unwrap_err();
    assert!(
        matches!(&e, ModelError::BadLimits { joint, .. } if joint == "elbow_flex_joint"),
        "{e}"
    );
    let revolute_torso = FETCH_URDF.replace(
        "<joint name=\"torso_lift_joint\" type=\"prismatic\">",
        "<joint name=\"torso_lift_joint\" type=\"revolute\">",
    );
    let e = load(&revolute_torso).unwrap_err();
    assert!(
        matches!(&e, ModelError::WrongJointType { joint, .. } if joint == "torso_lift_joint"),
        "{e}"
    );
    let zero_velocity = FETCH_URDF.replace("velocity=\"1.454\"", "velocity=\"0\"");
    let e = load(&zero_velocity).unwrap_err();
    assert!(
        matches!(&e, ModelError::BadLimits { joint, .. } if joint == "shoulder_lift_joint"),
        "{e}"
    );
}

#[test]
fn chain_config_is_typed_and_strict() {
    let good = serde_json::to_string(&ChainConfig::fetch()).unwrap();
    assert_eq!(ChainConfig::from_json(&good).unwrap(), ChainConfig::fetch());
    let extra = good.replacen('{', "{\"gripper\": \"x\", ", 1);
    let e = ChainConfig::from_json(&extra).unwrap_err();
    assert!(e.to_string().contains("unknown field"), "{e}");
    let mut six = ChainConfig::fetch();
    six.arm_joints.pop();
    let e = Chain::from_urdf_str(FETCH_URDF, &six).unwrap_err();
    assert!(e.to_string().contains("7 joints"), "{e}");
}

#[test]
fn other_link_names_load_through_the_config() {
    let renamed = FETCH_URDF
        .replace("gripper_link", "hand_frame")
        .replace("shoulder_pan_joint", "j1");
    let mut cfg = ChainConfig::fetch();
    cfg.tip_link = "hand_frame".into();
    cfg.arm_joints[0] = "j1".into();
    let c = Chain::from_urdf_str(&renamed, &cfg).unwrap();
    let a = Chain::fetch();
    let q = robot_description::kinematics::ready_pose(0.1);
    assert!((c.fk(&q).translation.vector - a.fk(&q).translation.vector).norm() < 1e-12);
}
