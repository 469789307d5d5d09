//! `pacc-agent`: one robot's agent process. Subscribes only to its own robot's keys, plus the
//! sim-server's liveliness token (to notice a sim-server that went away and came back).
//!
//! Faults it survives without exiting:
//!
//! - **The sim-server goes away and comes back** (or a new episode starts: the tick goes
//!   backwards): the agent keeps its process, its Zenoh session and its token, and starts afresh
//!   from the next frame (new controller state, new MPC thread).
//! - **Stale sensor data in real time** (no frame for `4 × stale_command_s`, at least 0.2 s, e.g.
//!   a cut link; the sim-server damps the robot already after `stale_command_s`): the agent makes its robot safe (publishes a `Damp` command; the sim-server damps
//!   a robot without fresh commands anyway) and counts the event. When frames come back it
//!   re-initialises from the current state.
//! - **Joining a running episode** (a restarted agent, or one whose data was stale): the agent
//!   first stands the robot up with the stand controller (home pose, gravity compensation) until
//!   the legs are at home, the trunk upright and still, all feet down (at least 1 s, at most 4 s
//!   of simulated time), then walks again with a fresh walking controller.
//!
//! In real time only the newest queued sensor frame is answered; older ones are skipped.
use anyhow::{Context, Result};
use clap::Parser;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::MpcPlan;
use pacc_agent::node::{AgentStats, MpcRequest};
use pacc_agent::recovery::{Recovery, RecoveryStep};
use pacc_agent::Agent;
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::{init_logging, BadMessages, Shutdown};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::AgentReport;
use pacc_protocol::messages::sim_to_agent::{SensorFrame, SimToAgent};
use pacc_protocol::scenario::{Scenario, StepMode};
use pacc_protocol::{decode, encode, RobotId};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// The first frame a process sees counts as joining a running episode from this simulated time
/// on (earlier: an ordinary start, the first frames having been skipped or dropped).
const JOIN_AFTER_S: f64 = 0.5;
/// After stale sensor data, frames must keep coming for this long (wall time) before the agent
/// re-initialises from the newest; the robot stays safe meanwhile.
const RESYNC: Duration = Duration::from_millis(100);
/// Drives one robot of a scenario.
#[derive(Parser, Debug)]
#[command(name = "pacc-agent", version)]
struct Cli {
    /// The robot this agent drives.
    #[arg(long)]
    robot_id: u16,
    /// Scenario file (TOML): robot model, role, controller settings.
    #[arg(long)]
    scenario: PathBuf,
    /// World name (key prefix); defaults to the scenario name.
    #[arg(long)]
    world: Option<String>,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

// Frames move through the channel by value once per tick; boxing them would only add an allocation.
#[allow(clippy::large_enum_variant)]
enum Event {
    Sim(SimToAgent),
    Window(VelocityWindow),
    Bad(String, String),
    SimAlive(bool),
}

/// The robot's controller with its MPC thread; replaced as a whole on re-initialisation.
struct Brain {
    agent: Agent,
    req_tx: Option<mpsc::Sender<MpcRequest>>,
    plan_rx: mpsc::Receiver<(f64, MpcPlan)>,
    /// Standing up before walking (joined a running episode).
    recovery: Option<Recovery>,
}

impl Brain {
    /// A fresh controller; `recover` (the frame it starts from): stand up first.
    fn new(scenario: &Scenario, id: RobotId, recover: Option<&SensorFrame>) -> Result<Self> {
        let agent = Agent::new(scenario, id)?;
        let (plan_tx, plan_rx) = mpsc::channel::<(f64, MpcPlan)>();
        let req_tx = match agent.mpc_setup() {
            Some((model, settings)) => {
                let (req_tx, req_rx) = mpsc::channel::<MpcRequest>();
                // Ends when this brain (its request sender) is dropped.
                std::thread::Builder::new()
                    .name("mpc".into())
                    .spawn(move || {
                        let mut mpc = Mpc::new(model, settings);
                        for req in req_rx {
                            let plan = mpc.solve(&req.input);
                            if plan_tx.send((req.t_s, plan)).is_err() {
                                break;
                            }
                        }
                    })
                    .context("starting the MPC thread")?;
                Some(req_tx)
            }
            None => None,
        };
        let recovery = match recover {
            Some(f) => Recovery::for_join(scenario, id, f)?,
            None => None,
        };
        Ok(Self {
            agent,
            req_tx,
            plan_rx,
            recovery,
        })
    }

