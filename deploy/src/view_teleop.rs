//! Foxglove's Teleop panel drives the leader (`pacc run --foxglove --foxglove-teleop`): the
//! live WebSocket server lets clients publish (`clientPublish`, JSON), and [`TeleopBridge`]
//! reads every `geometry_msgs/Twist` they send ([`crate::twist`]) into an
//! [`OperatorCommand`] for `pacc/<world>/operator/cmd_vel`, which `pacc-leader --remote`
//! follows (with its dead-man timeout).
//!
//! The server calls the bridge from its own poll loop, which must not block: the bridge only
//! hands the command to [`OperatorOut`]'s thread (a bounded queue; a full queue drops the
//! command, the next one comes within a second), which puts it on Zenoh. Anything that is
//! not a JSON Twist is counted and logged once per kind, never a panic.

use crate::twist::{is_twist_channel, parse_twist};
use anyhow::Result;
use foxglove::websocket::{Client, ClientChannel, ServerListener};
use pacc_protocol::encode;
use pacc_protocol::messages::leader::OperatorCommand;
use pacc_runtime::net::zenoh_error;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{self, SyncSender, TrySendError};
use std::thread::JoinHandle;
use zenoh::Wait;

/// Commands waiting for the Zenoh thread at most (the panel sends a few a second).
const QUEUE: usize = 16;

/// What goes to the thread: a command, or the end.
type Item = Option<OperatorCommand>;

/// The thread that sends the bridge's commands on, ended and joined on drop.
pub struct OperatorOut {
    tx: SyncSender<Item>,
    thread: Option<JoinHandle<()>>,
}

impl OperatorOut {
    /// Each command is passed to `send`, in order, on a thread of its own.
    pub fn with(mut send: impl FnMut(OperatorCommand) + Send + 'static) -> Self {
        let (tx, rx) = mpsc::sync_channel::<Item>(QUEUE);
        let thread = std::thread::spawn(move || {
            while let Ok(Some(cmd)) = rx.recv() {
                send(cmd);
            }
        });
        Self {
            tx,
            thread: Some(thread),
        }
    }

    /// Commands put on `key` through `session` (the launcher's).
    pub fn on_zenoh(session: &zenoh::Session, key: String) -> Result<Self> {
        let publisher = session
            .declare_publisher(key.clone())
            .wait()
            .map_err(zenoh_error)?;
        let mut failed = false;
        Ok(Self::with(move |cmd| {
            if let Err(e) = publisher.put(encode(&cmd)).wait() {
                if !std::mem::replace(&mut failed, true) {
                    tracing::warn!(key, "operator command not sent: {e}");
                }
            }
        }))
    }
}

impl Drop for OperatorOut {
    fn drop(&mut self) {
        // The thread drains the queue, so this waits at most for the commands before it; a
        // thread that ended already has dropped its receiver and the send fails at once.
        let _ = self.tx.send(None);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

/// The counts of a bridge, for the end-of-run log line.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct BridgeCounts {
    /// Commands handed on.
    pub forwarded: u64,
    /// Messages on a channel that is not a JSON Twist.
    pub other_channels: u64,
    /// Twist messages that did not parse.
    pub malformed: u64,
    /// Commands dropped because the queue was full (or its thread gone).
    pub dropped: u64,
}

/// The server's listener: client Twists in, operator commands out.
pub struct TeleopBridge {
    tx: SyncSender<Item>,
    forwarded: AtomicU64,
    other_channels: AtomicU64,
    malformed: AtomicU64,
    dropped: AtomicU64,
    warned_channel: AtomicBool,
    warned_malformed: AtomicBool,
    warned_dropped: AtomicBool,
}

/// Counts one more and tells whether it is the first (to warn about once).
fn count(n: &AtomicU64, warned: &AtomicBool) -> bool {
    n.fetch_add(1, Ordering::Relaxed);
    !warned.swap(true, Ordering::Relaxed)
}

impl TeleopBridge {
    /// A bridge handing its commands to `out`.
    pub fn new(out: &OperatorOut) -> Self {
        Self {
            tx: out.tx.clone(),
            forwarded: AtomicU64::new(0),
            other_channels: AtomicU64::new(0),
            malformed: AtomicU64::new(0),
            dropped: AtomicU64::new(0),
            warned_channel: AtomicBool::new(false),
            warned_malformed: AtomicBool::new(false),
            warned_dropped: AtomicBool::new(false),
        }
    }

