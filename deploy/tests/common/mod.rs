//! Helpers shared by the deploy crate's integration tests.

use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// The bound of every wait that should end on an event (a delivery, a log line, an exit): it
/// only stops a hung test, no machine's speed reaches it.
pub const HANG: Duration = Duration::from_secs(600);

/// A free TCP port on loopback (bound then released).
pub fn free_port() -> u16 {
    pacc_runtime::net::free_loopback_port().expect("a free loopback port")
}

/// Whether a sample put by `from` on `key` reaches a subscriber declared on `to` (bounded by
/// [`HANG`]).
/// The put is repeated while waiting, since a link that is still forming may drop the first.
pub fn sample_flows(from: &zenoh::Session, to: &zenoh::Session, key: &str) -> bool {
    let (tx, rx) = mpsc::channel();
    let _sub = to
        .declare_subscriber(key)
        .callback(move |s| {
            let _ = tx.send(s.payload().to_bytes().to_vec());
        })
        .wait()
        .expect("subscriber");
    let publisher = from
        .declare_publisher(key.to_string())
        .wait()
        .expect("publisher");
    let deadline = Instant::now() + HANG;
    while Instant::now() < deadline {
        publisher.put("tick").wait().expect("put");
        if rx.recv_timeout(Duration::from_millis(50)).is_ok() {
            return true;
        }
    }
    false
}
