//! `pacc-leader`: publishes the operator's velocity commands as tick windows.
use anyhow::Result;
use clap::Parser;
use pacc_leader::plan::Route;
use pacc_leader::zenoh_bus::ZenohBus;
use pacc_protocol::keys::Keys;
use pacc_protocol::scenario::{LeaderInput, Scenario};
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::{exit_status, init_logging, Shutdown};
use std::path::PathBuf;
use std::process::ExitCode;
use zenoh::Wait;

/// Operator commands for a PACC run.
#[derive(Parser, Debug)]
#[command(name = "pacc-leader", version)]
struct Cli {
    /// Scenario file (TOML): the leader section.
    #[arg(long)]
    scenario: PathBuf,
    /// World name (key prefix); defaults to the scenario name.
    #[arg(long)]
    world: Option<String>,
    /// Drive from the terminal instead of the scenario's script.
    #[arg(long)]
    teleop: bool,
    /// Drive from a gamepad, Linux's joystick device (e.g. /dev/input/js0): left stick speed,
    /// right stick turn, the left shoulder button held as dead-man.
    #[arg(long, value_name = "DEVICE")]
    gamepad: Option<PathBuf>,
    /// Drive from a remote operator's commands on `pacc/<world>/operator/cmd_vel` (Foxglove's
    /// Teleop panel through `pacc run --foxglove-teleop`); each holds for 1.5 s (dead-man).
    #[arg(long, conflicts_with_all = ["teleop", "gamepad"])]
    remote: bool,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn main() -> ExitCode {
    init_logging();
    exit_status(lead(Cli::parse()))
}

fn lead(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install()?;
    let scenario = Scenario::from_path(&cli.scenario)?;
    let keys = Keys::new(scenario.world_name(cli.world.as_deref())?);
    let route = Route::of(&scenario, &keys)?;
    let keys_teleop = cli.teleop || scenario.leader.input == LeaderInput::Teleop;
    let teleop = keys_teleop || cli.gamepad.is_some() || cli.remote;
    let session = cli.zenoh.open()?;
    // Keys act on press; the terminal is put back when this guard goes, however `lead` ends.
    let _terminal = keys_teleop
        .then(pacc_leader::terminal::KeyTerminal::stdin)
        .flatten();
    let mut bus = ZenohBus::open(
        &session,
        &keys,
        &route,
        keys_teleop,
        cli.gamepad.as_deref(),
        cli.remote,
    )?;
    tracing::info!(targets = ?route.targets, teleop, "leader up");
    pacc_leader::run::run(&scenario, &route, teleop, &mut bus, &shutdown)?;
    drop(bus);
    let _ = session.close().wait();
    Ok(())
}
