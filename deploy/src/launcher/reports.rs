//! What the launcher hears on Zenoh, as [`Record`]s on one channel: the end-of-run reports, the
//! clock and the recorded streams. The only Zenoh code of a run's supervision.

use anyhow::Result;
use pacc_protocol::decode;
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::clock::Clock;
use pacc_protocol::messages::report::{
    AgentReport, GroundTruth, PayloadTruth, SimReport, Telemetry,
};
use pacc_protocol::messages::scene::{BodyPoses, SceneModel};
use pacc_runtime::net::zenoh_error;
use std::sync::mpsc;
use zenoh::Wait;

/// One message received by the launcher.
#[derive(Debug, Clone)]
pub enum Record {
    /// An agent's telemetry.
    Telemetry(Box<Telemetry>),
    /// The payload's ground truth.
    Payload(PayloadTruth),
    /// A robot's ground truth.
    Truth(GroundTruth),
    /// The sim-server's end-of-run report.
    Sim(SimReport),
    /// An agent's end-of-run report.
    Agent(AgentReport),
    /// The sim-server's clock.
    Clock(Clock),
    /// What the scene's bodies look like.
    SceneModel(Box<SceneModel>),
    /// Where every body is.
    Poses(BodyPoses),
    /// A message that did not decode: key and reason (counted and logged by the recorder).
    Bad(String, String),
}

/// The subscriptions of a run; dropping it ends them.
pub struct Subscriptions {
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
}

/// Subscribes `session` to everything the launcher records; the records arrive on the receiver.
pub fn subscribe(
    session: &zenoh::Session,
    keys: &Keys,
) -> Result<(Subscriptions, mpsc::Receiver<Record>)> {
    let (tx, rx) = mpsc::channel::<Record>();
    let mut subs = Vec::new();
    let t1 = tx.clone();
    subs.push(
        session
            .declare_subscriber(keys.sim_report())
            .callback(
                move |s| match decode::<SimReport>(&s.payload().to_bytes()) {
                    Ok(r) => {
                        let _ = t1.send(Record::Sim(r));
                    }
                    Err(e) => tracing::warn!("bad sim report: {e}"),
                },
            )
            .wait()
            .map_err(zenoh_error)?,
    );
    let t2 = tx.clone();
    subs.push(
        session
            .declare_subscriber(keys.every_robot(RobotChannel::Report))
            .callback(
                move |s| match decode::<AgentReport>(&s.payload().to_bytes()) {
                    Ok(r) => {
                        let _ = t2.send(Record::Agent(r));
                    }
                    Err(e) => tracing::warn!("bad agent report: {e}"),
                },
            )
            .wait()
            .map_err(zenoh_error)?,
    );
    let streams: [(String, Forward); 6] = [
        (
            keys.scene_model(),
            forward_checked::<SceneModel>(
                tx.clone(),
                |m| Record::SceneModel(Box::new(m)),
                SceneModel::validate,
            ),
        ),
        (
            keys.body_poses(),
            forward_checked::<BodyPoses>(tx.clone(), Record::Poses, BodyPoses::validate),
        ),
        (keys.clock(), forward::<Clock>(tx.clone(), Record::Clock)),
        (
            keys.every_robot(RobotChannel::Telemetry),
            forward::<Telemetry>(tx.clone(), |t| Record::Telemetry(Box::new(t))),
        ),
        (
            keys.every_ground_truth(),
            forward::<GroundTruth>(tx.clone(), Record::Truth),
        ),
        (
            keys.payload_truth(),
            forward::<PayloadTruth>(tx.clone(), Record::Payload),
        ),
    ];
    for (key, callback) in streams {
        subs.push(
            session
                .declare_subscriber(key)
                .callback(callback)
                .wait()
                .map_err(zenoh_error)?,
        );
    }
    Ok((Subscriptions { _subscribers: subs }, rx))
}

type Forward = Box<dyn Fn(zenoh::sample::Sample) + Send + Sync + 'static>;

/// A subscriber callback that decodes `T` and forwards it as a record, or forwards a `Bad`.
fn forward<T: serde::de::DeserializeOwned + 'static>(
    tx: mpsc::Sender<Record>,
    wrap: fn(T) -> Record,
) -> Forward {
    forward_checked(tx, wrap, |_| Ok(()))
}

/// [`forward`] for a message with a receiver-side check: one that decodes but fails `check`
/// is a `Bad` too.
fn forward_checked<T: serde::de::DeserializeOwned + 'static>(
    tx: mpsc::Sender<Record>,
    wrap: fn(T) -> Record,
    check: fn(&T) -> Result<(), String>,
) -> Forward {
    let tx = std::sync::Mutex::new(tx);
    Box::new(move |s| {
        let key = || s.key_expr().as_str().to_string();
        let rec = match decode::<T>(&s.payload().to_bytes()) {
            Ok(v) => match check(&v) {
                Ok(()) => wrap(v),
                Err(e) => Record::Bad(key(), e),
            },
            Err(e) => Record::Bad(key(), e.to_string()),
        };
        if let Ok(tx) = tx.lock() {
            let _ = tx.send(rec);
        }
    })
}
