//! `pacc run`: one host's run of a scenario. Starts `pacc-sim`, one `pacc-agent` per robot and
//! `pacc-leader` as separate OS processes (each with its own Zenoh session), records the reports
//! they publish, shows progress, stops them at the end or on Ctrl-C, and writes
//! `<out>/metrics.json` and `<out>/logs/<process>.log`.
//!
//! Networking by default: the launcher's session listens on a free loopback port; every child is
//! a Zenoh peer that connects to it, listens on loopback itself, and finds the other peers by
//! gossip, with multicast scouting off (nothing leaves the host). With `--zenoh-config FILE`
//! every process uses that file instead.
//!
//! By idea: [`plan`] decides what starts (binaries, command lines, endpoints), [`child`] starts
//! it, [`supervisor`] watches the children and decides the outcome, [`reports`] is what is
//! heard on Zenoh, [`recording`] and [`progress`] keep and show it, [`outputs`] writes the
//! results.

pub mod child;
pub mod outputs;
pub mod plan;
pub mod progress;
pub mod recording;
pub mod reports;
pub mod supervisor;

use crate::metrics::Metrics;
use crate::recorder::Recorder;
use crate::view_teleop::OperatorOut;
use anyhow::{Context, Result};
use pacc_protocol::keys::Keys;
use pacc_protocol::scenario::Scenario;
use pacc_protocol::WorldName;
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::Shutdown;
use plan::{Bins, ChildPlan};
use std::path::{Path, PathBuf};
use zenoh::Wait;

/// What `pacc run` was asked to do.
#[derive(Debug, Clone, clap::Args)]
pub struct RunArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Output folder (metrics.json, logs/).
    #[arg(long)]
    pub out: PathBuf,
    /// World name on Zenoh (default: scenario name plus a unique suffix).
    #[arg(long)]
    pub world: Option<String>,
    /// Duration, binaries and network of the processes.
    #[command(flatten)]
    pub launch: LaunchOptions,
    /// Loopback port the launcher's Zenoh peer listens on (default: a free one).
    #[arg(long)]
    pub port: Option<u16>,
    /// Drive the leader from this terminal.
    #[arg(long)]
    pub teleop: bool,
    /// Drive the leader from a gamepad (Linux's joystick device, e.g. /dev/input/js0).
    #[arg(long, value_name = "DEVICE")]
    pub gamepad: Option<PathBuf>,
    /// Render `run.mp4` after the run (`pacc render OUT` makes it later for any run).
    #[arg(long)]
    pub video: bool,
    /// Serve the run live to Foxglove on its WebSocket, on loopback (ws://127.0.0.1:PORT;
    /// 8765 when the port is left out).
    #[arg(long, value_name = "PORT", num_args = 0..=1, default_missing_value = "8765")]
    pub foxglove: Option<u16>,
    /// Let Foxglove's Teleop panel drive the leader: the live server takes JSON
    /// `geometry_msgs/Twist` messages from its clients (topic of your choice, e.g. /cmd_vel)
    /// and the leader follows them, each for 1.5 s (dead-man). Needs --foxglove.
    #[arg(long, requires = "foxglove", conflicts_with_all = ["teleop", "gamepad"])]
    pub foxglove_teleop: bool,
    /// A lockstep run at most at real speed (to watch it live). Driving the leader (`--teleop`,
    /// `--gamepad`, `--foxglove-teleop`) paces the run too.
    #[arg(long)]
    pub paced: bool,
    /// No progress bar (runs side by side in `pacc sweep --jobs`).
    #[arg(skip)]
    pub quiet: bool,
}

/// The options of a launch that `pacc run` and `pacc sweep` share.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct LaunchOptions {
    /// Override the scenario's duration.
    #[arg(long)]
    pub duration_s: Option<f64>,
    /// Folder holding pacc-sim, pacc-agent and pacc-leader (default: this binary's folder).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// A Zenoh configuration file for every process (default: peers on loopback).
    #[arg(long)]
    pub zenoh_config: Option<PathBuf>,
}

