//! The task journal: what a restarted executor needs to finish the task a dead one was
//! running, without the operator submitting it again.
//!
//! Append-only JSON lines, one [`Record`] each, written and synced (`fdatasync`) at every
//! transition before the executor acts on it: the task when it starts, a checkpoint of the
//! status at every status change, the plan in use, the object in the gripper and where it
//! is meant to go, each robot command as it is sent and as it ends, and the task's end.
//! A crash can cut the last line short; [`Journal::open`] ignores a line that does not
//! parse at the end of the file (with a warning) and refuses a bad line anywhere else, since
//! that is not a crash but a damaged file.
//!
//! What is resumed ([`Resumable`]) is deliberately little: the task, its counters, and the
//! carried object. Everything else (where the objects are, where the robot is, what the
//! bridge is doing) is asked of the robot again, so a stale journal can never make the
//! executor act on a world that has changed.
//!
//! The file is bounded across tasks: when a task ends and the file is over `max_bytes`, it
//! is renamed to `<path>.1` (replacing an older one) and a new file is started.

use protocol::Xy;
use protocol::operator::{State, Task};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

/// One journal line's content.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "record", rename_all = "snake_case")]
pub enum Record {
    /// A task starts (`resumes` > 0: taken up again after a restart).
    TaskStarted { task: Task, resumes: u32 },
    /// The status after a transition.
    Checkpoint {
        state: State,
        done: usize,
        total: usize,
        replans: u32,
        faults_recovered: u32,
    },
    /// The plan now in use (planner frame and units, objects by index into `names`) and
    /// who made it.
    Plan {
        plan_id: u64,
        source: String,
        names: Vec<String>,
        plan: planner::Plan,
    },
    /// What the gripper holds by the executor's account, and its planned place.
    Carry {
        object: Option<String>,
        place: Option<Xy>,
    },
    /// A robot command is sent (`kind` navigate, pick or place).
    Command {
        kind: String,
        object: Option<String>,
    },
    /// The command ended.
    CommandEnded { ok: bool },
    /// The task ended.
    TaskEnded { task_id: String, state: State },
}

/// A journal line: the record with the wall-clock time it was written.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Line {
    /// Seconds since the Unix epoch.
    pub wall: f64,
    #[serde(flatten)]
    pub record: Record,
}

/// A task a dead executor left unfinished.
#[derive(Clone, Debug, PartialEq)]
pub struct Resumable {
    pub task: Task,
    /// Times it has been resumed before this one.
    pub resumes: u32,
    pub replans: u32,
    pub faults_recovered: u32,
    /// The object the gripper held at the last account, and its planned place.
    pub carry: Option<(String, Option<Xy>)>,
    /// The command that was in flight, if the journal says one was sent and never ended.
    pub in_flight: Option<String>,
}

/// The journal file, open for appending.
#[derive(Debug)]
pub struct Journal {
    path: PathBuf,
    file: File,
    max_bytes: u64,
    warned: bool,
}

/// What reading a journal found.
#[derive(Debug)]
pub struct Opened {
    pub journal: Journal,
    /// The task to take up again, if one was left running.
    pub unfinished: Option<Resumable>,
    /// Things worth telling the operator (a cut-short last line).
    pub warnings: Vec<String>,
}

