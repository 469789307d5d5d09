//! `pacc-agent`: one robot's agent process. Subscribes only to its own robot's keys.
use anyhow::{Context, Result};
use clap::Parser;
use pacc_agent::mpc::solver::Mpc;
use pacc_agent::mpc::MpcPlan;
use pacc_agent::node::MpcRequest;
use pacc_agent::Agent;
use pacc_deploy::net::ZenohArgs;
use pacc_deploy::process::{init_logging, BadMessages, Shutdown};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::AgentReport;
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use pacc_protocol::scenario::{Scenario, StepMode};
use pacc_protocol::{decode, encode, RobotId};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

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
}

fn main() -> Result<()> {
    init_logging();
    let cli = Cli::parse();
    let shutdown = Shutdown::install()?;
    let scenario = Scenario::from_path(&cli.scenario)?;
    let id = RobotId(cli.robot_id);
    let mut agent = Agent::new(&scenario, id)?;
    let world = scenario.world_name(cli.world.as_deref())?;
    let keys = Keys::new(world);
    let session = cli.zenoh.open()?;
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");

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
    drop(tx);
    let command_pub = session
        .declare_publisher(keys.robot(id, RobotChannel::Command))
        .congestion_control(CongestionControl::Block)
        .wait()
        .map_err(z)?;
    let telemetry_pub = session
        .declare_publisher(keys.robot(id, RobotChannel::Telemetry))
        .wait()
        .map_err(z)?;
    // Declared last: the sim-server starts stepping once it sees this token, so the subscribers
    // above are in place by then.
    let _token = session
        .liveliness()
        .declare_token(keys.alive_agent(id))
        .wait()
        .map_err(z)?;
    // The complete list of what this process reads: its own robot's keys only.
    tracing::info!(robot = %id, role = ?agent.role(), "agent up; subscriptions: {sensors_key} {cmd_vel_key}");

    // The MPC runs in its own thread; the control loop hands it requests and installs plans.
    let (req_tx, req_rx) = mpsc::channel::<MpcRequest>();
    let (plan_tx, plan_rx) = mpsc::channel::<(f64, MpcPlan)>();
    if let Some((model, settings)) = agent.mpc_setup() {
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
    }
    let lockstep = scenario.step_mode == StepMode::Lockstep;
    let mut bad = BadMessages::default();
    let mut answered = 0u64;
    let mut cmd_vel_timeouts = 0u64;
    let cmd_vel_wait = Duration::from_secs_f64(scenario.lockstep_timeout_s / 2.0);
    let reason = loop {
        if shutdown.requested() {
            break "interrupted".to_string();
        }
        let ev = match rx.recv_timeout(Duration::from_millis(100)) {
            Ok(ev) => ev,
            Err(mpsc::RecvTimeoutError::Timeout) => continue,
            Err(mpsc::RecvTimeoutError::Disconnected) => break "subscribers closed".to_string(),
        };
        match ev {
            Event::Bad(key, why) => bad.record(&key, &why),
            Event::Window(w) => agent.on_window(w),
            Event::Sim(SimToAgent::Shutdown { reason }) => break reason,
            Event::Sim(SimToAgent::Sensors(frame)) => {
                // Lockstep leader: hold the answer until a velocity window covers this tick.
                let deadline = Instant::now() + cmd_vel_wait;
                let mut pending_shutdown = None;
                while agent.needs_cmd_vel(frame.tick) && pending_shutdown.is_none() {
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
                        Ok(Event::Window(w)) => agent.on_window(w),
                        Ok(Event::Bad(key, why)) => bad.record(&key, &why),
                        Ok(Event::Sim(SimToAgent::Shutdown { reason })) => {
                            pending_shutdown = Some(reason)
                        }
                        Ok(Event::Sim(SimToAgent::Sensors(newer))) => {
                            tracing::warn!(
                                tick = newer.tick,
                                "sensor frame while waiting for a velocity command: dropped"
                            );
                        }
                        Err(_) => {}
                    }
                }
                if let Some(reason) = pending_shutdown {
                    break reason;
                }
                if lockstep {
                    // Deterministic: a plan is installed exactly at its due tick.
                    if agent.plan_due(frame.tick).is_some() {
                        let (t, plan) = plan_rx
                            .recv_timeout(Duration::from_secs(10))
                            .context("the MPC thread did not answer within 10 s")?;
                        agent.install_plan(t, plan);
                    }
                } else {
                    while let Ok((t, plan)) = plan_rx.try_recv() {
                        agent.install_plan(t, plan);
                    }
                }
                let out = agent.step(&frame);
                if let Some(req) = out.mpc_request {
                    req_tx.send(req).context("the MPC thread stopped")?;
                }
                command_pub.put(encode(&out.command)).wait().map_err(z)?;
                answered += 1;
                if let Some(t) = out.telemetry {
                    let _ = telemetry_pub.put(encode(&t)).wait();
                }
            }
        }
    };
    let st = agent.stats();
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
        "agent stopping: {reason}"
    );
    std::thread::sleep(Duration::from_millis(200));
    let _ = session.close().wait();
    Ok(())
}
