//! The event log records messages in and out and turns back into the robot commands sent.

use executor::wirelog::{Dir, WireLog, read, robot_commands};
use protocol::robot::{ActionGoal, ArmMotion, Command, GripperGoal};
use protocol::{Header, VERSION, encode};
use robot_description::Pose2;

#[test]
fn a_log_turns_back_into_the_robot_commands() {
    let p = std::env::temp_dir().join(format!("wirelog-{}.jsonl", std::process::id()));
    let log = WireLog::create(&p).unwrap();
    let cmds = vec![
        Command::Navigate {
            pose: Pose2::new(0.5, -0.35, 1.0),
        },
        Command::Pick {
            object: "cup".into(),
            position: [0.5, 0.2],
            yaw: 0.3,
            arm: ArmMotion {
                joints: (0..8).map(|j| format!("j{j}")).collect(),
                pregrasp: vec![[0.1; 8]],
                descend: vec![[0.15; 8], [0.2; 8]],
                gripper: GripperGoal {
                    position: 0.0,
                    max_effort: 60.0,
                },
                retreat: vec![[0.15; 8], [0.1; 8]],
            },
        },
    ];
    for (i, c) in cmds.iter().enumerate() {
        let g = ActionGoal {
            v: VERSION,
            goal_id: i as u64 + 1,
            task_id: "t".into(),
            header: Header::map(),
            deadline_s: 60.0,
            command: c.clone(),
        };
        log.record(Dir::Out, "rearrange/fetch/robot/action/goal", &encode(&g));
        // Replies and other keys are logged too but are not commands.
        log.record(
            Dir::In,
            "rearrange/fetch/robot/action/goal",
            b"{\"v\":2,\"goal_id\":1,\"accepted\":true}",
        );
        log.record(Dir::Out, "rearrange/fetch/executor/status", b"{\"v\":2}");
    }
    log.record(Dir::In, "rearrange/fetch/robot/observe", b"not json");
    drop(log);
    let entries = read(&p).unwrap();
    assert_eq!(entries.len(), 7);
    assert!(
        entries.windows(2).all(|w| w[0].t <= w[1].t),
        "timestamps only grow"
    );
    assert_eq!(entries[6].msg, serde_json::Value::String("not json".into()));
    assert_eq!(robot_commands(&entries), cmds);
    std::fs::write(&p, "{\"t\": 1}\n").unwrap();
    let e = read(&p).unwrap_err();
    assert!(e.contains("line 1"), "{e}");
}
