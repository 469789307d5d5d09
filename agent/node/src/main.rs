//! `pacc-agent`: one robot's agent process. It wires the agent's loop
//! ([`pacc_agent::process::run`]: staleness, resync, episode restarts, the supervisor) to Zenoh
//! ([`zenoh_bus::ZenohBus`]: this robot's keys only, plus the sim-server's liveliness).
use anyhow::Result;
use clap::Parser;
use pacc_agent::process::{self, Supervisor, SystemClock};
use pacc_protocol::keys::Keys;
use pacc_protocol::scenario::{Scenario, StepMode};
use pacc_protocol::RobotId;
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::{exit_status, init_logging, Shutdown};
use std::path::PathBuf;
use std::process::ExitCode;

mod zenoh_bus;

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

fn main() -> ExitCode {
    init_logging();
    exit_status(drive(Cli::parse()))
}

fn drive(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install()?;
    let scenario = Scenario::from_path(&cli.scenario)?;
    let id = RobotId(cli.robot_id);
    let supervisor = Supervisor::new(&scenario, id)?;
    let keys = Keys::new(scenario.world_name(cli.world.as_deref())?);
    let lockstep = scenario.step_mode == StepMode::Lockstep;
    let mut bus = zenoh_bus::ZenohBus::open(cli.zenoh.open()?, &keys, id, lockstep)?;
    tracing::info!(robot = %id, role = ?supervisor.role(), "agent up; subscriptions: {}", bus.subscriptions());
    let out = process::run(supervisor, &mut bus, &SystemClock, &|| shutdown.requested())?;
    let n = &out.counters;
    tracing::info!(
        answered = n.answered,
        bad = n.bad,
        cmd_vel_timeouts = n.cmd_vel_timeouts,
        stale_sensor_events = n.stale_events,
        reinits = n.reinits,
        skipped_frames = n.skipped,
        "agent stopping: {}",
        out.reason
    );
    bus.close();
    Ok(())
}