impl Journal {
    /// Opens (creating it and its directory if needed) the journal at `path` and reads
    /// what a previous executor left in it.
    pub fn open(path: &Path, max_bytes: u64) -> Result<Opened, String> {
        let name = path.display().to_string();
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(|e| format!("journal {name}: {e}"))?;
        }
        let bytes = match std::fs::read(path) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => vec![],
            Err(e) => return Err(format!("journal {name}: {e}")),
        };
        let mut warnings = Vec::new();
        // A crash mid-write leaves the last line without its newline: nothing after it was
        // acted on, so it is cut off the file (the next line must start on a line of its
        // own).
        let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
        if whole < bytes.len() {
            warnings.push(format!(
                "journal {name}: ignored a cut-short last line ({} bytes)",
                bytes.len() - whole
            ));
            OpenOptions::new()
                .write(true)
                .open(path)
                .and_then(|f| f.set_len(whole as u64))
                .map_err(|e| format!("journal {name}: {e}"))?;
        }
        let lines = read_lines(&bytes[..whole], &name);
        let unfinished = match lines {
            Ok(lines) => unfinished(&lines),
            Err(e) => {
                // A bad whole line is damage, not a crash: keep the file for a post-mortem,
                // start a new one, resume nothing.
                let aside = PathBuf::from(format!("{}.damaged", path.display()));
                let _ = std::fs::rename(path, &aside);
                warnings.push(format!(
                    "{e}; moved it to {} and resumed nothing",
                    aside.display()
                ));
                None
            }
        };
        let file = OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(|e| format!("journal {name}: {e}"))?;
        Ok(Opened {
            journal: Self {
                path: path.to_path_buf(),
                file,
                max_bytes,
                warned: false,
            },
            unfinished,
            warnings,
        })
    }

    /// Appends `record` and syncs it to disk. A write failure is reported once on stderr and
    /// does not stop the robot: the journal is for the next executor, not for this one.
    pub fn write(&mut self, record: Record) {
        let line = Line {
            wall: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map_or(0.0, |d| d.as_secs_f64()),
            record,
        };
        let ended = matches!(line.record, Record::TaskEnded { .. });
        let mut text = serde_json::to_string(&line).unwrap_or_default();
        text.push('\n');
        let r = self
            .file
            .write_all(text.as_bytes())
            .and_then(|()| self.file.sync_data());
        if let Err(e) = r
            && !self.warned
        {
            eprintln!(
                "executor: cannot write the journal {}: {e}",
                self.path.display()
            );
            self.warned = true;
        }
        if ended {
            self.rotate_if_big();
        }
    }

    /// Between tasks: a file over `max_bytes` becomes `<path>.1` and a new one starts.
    fn rotate_if_big(&mut self) {
        let big = self
            .file
            .metadata()
            .map(|m| m.len() > self.max_bytes)
            .unwrap_or(false);
        if !big {
            return;
        }
        let old = rotated(&self.path, 1);
        let reopened = std::fs::rename(&self.path, &old).and_then(|()| {
            OpenOptions::new()
                .create(true)
                .append(true)
                .open(&self.path)
        });
        match reopened {
            Ok(f) => self.file = f,
            Err(e) => eprintln!(
                "executor: cannot rotate the journal {}: {e}",
                self.path.display()
            ),
        }
    }
}

/// `<path>.<k>`.
pub fn rotated(path: &Path, k: u32) -> PathBuf {
    let mut s = path.as_os_str().to_owned();
    s.push(format!(".{k}"));
    PathBuf::from(s)
}

fn read_lines(bytes: &[u8], name: &str) -> Result<Vec<Line>, String> {
    let mut lines = Vec::new();
    for (i, l) in bytes.split(|&b| b == b'\n').enumerate() {
        if l.iter().all(u8::is_ascii_whitespace) {
            continue;
        }
        let line = serde_json::from_slice::<Line>(l)
            .map_err(|e| format!("journal {name} line {}: {e}", i + 1))?;
        lines.push(line);
    }
    Ok(lines)
}

/// The last task started and never ended, with its latest counters and carry.
fn unfinished(lines: &[Line]) -> Option<Resumable> {
    let start = lines
        .iter()
        .rposition(|l| matches!(l.record, Record::TaskStarted { .. }))?;
    let Record::TaskStarted { task, resumes } = &lines[start].record else {
        return None;
    };
    let mut r = Resumable {
        task: task.clone(),
        resumes: *resumes,
        replans: 0,
        faults_recovered: 0,
        carry: None,
        in_flight: None,
    };
    for l in &lines[start + 1..] {
        match &l.record {
            Record::TaskEnded { task_id, .. } if *task_id == r.task.task_id => return None,
            // The terminal status goes out with this checkpoint, before `TaskEnded` is
            // written: an executor killed between the two finished the task.
            Record::Checkpoint { state, .. } if state.is_terminal() => return None,
            Record::Checkpoint {
                replans,
                faults_recovered,
                ..
            } => {
                r.replans = *replans;
                r.faults_recovered = *faults_recovered;
            }
            Record::Carry { object, place } => {
                r.carry = object.clone().map(|o| (o, *place));
            }
            Record::Command { kind, object } => {
                r.in_flight = Some(match object {
                    Some(o) => format!("{kind} {o}"),
                    None => kind.clone(),
                });
            }
            Record::CommandEnded { .. } => r.in_flight = None,
            _ => {}
        }
    }
    Some(r)
}

#[cfg(test)]
mod tests {
    use super::*;
    use protocol::operator::ObjectGoal;

    fn task(id: &str) -> Task {
        Task {
            task_id: id.into(),
            header: protocol::Header {
                frame_id: protocol::MAP_FRAME.into(),
                stamp: 1.5,
            },
            goals: vec![ObjectGoal {
                name: "cup".into(),
                position: [1.0, 0.5],
            }],
        }
    }

    fn dir() -> tempfile::TempDir {
        tempfile::tempdir().unwrap()
    }

    /// A journal at `p` whose first record starts task `t1`.
    fn started(p: &std::path::Path) -> Journal {
        let mut j = Journal::open(p, 1 << 20).unwrap().journal;
        j.write(Record::TaskStarted {
            task: task("t1"),
            resumes: 0,
        });
        j
    }

