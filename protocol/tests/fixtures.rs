//! Every fixture decodes into its message type and re-encodes to the same JSON; bad bytes
//! and other versions are refused with a clear error. The Python bridge tests round-trip
//! the same files.

use protocol::operator::*;
use protocol::robot::*;
use protocol::{CodecError, decode, encode};

use protocol::planning::{PlanReply, PlanRequest, PlanUpdate};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::PathBuf;

fn fixture(name: &str) -> Vec<u8> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("fixtures/{name}.json"));
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn round_trip<T: Serialize + DeserializeOwned + PartialEq + std::fmt::Debug>(name: &str) -> T {
    let bytes = fixture(name);
    let msg: T = decode("fixture", &bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
    let again: serde_json::Value = serde_json::from_slice(&encode(&msg)).unwrap();
    let orig: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(again, orig, "{name} does not round-trip");
    let back: T = decode("again", &encode(&msg)).unwrap();
    assert_eq!(back, msg);
    msg
}

#[test]
fn every_fixture_round_trips() {
    round_trip::<PlanRequest>("plan_request");
    round_trip::<PlanReply>("plan_reply_solved");
    round_trip::<PlanReply>("plan_reply_error");
    round_trip::<PlanUpdate>("plan_update");
    round_trip::<ActionGoal>("action_goal_navigate");
    round_trip::<ActionGoal>("action_goal_pick");
    round_trip::<ActionGoal>("action_goal_place");
    round_trip::<GoalAck>("goal_ack");
    round_trip::<CancelRequest>("cancel_request");
    round_trip::<CancelAck>("cancel_ack");
    round_trip::<ActionFeedback>("action_feedback");
    round_trip::<ActionResult>("action_result_succeeded");
    round_trip::<ActionResult>("action_result_failed");
    round_trip::<ObserveRequest>("observe_request");
    round_trip::<RobotStatusRequest>("robot_status_request");
    round_trip::<protocol::Heartbeat>("heartbeat");
    round_trip::<RobotStatus>("robot_status");
    round_trip::<Observation>("observation");
    round_trip::<GroundTruthRequest>("ground_truth_request");
    round_trip::<GroundTruth>("ground_truth");
    round_trip::<OperatorCommand>("operator_submit");
    round_trip::<OperatorCommand>("operator_pause");
    round_trip::<OperatorReply>("operator_reply");
    round_trip::<Status>("status");
    round_trip::<Event>("event");
}

/// The fixtures `every_fixture_round_trips` decodes, each with its type.
const COVERED: &[&str] = &[
    "plan_request",
    "plan_reply_solved",
    "plan_reply_error",
    "plan_update",
    "action_goal_navigate",
    "action_goal_pick",
    "action_goal_place",
    "goal_ack",
    "cancel_request",
    "cancel_ack",
    "action_feedback",
    "action_result_succeeded",
    "action_result_failed",
    "observe_request",
    "robot_status_request",
    "robot_status",
    "heartbeat",
    "observation",
    "ground_truth_request",
    "ground_truth",
    "operator_submit",
    "operator_pause",
    "operator_reply",
    "status",
    "event",
];

#[test]
fn every_fixture_file_is_covered() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures");
    let mut files: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| {
            let p = e.unwrap().path();
            p.file_stem().unwrap().to_string_lossy().into_owned()
        })
        .collect();
    files.sort();
    let mut covered: Vec<String> = COVERED.iter().map(|s| s.to_string()).collect();
    covered.sort();
    assert_eq!(
        files, covered,
        "a fixture was added without a round-trip line above"
    );
}

