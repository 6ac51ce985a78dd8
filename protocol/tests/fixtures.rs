//! Every fixture of this version decodes into its message type, holds the values written
//! below (by hand, from what the fixture writer was asked to write, not from its code) and
//! re-encodes to the same JSON; every fixture of version 1 is refused naming both versions;
//! bad bytes and fields are refused with a clear error. The Python bridge tests check the
//! same files.

use protocol::operator::*;
use protocol::planning::{
    PlanCancel, PlanCancelAck, PlanReply, PlanRequest, PlanResult, PlanUpdate, PlannerLoad,
};
use protocol::robot::*;
use protocol::{CodecError, VERSION, decode, encode};
use serde::Serialize;
use serde::de::DeserializeOwned;

mod common;
use common::{decode_as, dir, stems};

fn fixture_of(version: u32, name: &str) -> Vec<u8> {
    let p = dir(version).join(format!("{name}.json"));
    std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn fixture(name: &str) -> Vec<u8> {
    fixture_of(VERSION, name)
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

fn map(stamp: f64) -> protocol::Header {
    protocol::Header {
        frame_id: "map".into(),
        stamp,
    }
}

const JOINTS: [&str; 8] = [
    "torso_lift_joint",
    "shoulder_pan_joint",
    "shoulder_lift_joint",
    "upperarm_roll_joint",
    "elbow_flex_joint",
    "forearm_roll_joint",
    "wrist_flex_joint",
    "wrist_roll_joint",
];

#[test]
fn every_fixture_round_trips_and_holds_the_written_values() {
    let pose = protocol::Pose2::new(1.6, -0.35, 1.25);
    let r: PlanRequest = round_trip("plan_request");
    assert_eq!(r.header.frame_id, "table");
    assert_eq!(
        (r.timeout_s, r.seed, r.algorithm.as_str()),
        (2.0, 3, "strap")
    );
    assert_eq!(r.problem.start[1].x, 300.0);
    let warm = r.warm_start.expect("the fixture carries a warm start");
    assert_eq!(warm.cost, 2904.5);
    let from = warm.actions[0].pick_from.expect("a stand point");
    assert_eq!((from.x, from.y), (100.0, -80.0));
    assert_eq!(warm.actions[1].pick_from, None);
    let r: PlanReply = round_trip("plan_reply_solved");
    assert_eq!(r.header.frame_id, "table");
    let PlanResult::Solved { plan } = r.result else {
        panic!("solved")
    };
    assert_eq!(plan.actions.len(), 2);
    assert_eq!(plan.actions[1].place.x, 100.0);
    let r: PlanReply = round_trip("plan_reply_error");
    assert!(matches!(
        r.result,
        PlanResult::Error {
            kind: protocol::planning::PlanErrorKind::InvalidProblem,
            ..
        }
    ));
    let u: PlanUpdate = round_trip("plan_update");
    assert_eq!((u.seq, u.is_final, u.actions.len()), (7, false, 2));
    let c: PlanCancel = round_trip("plan_cancel");
    assert_eq!(c.request_id, "task-1/plan-4");
    let c: PlanCancelAck = round_trip("plan_cancel_ack");
    assert!(c.cancelled);
    let l: PlannerLoad = round_trip("planner_load");
    assert_eq!(
        (l.service.as_str(), l.running, l.waiting, l.capacity),
        ("plan-a", 2, 1, 2)
    );

    let g: ActionGoal = round_trip("action_goal_navigate");
    assert_eq!((g.goal_id, g.deadline_s, g.header), (11, 60.0, map(7.0)));
    assert_eq!(g.command, Command::Navigate { pose });
    let g: ActionGoal = round_trip("action_goal_pick");
    assert_eq!((g.goal_id, g.deadline_s), (12, 30.0));
    let Command::Pick { arm, position, .. } = g.command else {
        panic!("pick")
    };
    assert_eq!(position, [1.6, 0.1]);
    assert_eq!(arm.joints, JOINTS.map(String::from).to_vec());
    assert_eq!(
        (arm.pregrasp.len(), arm.descend.len(), arm.retreat.len()),
        (1, 2, 2)
    );
    assert_eq!(arm.descend[1][6], 0.7);
    assert_eq!(arm.retreat[1], arm.pregrasp[0]);
    assert_eq!((arm.gripper.position, arm.gripper.max_effort), (0.0, 60.0));
    assert_eq!(arm.check(), Ok(()));
    let g: ActionGoal = round_trip("action_goal_place");
    let Command::Place { arm, .. } = g.command else {
        panic!("place")
    };
    assert_eq!(arm.gripper.position, 0.1);
    let a: GoalAck = round_trip("goal_ack");
    assert_eq!(a.reason.as_deref(), Some("already running goal 11"));
    let c: CancelRequest = round_trip("cancel_request");
    assert_eq!(c.goal_id, 12);
    let c: CancelAck = round_trip("cancel_ack");
    assert!(c.cancelled);
    let f: ActionFeedback = round_trip("action_feedback");
    assert_eq!((f.robot, f.progress, f.header), (pose, 0.5, map(7.5)));
    let r: ActionResult = round_trip("action_result_succeeded");
    assert_eq!(
        (r.outcome, r.holding.as_deref()),
        (Outcome::Succeeded, Some("cup"))
    );
    let r: ActionResult = round_trip("action_result_failed");
    assert_eq!(
        r.outcome,
        Outcome::Failed {
            reason: Failure::GraspMissed,
            message: "gripper closed on nothing".into()
        }
    );
    let o: ObserveRequest = round_trip("observe_request");
    assert_eq!(o.request_id, "obs-4");
    assert!(o.look_at.is_empty() && o.expect.is_empty());
    let o: ObserveRequest = round_trip("observe_request_looking");
    assert_eq!(o.look_at, vec![[1.2, 0.3], [1.6, 0.5]]);
    assert_eq!(
        (o.expect[0].name.as_str(), o.expect[0].position),
        ("cup", [1.6, 0.1])
    );
    let s: RobotStatusRequest = round_trip("robot_status_request");
    assert_eq!(s.request_id, "status-1");
    let s: RobotStatus = round_trip("robot_status");
    assert_eq!(
        s.goal.map(|g| (g.goal_id, g.state)),
        Some((13, GoalState::Cancelling))
    );
    assert_eq!(s.last_result.map(|r| r.seq), Some(41));
    assert_eq!(s.clock_offset_s, Some(-0.012));
    let h: protocol::Heartbeat = round_trip("heartbeat");
    assert_eq!((h.seq, h.period_s), (17, 0.2));
    let o: Observation = round_trip("observation");
    assert_eq!((o.header, o.objects.len()), (map(12.5), 2));
    assert_eq!(o.objects[1].position, [1.8, 0.5]);
    assert_eq!(o.unseen, None);
    let o: Observation = round_trip("observation_unseen");
    assert_eq!(o.objects.len(), 1);
    let unseen = o.unseen.expect("the fixture says why");
    assert_eq!(
        unseen
            .iter()
            .map(|u| (u.name.as_str(), u.why))
            .collect::<Vec<_>>(),
        vec![
            ("cup", UnseenWhy::OutOfView),
            ("plate", UnseenWhy::NotThere)
        ]
    );
    let _: GroundTruthRequest = round_trip("ground_truth_request");
    let g: GroundTruth = round_trip("ground_truth");
    assert_eq!(g.faults, vec!["grasp_miss".to_string()]);
    let c: OperatorCommand = round_trip("operator_submit");
    let OpCommand::Submit { task } = c.command else {
        panic!("submit")
    };
    assert_eq!(
        (task.header, task.goals[0].position),
        (map(0.5), [1.9, 0.3])
    );
    let c: OperatorCommand = round_trip("operator_pause");
    assert_eq!(c.command, OpCommand::Pause);
    let c: OperatorCommand = round_trip("operator_stop");
    assert_eq!(c.command, OpCommand::Stop);
    let r: OperatorReply = round_trip("operator_reply");
    assert_eq!(r.status.state, State::Executing);
    let s: Status = round_trip("status");
    let p = s.progress.expect("progress");
    assert_eq!(
        (p.goal_id, p.phase.as_str(), p.fraction),
        (12, "descend", 0.25)
    );
    assert_eq!(s.planner.as_deref(), Some("fallback trlb"));
    let plan = s.plan.as_ref().expect("the plan ahead");
    assert_eq!((plan.plan_id, plan.remaining_cost), (2, 1454.25));
    assert_eq!(
        (plan.actions[0].object.as_str(), plan.actions[0].place),
        ("cup", [1.9, 0.3])
    );
    let believed = s.believed.as_ref().expect("the belief");
    assert_eq!(
        (believed[1].name.as_str(), believed[1].position),
        ("bowl", [1.75, 0.45])
    );
    let m = s.metrics.expect("metrics");
    assert_eq!(
        (m.goals_sent, m.goals_failed, m.plan_cost),
        (4, 1, Some(2904.5))
    );
    assert_eq!(m.counts.get("grasp.retry_turned_and_offset"), Some(&1));
    assert_eq!(m.failed_by.get("pick.grasp_missed"), Some(&1));
    assert_eq!(
        (m.first_plan_cost, m.executed_cost, m.plan_wait_s),
        (Some(3010.0), Some(1450.25), Some(0.125))
    );
    assert_eq!(
        (m.step_s.get("observe"), m.step_s.get("pick"), m.base_walk_m),
        (Some(&2.5), Some(&3.0), Some(1.5))
    );
    let e: Event = round_trip("event");
    assert_eq!((e.step, e.t), (EventStep::Pick, 4.25));
    assert_eq!((e.data.goal_id, e.data.attempt), (Some(12), Some(1)));
    assert_eq!(e.data.position, Some([1.6, 0.1]));
}

/// The fixtures the test above checks.
const COVERED: &[&str] = &[
    "plan_request",
    "plan_reply_solved",
    "plan_reply_error",
    "plan_update",
    "plan_cancel",
    "plan_cancel_ack",
    "planner_load",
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
    "observe_request_looking",
    "robot_status_request",
    "robot_status",
    "heartbeat",
    "observation",
    "observation_unseen",
    "ground_truth_request",
    "ground_truth",
    "operator_submit",
    "operator_pause",
    "operator_stop",
    "operator_reply",
    "status",
    "event",
];

#[test]
fn every_fixture_file_is_covered() {
    let mut covered: Vec<String> = COVERED.iter().map(|s| s.to_string()).collect();
    covered.sort();
    assert_eq!(
        stems(VERSION),
        covered,
        "a fixture was added without a check above"
    );
    for name in COVERED {
        decode_as(name, &fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    }
}

/// Golden: every message of version 1, as v1 peers sent it, is refused by this build with
/// the version message naming both versions, before any field is looked at.
#[test]
fn version_1_messages_are_refused_naming_both_versions() {
    let old = stems(1);
    assert!(old.len() >= 20, "the v1 fixtures are kept: {old:?}");
    for name in &old {
        let e = decode_as(name, &fixture_of(1, name)).unwrap_err();
        assert_eq!(
            e,
            CodecError::Version {
                what: "fixture".into(),
                found: 1
            },
            "{name}"
        );
        assert_eq!(
            e.to_string(),
            "fixture message has protocol version 1, this build speaks 2",
            "{name}"
        );
    }
}

#[test]
fn bad_bytes_versions_and_fields_are_refused() {
    let e = decode::<PlanRequest>("plan request", b"{not json").unwrap_err();
    assert!(matches!(e, CodecError::Malformed { .. }), "{e}");
    let mut v: serde_json::Value = serde_json::from_slice(&fixture("plan_request")).unwrap();
    v["v"] = 3.into();
    let e = decode::<PlanRequest>("plan request", &serde_json::to_vec(&v).unwrap()).unwrap_err();
    assert_eq!(
        e,
        CodecError::Version {
            what: "plan request".into(),
            found: 3
        }
    );
    assert!(e.to_string().contains("version 3"));
    v["v"] = 2.into();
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
    let mut g: serde_json::Value = serde_json::from_slice(&fixture("action_goal_pick")).unwrap();
    g.as_object_mut().unwrap().remove("header");
    let e = decode::<ActionGoal>("action goal", &serde_json::to_vec(&g).unwrap()).unwrap_err();
    assert!(e.to_string().contains("missing field `header`"), "{e}");
}

#[test]
fn frames_are_checked_and_arm_motions_refuse_what_cannot_run() {
    let o: Observation = decode("observation", &fixture("observation")).unwrap();
    assert_eq!(o.header.expect("observation", protocol::MAP_FRAME), Ok(()));
    let e = o
        .header
        .expect("observation", protocol::TABLE_FRAME)
        .unwrap_err();
    assert_eq!(
        e.to_string(),
        "observation is in frame `map`, expected `table`"
    );
    let g: ActionGoal = decode("goal", &fixture("action_goal_pick")).unwrap();
    let Command::Pick { arm, .. } = g.command else {
        panic!("pick")
    };
    let mut bad = arm.clone();
    bad.descend.clear();
    assert_eq!(bad.check(), Err("phase `descend` has no waypoints".into()));
    let mut bad = arm.clone();
    bad.retreat[0][3] = f64::NAN;
    assert_eq!(
        bad.check(),
        Err("phase `retreat` waypoint 0 is not finite".into())
    );
    let mut bad = arm;
    bad.joints.pop();
    assert!(bad.check().unwrap_err().contains("7 joint names"));
}

/// Both languages' keys come from one declaration: the Python bridges' `Keys` is the file
/// `python_keys` generates, byte for byte (regenerate with the fixture writer).
#[test]
fn the_python_keys_are_the_declaration() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../bridges/rearrange_bridges/keys.py");
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == protocol::keys::python_keys(),
        "{} is not what protocol/src/keys.rs declares: run \
         `cargo run -p protocol --example write_fixtures`",
        path.display()
    );
    // The declaration names real message kinds: every query's request and reply, and every
    // topic's message, is a type the codec round-trips in the fixtures above.
    let names: Vec<&str> = protocol::keys::endpoints()
        .iter()
        .flat_map(|e| match e.carries {
            protocol::keys::Carries::Query { request, reply } => vec![request, reply],
            protocol::keys::Carries::Topic { message } => vec![message],
            protocol::keys::Carries::Token => vec![],
        })
        .collect();
    assert!(
        names.contains(&"PlanRequest") && names.contains(&"GoalAck"),
        "{names:?}"
    );
    assert!(
        names
            .iter()
            .all(|n| n.chars().next().is_some_and(char::is_uppercase))
    );
}

/// The Python message types are generated from the messages' JSON Schema, which is the Rust
/// types' own: the checked-in schema is what the types export, byte for byte (regenerate with
/// the fixture writer, then `python3 scripts/gen-python-messages.py`; the bridges' tests
/// check `messages.py` against the schema).
#[test]
fn the_checked_in_schema_is_the_rust_types() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("schema/messages.json");
    let have = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        have == protocol::schema::document_text(),
        "{} is not what the Rust types export: run \
         `cargo run -p protocol --example write_fixtures`",
        path.display()
    );
    // The kinds are named as the codec and the Python `decode` name them.
    let doc = protocol::schema::document();
    for kind in [
        "action_goal",
        "plan_request",
        "operator_command",
        "status",
        "event",
    ] {
        assert!(doc["kinds"].get(kind).is_some(), "{kind}");
    }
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
    // Liveliness: followers use the pattern, each session declares its own instance key,
    // which the pattern matches.
    use protocol::keys::Keys;
    assert_eq!(k.robot_alive(), "rearrange/fetch-1/robot/alive/**");
    assert_eq!(k.operator_command(), "rearrange/fetch-1/executor/command");
    assert_eq!(k.status_view(), "rearrange/fetch-1/executor/view");
    let t = Keys::token(&k.robot_alive(), "a1b2");
    assert_eq!(t, "rearrange/fetch-1/robot/alive/a1b2");
    let pattern = zenoh::key_expr::KeyExpr::try_from(k.robot_alive()).unwrap();
    assert!(pattern.intersects(&zenoh::key_expr::KeyExpr::try_from(t).unwrap()));
    assert!(protocol::keys::Keys::new("a/b").is_err());
    assert!(protocol::keys::Keys::new("").is_err());
    assert!(protocol::keys::Keys::new("x*").is_err());
    // The typed endpoints are the same keys, carrying what the declaration says.
    let typed = k.typed();
    assert_eq!(typed.plan_request().key(), k.plan_request());
    assert_eq!(typed.plan_request().reply_name(), "PlanReply");
    assert_eq!(typed.status_view().key(), k.status_view());
    assert_eq!(typed.status().key(), k.status());
    assert_eq!(typed.robot_alive().key(), k.robot_alive());
    // One service's key of a `*` pattern: the name in the place of the `*`, which the
    // pattern then matches; a key without `*` has no members.
    use protocol::keys::Name;
    let a = Name::new("plan-a").unwrap();
    let one = typed.service_plan_request().one(&a).unwrap();
    assert_eq!(
        one.key(),
        "rearrange/fetch-1/planner/service/plan-a/request"
    );
    let pattern = zenoh::key_expr::KeyExpr::try_from(k.service_plan_request()).unwrap();
    assert!(pattern.intersects(&zenoh::key_expr::KeyExpr::try_from(one.key()).unwrap()));
    assert_eq!(
        typed.planner_load().one(&a).unwrap().key(),
        "rearrange/fetch-1/planner/load/plan-a"
    );
    assert!(typed.plan_request().one(&a).is_none());
    for bad in ["", "a/b", "*", "a*", "**"] {
        assert!(Name::new(bad).is_err(), "{bad}");
    }
    let declared: Vec<String> = protocol::keys::endpoints()
        .iter()
        .map(|e| format!("rearrange/fetch-1/{}", e.tail))
        .collect();
    assert_eq!(
        declared,
        k.all(),
        "the table and the methods are one declaration"
    );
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
        // Recovery handles an unknown reason as a controller failure, a known one as itself.
        let want = if known {
            reason.clone()
        } else {
            Failure::ControllerFailed
        };
        assert_eq!(reason.for_recovery(), want, "{name}");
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

