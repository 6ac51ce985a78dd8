//! One MCAP file per task (#35), written from the wire log's lines as they are written
//! ([`crate::wirelog`]): the executor alone sees every query's payload, so its record is the
//! complete one. A file opens when the executor announces a task (its `task` event, started:
//! a new task or one resumed after a restart), taking the `submit` command and its reply that
//! came just before, and closes after the task's terminal status.
//!
//! Channels:
//! * `/wire/in/<key>` and `/wire/out/<key>`: every wire-log line of the task, verbatim (JSON,
//!   schema `rearrange.WireLogLine`), so the task's slice of the JSON-lines log is rebuilt
//!   exactly by joining them in file order with newlines (`tests/e2e` does so).
//! * `/events` and `/status`: the executor's events and status publications as Foxglove's
//!   well-known `foxglove.Log` (JSON): an event's step, phase, object and detail; a status's
//!   state, progress and message; failures at level ERROR.
//! * `/metrics`: the task's metrics (`protocol::operator::Metrics`: seconds by step kind,
//!   base walk, plan and executed cost, replans, rules fired...) from every status that
//!   carries them, as JSON (schema `rearrange.Metrics`), for plots over the task.
//! * `/scene/...` and `/tf`: the table, the goals, the objects as observed and as believed,
//!   the plan ahead, the base and the arm's target, as Foxglove's `foxglove.SceneUpdate` and
//!   `foxglove.FrameTransforms` ([`crate::scene`] says what each topic draws).
//!
//! Log time is the wall clock (what a viewer's timeline shows), publish time the wire log's
//! monotonic `t`, both in nanoseconds. The file is named by the task's start (UTC) and its id
//! made safe for a file name: `20261224T093000Z-task-1.mcap`. Chunks are flushed every
//! [`FLUSH_EVERY`] messages, so a killed executor leaves a file readable up to then.
//!
//! A write failure never stops the robot: it is reported on stderr once and the task's
//! recording stops.

use crate::scene::{
    Drawn, FrameTransforms, SCENE_TOPICS, Scene, SceneConfig, SceneUpdate, TF_TOPIC,
};
use crate::wirelog::{Dir, Entry, LineSink};
use mcap::records::MessageHeader;
use protocol::operator::State;
use serde::Deserialize;
use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

/// Messages between two chunk flushes.
pub const FLUSH_EVERY: u32 = 64;
/// Lines kept from a `submit` while waiting for its task to start.
const PENDING_MAX: usize = 16;

/// The JSON Schema of a wire-log line's channel.
const WIRE_SCHEMA: &str = r#"{"title":"rearrange.WireLogLine","type":"object","required":["t","dir","key","msg"],"properties":{"t":{"type":"number","description":"monotonic seconds since the executor started"},"wall":{"type":"number","description":"wall-clock seconds since the Unix epoch"},"dir":{"type":"string","enum":["in","out"]},"key":{"type":"string"},"msg":{"description":"the message as JSON (null when omitted or refused)"},"omitted":{"type":"object"},"refused":{"type":"object"}}}"#;

/// Foxglove's `foxglove.Log`, as its JSON Schema gives it.
const LOG_SCHEMA: &str = r#"{"title":"foxglove.Log","description":"A log message","type":"object","properties":{"timestamp":{"type":"object","title":"time","properties":{"sec":{"type":"integer","minimum":0},"nsec":{"type":"integer","minimum":0,"maximum":999999999}},"description":"Timestamp of log message"},"level":{"title":"foxglove.LogLevel","description":"Log level","oneOf":[{"title":"UNKNOWN","const":0},{"title":"DEBUG","const":1},{"title":"INFO","const":2},{"title":"WARNING","const":3},{"title":"ERROR","const":4},{"title":"FATAL","const":5}]},"message":{"type":"string","description":"Log message"},"name":{"type":"string","description":"Process or node name"},"file":{"type":"string","description":"Filename"},"line":{"type":"integer","minimum":0,"description":"Line number in the file"}}}"#;

/// The protocol's message schema (`protocol/schema/messages.json`, which protocol's tests
/// hold equal to the Rust types): the `/metrics` channel's schema is its `Metrics`.
const MESSAGES_SCHEMA: &str = include_str!("../../protocol/schema/messages.json");

