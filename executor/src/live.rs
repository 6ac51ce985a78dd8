//! The live view (#35): a WebSocket server speaking Foxglove's WebSocket protocol
//! (subprotocol `foxglove.websocket.v1`), streaming the channels of the task's recording
//! as the executor writes them, so Foxglove (Open connection > Foxglove WebSocket) shows a
//! run as it happens with the same panels as its MCAP.
//!
//! It is one more sink of the wire log ([`crate::wirelog::LineSink`]): each line becomes the
//! same records as in the MCAP ([`crate::recording::records`]), on channels advertised as
//! they first appear. The last message of each scene topic is kept and sent to a client as
//! it subscribes, so a viewer that joins mid-task sees the table and the goals.
//!
//! The executor never waits for a viewer: each client has a bounded queue, filled without
//! blocking from the wire log's writer; a client that does not keep up loses messages (they
//! are counted, and the count is on stderr when the client leaves), and a client that is
//! gone is dropped at the next message. Each client is served by a thread of its own.
//!
//! Off by default (`[live] listen`); on loopback unless `allow_remote`; never off loopback
//! under the secure profile, whose rules it cannot enforce (it has no access control of its
//! own): reach it there over SSH (`ssh -L 8765:localhost:8765 robot`). [`check_listen`]
//! holds that rule.

use crate::recording::{records, schema_for};
use crate::scene::{Scene, SceneConfig};
use crate::wirelog::{Entry, LineSink};
use std::collections::HashMap;
use std::io::ErrorKind;
use std::net::{SocketAddr, TcpListener, TcpStream};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError, sync_channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;
use tungstenite::handshake::server::{Request, Response};
use tungstenite::http::HeaderValue;
use tungstenite::{Message, WebSocket};

/// Foxglove's WebSocket subprotocol.
pub const SUBPROTOCOL: &str = "foxglove.websocket.v1";
/// Messages queued per client before new ones are dropped for it.
pub const CLIENT_QUEUE: usize = 4096;
/// How long a client's thread waits for the client before it looks at its queue again.
const POLL: Duration = Duration::from_millis(20);
/// How long a write to a client may wait before the client is taken as gone, and how long
/// a new connection has to finish its handshake.
const WRITE_TIMEOUT: Duration = Duration::from_secs(5);
/// Viewers served at once; a connection past them is closed at once.
pub const MAX_CLIENTS: usize = 16;

/// Why a live view cannot listen where it was asked to.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ListenError {
    #[error("live.listen `{0}` is not an address and port (e.g. 127.0.0.1:8765)")]
    NotAnAddress(String),
    #[error(
        "live.listen `{0}` is not a loopback address: the live view has no access control of \
         its own; set live.allow_remote = true to serve the network anyway"
    )]
    NotLoopback(String),
    #[error(
        "live.listen `{0}` is not a loopback address, and the executor runs under the secure \
         profile, whose access rules the live view cannot enforce: listen on loopback and \
         reach it over SSH (ssh -L 8765:localhost:8765 <robot>)"
    )]
    SecureProfile(String),
}

/// Where the live view may listen: `listen` on loopback, or anywhere with `allow_remote`
/// when the executor is not under the secure profile (`secure`).
pub fn check_listen(
    listen: &str,
    allow_remote: bool,
    secure: bool,
) -> Result<SocketAddr, ListenError> {
    let addr: SocketAddr = listen
        .parse()
        .map_err(|_| ListenError::NotAnAddress(listen.into()))?;
    if !addr.ip().is_loopback() {
        if secure {
            return Err(ListenError::SecureProfile(listen.into()));
        }
        if !allow_remote {
            return Err(ListenError::NotLoopback(listen.into()));
        }
    }
    Ok(addr)
}

/// What a client's thread is given to send.
#[derive(Clone, Debug)]
enum Out {
    /// A JSON control message (`advertise`).
    Text(String),
    /// A message on channel `channel`, received at `ts` (ns since the Unix epoch).
    Data {
        channel: u32,
        ts: u64,
        payload: Arc<str>,
    },
}

