//! The leader's [`Bus`] on Zenoh: the clock, the leader robot's ground truth when it closes a
//! waypoint loop, the terminal's keys in teleop, the gamepad's events, a remote operator's
//! commands with their dead-man, and one publisher per target.

use crate::gamepad::{JsEvent, Pad};
use crate::plan::Route;
use crate::remote::{remote_event, DeadMan, REMOTE_TIMEOUT, WATCHDOG_EVERY};
use crate::run::{clock_event, pose_event, Bus, Event, Received};
use anyhow::{Context, Result};
use pacc_protocol::encode;
use pacc_protocol::keys::Keys;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_runtime::net::zenoh_error;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{mpsc, Arc, Mutex};
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// The leader's subscriptions, publishers and liveliness token on one session.
pub struct ZenohBus {
    rx: mpsc::Receiver<Event>,
    publishers: Vec<zenoh::pubsub::Publisher<'static>>,
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    _watchdog: Option<StopOnDrop>,
}

/// Raises its flag when dropped: the remote command's watchdog thread ends with the bus.
struct StopOnDrop(Arc<AtomicBool>);

impl Drop for StopOnDrop {
    fn drop(&mut self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

impl ZenohBus {
    /// Declares everything on `session` for `route`; `teleop` reads keys from stdin as they come
    /// (see [`crate::terminal`] for the terminal's mode), `gamepad` a joystick device, `remote`
    /// the operator's key (with its dead-man, [`crate::remote`]).
    pub fn open(
        session: &zenoh::Session,
        keys: &Keys,
        route: &Route,
        teleop: bool,
        gamepad: Option<&std::path::Path>,
        remote: bool,
    ) -> Result<Self> {
        let (tx, rx) = mpsc::channel::<Event>();
        let mut subscribers = Vec::new();
        let txc = tx.clone();
        subscribers.push(
            session
                .declare_subscriber(keys.clock())
                .callback(move |sample| {
                    let key = sample.key_expr().to_string();
                    let _ = txc.send(clock_event(&key, &sample.payload().to_bytes()));
                })
                .wait()
                .map_err(zenoh_error)?,
        );
        // The operator watches the leader robot: its agent's reported pose closes the waypoint loop.
        if let Some(key) = &route.pose_key {
            let txp = tx.clone();
            subscribers.push(
                session
                    .declare_subscriber(key)
                    .callback(move |sample| {
                        let key = sample.key_expr().to_string();
                        let _ = txp.send(pose_event(&key, &sample.payload().to_bytes()));
                    })
                    .wait()
                    .map_err(zenoh_error)?,
            );
        }
        if teleop {
            let txk = tx.clone();
            std::thread::spawn(move || {
                use std::io::Read;
                eprintln!(
                    "teleop: keys act on press — w/s forward/back, a/d turn, q/e sideways, \
                     x or space stop, Ctrl-C quits"
                );
                let mut byte = [0u8; 1];
                let mut stdin = std::io::stdin().lock();
                while stdin.read(&mut byte).map(|n| n > 0).unwrap_or(false) {
                    let key = char::from(byte[0]).to_string();
                    if txk.send(Event::Keys(key)).is_err() {
                        break;
                    }
                }
            });
        }
        if let Some(path) = gamepad {
            let mut pad = std::fs::File::open(path)
                .with_context(|| format!("opening the gamepad {}", path.display()))?;
            let txp = tx.clone();
            let name = path.display().to_string();
            std::thread::spawn(move || read_pad(&mut pad, &name, &txp));
        }
        let watchdog = if remote {
            let (subscriber, stop) = listen_remote(session, keys, &tx)?;
            subscribers.push(subscriber);
            Some(stop)
        } else {
            None
        };
        drop(tx);
        let mut publishers = Vec::new();
        for target in &route.targets {
            publishers.push(
                session
                    .declare_publisher(target.clone())
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(zenoh_error)?,
            );
        }
        let token = session
            .liveliness()
            .declare_token(keys.alive_leader())
            .wait()
            .map_err(zenoh_error)?;
        Ok(Self {
            rx,
            publishers,
            _subscribers: subscribers,
            _token: token,
            _watchdog: watchdog,
        })
    }
}

/// Subscribes to the operator's commands and starts their watchdog: every command goes on as
/// an [`Event::Remote`], and a zero one when none came for [`REMOTE_TIMEOUT`]. Both send
/// under the dead-man's lock, so that a fresh command is never overtaken by a stale zero.
fn listen_remote(
    session: &zenoh::Session,
    keys: &Keys,
    tx: &mpsc::Sender<Event>,
) -> Result<(zenoh::pubsub::Subscriber<()>, StopOnDrop)> {
    let dead_man = Arc::new(Mutex::new(DeadMan::new(REMOTE_TIMEOUT)));
    let (txr, dm) = (tx.clone(), dead_man.clone());
    let subscriber = session
        .declare_subscriber(keys.operator_cmd_vel())
        .callback(move |sample| {
            let key = sample.key_expr().to_string();
            let ev = remote_event(&key, &sample.payload().to_bytes());
            let mut d = dm.lock().unwrap_or_else(|e| e.into_inner());
            if let Event::Remote(cmd) = &ev {
                d.on_command(*cmd, Instant::now());
            }
            let _ = txr.send(ev);
        })
        .wait()
        .map_err(zenoh_error)?;
    let stop = Arc::new(AtomicBool::new(false));
    let (txw, flag) = (tx.clone(), stop.clone());
    std::thread::spawn(move || {
        while !flag.load(Ordering::Relaxed) {
            std::thread::sleep(WATCHDOG_EVERY);
            let mut d = dead_man.lock().unwrap_or_else(|e| e.into_inner());
            if d.expired(Instant::now()) {
                tracing::warn!(
                    timeout_s = REMOTE_TIMEOUT.as_secs_f64(),
                    "remote command timed out: command zero"
                );
                if txw.send(Event::Remote([0.0; 3])).is_err() {
                    return;
                }
            }
        }
    });
    tracing::info!(
        key = %keys.operator_cmd_vel(),
        timeout_s = REMOTE_TIMEOUT.as_secs_f64(),
        "remote operator: commands hold until the dead-man timeout"
    );
    Ok((subscriber, StopOnDrop(stop)))
}

/// Reads joystick events from `pad` until it ends, sending each new command; a pad that goes
/// away (unplugged, an error) stops the robot.
fn read_pad(pad: &mut impl std::io::Read, name: &str, tx: &mpsc::Sender<Event>) {
    let mut state = Pad::default();
    let mut buf = [0u8; 8];
    while pad.read_exact(&mut buf).is_ok() {
        if state.apply(JsEvent::from_bytes(buf)) && tx.send(Event::Pad(state.command())).is_err() {
            return;
        }
    }
    tracing::warn!(pad = name, "gamepad gone: command zero");
    let _ = tx.send(Event::Pad([0.0; 3]));
}

impl Bus for ZenohBus {
    fn recv(&mut self, timeout: Duration) -> Received {
        match self.rx.recv_timeout(timeout) {
            Ok(ev) => Received::Event(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => Received::Timeout,
            Err(mpsc::RecvTimeoutError::Disconnected) => Received::Closed,
        }
    }

    fn try_recv(&mut self) -> Option<Event> {
        self.rx.try_recv().ok()
    }

    fn publish(&mut self, w: &VelocityWindow) -> Result<u64> {
        let bytes = encode(w);
        for p in &self.publishers {
            p.put(bytes.clone()).wait().map_err(zenoh_error)?;
        }
        Ok(self.publishers.len() as u64)
    }
}