/// The JSON Schema of the `/metrics` channel: the protocol's own `Metrics` definition
/// (self-contained), titled `rearrange.Metrics`.
fn metrics_schema() -> Result<String, String> {
    let doc: serde_json::Value =
        serde_json::from_str(MESSAGES_SCHEMA).map_err(|e| e.to_string())?;
    let mut m = doc["$defs"]["Metrics"].clone();
    let obj = m
        .as_object_mut()
        .ok_or("the protocol schema has no `Metrics`")?;
    obj.insert("title".into(), "rearrange.Metrics".into());
    Ok(m.to_string())
}

/// Foxglove's log levels used here.
const INFO: u8 = 2;
const ERROR: u8 = 4;

/// The recorder: at most one task's file open.
#[derive(Debug)]
pub struct Recorder {
    dir: PathBuf,
    scene: SceneConfig,
    open: Option<TaskFile>,
    /// Lines since the last `submit`, while no task is open.
    pending: Vec<(Entry, String)>,
}

struct TaskFile {
    task_id: String,
    path: PathBuf,
    w: mcap::Writer<BufWriter<File>>,
    /// Schema ids by name, and channel ids (with each channel's next sequence) by topic.
    schemas: HashMap<&'static str, u16>,
    channels: HashMap<String, (u16, u32)>,
    scene: Scene,
    written: u32,
}

impl std::fmt::Debug for TaskFile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TaskFile")
            .field("task_id", &self.task_id)
            .field("path", &self.path)
            .field("written", &self.written)
            .finish_non_exhaustive()
    }
}

/// A task id made safe for a file name: letters, digits, `.`, `_` and `-` kept, anything
/// else `_`, at most 64 characters, never empty nor starting with a dot.
pub fn file_safe(id: &str) -> String {
    let mut s: String = id
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-') {
                c
            } else {
                '_'
            }
        })
        .take(64)
        .collect();
    if s.is_empty() || s.starts_with('.') {
        s.insert(0, '_');
    }
    s
}

/// `20261224T093000Z` for wall-clock seconds `wall` (UTC).
pub fn utc_stamp(wall: f64) -> String {
    let secs = wall.max(0.0) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Civil date from days since 1970-01-01 (Howard Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}{m:02}{d:02}T{:02}{:02}{:02}Z",
        rem / 3600,
        rem % 3600 / 60,
        rem % 60
    )
}

fn ns(seconds: f64) -> u64 {
    (seconds.max(0.0) * 1e9).round() as u64
}

fn is_key(e: &Entry, tail: &str) -> bool {
    e.key.ends_with(tail)
}

/// The task a `submit` command line submits.
fn submitted(e: &Entry) -> Option<&str> {
    if e.dir != Dir::In || !is_key(e, "executor/command") {
        return None;
    }
    let c = e.msg.get("command")?;
    (c.get("kind")?.as_str()? == "submit")
        .then(|| c.get("task")?.get("task_id")?.as_str())
        .flatten()
}

/// The task an outgoing `task` event announces as started.
fn started(e: &Entry) -> Option<&str> {
    if e.dir != Dir::Out || !is_key(e, "executor/events") {
        return None;
    }
    let m = &e.msg;
    let starts =
        m.get("step")?.as_str()? == "task" && m.get("phase")?.get("phase")?.as_str()? == "started";
    starts.then(|| m.get("task_id")?.as_str()).flatten()
}

/// An outgoing status of task `id` in a terminal state.
fn ended(e: &Entry, id: &str) -> bool {
    e.dir == Dir::Out
        && is_key(e, "executor/status")
        && e.msg.get("task_id").and_then(|t| t.as_str()) == Some(id)
        && e.msg
            .get("state")
            .and_then(|s| State::deserialize(s).ok())
            .is_some_and(State::is_terminal)
}

impl Recorder {
    /// Records into `dir` (created now), drawing the scene with `scene`.
    pub fn new(dir: &Path, scene: SceneConfig) -> std::io::Result<Self> {
        std::fs::create_dir_all(dir)?;
        Ok(Self {
            dir: dir.to_path_buf(),
            scene,
            open: None,
            pending: Vec::new(),
        })
    }
}

