//! The event log: every message in and out, timestamped, as JSON lines
//! `{"t": s, "dir": "in"|"out", "key": "...", "msg": {...}}`, for replay tests and
//! post-mortems. [`robot_commands`] turns a log back into the robot commands it sent.

use protocol::robot::{ActionGoal, Command};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::Path;
use std::sync::Mutex;
use std::time::Instant;

/// Which way a message went, seen from the process that logs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Dir {
    In,
    Out,
}

/// One line of the log.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Entry {
    pub t: f64,
    pub dir: Dir,
    pub key: String,
    /// The message as JSON; bytes that were not JSON are kept as a string.
    pub msg: serde_json::Value,
}

/// An append-only JSON-lines log; a disabled log records nothing.
#[derive(Debug)]
pub struct WireLog {
    out: Option<Mutex<BufWriter<File>>>,
    t0: Instant,
}

impl WireLog {
    pub fn disabled() -> Self {
        Self {
            out: None,
            t0: Instant::now(),
        }
    }

    pub fn create(path: &Path) -> std::io::Result<Self> {
        if let Some(dir) = path.parent() {
            std::fs::create_dir_all(dir)?;
        }
        Ok(Self {
            out: Some(Mutex::new(BufWriter::new(File::create(path)?))),
            t0: Instant::now(),
        })
    }

    pub fn record(&self, dir: Dir, key: &str, bytes: &[u8]) {
        let Some(out) = &self.out else { return };
        let msg = serde_json::from_slice(bytes)
            .unwrap_or_else(|_| serde_json::Value::String(String::from_utf8_lossy(bytes).into()));
        let e = Entry {
            t: self.t0.elapsed().as_secs_f64(),
            dir,
            key: key.into(),
            msg,
        };
        let mut w = out.lock().unwrap_or_else(|p| p.into_inner());
        // A log write failure must not stop the robot; it is reported once on stderr.
        if serde_json::to_writer(&mut *w, &e).is_err() || writeln!(w).is_err() || w.flush().is_err()
        {
            eprintln!("executor: cannot write the event log");
        }
    }
}

/// Reads a log.
pub fn read(path: &Path) -> Result<Vec<Entry>, String> {
    let f = File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    BufReader::new(f)
        .lines()
        .enumerate()
        .map(|(i, l)| {
            let l = l.map_err(|e| format!("{}: {e}", path.display()))?;
            serde_json::from_str(&l).map_err(|e| format!("{} line {}: {e}", path.display(), i + 1))
        })
        .collect()
}

/// The robot commands sent, in order: every outgoing `ActionGoal` in the log.
pub fn robot_commands(entries: &[Entry]) -> Vec<Command> {
    entries
        .iter()
        .filter(|e| e.dir == Dir::Out && e.key.ends_with("robot/action/goal"))
        .filter_map(|e| serde_json::from_value::<ActionGoal>(e.msg.clone()).ok())
        .map(|g| g.command)
        .collect()
}