    #[test]
    fn an_unfinished_task_is_found_with_its_counters_carry_and_command() {
        let d = dir();
        let p = d.path().join("j.jsonl");
        let mut j = started(&p);
        j.write(Record::Checkpoint {
            state: State::Executing,
            done: 1,
            total: 3,
            replans: 2,
            faults_recovered: 1,
        });
        j.write(Record::Carry {
            object: Some("cup".into()),
            place: Some([1.0, 0.5]),
        });
        j.write(Record::Command {
            kind: "place".into(),
            object: Some("cup".into()),
        });
        drop(j);
        let o = Journal::open(&p, 1 << 20).unwrap();
        let r = o.unfinished.expect("unfinished");
        assert_eq!(r.task, task("t1"));
        assert_eq!((r.replans, r.faults_recovered, r.resumes), (2, 1, 0));
        assert_eq!(r.carry, Some(("cup".into(), Some([1.0, 0.5]))));
        assert_eq!(r.in_flight.as_deref(), Some("place cup"));
        assert!(o.warnings.is_empty());
    }

    #[test]
    fn an_ended_task_is_not_resumed() {
        let d = dir();
        let p = d.path().join("j.jsonl");
        let mut j = started(&p);
        j.write(Record::TaskEnded {
            task_id: "t1".into(),
            state: State::Succeeded,
        });
        drop(j);
        assert_eq!(Journal::open(&p, 1 << 20).unwrap().unfinished, None);
    }

    /// Killed after its terminal checkpoint and before `TaskEnded`: nothing to resume
    /// (a flake hunt caught a finished task resumed this way); one checkpoint short of
    /// the end, it is resumed.
    #[test]
    fn a_task_whose_terminal_checkpoint_is_journaled_is_not_resumed() {
        for (state, resumed) in [
            (State::Executing, true),
            (State::Succeeded, false),
            (State::Failed, false),
            (State::Aborted, false),
        ] {
            let d = dir();
            let p = d.path().join("j.jsonl");
            let mut j = started(&p);
            j.write(Record::Checkpoint {
                state,
                done: 3,
                total: 3,
                replans: 0,
                faults_recovered: 0,
            });
            drop(j);
            let o = Journal::open(&p, 1 << 20).unwrap();
            assert_eq!(o.unfinished.is_some(), resumed, "{state:?}");
        }
    }

    #[test]
    fn a_cut_short_last_line_is_cut_off_and_a_damaged_file_set_aside() {
        let d = dir();
        let p = d.path().join("j.jsonl");
        let j = started(&p);
        drop(j);
        let mut f = OpenOptions::new().append(true).open(&p).unwrap();
        f.write_all(br#"{"wall":1.0,"record":"carry","obj"#)
            .unwrap();
        drop(f);
        let o = Journal::open(&p, 1 << 20).unwrap();
        assert_eq!(o.unfinished.map(|r| r.task.task_id), Some("t1".into()));
        assert_eq!(o.warnings.len(), 1);
        assert!(o.warnings[0].contains("cut-short"), "{:?}", o.warnings);
        // Written after it, the next record is a line of its own and reads back.
        let mut j = o.journal;
        j.write(Record::CommandEnded { ok: true });
        drop(j);
        let o = Journal::open(&p, 1 << 20).unwrap();
        assert!(o.warnings.is_empty(), "{:?}", o.warnings);
        assert!(o.unfinished.is_some());
        drop(o);
        // A bad whole line is damage: set aside, nothing resumed, a fresh file.
        let text = std::fs::read_to_string(&p).unwrap();
        std::fs::write(&p, format!("{{not json}}\n{text}")).unwrap();
        let o = Journal::open(&p, 1 << 20).unwrap();
        assert_eq!(o.unfinished, None);
        assert!(o.warnings[0].contains("line 1"), "{:?}", o.warnings);
        assert!(d.path().join("j.jsonl.damaged").exists());
        assert_eq!(std::fs::metadata(&p).unwrap().len(), 0);
    }

    #[test]
    fn the_file_is_rotated_between_tasks_when_big() {
        let d = dir();
        let p = d.path().join("j.jsonl");
        let mut j = Journal::open(&p, 200).unwrap().journal;
        for k in 0..3 {
            j.write(Record::TaskStarted {
                task: task(&format!("t{k}")),
                resumes: 0,
            });
            j.write(Record::TaskEnded {
                task_id: format!("t{k}"),
                state: State::Succeeded,
            });
        }
        assert!(rotated(&p, 1).exists());
        assert!(!rotated(&p, 2).exists(), "one old file kept");
        let now = std::fs::metadata(&p).unwrap().len();
        assert!(now <= 200 + 400, "bounded: {now}");
        assert_eq!(Journal::open(&p, 200).unwrap().unfinished, None);
    }
}
