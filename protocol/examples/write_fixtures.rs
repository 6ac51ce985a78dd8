//! Writes one JSON fixture per message to `protocol/fixtures/` (run after changing a
//! message; the fixtures are committed and round-tripped by the Rust and Python tests).
//!
//! `cargo run -p protocol --example write_fixtures`

use protocol::operator::*;
use protocol::planning::*;
use protocol::robot::*;
use protocol::{VERSION, encode};
use rearrange_types::Pose2;
use rearrange_types::{Action, Instance, Plan, Point, Robot, RobotModel, Stats, Table};
use std::path::PathBuf;

fn main() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures");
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
        },
        start: vec![Point::new(100.0, 100.0), Point::new(300.0, 500.0)],
        goal: vec![Point::new(900.0, 600.0), Point::new(100.0, 100.0)],
    };
    let actions = vec![
        Action {
            object: 0,
            pick: Point::new(100.0, 100.0),
            place: Point::new(900.0, 600.0),
        },
        Action {
            object: 1,
            pick: Point::new(300.0, 500.0),
            place: Point::new(100.0, 100.0),
        },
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
            problem: instance,
            algorithm: "strap".into(),
            timeout_s: 2.0,
            iterations: None,
            seed: 3,
        }),
    );
    write(
        "plan_reply_solved",
        encode(&PlanReply {
            v: VERSION,
            request_id: "task-1/plan-2".into(),
            result: PlanResult::Solved { plan },
        }),
    );
    write(
        "plan_reply_error",
        encode(&PlanReply::error(
            "task-1/plan-3",
            PlanErrorKind::InvalidProblem,
            "start object 2 overlaps start object 5",
        )),
    );
    write(
        "plan_update",
        encode(&PlanUpdate {
            v: VERSION,
            seq: 7,
            request_id: "task-1/plan-2".into(),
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
            command: Command::Navigate { pose },
        }),
    );
    let q = [0.2, 0.1, -0.4, 0.0, 1.0, 0.0, 0.9, 0.0];
    write(
        "action_goal_pick",
        encode(&ActionGoal {
            v: VERSION,
            goal_id: 12,
            task_id: "task-1".into(),
            command: Command::Pick {
                object: "cup".into(),
                position: [1.6, 0.1],
                yaw: 1.25,
                pregrasp: q,
                grasp: q,
            },
        }),
    );
    write(
        "action_goal_place",
        encode(&ActionGoal {
            v: VERSION,
            goal_id: 13,
            task_id: "task-1".into(),
            command: Command::Place {
                object: "cup".into(),
                position: [1.9, 0.3],
                yaw: 1.25,
                pregrasp: q,
                grasp: q,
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
                outcome: Outcome::Succeeded,
                robot: pose,
                holding: Some("cup".into()),
            }),
        }),
    );
    write(
        "observe_request",
        encode(&ObserveRequest {
            v: VERSION,
            request_id: "obs-4".into(),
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
            stamp: 12.5,
            robot: pose,
            objects: objects.clone(),
            holding: None,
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
            robot: pose,
            objects: objects.clone(),
            holding: None,
            faults: vec!["grasp_miss".into()],
        }),
    );
    let task = Task {
        task_id: "task-1".into(),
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
    let status = Status {
        v: VERSION,
        seq: 9,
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
            task_id: Some("task-1".into()),
            step: EventStep::Pick,
            phase: EventPhase::Failed {
                reason: "grasp_missed".into(),
            },
            object: Some("cup".into()),
            detail: "attempt 1 of 3".into(),
        }),
    );
    println!("fixtures written to {}", dir.display());
}
