//! The agent's Zenoh side: its own robot's keys only, plus the sim-server's liveliness (to
//! notice a sim-server that went away and came back). Messages are decoded and validated here;
//! the loop ([`pacc_agent::process::run`]) sees only [`Event`]s.

use anyhow::Result;
use pacc_agent::process::{Bus, BusError, Closed, Event};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::agent_to_sim::JointCommand;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{AgentReport, Telemetry};
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use pacc_protocol::{decode, encode, RobotId};
use pacc_runtime::net::zenoh_error;
use pacc_runtime::process::BadMessages;
use std::sync::mpsc;
use std::time::Duration;
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

/// How long the process lingers after the report, so it reaches its subscribers.
const LINGER: Duration = Duration::from_millis(200);

/// One agent's subscriptions, publishers and liveliness token on a Zenoh session.
pub struct ZenohBus {
    session: Session,
    rx: mpsc::Receiver<Event>,
    command: Publisher<'static>,
    telemetry: Publisher<'static>,
    report_key: String,
    subscriptions: String,
    bad: BadMessages,
    _subscribers: [Subscriber<()>; 3],
    _token: LivelinessToken,
}

/// Subscribes to `key`, sending what `read` makes of each message (or why it refused it).
fn subscribe(
    session: &Session,
    key: &str,
    tx: mpsc::Sender<Event>,
    read: impl Fn(&[u8]) -> Result<Event, String> + Send + Sync + 'static,
) -> Result<Subscriber<()>> {
    let k = key.to_string();
    session
        .declare_subscriber(key)
        .callback(move |sample| {
            let ev = read(&sample.payload().to_bytes()).unwrap_or_else(|reason| Event::Refused {
                key: k.clone(),
                reason,
            });
            let _ = tx.send(ev);
        })
        .wait()
        .map_err(zenoh_error)
}

impl ZenohBus {
    /// Declares robot `id`'s subscribers and publishers, and its liveliness token last.
    pub fn open(session: Session, keys: &Keys, id: RobotId, lockstep: bool) -> Result<Self> {
        let (tx, rx) = mpsc::channel::<Event>();
        let sensors_key = keys.robot(id, RobotChannel::Sensors);
        let sensors = subscribe(
            &session,
            &sensors_key,
            tx.clone(),
            move |bytes| match decode::<SimToAgent>(bytes).map_err(|e| e.to_string())? {
                SimToAgent::Sensors(f) if f.robot != id => {
                    Err(format!("frame of robot {} on robot {id}'s key", f.robot))
                }
                SimToAgent::Sensors(f) => {
                    f.validate()?;
                    Ok(Event::Sim(SimToAgent::Sensors(f)))
                }
                other => Ok(Event::Sim(other)),
            },
        )?;
        let cmd_vel_key = keys.robot(id, RobotChannel::CmdVel);
        let cmd_vel = subscribe(&session, &cmd_vel_key, tx.clone(), |bytes| {
            let w = decode::<VelocityWindow>(bytes).map_err(|e| e.to_string())?;
            w.validate()?;
            Ok(Event::Window(w))
        })?;
        let sim_alive = session
            .liveliness()
            .declare_subscriber(keys.alive_sim())
            .history(true)
            .callback(move |sample| {
                let _ = tx.send(Event::SimAlive(sample.kind() == SampleKind::Put));
            })
            .wait()
            .map_err(zenoh_error)?;
        // Lockstep must not lose a command; in real time only the latest one matters, and a
        // command that cannot go out (a cut link) must not block the control loop.
        let command_cc = if lockstep {
            CongestionControl::Block
        } else {
            CongestionControl::Drop
        };
        let command = session
            .declare_publisher(keys.robot(id, RobotChannel::Command))
            .congestion_control(command_cc)
            .wait()
            .map_err(zenoh_error)?;
        // A robot leader's waypoint loop runs on this telemetry: in lockstep it is not dropped.
        let telemetry = session
            .declare_publisher(keys.robot(id, RobotChannel::Telemetry))
            .congestion_control(command_cc)
            .wait()
            .map_err(zenoh_error)?;
        // Declared last: the sim-server starts stepping once it sees this token, so the
        // subscribers above are in place by then.
        let token = session
            .liveliness()
            .declare_token(keys.alive_agent(id))
            .wait()
            .map_err(zenoh_error)?;
        Ok(Self {
            rx,
            command,
            telemetry,
            report_key: keys.robot(id, RobotChannel::Report),
            // The complete list of what this process reads.
            subscriptions: format!("{sensors_key} {cmd_vel_key} {}", keys.alive_sim()),
            bad: BadMessages::default(),
            _subscribers: [sensors, cmd_vel, sim_alive],
            _token: token,
            session,
        })
    }

    /// The keys this process reads, for the log.
    pub fn subscriptions(&self) -> &str {
        &self.subscriptions
    }

    /// Lingers so the report reaches its subscribers, then closes the session.
    pub fn close(self) {
        std::thread::sleep(LINGER);
        let _ = self.session.close().wait();
    }
}

impl Bus for ZenohBus {
    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, Closed> {
        match self.rx.recv_timeout(timeout) {
            Ok(ev) => Ok(Some(ev)),
            Err(mpsc::RecvTimeoutError::Timeout) => Ok(None),
            Err(mpsc::RecvTimeoutError::Disconnected) => Err(Closed),
        }
    }

    fn try_next(&mut self) -> Option<Event> {
        self.rx.try_recv().ok()
    }

    fn put_command(&mut self, command: &JointCommand) -> Result<(), BusError> {
        self.command
            .put(encode(command))
            .wait()
            .map_err(|e| BusError(e.to_string()))
    }

    fn put_telemetry(&mut self, telemetry: &Telemetry) {
        let _ = self.telemetry.put(encode(telemetry)).wait();
    }

    fn put_report(&mut self, report: &AgentReport) -> Result<(), BusError> {
        self.session
            .put(self.report_key.as_str(), encode(report))
            .congestion_control(CongestionControl::Block)
            .wait()
            .map_err(|e| BusError(e.to_string()))
    }

    fn refused(&mut self, key: &str, reason: &str, _n: u64) {
        self.bad.record(key, reason);
    }
}