impl LineSink for Recorder {
    /// One wire-log line (`text` without its newline) as it is written.
    fn line(&mut self, e: &Entry, text: &str) {
        if self.open.is_none() {
            if submitted(e).is_some() {
                self.pending = vec![(e.clone(), text.to_string())];
                return;
            }
            if let Some(id) = started(e) {
                let id = id.to_string();
                self.start(&id, e.wall.unwrap_or(0.0));
            } else {
                if !self.pending.is_empty() {
                    self.pending.push((e.clone(), text.to_string()));
                    if self.pending.len() > PENDING_MAX {
                        self.pending.clear();
                    }
                }
                return;
            }
        }
        self.write(e, text);
        if let Some(t) = &self.open
            && ended(e, &t.task_id)
        {
            self.close();
        }
    }
}

impl Recorder {
    /// Opens task `id`'s file and writes what came since its `submit` (nothing for a task
    /// resumed after a restart, or when the lines kept are another task's).
    fn start(&mut self, id: &str, wall: f64) {
        let name = format!("{}-{}.mcap", utc_stamp(wall), file_safe(id));
        let path = self.dir.join(name);
        match open_file(&path, id, self.scene, wall) {
            Ok(t) => self.open = Some(t),
            Err(e) => {
                eprintln!(
                    "executor: cannot record task `{}` to {}: {e}",
                    file_safe(id),
                    path.display()
                );
                self.pending.clear();
                return;
            }
        }
        let pending = std::mem::take(&mut self.pending);
        if pending.first().and_then(|(e, _)| submitted(e)) == Some(id) {
            for (e, text) in &pending {
                self.write(e, text);
            }
        }
    }

    fn write(&mut self, e: &Entry, text: &str) {
        let Some(t) = &mut self.open else { return };
        if let Err(err) = t.write(e, text) {
            eprintln!("executor: the recording {} stops: {err}", t.path.display());
            self.open = None;
        }
    }

    /// Finishes the open file, if any.
    pub fn close(&mut self) {
        if let Some(mut t) = self.open.take()
            && let Err(err) = t.w.finish()
        {
            eprintln!("executor: cannot finish {}: {err}", t.path.display());
        }
    }
}

impl Drop for Recorder {
    fn drop(&mut self) {
        self.close();
    }
}

/// A channel's schema: its name and its JSON Schema.
#[derive(Clone, Debug, PartialEq)]
pub struct SchemaDef {
    pub name: &'static str,
    pub text: String,
}

/// The topics every task's file declares when it opens (the `/wire/...` channels come as
/// their keys do).
pub const FIXED_TOPICS: [&str; 9] = [
    "/events",
    "/status",
    "/metrics",
    SCENE_TOPICS[0],
    SCENE_TOPICS[1],
    SCENE_TOPICS[2],
    SCENE_TOPICS[3],
    SCENE_TOPICS[4],
    TF_TOPIC,
];

/// The schema of `topic`'s channel, for the recording and the live view alike.
pub fn schema_for(topic: &str) -> Result<SchemaDef, String> {
    let def = |name: &'static str, text: String| Ok(SchemaDef { name, text });
    match topic {
        t if t.starts_with("/wire/") => def("rearrange.WireLogLine", WIRE_SCHEMA.into()),
        "/events" | "/status" => def("foxglove.Log", LOG_SCHEMA.into()),
        "/metrics" => def("rearrange.Metrics", metrics_schema()?),
        t if t.starts_with("/scene/") => def(
            "foxglove.SceneUpdate",
            crate::scene::schema::<SceneUpdate>("foxglove.SceneUpdate"),
        ),
        TF_TOPIC => def(
            "foxglove.FrameTransforms",
            crate::scene::schema::<FrameTransforms>("foxglove.FrameTransforms"),
        ),
        t => Err(format!("no channel `{t}`")),
    }
}

/// The wire-log line's own channel: `/wire/in/<key>` or `/wire/out/<key>`.
pub fn wire_topic(e: &Entry) -> String {
    let dir = match e.dir {
        Dir::In => "in",
        Dir::Out => "out",
    };
    format!("/wire/{dir}/{}", e.key)
}