#[derive(Debug)]
struct Channel {
    id: u32,
    topic: String,
    schema_name: &'static str,
    schema: String,
}

impl Channel {
    fn advertised(&self) -> serde_json::Value {
        serde_json::json!({
            "id": self.id, "topic": self.topic, "encoding": "json",
            "schemaName": self.schema_name, "schema": self.schema,
            "schemaEncoding": "jsonschema",
        })
    }
}

/// The channels and the clients, shared by the sink and the clients' threads.
#[derive(Debug, Default)]
struct Hub {
    channels: Vec<Channel>,
    by_topic: HashMap<String, u32>,
    /// The last message of each scene topic, for clients that subscribe later.
    latched: HashMap<u32, (u64, Arc<str>)>,
    clients: Vec<(SyncSender<Out>, Arc<Mutex<u64>>)>,
}

impl Hub {
    fn send_all(&mut self, out: &Out) {
        self.clients
            .retain(|(tx, dropped)| match tx.try_send(out.clone()) {
                Ok(()) => true,
                Err(TrySendError::Full(_)) => {
                    *dropped.lock().unwrap_or_else(|p| p.into_inner()) += 1;
                    true
                }
                Err(TrySendError::Disconnected(_)) => false,
            });
    }

    fn channel(&mut self, topic: &str) -> Option<u32> {
        if let Some(id) = self.by_topic.get(topic) {
            return Some(*id);
        }
        let def = schema_for(topic).ok()?;
        let id = self.channels.len() as u32 + 1;
        let c = Channel {
            id,
            topic: topic.into(),
            schema_name: def.name,
            schema: def.text,
        };
        let ad = serde_json::json!({"op": "advertise", "channels": [c.advertised()]});
        self.channels.push(c);
        self.by_topic.insert(topic.into(), id);
        self.send_all(&Out::Text(ad.to_string()));
        Some(id)
    }

    fn publish(&mut self, topic: &str, ts: u64, json: &str) {
        let Some(channel) = self.channel(topic) else {
            return;
        };
        let payload: Arc<str> = json.into();
        if topic.starts_with("/scene/") {
            self.latched.insert(channel, (ts, payload.clone()));
        }
        self.send_all(&Out::Data {
            channel,
            ts,
            payload,
        });
    }
}

/// The live view's sink: give it to the wire log ([`crate::wirelog::WireLog::with_sink`]).
pub struct Live {
    hub: Arc<Mutex<Hub>>,
    scene: Scene,
    addr: SocketAddr,
}

impl std::fmt::Debug for Live {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Live")
            .field("addr", &self.addr)
            .finish_non_exhaustive()
    }
}

