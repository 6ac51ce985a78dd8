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

/// A flood cannot rotate a task's record away: refused queries are counted, one line per key
/// a second at most, with their bytes and the first one's hash, never the bytes themselves;
/// a payload over `FULL_MAX_BYTES` is kept as its size and hash; the task's submission,
/// written before the flood, is still in the log after it, and no count is lost.
#[test]
fn refused_and_oversized_payloads_are_counted_not_written() {
    use executor::wirelog::{FULL_MAX_BYTES, REFUSED_EVERY_S, fnv1a64};
    use protocol::query::{Refusal, Tap};
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("wire.jsonl");
    // Small enough that writing the flood's bytes would rotate the submission out.
    let log = WireLog::open(&p, 256 << 10, 1).unwrap();
    let submission = br#"{"v":2,"command_id":"op-1","command":{"kind":"pause"}}"#;
    log.incoming("rearrange/r/executor/command", submission);
    let t0 = std::time::Instant::now();
    let big = vec![b'x'; 900 << 10];
    log.refused("rearrange/r/executor/view", b"first", Refusal::TooLarge);
    for _ in 0..2000 {
        log.refused("rearrange/r/executor/view", &big, Refusal::RateLimited);
    }
    let took = t0.elapsed().as_secs_f64();
    let huge = vec![b' '; FULL_MAX_BYTES + 1];
    log.incoming("rearrange/r/executor/view", &huge);
    let entries = read(&p).unwrap();
    assert!(!dir.path().join("wire.jsonl.1").exists(), "nothing rotated");
    assert_eq!(entries[0].key, "rearrange/r/executor/command");
    assert_eq!(
        entries[0].msg["command_id"], "op-1",
        "the submission is kept"
    );
    let refused: Vec<_> = entries.iter().filter_map(|e| e.refused.clone()).collect();
    // The first refusal is written at once, then one line a second at most.
    assert!(!refused.is_empty());
    assert!(
        refused.len() as f64 <= 2.0 + took / REFUSED_EVERY_S,
        "{} lines in {took:.2} s",
        refused.len()
    );
    assert_eq!((refused[0].too_large, refused[0].rate_limited), (1, 0));
    assert_eq!(refused[0].first_fnv1a64, fnv1a64(b"first"));
    let omitted = entries
        .iter()
        .find_map(|e| e.omitted.clone())
        .expect("an omitted line");
    assert_eq!(omitted.bytes, (FULL_MAX_BYTES + 1) as u64);
    assert_eq!(omitted.fnv1a64, fnv1a64(&huge));
    assert!(
        std::fs::metadata(&p).unwrap().len() < 8192,
        "the flood wrote no bytes of its own"
    );
    // A second later the rest of the count is written with the next line: none is lost.
    std::thread::sleep(std::time::Duration::from_secs_f64(REFUSED_EVERY_S + 0.1));
    log.outgoing("rearrange/r/executor/status", br#"{"v":2}"#);
    let all: Vec<_> = read(&p)
        .unwrap()
        .into_iter()
        .filter_map(|e| e.refused)
        .collect();
    let sum = |f: fn(&executor::wirelog::Refused) -> u64| all.iter().map(f).sum::<u64>();
    assert_eq!(sum(|r| r.rate_limited), 2000);
    assert_eq!(sum(|r| r.too_large), 1);
    assert_eq!(sum(|r| r.bytes), 2000 * (900 << 10) + 5);
    assert!(all.iter().skip(1).all(|r| r.first_fnv1a64 == fnv1a64(&big)));
}

/// 64-bit FNV-1a, against its published test vectors.
#[test]
fn the_log_hash_is_fnv1a_64() {
    use executor::wirelog::fnv1a64;
    assert_eq!(fnv1a64(b""), "cbf29ce484222325");
    assert_eq!(fnv1a64(b"a"), "af63dc4c8601ec8c");
    assert_eq!(fnv1a64(b"foobar"), "85944171f73967e8");
}