    /// One message a client published on `channel`; never blocks.
    pub fn on_payload(&self, channel: &ClientChannel, payload: &[u8]) {
        if !is_twist_channel(&channel.schema_name, &channel.encoding) {
            if count(&self.other_channels, &self.warned_channel) {
                tracing::warn!(
                    topic = channel.topic,
                    schema = channel.schema_name,
                    encoding = channel.encoding,
                    "Foxglove client message ignored: only JSON geometry_msgs/Twist drives the \
                     leader (further ones counted, not logged)"
                );
            }
            return;
        }
        let cmd = match parse_twist(payload) {
            Ok(c) => c,
            Err(e) => {
                if count(&self.malformed, &self.warned_malformed) {
                    tracing::warn!(
                        topic = channel.topic,
                        "Foxglove Twist refused: {e} (further ones counted, not logged)"
                    );
                }
                return;
            }
        };
        match self.tx.try_send(Some(cmd)) {
            Ok(()) => {
                if self.forwarded.fetch_add(1, Ordering::Relaxed) == 0 {
                    tracing::info!(topic = channel.topic, cmd = ?cmd.as_array(), "Foxglove teleop: first command");
                }
            }
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                if count(&self.dropped, &self.warned_dropped) {
                    tracing::warn!("Foxglove teleop command dropped: the queue to Zenoh is full");
                }
            }
        }
    }

    /// What the bridge did so far.
    pub fn counts(&self) -> BridgeCounts {
        BridgeCounts {
            forwarded: self.forwarded.load(Ordering::Relaxed),
            other_channels: self.other_channels.load(Ordering::Relaxed),
            malformed: self.malformed.load(Ordering::Relaxed),
            dropped: self.dropped.load(Ordering::Relaxed),
        }
    }
}

impl ServerListener for TeleopBridge {
    fn on_message_data(&self, _client: Client, channel: &ClientChannel, payload: &[u8]) {
        self.on_payload(channel, payload);
    }

    fn on_client_advertise(&self, _client: Client, channel: &ClientChannel) {
        tracing::info!(
            topic = channel.topic,
            schema = channel.schema_name,
            encoding = channel.encoding,
            drives_leader = is_twist_channel(&channel.schema_name, &channel.encoding),
            "Foxglove client channel"
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::websocket::ClientChannelId;
    use std::sync::{Arc, Mutex};

    fn channel(schema_name: &str, encoding: &str) -> ClientChannel {
        ClientChannel {
            id: ClientChannelId::new(1),
            topic: "/cmd_vel".into(),
            encoding: encoding.into(),
            schema_name: schema_name.into(),
            schema_encoding: None,
            schema: None,
        }
    }

    #[test]
    fn twists_go_out_in_order_and_everything_else_is_counted() {
        let got = Arc::new(Mutex::new(Vec::new()));
        let sink = got.clone();
        let out = OperatorOut::with(move |c| sink.lock().unwrap().push(c.as_array()));
        let bridge = TeleopBridge::new(&out);
        let twist = channel("geometry_msgs/msg/Twist", "json");
        bridge.on_payload(&twist, br#"{"linear":{"x":0.3}}"#);
        bridge.on_payload(&twist, b"{oops");
        bridge.on_payload(&twist, br#"{"linear":{"x":"fast"}}"#);
        bridge.on_payload(
            &channel("geometry_msgs/Twist", "json"),
            br#"{"angular":{"z":9}}"#,
        );
        bridge.on_payload(&channel("std_msgs/String", "json"), br#"{"data":"hi"}"#);
        bridge.on_payload(&channel("geometry_msgs/Twist", "cdr"), &[0, 1, 0, 0]);
        let counts = bridge.counts();
        drop(bridge);
        drop(out); // ends and joins the thread: every command queued has been sent
        assert_eq!(*got.lock().unwrap(), [[0.3, 0.0, 0.0], [0.0, 0.0, 0.6]]);
        assert_eq!(
            counts,
            BridgeCounts {
                forwarded: 2,
                other_channels: 2,
                malformed: 2,
                dropped: 0
            }
        );
    }

    #[test]
    fn a_full_queue_drops_commands_without_blocking() {
        let (release_tx, release) = mpsc::channel::<()>();
        let out = OperatorOut::with(move |_| {
            let _ = release.recv();
        });
        let bridge = TeleopBridge::new(&out);
        let twist = channel("geometry_msgs/Twist", "json");
        // One command is taken by the thread (which then waits), QUEUE wait in the queue.
        for _ in 0..QUEUE + 20 {
            bridge.on_payload(&twist, br#"{"linear":{"x":0.1}}"#);
        }
        let c = bridge.counts();
        assert_eq!(c.forwarded + c.dropped, QUEUE as u64 + 20);
        assert!(c.dropped >= 19, "{c:?}");
        for _ in 0..=QUEUE + 1 {
            let _ = release_tx.send(());
        }
        drop(release_tx);
        drop(out);
    }
}