fn lock(hub: &Mutex<Hub>) -> std::sync::MutexGuard<'_, Hub> {
    hub.lock().unwrap_or_else(|p| p.into_inner())
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl Live {
    /// Listens on `addr` (checked by [`check_listen`] first) and serves every client that
    /// comes; the table is drawn at once.
    pub fn start(addr: SocketAddr, scene: SceneConfig) -> std::io::Result<Self> {
        let listener = TcpListener::bind(addr)?;
        let addr = listener.local_addr()?;
        let hub = Arc::new(Mutex::new(Hub::default()));
        let scene = Scene::new(scene);
        let (topic, json) = crate::recording::drawn(
            scene.table(crate::scene::Time::from_seconds(now_ns() as f64 / 1e9)),
        );
        lock(&hub).publish(&topic, now_ns(), &json);
        let accepting = hub.clone();
        let served = Arc::new(std::sync::atomic::AtomicUsize::new(0));
        std::thread::Builder::new()
            .name("live-accept".into())
            .spawn(move || {
                use std::sync::atomic::Ordering::SeqCst;
                for stream in listener.incoming().flatten() {
                    if served.fetch_add(1, SeqCst) >= MAX_CLIENTS {
                        served.fetch_sub(1, SeqCst);
                        continue; // dropped: closed
                    }
                    let (hub, served) = (accepting.clone(), served.clone());
                    let spawned = std::thread::Builder::new()
                        .name("live-client".into())
                        .spawn(move || {
                            serve(stream, &hub);
                            served.fetch_sub(1, SeqCst);
                        });
                    if spawned.is_err() {
                        eprintln!("executor: live view: cannot start a thread for a viewer");
                    }
                }
            })?;
        Ok(Self { hub, scene, addr })
    }

    /// Where it listens (the port chosen, for `:0`).
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

impl LineSink for Live {
    fn line(&mut self, e: &Entry, text: &str) {
        let ts = e.wall.map_or_else(now_ns, |w| (w.max(0.0) * 1e9) as u64);
        let recs = records(e, text, &mut self.scene);
        let mut hub = lock(&self.hub);
        for (topic, json) in recs {
            hub.publish(&topic, ts, &json);
        }
    }
}

/// One client, from its handshake to its leaving.
fn serve(stream: TcpStream, hub: &Mutex<Hub>) {
    let peer = stream.peer_addr().map_or("?".into(), |a| a.to_string());
    // A connection that never finishes its handshake does not hold its thread.
    if stream.set_read_timeout(Some(WRITE_TIMEOUT)).is_err() {
        return;
    }
    let handshake = tungstenite::accept_hdr(stream, |req: &Request, mut resp: Response| {
        let offered = req
            .headers()
            .get_all("Sec-WebSocket-Protocol")
            .iter()
            .filter_map(|v| v.to_str().ok())
            .any(|v| v.split(',').any(|p| p.trim() == SUBPROTOCOL));
        if offered {
            resp.headers_mut().insert(
                "Sec-WebSocket-Protocol",
                HeaderValue::from_static(SUBPROTOCOL),
            );
        }
        Ok(resp)
    });
    let Ok(mut ws) = handshake else { return };
    // A viewer that stops reading is dropped once a write has waited WRITE_TIMEOUT.
    let s = ws.get_ref();
    if s.set_read_timeout(Some(POLL)).is_err() || s.set_write_timeout(Some(WRITE_TIMEOUT)).is_err()
    {
        return;
    }
    let (tx, rx) = sync_channel(CLIENT_QUEUE);
    let dropped = Arc::new(Mutex::new(0u64));
    // Registered and told every channel so far under one lock: no advertisement is missed.
    let hello = {
        let mut h = lock(hub);
        h.clients.push((tx, dropped.clone()));
        let channels: Vec<_> = h.channels.iter().map(Channel::advertised).collect();
        [
            serde_json::json!({
                "op": "serverInfo", "name": "rearrange executor", "capabilities": [],
                "supportedEncodings": [], "metadata": {},
            }),
            serde_json::json!({"op": "advertise", "channels": channels}),
        ]
    };
    let mut ok = hello
        .iter()
        .all(|m| ws.send(Message::text(m.to_string())).is_ok());
    let mut subs: HashMap<u32, u32> = HashMap::new();
    while ok {
        ok = drain(&mut ws, &rx, &subs) && read(&mut ws, hub, &mut subs);
    }
    let lost = *dropped.lock().unwrap_or_else(|p| p.into_inner());
    if lost > 0 {
        eprintln!("executor: live viewer {peer} left; {lost} messages dropped for it");
    }
}

/// Sends what is queued; false once the client is gone.
fn drain(ws: &mut WebSocket<TcpStream>, rx: &Receiver<Out>, subs: &HashMap<u32, u32>) -> bool {
    let mut sent = false;
    while let Ok(out) = rx.try_recv() {
        let msg = match out {
            Out::Text(t) => Message::text(t),
            Out::Data {
                channel,
                ts,
                payload,
            } => match subs.get(&channel) {
                Some(sub) => Message::binary(frame(*sub, ts, &payload)),
                None => continue,
            },
        };
        if ws.write(msg).is_err() {
            return false;
        }
        sent = true;
    }
    !sent || ws.flush().is_ok()
}

/// Foxglove's message data frame: opcode 1, the subscription id, the time, the payload.
pub fn frame(subscription: u32, ts: u64, payload: &str) -> Vec<u8> {
    let mut b = Vec::with_capacity(13 + payload.len());
    b.push(1);
    b.extend_from_slice(&subscription.to_le_bytes());
    b.extend_from_slice(&ts.to_le_bytes());
    b.extend_from_slice(payload.as_bytes());
    b
}

/// Reads the client's requests for one poll; false once it is gone.
fn read(ws: &mut WebSocket<TcpStream>, hub: &Mutex<Hub>, subs: &mut HashMap<u32, u32>) -> bool {
    match ws.read() {
        Ok(Message::Text(t)) => {
            let reply = request(t.as_str(), hub, subs);
            reply.into_iter().all(|m| ws.write(m).is_ok()) && ws.flush().is_ok()
        }
        Ok(Message::Close(_)) => false,
        Ok(_) => true,
        Err(tungstenite::Error::Io(e))
            if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) =>
        {
            true
        }
        Err(_) => false,
    }
}