    fn on_window(&mut self, w: VelocityWindow) {
        if let Some(r) = &mut self.recovery {
            r.on_window(w);
        }
        self.agent.on_window(w);
    }
}

fn merge(acc: &mut AgentStats, s: &AgentStats) {
    acc.solve_ms.extend_from_slice(&s.solve_ms);
    acc.mpc_failures += s.mpc_failures;
    acc.zmp_margins_m.extend_from_slice(&s.zmp_margins_m);
    acc.stand_fallback_ticks += s.stand_fallback_ticks;
    acc.clipped_joint_ticks += s.clipped_joint_ticks;
}

/// What happened to the link with the sim-server, as the control loop sees it.
#[derive(Default)]
struct Link {
    /// The sim-server's token went away; the next frame starts a new episode.
    sim_lost: bool,
    /// Real time: the robot was made safe for stale sensor data; frames arriving again
    /// re-initialise it once they have kept coming for `RESYNC` (the first ones out of a link
    /// that comes back are the backlog of the cut).
    stale: bool,
    /// When frames started arriving again after staleness.
    back_at: Option<Instant>,
    /// Times the robot was made safe for stale sensor data.
    stale_events: u64,
    /// Re-initialisations (new episode, data back after staleness).
    reinits: u64,
    /// Sensor frames skipped (duplicates, or older than a newer queued one in real time).
    skipped: u64,
}

impl Link {
    fn on_sim_alive(&mut self, up: bool) {
        if up {
            tracing::info!("sim-server up");
        } else {
            tracing::warn!("sim-server gone: waiting for it to come back");
            self.sim_lost = true;
        }
    }
}

fn main() -> Result<()> {
    init_logging();
    let cli = Cli::parse();
    let shutdown = Shutdown::install()?;
    let scenario = Scenario::from_path(&cli.scenario)?;
    let id = RobotId(cli.robot_id);
    let mut brain = Brain::new(&scenario, id, None)?;
    let world = scenario.world_name(cli.world.as_deref())?;
    let keys = Keys::new(world);
    let session = cli.zenoh.open()?;
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let lockstep = scenario.step_mode == StepMode::Lockstep;

    let (tx, rx) = mpsc::channel::<Event>();
    let sensors_key = keys.robot(id, RobotChannel::Sensors);
    let txs = tx.clone();
    let k = sensors_key.clone();
    let _sensors = session
        .declare_subscriber(&sensors_key)
        .callback(move |sample| {
            let ev = match decode::<SimToAgent>(&sample.payload().to_bytes()) {
                Err(e) => Event::Bad(k.clone(), e.to_string()),
                Ok(SimToAgent::Sensors(f)) if f.robot != id => Event::Bad(
                    k.clone(),
                    format!("frame of robot {} on robot {id}'s key", f.robot),
                ),
                Ok(SimToAgent::Sensors(f)) => match f.validate() {
                    Err(e) => Event::Bad(k.clone(), e),
                    Ok(()) => Event::Sim(SimToAgent::Sensors(f)),
                },
                Ok(other) => Event::Sim(other),
            };
            let _ = txs.send(ev);
        })
        .wait()
        .map_err(z)?;
    let cmd_vel_key = keys.robot(id, RobotChannel::CmdVel);
    let txv = tx.clone();
    let k = cmd_vel_key.clone();
    let _cmd_vel = session
        .declare_subscriber(&cmd_vel_key)
        .callback(move |sample| {
            let ev = match decode::<VelocityWindow>(&sample.payload().to_bytes()) {
                Err(e) => Event::Bad(k.clone(), e.to_string()),
                Ok(w) => match w.validate() {
                    Err(e) => Event::Bad(k.clone(), e),
                    Ok(()) => Event::Window(w),
                },
            };
            let _ = txv.send(ev);
        })
        .wait()
        .map_err(z)?;
    let txl = tx.clone();
    let _sim_alive = session
        .liveliness()
        .declare_subscriber(keys.alive_sim())
        .history(true)
        .callback(move |sample| {
            let _ = txl.send(Event::SimAlive(sample.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(z)?;
    drop(tx);
    // Lockstep must not lose a command; in real time only the latest one matters, and a command
    // that cannot go out (a cut link) must not block the control loop.
    let command_cc = if lockstep {
        CongestionControl::Block
    } else {
        CongestionControl::Drop
    };
    let command_pub = session
        .declare_publisher(keys.robot(id, RobotChannel::Command))
        .congestion_control(command_cc)
        .wait()
        .map_err(z)?;
    // A robot leader's waypoint loop runs on this telemetry: in lockstep it is not dropped.
    let telemetry_pub = session
        .declare_publisher(keys.robot(id, RobotChannel::Telemetry))
        .congestion_control(command_cc)
        .wait()
        .map_err(z)?;
    // Declared last: the sim-server starts stepping once it sees this token, so the subscribers
    // above are in place by then.
    let _token = session
        .liveliness()
        .declare_token(keys.alive_agent(id))
        .wait()
        .map_err(z)?;
    // The complete list of what this process reads: its own robot's keys only (and the
    // sim-server's liveliness).
    tracing::info!(robot = %id, role = ?brain.agent.role(), "agent up; subscriptions: {sensors_key} {cmd_vel_key} {}", keys.alive_sim());

    let mut bad = BadMessages::default();
    let mut answered = 0u64;
    let mut cmd_vel_timeouts = 0u64;
    let mut stats = AgentStats::default();
    let mut link = Link::default();
    let mut last_tick: Option<u64> = None;
    let mut last_frame_at: Option<Instant> = None;
    let cmd_vel_wait = Duration::from_secs_f64(scenario.lockstep_timeout_s / 2.0);
    let stale_after = Duration::from_secs_f64((4.0 * scenario.stale_command_s).max(0.2));
    let reason = loop {
        if shutdown.requested() {
            break "interrupted".to_string();
        }
        let ev = match rx.recv_timeout(Duration::from_millis(5)) {
            Ok(ev) => Some(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => break "subscribers closed".to_string(),
        };
        // Checked on every event, not only on silence: velocity windows may keep coming from a
        // leader that is still reachable while the sim-server is not.
        let stale_for = last_frame_at.map(|t| t.elapsed());
        if !lockstep && !link.stale && stale_for.is_some_and(|d| d > stale_after) {
            link.stale = true;
            link.stale_events += 1;
            let tick = last_tick.unwrap_or(0);
            tracing::warn!(
                last_tick = tick,
                stale_ms = stale_for.unwrap_or_default().as_secs_f64() * 1e3,
                count = link.stale_events,
                "sensor data stale: robot made safe (damping)"
            );
            let safe = JointCommand {
                robot: id,
                tick,
                mode: CommandMode::Damp,
                tau_nm: Vec::new(),
            };
            let _ = command_pub.put(encode(&safe)).wait();
        }
        let Some(ev) = ev else { continue };
        let mut frame = match ev {
            Event::Bad(key, why) => {
                bad.record(&key, &why);
                continue;
            }
            Event::Window(w) => {
                brain.on_window(w);
                continue;
            }
            Event::SimAlive(up) => {
                link.on_sim_alive(up);
                continue;
            }
            Event::Sim(SimToAgent::Shutdown { reason }) => break reason,
            Event::Sim(SimToAgent::Sensors(frame)) => frame,
        };
        let mut pending_shutdown = None;
        if !lockstep {
            // Real time: answer only the newest frame that has arrived.
            while let Ok(ev) = rx.try_recv() {
                match ev {
                    Event::Bad(key, why) => bad.record(&key, &why),
                    Event::Window(w) => brain.on_window(w),
                    Event::SimAlive(up) => link.on_sim_alive(up),
                    Event::Sim(SimToAgent::Shutdown { reason }) => pending_shutdown = Some(reason),
                    Event::Sim(SimToAgent::Sensors(newer)) => {
                        link.skipped += 1;
                        frame = newer;
                    }
                }
            }
        }
        if let Some(reason) = pending_shutdown {
            break reason;
        }
        if link.stale {
            let back = *link.back_at.get_or_insert_with(Instant::now);
            if back.elapsed() < RESYNC {
                link.skipped += 1;
                continue;
            }
        }
        let restart = match last_tick {
            // The sim-server sent this tick again (this agent came up while it waited).
            Some(t) if frame.tick == t && !link.sim_lost => {
                link.skipped += 1;
                continue;
            }
            Some(t) if frame.tick < t => Some("the tick went backwards: new episode"),
            _ if link.sim_lost => Some("first frame from the sim-server after it came back"),
            _ if link.stale => Some("sensor data back after being stale"),
            None if frame.sim_time_s >= JOIN_AFTER_S => Some("joined a running episode"),
            _ => None,
        };
        if let Some(why) = restart {
            let recover = (frame.sim_time_s >= JOIN_AFTER_S).then_some(&frame);
            merge(&mut stats, brain.agent.stats());
            brain = Brain::new(&scenario, id, recover)?;
            let lying = brain.recovery.as_ref().is_some_and(|r| r.rising());
            tracing::warn!(
                tick = frame.tick,
                lying,
                stale_for_s = last_frame_at.map_or(0.0, |t| t.elapsed().as_secs_f64()),
                stand_up_first = recover.is_some(),
                "re-initialising from the current state: {why}"
            );
            link.reinits += 1;
            link.sim_lost = false;
            link.stale = false;
            link.back_at = None;
        }
        last_tick = Some(frame.tick);
        last_frame_at = Some(Instant::now());

        // Lockstep leader: hold the answer until a velocity window covers this tick.
        let deadline = Instant::now() + cmd_vel_wait;
        while brain.agent.needs_cmd_vel(frame.tick) && pending_shutdown.is_none() {
            let now = Instant::now();
            if now >= deadline {
                cmd_vel_timeouts += 1;
                tracing::warn!(
                    tick = frame.tick,
                    "no velocity command for this tick: standing still"
                );
                break;
            }
            match rx.recv_timeout(deadline - now) {
                Ok(Event::Window(w)) => brain.on_window(w),
                Ok(Event::Bad(key, why)) => bad.record(&key, &why),
                Ok(Event::SimAlive(up)) => link.on_sim_alive(up),
                Ok(Event::Sim(SimToAgent::Shutdown { reason })) => pending_shutdown = Some(reason),
                // The sim-server moved on without this tick's answer (it was not waiting for
                // this agent yet, or timed out): answer the newer frame instead.
                Ok(Event::Sim(SimToAgent::Sensors(newer))) if newer.tick > frame.tick => {
                    link.skipped += 1;
                    last_tick = Some(newer.tick);
                    frame = newer;
                }
                // The same tick again (sent once more for an agent that just came up), or older.
                Ok(Event::Sim(SimToAgent::Sensors(_))) => link.skipped += 1,
                Err(_) => {}
            }
        }
        if let Some(reason) = pending_shutdown {
            break reason;
        }
        let step = brain.recovery.as_mut().map(|r| r.step(&frame));
        let out = match step {
            Some(RecoveryStep::Rise(tau_nm)) => {
                let rise_cmd = JointCommand {
                    robot: id,
                    tick: frame.tick,
                    mode: CommandMode::Torque,
                    tau_nm,
                };
                command_pub.put(encode(&rise_cmd)).wait().map_err(z)?;
                answered += 1;
                continue;
            }
            Some(RecoveryStep::Stand {
                output,
                rising_again,
            }) => {
                if let Some(off) = rising_again {
                    tracing::warn!(
                        tick = frame.tick,
                        off_home_rad = off,
                        height_m = frame.ground_truth.pos_m[2],
                        "not standing: rising again"
                    );
                }
                output
            }
            step => {
                if let Some(RecoveryStep::Done { stood_s, standing }) = step {
                    tracing::warn!(
                        tick = frame.tick,
                        stood_s,
                        standing,
                        height_m = frame.ground_truth.pos_m[2],
                        "stood up: walking again"
                    );
                    if let Some(r) = brain.recovery.take() {
                        merge(&mut stats, r.stand().stats());
                    }
                }
                if lockstep {
                    // Deterministic: a plan is installed exactly at its due tick.
                    if brain.agent.plan_due(frame.tick).is_some() {
                        let (t, plan) = brain
                            .plan_rx
                            .recv_timeout(Duration::from_secs(10))
                            .context("the MPC thread did not answer within 10 s")?;
                        brain.agent.install_plan(t, plan);
                    }
                } else {
                    while let Ok((t, plan)) = brain.plan_rx.try_recv() {
                        brain.agent.install_plan(t, plan);
                    }
                }
                brain.agent.step(&frame)
            }
        };
        if let Some(req) = out.mpc_request {
            if let Some(tx) = &brain.req_tx {
                tx.send(req).context("the MPC thread stopped")?;
            }
        }
        command_pub.put(encode(&out.command)).wait().map_err(z)?;
        answered += 1;
        if let Some(t) = out.telemetry {
            let _ = telemetry_pub.put(encode(&t)).wait();
        }
    };
    merge(&mut stats, brain.agent.stats());
    if let Some(r) = &brain.recovery {
        merge(&mut stats, r.stand().stats());
    }
    let st = stats;
    let mut margins = st.zmp_margins_m.clone();
    margins.sort_by(f64::total_cmp);
    let mut solve = st.solve_ms.clone();
    solve.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        (!solve.is_empty()).then(|| solve[((solve.len() - 1) as f64 * p).round() as usize])
    };
    let report = AgentReport {
        robot: id,
        ticks_answered: answered,
        bad_messages: bad.count(),
        cmd_vel_timeouts,
        mpc_solve_ms_median: pct(0.5),
        mpc_solve_ms_p99: pct(0.99),
        mpc_failures: st.mpc_failures,
        mpc_solves: solve.len() as u64,
        stand_fallback_ticks: st.stand_fallback_ticks,
        clipped_joint_ticks: st.clipped_joint_ticks,
        zmp_margin_min_m: margins.first().copied(),
        zmp_margin_p5_m: (!margins.is_empty())
            .then(|| margins[((margins.len() - 1) as f64 * 0.05).round() as usize]),
        zmp_inside_fraction: (!margins.is_empty())
            .then(|| margins.iter().filter(|m| **m >= 0.0).count() as f64 / margins.len() as f64),
    };
    session
        .put(keys.robot(id, RobotChannel::Report), encode(&report))
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(z)
        .context("publishing the report")?;
    tracing::info!(
        answered,
        bad = bad.count(),
        cmd_vel_timeouts,
        stale_sensor_events = link.stale_events,
        reinits = link.reinits,
        skipped_frames = link.skipped,
        "agent stopping: {reason}"
    );
    std::thread::sleep(Duration::from_millis(200));
    let _ = session.close().wait();
    Ok(())
}
