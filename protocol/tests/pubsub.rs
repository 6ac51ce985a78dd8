//! Typed publications: what a `Publisher<M>` sends a `Subscription<M>` on the same topic
//! receives decoded, with the bytes as they travelled; bytes that are not an `M` arrive as an
//! error naming the message, not as a panic or a silent drop.

use protocol::keys::Keys;
use protocol::pubsub::{Delivery, publisher, subscribe};
use protocol::session::{ZenohConfig, layered, open_config};
use protocol::{CodecError, Heartbeat, VERSION};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn session(z: &ZenohConfig) -> zenoh::Session {
    open_config(layered(z, &ZenohConfig::default()).unwrap()).unwrap()
}

#[test]
fn a_typed_publication_arrives_decoded_and_bad_bytes_arrive_as_an_error() {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    let router = session(&ZenohConfig::router(std::slice::from_ref(&endpoint)));
    let keys = Keys::new("pubsub-test").unwrap();
    let topic = keys.typed().robot_heartbeat();
    let sub = subscribe(&router, &topic).unwrap();
    let client = session(&ZenohConfig::client(std::slice::from_ref(&endpoint)));
    let publ = publisher(&client, &topic, Delivery::Reliable).unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !publ.matched() {
        assert!(Instant::now() < deadline, "the subscriber never matched");
        std::thread::sleep(Duration::from_millis(10));
    }
    let hb = Heartbeat {
        v: VERSION,
        seq: 7,
        sender: "test".into(),
        period_s: 0.2,
    };
    let (sent, ok) = publ.put(&hb);
    ok.unwrap();
    let got = sub
        .next_within(Duration::from_secs(10))
        .expect("no heartbeat");
    assert_eq!(got.bytes, sent);
    assert_eq!(got.message.unwrap(), hb);
    assert_eq!(sub.key(), topic.key());

    // Another message on the same key: refused by the codec, naming what was expected.
    client
        .put(topic.key(), r#"{"v":2,"seq":1}"#)
        .wait()
        .unwrap();
    let got = sub
        .next_within(Duration::from_secs(10))
        .expect("nothing arrived");
    match got.message {
        Err(CodecError::Malformed { what, .. }) => assert_eq!(what, "heartbeat"),
        other => panic!("expected a malformed heartbeat, got {other:?}"),
    }
    assert!(sub.try_next().is_none());
}
