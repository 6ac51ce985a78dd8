//! Writes one JSON fixture per message of this protocol version to
//! `protocol/fixtures/v<VERSION>/` (run after changing a message; the fixtures are committed
//! and checked by the Rust and Python tests). Older versions' directories are kept as they
//! were written, for the tests that refuse them.
//!
//! It also writes the two files generated from the Rust declarations: the Python keys and the
//! messages' JSON Schema (`protocol/schema/messages.json`; then run
//! `python3 scripts/gen-python-messages.py` for the Python message types).
//!
//! `cargo run -p protocol --example write_fixtures`

use protocol::operator::*;
use protocol::planning::*;
use protocol::robot::*;
use protocol::{Header, VERSION, encode};
use rearrange_types::Pose2;
use rearrange_types::{Action, Instance, Plan, Point, Robot, RobotModel, Stats, Table};
use std::path::PathBuf;

/// Where the generated Python keys go, from this crate's directory.
const PYTHON_KEYS: &str = "../bridges/rearrange_bridges/keys.py";
/// Where the messages' JSON Schema goes, from this crate's directory.
const SCHEMA: &str = "schema/messages.json";

fn main() {
    // The Python bridges' keys, generated from the one declaration.
    let keys_py = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(PYTHON_KEYS);
    std::fs::write(&keys_py, protocol::keys::python_keys()).unwrap();
    let schema = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(SCHEMA);
    std::fs::create_dir_all(schema.parent().unwrap()).unwrap();
    std::fs::write(&schema, protocol::schema::document_text()).unwrap();
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(format!("fixtures/v{VERSION}"));
    // Stamps fixed, so the files do not change from one run to the next.
    let map = |stamp: f64| Header {
        frame_id: protocol::MAP_FRAME.into(),
        stamp,
    };
    let table = |stamp: f64| Header {
        frame_id: protocol::TABLE_FRAME.into(),
        stamp,
    };
    std::fs::create_dir_all(&dir).unwrap();
    let write = |name: &str, bytes: Vec<u8>| {
        let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        let text = serde_json::to_string_pretty(&v).unwrap() + "\n";
        std::fs::write(dir.join(format!("{name}.json")), text).unwrap();
    };
    let instance = Instance {
        table: Table {
            width: 1200.0,
            height: 800.0,
        },
        radius: 40.0,
        manipulation_cost: 1.0,
        robot: Robot {
            model: RobotModel::Mobile,
            start: Point::new(600.0, 0.0),
            reach: None,
            stop_cost: None,
        },
        start: vec![Point::new(100.0, 100.0), Point::new(300.0, 500.0)],
        goal: vec![Point::new(900.0, 600.0), Point::new(100.0, 100.0)],
    };
    let actions = vec![
        Action {
            pick_from: Some(Pose2::new(100.0, -80.0, 1.5)),
            ..Action::new(0, Point::new(100.0, 100.0), Point::new(900.0, 600.0))
        },
        Action::new(1, Point::new(300.0, 500.0), Point::new(100.0, 100.0)),
    ];
    let mut stats = Stats::new();
    stats.insert("seed".into(), 3.into());
    let plan = Plan {
        algorithm: "strap".into(),
        cost: 2904.5,
        actions: actions.clone(),
        stats,
    };
    write(
        "plan_request",
        encode(&PlanRequest {
            v: VERSION,
            request_id: "task-1/plan-2".into(),
            header: table(3.5),
            problem: instance,
            algorithm: "strap".into(),
            timeout_s: 2.0,
            iterations: None,
            seed: 3,
            warm_start: Some(plan.clone()),
        }),
    );
    write(
        "plan_reply_solved",
        encode(&PlanReply {
            v: VERSION,
            request_id: "task-1/plan-2".into(),
            header: table(5.5),
            result: PlanResult::Solved { plan },
        }),
    );
    write(
        "plan_reply_error",
        encode(&PlanReply {
            header: table(6.0),
            ..PlanReply::error(
                "task-1/plan-3",
                PlanErrorKind::InvalidProblem,
                "start object 2 overlaps start object 5",
            )
        }),
    );
    write(
        "plan_cancel",
        encode(&PlanCancel {
            v: VERSION,
            request_id: "task-1/plan-4".into(),
        }),
    );
    write(
        "plan_cancel_ack",
        encode(&PlanCancelAck {
            v: VERSION,
            request_id: "task-1/plan-4".into(),
            cancelled: true,
        }),
    );
    write(
        "planner_load",
        encode(&PlannerLoad {
            v: VERSION,
            seq: 12,
            service: "plan-a".into(),
            session: "6f2c9d41a0b3e857".into(),
            running: 2,
            waiting: 1,
            capacity: 2,
            period_s: LOAD_PERIOD_S,
        }),
    );
    write(
        "plan_update",
        encode(&PlanUpdate {
            v: VERSION,
            seq: 7,
            request_id: "task-1/plan-2".into(),
            header: table(4.0),
            cost: 2904.5,
            elapsed_s: 0.012,
            is_final: false,
            actions,
        }),
    );
    let pose = Pose2::new(1.6, -0.35, 1.25);
    write(
        "action_goal_navigate",
        encode(&ActionGoal {
            v: VERSION,
            goal_id: 11,
            task_id: "task-1".into(),
            header: map(7.0),
            deadline_s: 60.0,
            command: Command::Navigate { pose },
        }),
    );
    let q = [0.2, 0.1, -0.4, 0.0, 1.0, 0.0, 0.9, 0.0];
    let q2 = [0.2, 0.1, -0.3, 0.0, 1.1, 0.0, 0.8, 0.0];
    let q3 = [0.2, 0.1, -0.2, 0.0, 1.2, 0.0, 0.7, 0.0];
    // The Fetch's joints in the order every arm motion names them: the torso, then the arm
    // (the robot description's, written there once).
    let chain = robot_description::ChainConfig::fetch();
    let joints: Vec<String> = std::iter::once(chain.torso_joint)
        .chain(chain.arm_joints)
        .collect();
    let arm = |position: f64, max_effort: f64| ArmMotion {
        joints: joints.clone(),
        pregrasp: vec![q],
        descend: vec![q2, q3],
        gripper: GripperGoal {
            position,
            max_effort,
        },
        retreat: vec![q2, q],
    };
    write(
        "action_goal_pick",
        encode(&ActionGoal {
            v: VERSION,
            goal_id: 12,
            task_id: "task-1".into(),
            header: map(8.0),
            deadline_s: 30.0,
            command: Command::Pick {
                object: "cup".into(),
                position: [1.6, 0.1],
                yaw: 1.25,
                arm: arm(0.0, 60.0),
            },
        }),
    );
    write(
        "action_goal_place",
        encode(&ActionGoal {
            v: VERSION,
            goal_id: 13,
            task_id: "task-1".into(),
            header: map(9.0),
            deadline_s: 30.0,
            command: Command::Place {
                object: "cup".into(),
                position: [1.9, 0.3],
                yaw: 1.25,
                arm: arm(0.1, 60.0),
            },
        }),
    );
    write(
        "goal_ack",
        encode(&GoalAck {
            v: VERSION,
            goal_id: 12,
            accepted: false,
            reason: Some("already running goal 11".into()),
        }),
    );
    write(
        "cancel_request",
        encode(&CancelRequest {
            v: VERSION,
            goal_id: 12,
        }),
    );
    write(
        "cancel_ack",
        encode(&CancelAck {
            v: VERSION,
            goal_id: 12,
            cancelled: true,
        }),
    );
    write(
        "action_feedback",
        encode(&ActionFeedback {
            v: VERSION,
            seq: 40,
            goal_id: 11,
            header: map(7.5),
            phase: "navigating".into(),
            progress: 0.5,
            robot: pose,
        }),
    );
    write(
        "action_result_succeeded",
        encode(&ActionResult {
            v: VERSION,
            seq: 41,
            goal_id: 12,
            header: map(8.5),
            outcome: Outcome::Succeeded,
            robot: pose,
            holding: Some("cup".into()),
        }),
    );
    write(
        "action_result_failed",
        encode(&ActionResult {
            v: VERSION,
            seq: 42,
            goal_id: 12,
            header: map(8.75),
            outcome: Outcome::Failed {
                reason: Failure::GraspMissed,
                message: "gripper closed on nothing".into(),
            },
            robot: pose,
            holding: None,
        }),
    );
    write(
        "heartbeat",
        encode(&protocol::Heartbeat {
            v: VERSION,
            seq: 17,
            sender: "executor".into(),
            period_s: protocol::HEARTBEAT_PERIOD_S,
        }),
    );
    write(
        "robot_status_request",
        encode(&RobotStatusRequest {
            v: VERSION,
            request_id: "status-1".into(),
        }),
    );
    write(
        "robot_status",
        encode(&RobotStatus {
            v: VERSION,
            request_id: "status-1".into(),
            bridge: "mock-fetch 0.1.0".into(),
            goal: Some(GoalInFlight {
                goal_id: 13,
                task_id: "task-1".into(),
                kind: "place".into(),
                state: GoalState::Cancelling,
            }),
            holding: Some("cup".into()),
            emergency_stop: false,
            last_result: Some(ActionResult {
                v: VERSION,
                seq: 41,
                goal_id: 12,
                header: map(8.5),
                outcome: Outcome::Succeeded,
                robot: pose,
                holding: Some("cup".into()),
            }),
            clock_offset_s: Some(-0.012),
        }),
    );
    write("observe_request", encode(&ObserveRequest::new("obs-4")));
    write(
        "observe_request_looking",
        encode(&ObserveRequest {
            look_at: vec![[1.2, 0.3], [1.6, 0.5]],
            expect: vec![ObservedObject {
                name: "cup".into(),
                position: [1.6, 0.1],
            }],
            ..ObserveRequest::new("obs-5")
        }),
    );
    let objects = vec![
        ObservedObject {
            name: "cup".into(),
            position: [1.6, 0.1],
        },
        ObservedObject {
            name: "bowl".into(),
            position: [1.8, 0.5],
        },
    ];
    write(
        "observation",
        encode(&Observation {
            v: VERSION,
            request_id: "obs-4".into(),
            seq: 43,
            header: map(12.5),
            robot: pose,
            objects: objects.clone(),
            holding: None,
            unseen: None,
        }),
    );
    write(
        "observation_unseen",
        encode(&Observation {
            v: VERSION,
            request_id: "obs-5".into(),
            seq: 44,
            header: map(13.0),
            robot: pose,
            objects: objects[1..].to_vec(),
            holding: None,
            unseen: Some(vec![
                Unseen {
                    name: "cup".into(),
                    why: UnseenWhy::OutOfView,
                },
                Unseen {
                    name: "plate".into(),
                    why: UnseenWhy::NotThere,
                },
            ]),
        }),
    );
    write(
        "ground_truth_request",
        encode(&GroundTruthRequest { v: VERSION }),
    );
    write(
        "ground_truth",
        encode(&GroundTruth {
            v: VERSION,
            header: map(13.0),
            robot: pose,
            objects: objects.clone(),
            holding: None,
            faults: vec!["grasp_miss".into()],
        }),
    );
    let task = Task {
        task_id: "task-1".into(),
        header: map(0.5),
        goals: vec![ObjectGoal {
            name: "cup".into(),
            position: [1.9, 0.3],
        }],
    };
    write(
        "operator_submit",
        encode(&OperatorCommand {
            v: VERSION,
            command_id: "op-1".into(),
            command: OpCommand::Submit { task },
        }),
    );
    write(
        "operator_pause",
        encode(&OperatorCommand {
            v: VERSION,
            command_id: "op-2".into(),
            command: OpCommand::Pause,
        }),
    );
    write(
        "operator_stop",
        encode(&OperatorCommand {
            v: VERSION,
            command_id: "op-3".into(),
            command: OpCommand::Stop,
        }),
    );
    let status = Status {
        v: VERSION,
        seq: 9,
        header: map(10.0),
        task_id: Some("task-1".into()),
        state: State::Executing,
        current_action: Some(CurrentAction {
            plan_id: 2,
            index: 0,
            object: "cup".into(),
            pick: [1.6, 0.1],
            place: [1.9, 0.3],
        }),
        done: 0,
        total: 1,
        replans: 1,
        faults_recovered: 1,
        not_at_goal: vec![NotAtGoal {
            name: "cup".into(),
            position: Some([1.6, 0.1]),
            reason: "not yet moved".into(),
        }],
        message: "executing plan 2".into(),
        progress: Some(GoalProgress {
            goal_id: 12,
            kind: "pick".into(),
            phase: "descend".into(),
            fraction: 0.25,
            robot: pose,
        }),
        metrics: Some(Metrics {
            elapsed_s: 9.5,
            goals_sent: 4,
            goals_failed: 1,
            failed_by: [("pick.grasp_missed".to_string(), 1)].into(),
            plan_cost: Some(2904.5),
            first_plan_cost: Some(3010.0),
            executed_cost: Some(1450.25),
            plan_wait_s: Some(0.125),
            step_s: [
                ("observe".to_string(), 2.5),
                ("navigate".to_string(), 1.75),
                ("pick".to_string(), 3.0),
            ]
            .into(),
            base_walk_m: Some(1.5),
            counts: [("grasp.retry_turned_and_offset".to_string(), 1)].into(),
        }),
        planner: Some("fallback trlb".into()),
        plan: Some(PlanAhead {
            plan_id: 2,
            remaining_cost: 1454.25,
            actions: vec![PlannedAction {
                object: "cup".into(),
                pick: [1.6, 0.1],
                place: [1.9, 0.3],
            }],
        }),
        believed: Some(vec![
            ObjectAt {
                name: "cup".into(),
                position: [1.6, 0.1],
            },
            ObjectAt {
                name: "bowl".into(),
                position: [1.75, 0.45],
            },
        ]),
    };
    write(
        "operator_reply",
        encode(&OperatorReply {
            v: VERSION,
            command_id: "op-2".into(),
            accepted: true,
            reason: None,
            status: status.clone(),
        }),
    );
    write("status", encode(&status));
    write(
        "event",
        encode(&Event {
            v: VERSION,
            seq: 30,
            t: 4.25,
            header: map(4.25),
            task_id: Some("task-1".into()),
            step: EventStep::Pick,
            phase: EventPhase::Failed {
                reason: "grasp_missed".into(),
            },
            object: Some("cup".into()),
            detail: "attempt 1 of 3".into(),
            data: EventData {
                goal_id: Some(12),
                attempt: Some(1),
                position: Some([1.6, 0.1]),
                ..EventData::default()
            },
        }),
    );
    println!("fixtures written to {}", dir.display());
}