#[test]
fn bad_bytes_versions_and_fields_are_refused() {
    let e = decode::<PlanRequest>("plan request", b"{not json").unwrap_err();
    assert!(matches!(e, CodecError::Malformed { .. }), "{e}");
    let mut v: serde_json::Value = serde_json::from_slice(&fixture("plan_request")).unwrap();
    v["v"] = 2.into();
    let e = decode::<PlanRequest>("plan request", &serde_json::to_vec(&v).unwrap()).unwrap_err();
    assert_eq!(
        e,
        CodecError::Version {
            what: "plan request",
            found: 2
        }
    );
    assert!(e.to_string().contains("version 2"));
    v["v"] = 1.into();
    v["extra"] = true.into();
    let e = decode::<PlanRequest>("plan request", &serde_json::to_vec(&v).unwrap()).unwrap_err();
    assert!(e.to_string().contains("unknown field `extra`"), "{e}");
    let mut g: serde_json::Value = serde_json::from_slice(&fixture("action_goal_pick")).unwrap();
    g["command"]["kind"] = "dance".into();
    let e = decode::<ActionGoal>("action goal", &serde_json::to_vec(&g).unwrap()).unwrap_err();
    assert!(e.to_string().contains("dance"), "{e}");
    g.as_object_mut().unwrap().remove("v");
    let e = decode::<ActionGoal>("action goal", &serde_json::to_vec(&g).unwrap()).unwrap_err();
    assert!(e.to_string().contains("missing protocol version"), "{e}");
}

#[test]
fn keys_are_prefixed_by_the_robot_and_ids_are_checked() {
    let k = protocol::keys::Keys::new("fetch-1").unwrap();
    for key in k.all() {
        assert!(key.starts_with("rearrange/fetch-1/"), "{key}");
        assert!(!key.ends_with('/') && !key.contains("//"));
    }
    let mut all = k.all();
    all.sort();
    all.dedup();
    assert_eq!(all.len(), k.all().len(), "keys are distinct");
    assert!(protocol::keys::Keys::new("a/b").is_err());
    assert!(protocol::keys::Keys::new("").is_err());
    assert!(protocol::keys::Keys::new("x*").is_err());
}

#[test]
fn seq_filter_spots_duplicates_and_stale_messages() {
    use protocol::{SeqFilter, SeqVerdict::*};
    let mut f = SeqFilter::default();
    assert_eq!(f.judge(3), Fresh);
    assert_eq!(f.judge(3), Duplicate);
    assert_eq!(f.judge(2), Stale);
    assert_eq!(f.judge(4), Fresh);
    f.reset();
    assert_eq!(f.judge(0), Fresh);
}

/// Every failure reason survives a round trip inside a result, spelled as written here; a
/// reason this build does not know decodes as `Unknown` with its text kept, and goes out
/// again unchanged, instead of the whole result being refused.
#[test]
fn every_failure_reason_round_trips_and_unknown_ones_are_kept() {
    let names = [
        "grasp_missed",
        "nothing_held",
        "placement_blocked",
        "navigation_failed",
        "unreachable",
        "bad_command",
        "emergency_stop",
        "controller_failed",
        "motion_planning_failed",
        "collision",
        "timeout",
        "perception_failed",
        "gripper_on_fire",
    ];
    let base = fixture("action_result_failed");
    let mut v: serde_json::Value = serde_json::from_slice(&base).unwrap();
    for name in names {
        v["outcome"]["reason"] = name.into();
        let bytes = serde_json::to_vec(&v).unwrap();
        let r: ActionResult = decode("result", &bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        let Outcome::Failed { reason, .. } = &r.outcome else {
            panic!("{name}: not a failure");
        };
        assert_eq!(reason.name(), name);
        let known = name != "gripper_on_fire";
        assert_eq!(matches!(reason, Failure::Unknown(_)), !known, "{name}");
        let again: serde_json::Value = serde_json::from_slice(&encode(&r)).unwrap();
        assert_eq!(
            again["outcome"]["reason"], name,
            "{name} goes out as it came in"
        );
    }
    assert_eq!(
        Failure::KNOWN.len(),
        names.len() - 1,
        "a test name per known reason"
    );
}