/// Every message of the record wire line `e` (`text`, as written) makes, topic and JSON, in
/// the order they are written: the line itself, then its log, metrics and what it draws.
pub fn records(e: &Entry, text: &str, scene: &mut Scene) -> Vec<(String, String)> {
    let mut out = vec![(wire_topic(e), text.to_string())];
    if let Some((topic, log)) = as_log(e) {
        out.push((topic.into(), log.to_string()));
    }
    if e.dir == Dir::Out
        && is_key(e, "executor/status")
        && let Some(m) = e.msg.get("metrics").filter(|m| m.is_object())
    {
        out.push(("/metrics".into(), m.to_string()));
    }
    out.extend(scene.draw(e).into_iter().map(drawn));
    out
}

/// A drawn message as its topic and JSON.
pub fn drawn(d: Drawn) -> (String, String) {
    let (topic, json) = match &d {
        Drawn::Scene(topic, u) => (*topic, serde_json::to_string(u)),
        Drawn::Transforms(t) => (TF_TOPIC, serde_json::to_string(t)),
    };
    // The scene's types serialise to JSON without fail (numbers, strings, lists).
    (topic.into(), json.unwrap_or_default())
}

fn open_file(
    path: &Path,
    task_id: &str,
    scene: SceneConfig,
    wall: f64,
) -> Result<TaskFile, String> {
    let f = File::create(path).map_err(|e| e.to_string())?;
    let w = mcap::Writer::new(BufWriter::new(f)).map_err(|e| e.to_string())?;
    let mut t = TaskFile {
        task_id: task_id.to_string(),
        path: path.to_path_buf(),
        w,
        schemas: HashMap::new(),
        channels: HashMap::new(),
        written: 0,
        scene: Scene::new(scene),
    };
    for topic in FIXED_TOPICS {
        t.channel(topic, &BTreeMap::new())?;
    }
    let mut meta = BTreeMap::new();
    meta.insert("task_id".to_string(), task_id.to_string());
    t.w.write_metadata(&mcap::records::Metadata {
        name: "task".into(),
        metadata: meta,
    })
    .map_err(|e| e.to_string())?;
    let (topic, json) = drawn(t.scene.table(crate::scene::Time::from_seconds(wall)));
    t.put(&topic, &json, ns(wall), 0)
        .map_err(|e| e.to_string())?;
    Ok(t)
}

impl TaskFile {
    /// `topic`'s channel id, declared (with its schema, once per file) on first use.
    fn channel(&mut self, topic: &str, meta: &BTreeMap<String, String>) -> Result<u16, String> {
        if let Some((c, _)) = self.channels.get(topic) {
            return Ok(*c);
        }
        let def = schema_for(topic)?;
        let err = |e: mcap::McapError| e.to_string();
        let schema = match self.schemas.get(def.name) {
            Some(s) => *s,
            None => {
                let s = self
                    .w
                    .add_schema(def.name, "jsonschema", def.text.as_bytes())
                    .map_err(err)?;
                self.schemas.insert(def.name, s);
                s
            }
        };
        let c = self
            .w
            .add_channel(schema, topic, "json", meta)
            .map_err(err)?;
        self.channels.insert(topic.to_string(), (c, 0));
        Ok(c)
    }

    /// One message on `topic`, sequenced per channel.
    fn put(
        &mut self,
        topic: &str,
        json: &str,
        log_time: u64,
        publish_time: u64,
    ) -> Result<(), mcap::McapError> {
        let Some((channel, seq)) = self.channels.get_mut(topic) else {
            return Err(mcap::McapError::Io(std::io::Error::other(format!(
                "no channel `{topic}`"
            ))));
        };
        let header = MessageHeader {
            channel_id: *channel,
            sequence: *seq,
            log_time,
            publish_time,
        };
        *seq += 1;
        self.w.write_to_known_channel(&header, json.as_bytes())
    }

