//! The event log: every message in and out, timestamped, as JSON lines
//! `{"t": s, "wall": s, "dir": "in"|"out", "key": "...", "msg": {...}}`, for replay tests and
//! post-mortems. [`robot_commands`] turns a log back into the robot commands it sent.
//!
//! `t` is monotonic seconds since this process started (it restarts at 0 with a restarted
//! executor), `wall` the wall clock (seconds since the Unix epoch), so the lines of several
//! runs appended to one file can be put side by side with other machines' logs. The log is
//! appended to, never truncated; when it grows past its size limit it is renamed to
//! `<log>.1` (older ones shift to `.2`, ... up to the number kept) and a new file starts.

use protocol::robot::{ActionGoal, Command};
use serde::{Deserialize, Serialize};
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Write};
use std::path::{Path, PathBuf};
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
    /// Wall-clock seconds since the Unix epoch (absent in logs from before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall: Option<f64>,
    pub dir: Dir,
    pub key: String,
    /// The message as JSON; bytes that were not JSON are kept as a string.
    pub msg: serde_json::Value,
}

/// An append-only JSON-lines log; a disabled log records nothing.
#[derive(Debug)]
pub struct WireLog {
    out: Option<Mutex<Sink>>,
    t0: Instant,
}

#[derive(Debug)]
struct Sink {
    path: PathBuf,
    w: BufWriter<File>,
    written: u64,
    max_bytes: u64,
    keep: u32,
}

impl Sink {
    fn open(path: &Path, max_bytes: u64, keep: u32) -> std::io::Result<Self> {
        let f = OpenOptions::new().create(true).append(true).open(path)?;
        let written = f.metadata()?.len();
        let mut s = Self {
            path: path.to_path_buf(),
            w: BufWriter::new(f),
            written,
            max_bytes,
            keep,
        };
        if s.written >= s.max_bytes {
            s.rotate()?;
        }
        Ok(s)
    }

    /// `<log>.k` -> `<log>.k+1` for the kept ones, `<log>` -> `<log>.1`, a new `<log>`.
    fn rotate(&mut self) -> std::io::Result<()> {
        self.w.flush()?;
        if self.keep == 0 {
            std::fs::remove_file(&self.path)?;
        } else {
            for k in (1..self.keep).rev() {
                let from = crate::journal::rotated(&self.path, k);
                if from.exists() {
                    std::fs::rename(&from, crate::journal::rotated(&self.path, k + 1))?;
                }
            }
            std::fs::rename(&self.path, crate::journal::rotated(&self.path, 1))?;
        }
        let f = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.path)?;
        self.w = BufWriter::new(f);
        self.written = 0;
        Ok(())
    }

    fn line(&mut self, text: &str) -> std::io::Result<()> {
        if self.written > 0 && self.written + text.len() as u64 > self.max_bytes {
            self.rotate()?;
        }
        self.w.write_all(text.as_bytes())?;
        self.w.flush()?;
        self.written += text.len() as u64;
        Ok(())
    }
}

/// The query client and servers write to the wire log through this (`protocol::query`).
impl protocol::query::Tap for WireLog {
    fn incoming(&self, key: &str, bytes: &[u8]) {
        self.record(Dir::In, key, bytes);
    }
    fn outgoing(&self, key: &str, bytes: &[u8]) {
        self.record(Dir::Out, key, bytes);
    }
}

impl WireLog {
    pub fn disabled() -> Self {
        Self {
            out: None,
            t0: Instant::now(),
        }
    }

    /// Appends to the log at `path` (creating it), rotated past `max_bytes` keeping `keep`
    /// old files.
    pub fn open(path: &Path, max_bytes: u64, keep: u32) -> std::io::Result<Self> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        Ok(Self {
            out: Some(Mutex::new(Sink::open(path, max_bytes, keep)?)),
            t0: Instant::now(),
        })
    }

    pub fn record(&self, dir: Dir, key: &str, bytes: &[u8]) {
        let Some(out) = &self.out else { return };
        let msg = serde_json::from_slice(bytes)
            .unwrap_or_else(|_| serde_json::Value::String(String::from_utf8_lossy(bytes).into()));
        let e = Entry {
            t: self.t0.elapsed().as_secs_f64(),
            wall: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .ok()
                .map(|d| d.as_secs_f64()),
            dir,
            key: key.into(),
            msg,
        };
        let mut text = serde_json::to_string(&e).unwrap_or_default();
        text.push('\n');
        let mut w = out.lock().unwrap_or_else(|p| p.into_inner());
        // A log write failure must not stop the robot; it is reported on stderr.
        if let Err(err) = w.line(&text) {
            eprintln!("executor: cannot write the event log: {err}");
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
