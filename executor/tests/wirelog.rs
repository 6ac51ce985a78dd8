//! The event log records messages in and out and turns back into the robot commands sent.

use executor::wirelog::{Dir, WireLog, read, robot_commands};
use protocol::robot::{ActionGoal, ArmMotion, Command, GripperGoal};
use protocol::{Header, VERSION, encode};
use robot_description::Pose2;

#[test]
fn a_log_turns_back_into_the_robot_commands() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wire.jsonl");
    let log = WireLog::open(&p, 1 << 20, 2).unwrap();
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

#[test]
fn a_log_is_appended_to_with_wall_stamps_and_rotated_by_size() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wire.jsonl");
    let line = |log: &WireLog, k: usize| {
        log.record(
            Dir::Out,
            "rearrange/fetch/executor/status",
            format!("{{\"k\":{k}}}").as_bytes(),
        )
    };
    // Two runs append to one file: the second does not truncate the first.
    for run in 0..2 {
        let log = WireLog::open(&p, 1 << 20, 2).unwrap();
        line(&log, run);
    }
    let e = read(&p).unwrap();
    assert_eq!(e.len(), 2);
    assert_eq!(e[0].msg["k"], 0);
    assert_eq!(e[1].msg["k"], 1);
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs_f64();
    for x in &e {
        let w = x.wall.expect("wall-clock stamp");
        assert!((now - w).abs() < 60.0, "{w} vs {now}");
    }
    // Past the size limit the file rotates, keeping two old ones.
    let log = WireLog::open(&p, 400, 2).unwrap();
    for k in 0..40 {
        line(&log, k);
    }
    drop(log);
    let one = executor::journal::rotated(&p, 1);
    let two = executor::journal::rotated(&p, 2);
    assert!(one.exists() && two.exists());
    assert!(!executor::journal::rotated(&p, 3).exists(), "only two kept");
    for f in [&p, &one, &two] {
        let n = std::fs::metadata(f).unwrap().len();
        assert!(n <= 400, "{} is {n} bytes", f.display());
        read(f).unwrap();
    }
    let last = read(&p).unwrap();
    assert_eq!(
        last.last().unwrap().msg["k"],
        39,
        "the newest lines are in the log itself"
    );
}
