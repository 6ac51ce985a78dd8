//! The live view over a real socket (`executor::live`): a client speaking Foxglove's
//! WebSocket protocol is told the server and its channels, gets the scene it missed when it
//! subscribes, then each new channel's advertisement and the messages of the channels it
//! subscribed to, framed as the protocol says, and nothing of the others. Every wait is
//! bounded by the client socket's read timeout.

use executor::live::{Live, SUBPROTOCOL};
use executor::recording::records;
use executor::scene::{Scene, SceneConfig};
use executor::wirelog::{Entry, LineSink};
use rearrange_types::Pose2;
use robot_description::TableGeometry;
use serde_json::{Value, json};
use std::net::TcpStream;
use std::time::{Duration, Instant};
use tungstenite::client::IntoClientRequest;
use tungstenite::{Message, WebSocket};

fn scene() -> SceneConfig {
    SceneConfig {
        table: TableGeometry {
            corner: Pose2::new(0.0, 0.0, 0.0),
            width: 1.2,
            depth: 0.8,
            height: 0.72,
        },
        radius: 0.04,
        height: 0.06,
    }
}

fn line(v: Value) -> (Entry, String) {
    let text = v.to_string();
    (serde_json::from_str(&text).unwrap(), text)
}

fn submit() -> (Entry, String) {
    line(json!({"t": 1.0, "wall": 1_798_000_000.5, "dir": "in",
        "key": "rearrange/r/executor/command",
        "msg": {"v": 2, "command_id": "c1", "command": {"kind": "submit", "task": {
            "task_id": "t1", "header": {"frame_id": "map", "stamp": 0.0},
            "goals": [{"name": "cup", "position": [0.3, 0.2]},
                      {"name": "bowl", "position": [0.9, 0.5]}]}}}}))
}

fn status(seq: u64, state: &str) -> (Entry, String) {
    line(
        json!({"t": 2.0 + seq as f64, "wall": 1_798_000_001.0 + seq as f64, "dir": "out",
        "key": "rearrange/r/executor/status",
        "msg": {"v": 2, "seq": seq, "header": {"frame_id": "map", "stamp": 2.0},
            "task_id": "t1", "state": state, "current_action": null, "done": 0, "total": 2,
            "replans": 0, "faults_recovered": 0, "not_at_goal": [], "message": "m"}}),
    )
}

struct Client(WebSocket<TcpStream>);

impl Client {
    fn connect(live: &Live) -> Self {
        Self::try_connect(live).expect("the handshake")
    }

    /// The handshake offering Foxglove's subprotocol, which the server must take.
    fn try_connect(live: &Live) -> Option<Self> {
        let stream = TcpStream::connect(live.addr()).unwrap();
        stream
            .set_read_timeout(Some(Duration::from_secs(5)))
            .unwrap();
        let mut req = format!("ws://{}", live.addr())
            .into_client_request()
            .unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", SUBPROTOCOL.parse().unwrap());
        let (ws, resp) = tungstenite::client(req, stream).ok()?;
        assert_eq!(resp.headers()["Sec-WebSocket-Protocol"], SUBPROTOCOL);
        Some(Self(ws))
    }

    fn next(&mut self) -> Message {
        let deadline = Instant::now() + Duration::from_secs(10);
        loop {
            assert!(Instant::now() < deadline, "nothing from the server");
            let m = self.0.read().expect("a message within the read timeout");
            if matches!(m, Message::Text(_) | Message::Binary(_)) {
                return m;
            }
        }
    }

    fn text(&mut self) -> Value {
        match self.next() {
            Message::Text(t) => serde_json::from_str(t.as_str()).unwrap(),
            m => panic!("expected text, got {m:?}"),
        }
    }

    /// A data frame: (subscription id, time, payload).
    fn data(&mut self) -> (u32, u64, Value) {
        match self.next() {
            Message::Binary(b) => {
                assert_eq!(b[0], 1, "opcode of message data");
                let sub = u32::from_le_bytes(b[1..5].try_into().unwrap());
                let ts = u64::from_le_bytes(b[5..13].try_into().unwrap());
                (sub, ts, serde_json::from_slice(&b[13..]).unwrap())
            }
            m => panic!("expected data, got {m:?}"),
        }
    }

    fn send(&mut self, v: Value) {
        self.0.send(Message::text(v.to_string())).unwrap();
    }
}

fn channel_id(advertise: &Value, topic: &str) -> Option<u64> {
    advertise["channels"]
        .as_array()?
        .iter()
        .find(|c| c["topic"] == topic)
        .and_then(|c| c["id"].as_u64())
}

