//! The link's own size limit (`transport/link/rx/max_message_size`, from the project's
//! defaults): a zenoh message larger than [`MAX_LINK_MESSAGE_BYTES`] is dropped by the
//! receiving link before anything of ours reassembles it, and the link goes on carrying
//! the next message; one at the codec's own limit still arrives whole.

use protocol::codec::{MAX_LINK_MESSAGE_BYTES, MAX_MESSAGE_BYTES};
use protocol::session::{ZenohConfig, layered, open_config};
use std::time::{Duration, Instant};
use zenoh::Wait;

fn session(z: &ZenohConfig) -> zenoh::Session {
    open_config(layered(z, &ZenohConfig::default()).unwrap()).unwrap()
}

#[test]
fn a_message_over_the_link_limit_is_dropped_and_the_next_arrives() {
    let dir = tempfile::tempdir().unwrap();
    let endpoint = format!("unixsock-stream/{}", dir.path().join("z.sock").display());
    let router = session(&ZenohConfig::router(std::slice::from_ref(&endpoint)));
    let key = "rearrange/limit-test/blob";
    let sub = router.declare_subscriber(key).wait().unwrap();
    let client = session(&ZenohConfig::client(std::slice::from_ref(&endpoint)));
    let publ = client.declare_publisher(key).wait().unwrap();
    let deadline = Instant::now() + Duration::from_secs(10);
    while !publ.matching_status().wait().unwrap().matching() {
        assert!(Instant::now() < deadline, "the subscriber never matched");
        std::thread::sleep(Duration::from_millis(10));
    }
    // In order on one link: if the big one got through it would arrive first.
    publ.put(vec![b'x'; MAX_LINK_MESSAGE_BYTES + 1])
        .wait()
        .unwrap();
    publ.put(vec![b'y'; MAX_MESSAGE_BYTES]).wait().unwrap();
    publ.put(b"after".to_vec()).wait().unwrap();
    let mut got = Vec::new();
    while got.len() < 2 {
        let s = sub
            .recv_timeout(Duration::from_secs(20))
            .ok()
            .flatten()
            .unwrap_or_else(|| panic!("only {} messages arrived: {got:?}", got.len()));
        got.push(s.payload().len());
    }
    assert_eq!(
        got,
        vec![MAX_MESSAGE_BYTES, 5],
        "the oversized message was not dropped"
    );
}