/// A client's `subscribe` or `unsubscribe` (anything else is answered with a warning), and
/// what it gets at once: the latched scene of each channel it subscribes to.
fn request(text: &str, hub: &Mutex<Hub>, subs: &mut HashMap<u32, u32>) -> Vec<Message> {
    let status = |message: String| {
        Message::text(
            serde_json::json!({"op": "status", "level": 1, "message": message}).to_string(),
        )
    };
    let Ok(v) = serde_json::from_str::<serde_json::Value>(text) else {
        return vec![status("not JSON".into())];
    };
    match v.get("op").and_then(|o| o.as_str()) {
        Some("subscribe") => {
            let mut out = vec![];
            let h = lock(hub);
            for s in v["subscriptions"].as_array().into_iter().flatten() {
                let (Some(id), Some(channel)) = (s["id"].as_u64(), s["channelId"].as_u64()) else {
                    out.push(status(format!("bad subscription {s}")));
                    continue;
                };
                let (Ok(id), Ok(channel)) = (u32::try_from(id), u32::try_from(channel)) else {
                    out.push(status(format!("bad subscription {s}")));
                    continue;
                };
                if !h.channels.iter().any(|c| c.id == channel) {
                    out.push(status(format!("no channel {channel}")));
                    continue;
                }
                subs.insert(channel, id);
                if let Some((ts, payload)) = h.latched.get(&channel) {
                    out.push(Message::binary(frame(id, *ts, payload)));
                }
            }
            out
        }
        Some("unsubscribe") => {
            let ids: Vec<u64> = v["subscriptionIds"]
                .as_array()
                .into_iter()
                .flatten()
                .filter_map(|x| x.as_u64())
                .collect();
            subs.retain(|_, sub| !ids.contains(&u64::from(*sub)));
            vec![]
        }
        other => vec![status(format!("unsupported op {other:?}"))],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_live_view_listens_on_loopback_unless_told_and_never_off_it_under_the_secure_profile() {
        assert!(check_listen("127.0.0.1:8765", false, true).is_ok());
        assert!(check_listen("[::1]:8765", false, false).is_ok());
        assert_eq!(
            check_listen("0.0.0.0:8765", false, false),
            Err(ListenError::NotLoopback("0.0.0.0:8765".into()))
        );
        assert!(check_listen("0.0.0.0:8765", true, false).is_ok());
        assert_eq!(
            check_listen("10.0.0.5:8765", true, true),
            Err(ListenError::SecureProfile("10.0.0.5:8765".into()))
        );
        assert_eq!(
            check_listen("localhost", false, false),
            Err(ListenError::NotAnAddress("localhost".into()))
        );
    }

    #[test]
    fn a_data_frame_is_opcode_subscription_time_payload() {
        let f = frame(7, 0x0102_0304_0506_0708, "{}");
        assert_eq!(f[0], 1);
        assert_eq!(&f[1..5], &7u32.to_le_bytes());
        assert_eq!(&f[5..13], &0x0102_0304_0506_0708u64.to_le_bytes());
        assert_eq!(&f[13..], b"{}");
    }
}