/// The refusals both decoders make alike (`protocol/fixtures/refusals.json`, the words
/// written there by hand; `bridges/tests/test_fixtures.py` checks the same file): each
/// fixture with its one text replaced is refused, and the error says the case's reason.
#[test]
fn what_both_decoders_refuse_is_refused_here_in_the_same_words() {
    let path = dir(VERSION).join("../refusals.json");
    let doc: serde_json::Value = serde_json::from_slice(&std::fs::read(&path).unwrap()).unwrap();
    let cases = doc["cases"].as_array().unwrap();
    assert!(cases.len() >= 10);
    for c in cases {
        let name = c["fixture"].as_str().unwrap();
        let (old, new) = (
            c["replace"][0].as_str().unwrap(),
            c["replace"][1].as_str().unwrap(),
        );
        let text = String::from_utf8(fixture(name)).unwrap();
        assert!(text.contains(old), "{name} has no `{old}`");
        decode_as(name, text.as_bytes()).unwrap_or_else(|e| panic!("{name} as is: {e}"));
        let bad = text.replacen(old, new, 1);
        let e = decode_as(name, bad.as_bytes())
            .expect_err(&format!("{name} with `{new}` decoded"))
            .to_string();
        let reason = c["reason"].as_str().unwrap();
        assert!(
            e.contains(reason),
            "{name} with `{new}`: {e}, not `{reason}`"
        );
    }
}
