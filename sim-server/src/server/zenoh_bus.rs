//! The [`Bus`] over a Zenoh session: subscribers feed a channel of [`Event`]s; each robot's
//! sensors and ground truth go out on its own key.

use super::bus::{Bus, Event};
use super::intake::{command_event, human_window_event};
use anyhow::Result;
use pacc_protocol::encode;
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::clock::Clock;
use pacc_protocol::messages::report::{GroundTruth, PayloadTruth, SimReport};
use pacc_protocol::messages::scene::{BodyPoses, SceneModel};
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use pacc_protocol::scenario::{Scenario, StepMode};
use pacc_protocol::RobotId;
use pacc_runtime::net::zenoh_error;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// The sim-server's declarations on a session; dropping it undeclares them.
pub struct ZenohBus<'s> {
    session: &'s zenoh::Session,
    keys: Keys,
    rx: mpsc::Receiver<Event>,
    _subscribers: [Subscriber<()>; 4],
    sensor_pubs: Vec<Publisher<'s>>,
    truth_pubs: Vec<Publisher<'s>>,
    clock_pub: Publisher<'s>,
    payload_pub: Publisher<'s>,
    poses_pub: Publisher<'s>,
    _token: LivelinessToken,
}

impl<'s> ZenohBus<'s> {
    /// Subscribes to the agents' commands and liveliness, the leader's liveliness and the
    /// human leader's windows; declares the publishers of robots `ids` (scenario order); then
    /// announces the sim-server's liveliness.
    pub fn open(
        session: &'s zenoh::Session,
        keys: &Keys,
        scenario: &Scenario,
        ids: &[RobotId],
    ) -> Result<Self> {
        let (tx, rx) = mpsc::channel::<Event>();
        let cmd_keys = keys.clone();
        let txc = tx.clone();
        let commands = session
            .declare_subscriber(keys.every_robot(RobotChannel::Command))
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let ev =
                    command_event(&cmd_keys, key, &sample.payload().to_bytes(), Instant::now());
                let _ = txc.send(ev);
            })
            .wait()
            .map_err(zenoh_error)?;
        let alive_keys = keys.clone();
        let txa = tx.clone();
        let agents = session
            .liveliness()
            .declare_subscriber(keys.every_alive_agent())
            .history(true)
            .callback(move |sample| {
                if let Some(id) = alive_keys.parse_alive_agent(sample.key_expr().as_str()) {
                    let _ = txa.send(Event::AgentAlive(id, sample.kind() == SampleKind::Put));
                }
            })
            .wait()
            .map_err(zenoh_error)?;
        let txl = tx.clone();
        let leader = session
            .liveliness()
            .declare_subscriber(keys.alive_leader())
            .history(true)
            .callback(move |sample| {
                let _ = txl.send(Event::LeaderAlive(sample.kind() == SampleKind::Put));
            })
            .wait()
            .map_err(zenoh_error)?;
        let txh = tx.clone();
        let human = session
            .declare_subscriber(keys.human_cmd_vel())
            .callback(move |sample| {
                let key = sample.key_expr().as_str();
                let _ = txh.send(human_window_event(key, &sample.payload().to_bytes()));
            })
            .wait()
            .map_err(zenoh_error)?;
        drop(tx);

        // Lockstep must not lose a frame; in real time a frame that cannot go out (a cut link)
        // is dropped rather than stalling the clock of every robot.
        let per_tick = match scenario.step_mode {
            StepMode::Lockstep => CongestionControl::Block,
            StepMode::RealTime => CongestionControl::Drop,
        };
        let mut sensor_pubs = Vec::new();
        let mut truth_pubs = Vec::new();
        for &id in ids {
            sensor_pubs.push(
                session
                    .declare_publisher(keys.robot(id, RobotChannel::Sensors))
                    .congestion_control(per_tick)
                    .wait()
                    .map_err(zenoh_error)?,
            );
            truth_pubs.push(
                session
                    .declare_publisher(keys.ground_truth(id))
                    .wait()
                    .map_err(zenoh_error)?,
            );
        }
        let clock_pub = session
            .declare_publisher(keys.clock())
            .congestion_control(per_tick)
            .wait()
            .map_err(zenoh_error)?;
        let payload_pub = session
            .declare_publisher(keys.payload_truth())
            .wait()
            .map_err(zenoh_error)?;
        let poses_pub = session
            .declare_publisher(keys.body_poses())
            .wait()
            .map_err(zenoh_error)?;
        let token = session
            .liveliness()
            .declare_token(keys.alive_sim())
            .wait()
            .map_err(zenoh_error)?;
        Ok(Self {
            session,
            keys: keys.clone(),
            rx,
            _subscribers: [commands, agents, leader, human],
            sensor_pubs,
            truth_pubs,
            clock_pub,
            payload_pub,
            poses_pub,
            _token: token,
        })
    }
}

impl Bus for ZenohBus<'_> {
    fn now(&self) -> Instant {
        Instant::now()
    }

    fn try_recv(&mut self) -> Option<Event> {
        self.rx.try_recv().ok()
    }

    fn recv_timeout(&mut self, timeout: Duration) -> Option<Event> {
        self.rx.recv_timeout(timeout).ok()
    }

    fn publish_clock(&mut self, clock: &Clock) -> Result<()> {
        self.clock_pub
            .put(encode(clock))
            .wait()
            .map_err(zenoh_error)
    }

    fn publish_sensors(&mut self, idx: usize, msg: &SimToAgent) -> Result<()> {
        self.sensor_pubs[idx]
            .put(encode(msg))
            .wait()
            .map_err(zenoh_error)
    }

    fn publish_ground_truth(&mut self, idx: usize, truth: &GroundTruth) -> Result<()> {
        self.truth_pubs[idx]
            .put(encode(truth))
            .wait()
            .map_err(zenoh_error)
    }

    fn publish_payload_truth(&mut self, truth: &PayloadTruth) -> Result<()> {
        self.payload_pub
            .put(encode(truth))
            .wait()
            .map_err(zenoh_error)
    }

    fn publish_scene_model(&mut self, model: &SceneModel) -> Result<()> {
        self.session
            .put(self.keys.scene_model(), encode(model))
            .wait()
            .map_err(zenoh_error)
    }

    fn publish_body_poses(&mut self, poses: &BodyPoses) -> Result<()> {
        self.poses_pub
            .put(encode(poses))
            .wait()
            .map_err(zenoh_error)
    }

    fn publish_report(&mut self, report: &SimReport) -> Result<()> {
        self.session
            .put(self.keys.sim_report(), encode(report))
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(zenoh_error)
    }
}