/// Held from a loopback port's pick to the launcher's peer listening on it.
static PORT_PICK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// The launcher's session and how the children join it: the given configuration file, or
/// loopback peers connecting to the launcher's port.
fn open_network(args: &RunArgs) -> Result<(zenoh::Session, ZenohArgs)> {
    // Side by side (`pacc sweep --jobs`): no other run of this process may take the port between
    // its pick and this peer listening on it (another process's connection still can: the pick
    // is retried).
    let _pick = PORT_PICK.lock().unwrap_or_else(|e| e.into_inner());
    if let Some(file) = &args.launch.zenoh_config {
        let file = std::fs::canonicalize(file)
            .with_context(|| format!("Zenoh config {}", file.display()))?;
        let z = plan::from_config_file(file);
        return Ok((z.open()?, z));
    }
    let (port, session) = match args.port {
        Some(p) => (p, plan::launcher_listens_on(p).open()?),
        // Another process may take a picked port first: pick again.
        None => {
            pacc_runtime::net::open_on_a_free_port(pacc_runtime::net::free_loopback_port, |p| {
                plan::launcher_listens_on(p).open()
            })?
        }
    };
    Ok((session, plan::child_connects_to(port)))
}

/// The folder of the process binaries: `given`, else this binary's own folder.
pub fn bin_dir(given: Option<&Path>) -> Result<PathBuf> {
    match given {
        Some(d) => Ok(d.to_path_buf()),
        None => Ok(std::env::current_exe()?
            .parent()
            .context("launcher has no folder")?
            .to_path_buf()),
    }
}

/// Runs a scenario; returns the metrics (also written to `<out>/metrics.json`).
pub fn run(args: &RunArgs, shutdown: &Shutdown) -> Result<Metrics> {
    let mut scenario = Scenario::from_path(&args.scenario)?;
    if let Some(d) = args.launch.duration_s {
        scenario.duration_s = d;
        scenario.validate()?;
    }
    let scenario_path = std::fs::canonicalize(&args.scenario)
        .with_context(|| format!("scenario {}", args.scenario.display()))?;
    let world = WorldName::new(
        args.world
            .clone()
            .unwrap_or_else(|| plan::default_world(&scenario.name)),
    )?;
    let keys = Keys::new(world.clone());
    let bin_dir = bin_dir(args.launch.bin_dir.as_deref())?;
    let bins = Bins::find(&bin_dir)?;
    std::fs::create_dir_all(args.out.join("logs"))
        .with_context(|| format!("creating {}", args.out.display()))?;

    let (session, child_net) = open_network(args)?;
    let (_subscriptions, mut inbox) = reports::subscribe(&session, &keys)?;
    // The Teleop panel's commands go out on the launcher's own session.
    let operator = args
        .foxglove_teleop
        .then(|| OperatorOut::on_zenoh(&session, keys.operator_cmd_vel()))
        .transpose()?;
    let recorder = Recorder::new(&args.out, args.foxglove, operator)?;
    if let Some(port) = recorder.live_port() {
        tracing::info!("Foxglove: open a connection to ws://127.0.0.1:{port}");
        if args.foxglove_teleop {
            tracing::info!("Foxglove: a Teleop panel publishing geometry_msgs/Twist drives the leader (1.5 s dead-man)");
        }
    }

    let snapshots_json = std::path::absolute(args.out.join("snapshots.json"))?;
    let frames_json = std::path::absolute(args.out.join(outputs::FRAMES_FILE))?;
    let specs = ChildPlan {
        scenario: &scenario_path,
        world: world.as_str(),
        robots: scenario.robots.iter().map(|r| r.id).collect(),
        net: &child_net,
        snapshots: &snapshots_json,
        frames: &frames_json,
        duration_s: args.launch.duration_s,
        teleop: args.teleop,
        gamepad: args.gamepad.as_deref(),
        remote: args.foxglove_teleop,
        paced: args.paced || args.teleop || args.gamepad.is_some() || args.foxglove_teleop,
    }
    .children(&bins);
    let mut procs = child::spawn_all(&specs, &args.out)?;
    tracing::info!(world = %world, processes = procs.len(), out = %args.out.display(), "started");

    let progress = progress::Progress::new(scenario.total_ticks(), args.quiet);
    let mut recording = recording::Recording::new(recorder, progress);
    let verdict = supervisor::supervise(
        &mut procs,
        scenario.robots.len(),
        &supervisor::WallClock,
        &mut inbox,
        shutdown,
        &mut recording,
    );
    let metrics = outputs::Outputs {
        out: &args.out,
        bin_dir: &bin_dir,
        snapshots_json: &snapshots_json,
        video: args.video,
    }
    .write(world.as_str(), &scenario, verdict, &recording.recorder)?;
    let _ = session.close().wait();
    Ok(metrics)
}