    fn write(&mut self, e: &Entry, text: &str) -> Result<(), mcap::McapError> {
        let (log_time, publish_time) = (ns(e.wall.unwrap_or(e.t)), ns(e.t));
        for (topic, json) in records(e, text, &mut self.scene) {
            if !self.channels.contains_key(&topic) {
                let mut meta = BTreeMap::new();
                meta.insert("key".to_string(), e.key.clone());
                self.channel(&topic, &meta)
                    .map_err(|m| mcap::McapError::Io(std::io::Error::other(m)))?;
            }
            self.put(&topic, &json, log_time, publish_time)?;
        }
        self.written += 1;
        if self.written.is_multiple_of(FLUSH_EVERY) {
            self.w.flush()?;
        }
        Ok(())
    }
}

/// An outgoing event or status as a `foxglove.Log`, with its topic.
fn as_log(e: &Entry) -> Option<(&'static str, serde_json::Value)> {
    if e.dir != Dir::Out {
        return None;
    }
    let m = &e.msg;
    fn s(v: Option<&serde_json::Value>) -> &str {
        v.and_then(|v| v.as_str()).unwrap_or("")
    }
    let (topic, level, message) = if is_key(e, "executor/events") {
        let phase = m.get("phase");
        let (word, level) = match s(phase.and_then(|p| p.get("phase"))) {
            "failed" => (
                format!("failed ({})", s(phase.and_then(|p| p.get("reason")))),
                ERROR,
            ),
            p => (p.to_string(), INFO),
        };
        let object = s(m.get("object"));
        let object = if object.is_empty() {
            String::new()
        } else {
            format!(" `{object}`")
        };
        (
            "/events",
            level,
            format!(
                "{} {word}{object}: {}",
                s(m.get("step")),
                s(m.get("detail"))
            ),
        )
    } else if is_key(e, "executor/status") {
        let state = s(m.get("state"));
        let level = if matches!(state, "failed" | "aborted") {
            ERROR
        } else {
            INFO
        };
        (
            "/status",
            level,
            format!(
                "{state}, {} of {} done: {}",
                m.get("done").and_then(|v| v.as_u64()).unwrap_or(0),
                m.get("total").and_then(|v| v.as_u64()).unwrap_or(0),
                s(m.get("message"))
            ),
        )
    } else {
        return None;
    };
    let wall = e.wall.unwrap_or(e.t).max(0.0);
    Some((
        topic,
        serde_json::json!({
            "timestamp": {"sec": wall.floor() as u64, "nsec": ((wall.fract()) * 1e9) as u64},
            "level": level,
            "message": message,
            "name": "executor",
            "file": "",
            "line": 0,
        }),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_metrics_channel_s_schema_is_the_protocol_s_metrics() {
        let schema: serde_json::Value =
            serde_json::from_str(&metrics_schema().expect("a schema")).expect("json");
        assert_eq!(schema["title"], "rearrange.Metrics");
        let props = schema["properties"].as_object().expect("properties");
        // Every field a status's metrics carry is described.
        let m = serde_json::to_value(protocol::operator::Metrics {
            plan_cost: Some(1.0),
            first_plan_cost: Some(1.0),
            executed_cost: Some(1.0),
            plan_wait_s: Some(1.0),
            step_s: [("navigate".to_string(), 1.0)].into(),
            base_walk_m: Some(1.0),
            counts: [("grasp.turned".to_string(), 1)].into(),
            ..Default::default()
        })
        .expect("json");
        for k in m.as_object().expect("object").keys() {
            assert!(props.contains_key(k), "{k} is not in the schema");
        }
    }

    #[test]
    fn task_ids_become_safe_file_names() {
        assert_eq!(file_safe("task-1"), "task-1");
        assert_eq!(file_safe("../../etc/passwd"), "_.._.._etc_passwd");
        assert_eq!(file_safe(".hidden"), "_.hidden");
        assert_eq!(file_safe(""), "_");
        assert_eq!(file_safe("a\nb\u{1b}[31m"), "a_b__31m");
        assert_eq!(file_safe(&"x".repeat(300)).len(), 64);
    }

    #[test]
    fn stamps_are_utc_calendar_times() {
        assert_eq!(utc_stamp(0.0), "19700101T000000Z");
        // 2026-12-24 09:22:07 UTC.
        assert_eq!(utc_stamp(1_798_104_127.9), "20261224T092207Z");
        // A leap day.
        assert_eq!(utc_stamp(951_782_400.0), "20000229T000000Z");
    }
}