#[test]
fn a_foxglove_client_gets_the_channels_the_scene_so_far_and_what_it_subscribed_to() {
    let mut live = Live::start("127.0.0.1:0".parse().unwrap(), scene()).unwrap();
    let (e, text) = submit();
    live.line(&e, &text);

    let mut c = Client::connect(&live);
    let info = c.text();
    assert_eq!(info["op"], "serverInfo");
    let ad = c.text();
    assert_eq!(ad["op"], "advertise");
    for c in ad["channels"].as_array().unwrap() {
        assert_eq!(
            (c["encoding"].as_str(), c["schemaEncoding"].as_str()),
            (Some("json"), Some("jsonschema"))
        );
        // The schema is a JSON Schema of the channel's own name.
        let schema: Value = serde_json::from_str(c["schema"].as_str().unwrap()).unwrap();
        assert_eq!(schema["title"], c["schemaName"]);
    }
    let table = channel_id(&ad, "/scene/table").expect("the table's channel");
    let goals = channel_id(&ad, "/scene/goals").expect("the goals' channel");
    assert!(channel_id(&ad, "/wire/in/rearrange/r/executor/command").is_some());
    assert!(channel_id(&ad, "/status").is_none(), "no status yet");

    // Subscribing gets the scene drawn before the client came.
    c.send(json!({"op": "subscribe", "subscriptions": [
        {"id": 10, "channelId": table}, {"id": 11, "channelId": goals}]}));
    let mut got: Vec<(u32, Value)> = (0..2)
        .map(|_| {
            let (s, _, v) = c.data();
            (s, v)
        })
        .collect();
    got.sort_by_key(|(s, _)| *s);
    assert_eq!(got[0].1["entities"][0]["id"], "table");
    assert_eq!(got[1].1["entities"][0]["id"], "goals");
    let labels: Vec<&str> = got[1].1["entities"][0]["texts"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["text"].as_str().unwrap())
        .collect();
    assert_eq!(labels, ["cup", "bowl"]);

    // A status line: its new channels are advertised; subscribed, the next one arrives, as
    // the recording's record of it, at the line's wall-clock time.
    let (e, text) = status(1, "planning");
    live.line(&e, &text);
    let mut status_channel = None;
    while status_channel.is_none() {
        let ad = c.text();
        assert_eq!(ad["op"], "advertise");
        status_channel = channel_id(&ad, "/status");
    }
    c.send(json!({"op": "subscribe", "subscriptions": [
        {"id": 12, "channelId": status_channel.unwrap()}]}));
    // The subscription is the server's once it answers a request after it: a bad one.
    c.send(json!({"op": "hello"}));
    assert_eq!(c.text()["op"], "status");
    let (e, text) = status(2, "executing");
    live.line(&e, &text);
    let (sub, ts, log) = c.data();
    assert_eq!(sub, 12, "only the subscribed channel's messages come");
    assert_eq!(ts, 1_798_000_003_000_000_000);
    let mut scene = Scene::new(scene());
    let want = records(&e, &text, &mut scene)
        .into_iter()
        .find(|(t, _)| t == "/status")
        .map(|(_, j)| serde_json::from_str::<Value>(&j).unwrap())
        .unwrap();
    assert_eq!(log, want);
    assert!(log["message"].as_str().unwrap().starts_with("executing"));
}

#[test]
fn a_viewer_that_does_not_read_never_holds_up_the_executor() {
    let mut live = Live::start("127.0.0.1:0".parse().unwrap(), scene()).unwrap();
    let mut c = Client::connect(&live);
    assert_eq!(c.text()["op"], "serverInfo");
    let ad = c.text();
    let table = channel_id(&ad, "/scene/table").unwrap();
    c.send(json!({"op": "subscribe", "subscriptions": [{"id": 1, "channelId": table}]}));
    let _ = c.data();
    // The client stops reading; far more lines than its queue holds all go through.
    for k in 0..(3 * executor::live::CLIENT_QUEUE as u64) {
        let (e, text) = status(k, "executing");
        live.line(&e, &text);
    }
    // And a new client is still served at once.
    let mut d = Client::connect(&live);
    assert_eq!(d.text()["op"], "serverInfo");
    let ad = d.text();
    assert!(channel_id(&ad, "/status").is_some());
}

#[test]
fn connections_past_the_cap_are_closed_and_a_silent_one_does_not_hold_a_place() {
    let live = Live::start("127.0.0.1:0".parse().unwrap(), scene()).unwrap();
    // Connections that never send their handshake: each holds a place until its timeout.
    let silent: Vec<TcpStream> = (0..executor::live::MAX_CLIENTS)
        .map(|_| TcpStream::connect(live.addr()).unwrap())
        .collect();
    let extra = TcpStream::connect(live.addr()).unwrap();
    extra
        .set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let mut b = [0u8; 1];
    use std::io::Read;
    // Closed by the server at once, not served.
    assert_eq!(
        (&extra).read(&mut b).unwrap(),
        0,
        "a connection past the cap is closed"
    );
    drop(silent);
    // Once they are gone, a viewer is served again (bounded by the client's own timeouts).
    let deadline = Instant::now() + Duration::from_secs(15);
    loop {
        if let Some(mut c) = Client::try_connect(&live) {
            assert_eq!(c.text()["op"], "serverInfo");
            break;
        }
        assert!(
            Instant::now() < deadline,
            "no viewer served after the silent ones left"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}
