//! The event log: every message in and out, timestamped, as JSON lines
//! `{"t": s, "wall": s, "dir": "in"|"out", "key": "...", "msg": {...}}`, for replay tests and
//! post-mortems. [`robot_commands`] turns a log back into the robot commands it sent.
//!
//! `t` is monotonic seconds since this process started (it restarts at 0 with a restarted
//! executor), `wall` the wall clock (seconds since the Unix epoch), so the lines of several
//! runs appended to one file can be put side by side with other machines' logs. The log is
//! appended to, never truncated; when it grows past its size limit it is renamed to
//! `<log>.1` (older ones shift to `.2`, ... up to the number kept) and a new file starts.
//!
//! What a flood could push through it is kept small, so that it cannot rotate a task's
//! record away: a payload over [`FULL_MAX_BYTES`] is written as its size and hash only
//! (`omitted`, `msg` null), and queries refused before they were read (too large, past the
//! rate limit: `protocol::query::Tap::refused`) are counted per key, one `refused` line at
//! most every [`REFUSED_EVERY_S`] per key, the count since the last one with the bytes and
//! the hash of the first. The hash is 64-bit FNV-1a of the bytes, as hex: enough to tell two
//! payloads apart, not a digest anyone should trust.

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
    /// The message as JSON; bytes that were not JSON are kept as a string; null when
    /// `omitted` or `refused` says why not.
    #[serde(default)]
    pub msg: serde_json::Value,
    /// A payload over [`FULL_MAX_BYTES`]: its size and hash instead of it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub omitted: Option<Omitted>,
    /// Queries on `key` refused before they were read, since the key's last such line.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub refused: Option<Refused>,
}

/// Payloads written as their size and hash (module docs).
pub const FULL_MAX_BYTES: usize = 64 << 10;

/// At most one `refused` line per key this often (s).
pub const REFUSED_EVERY_S: f64 = 1.0;

/// A payload kept as its size and hash.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Omitted {
    pub bytes: u64,
    pub fnv1a64: String,
}

/// Refusals counted on one key.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Refused {
    pub too_large: u64,
    pub rate_limited: u64,
    /// The refused payloads' bytes, all together.
    pub bytes: u64,
    /// The hash of the first of them.
    pub first_fnv1a64: String,
}

/// 64-bit FNV-1a of `bytes`, as 16 hex digits.
pub fn fnv1a64(bytes: &[u8]) -> String {
    let h = bytes.iter().fold(0xcbf2_9ce4_8422_2325_u64, |h, &b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    });
    format!("{h:016x}")
}

/// An append-only JSON-lines log; a disabled log records nothing.
#[derive(Debug)]
pub struct WireLog {
    out: Option<Mutex<Sink>>,
    t0: Instant,
    /// Per key: refusals not written yet, and when its last `refused` line was.
    refusals: Mutex<std::collections::HashMap<String, (Refused, Option<f64>)>>,
    /// Where the same lines also go, in this order (the executor's MCAP recording,
    /// `crate::recording`; its live view, `crate::live`).
    sinks: Mutex<Vec<Box<dyn LineSink>>>,
    has_sinks: bool,
}

/// Takes each line as the log writes it (`text` without its newline), in the log's order.
pub trait LineSink: Send + std::fmt::Debug {
    fn line(&mut self, e: &Entry, text: &str);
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
    fn refused(&self, key: &str, bytes: &[u8], why: protocol::query::Refusal) {
        if self.out.is_none() && !self.has_sinks {
            return;
        }
        {
            let mut all = self.refusals.lock().unwrap_or_else(|p| p.into_inner());
            let (r, _) = all.entry(key.to_string()).or_default();
            match why {
                protocol::query::Refusal::TooLarge => r.too_large += 1,
                protocol::query::Refusal::RateLimited => r.rate_limited += 1,
            }
            r.bytes += bytes.len() as u64;
            if r.first_fnv1a64.is_empty() {
                // One hash per line, not per payload: a flood is not made to hash it all.
                r.first_fnv1a64 = fnv1a64(bytes);
            }
        }
        // Written at once on a key's first refusal, then with the rest (`flush_refusals`).
        self.flush_refusals();
    }
}

impl WireLog {
    pub fn disabled() -> Self {
        Self {
            out: None,
            t0: Instant::now(),
            refusals: Mutex::default(),
            sinks: Mutex::default(),
            has_sinks: false,
        }
    }

    /// Also gives every line to `sink`, in this log's order (even when this log itself is
    /// disabled), after the sinks given before it: the executor's MCAP recording, its live
    /// view.
    pub fn with_sink(mut self, sink: Box<dyn LineSink>) -> Self {
        self.sinks
            .get_mut()
            .unwrap_or_else(|p| p.into_inner())
            .push(sink);
        self.has_sinks = true;
        self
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
            refusals: Mutex::default(),
            sinks: Mutex::default(),
            has_sinks: false,
        })
    }

    /// Writes one message (module docs: a payload over [`FULL_MAX_BYTES`] as its size and
    /// hash).
    pub fn record(&self, dir: Dir, key: &str, bytes: &[u8]) {
        if self.out.is_none() && !self.has_sinks {
            return;
        }
        self.flush_refusals();
        if bytes.len() > FULL_MAX_BYTES {
            let omitted = Omitted {
                bytes: bytes.len() as u64,
                fnv1a64: fnv1a64(bytes),
            };
            return self.write(dir, key, serde_json::Value::Null, Some(omitted), None);
        }
        let msg = serde_json::from_slice(bytes)
            .unwrap_or_else(|_| serde_json::Value::String(String::from_utf8_lossy(bytes).into()));
        self.write(dir, key, msg, None, None);
    }

    /// Writes the refusals counted since a key's last `refused` line once that line is
    /// [`REFUSED_EVERY_S`] old: a flood's last count is written soon after it ends.
    fn flush_refusals(&self) {
        let now = self.t0.elapsed().as_secs_f64();
        let due: Vec<(String, Refused)> = {
            let mut all = self.refusals.lock().unwrap_or_else(|p| p.into_inner());
            all.iter_mut()
                .filter(|(_, (r, last))| {
                    r.too_large + r.rate_limited > 0
                        && last.is_none_or(|t| now - t >= REFUSED_EVERY_S)
                })
                .map(|(k, (r, last))| {
                    *last = Some(now);
                    (k.clone(), std::mem::take(r))
                })
                .collect()
        };
        for (key, r) in due {
            self.write(Dir::In, &key, serde_json::Value::Null, None, Some(r));
        }
    }

    fn write(
        &self,
        dir: Dir,
        key: &str,
        msg: serde_json::Value,
        omitted: Option<Omitted>,
        refused: Option<Refused>,
    ) {
        let e = Entry {
            t: self.t0.elapsed().as_secs_f64(),
            wall: std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .ok()
                .map(|d| d.as_secs_f64()),
            dir,
            key: key.into(),
            msg,
            omitted,
            refused,
        };
        let mut text = serde_json::to_string(&e).unwrap_or_default();
        // The sinks' lock is held while the log writes too, so all have the lines in one
        // order (the recording rebuilds its slice of the log exactly).
        let mut sinks = self.sinks.lock().unwrap_or_else(|p| p.into_inner());
        for s in sinks.iter_mut() {
            s.line(&e, &text);
        }
        let Some(out) = &self.out else { return };
        text.push('\n');
        let mut w = out.lock().unwrap_or_else(|p| p.into_inner());
        // A log write failure must not stop the robot; it is reported on stderr.
        if let Err(err) = w.line(&text) {
            eprintln!("executor: cannot write the event log: {err}");
        }
        drop(w);
        drop(sinks);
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
