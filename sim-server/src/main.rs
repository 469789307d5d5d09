//! `pacc-sim`: the sim-server of a PACC run.
use anyhow::{Context, Result};
use clap::Parser;
use pacc_protocol::keys::Keys;
use pacc_protocol::scenario::Scenario;
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::{exit_status, init_logging, Shutdown};
use pacc_sim::server::{serve, SimOptions};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Runs the MuJoCo world of a scenario, stepping it with the agents over Zenoh.
#[derive(Parser, Debug)]
#[command(name = "pacc-sim", version)]
struct Cli {
    /// Scenario file (TOML).
    #[arg(long)]
    scenario: PathBuf,
    /// World name (key prefix); defaults to the scenario name.
    #[arg(long)]
    world: Option<String>,
    /// Override the scenario's duration.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Do not wait for the leader process before starting.
    #[arg(long)]
    no_wait_leader: bool,
    /// Write the end-of-run report as JSON to this file too.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Record evenly spaced snapshots of the run into this JSON file (render them with
    /// `pacc-snapshots`).
    #[arg(long)]
    snapshots: Option<PathBuf>,
    /// Number of snapshots.
    #[arg(long, default_value_t = 6)]
    snapshot_count: usize,
    /// Record the run's states for a video into this file (render it with `pacc-video`).
    #[arg(long)]
    frames: Option<PathBuf>,
    /// Video frames per simulated second.
    #[arg(long, default_value_t = 30.0)]
    frames_per_s: f64,
    /// Lockstep at most at real speed (for an operator or a live viewer); the run stays
    /// lockstep, so a slow machine slows it down instead of missing ticks.
    #[arg(long)]
    paced: bool,
    #[command(flatten)]
    zenoh: ZenohArgs,
}

fn write(path: &Path, json: String) -> Result<()> {
    std::fs::write(path, json).with_context(|| format!("writing {}", path.display()))
}

fn main() -> ExitCode {
    init_logging();
    exit_status(simulate(Cli::parse()))
}

fn simulate(cli: Cli) -> Result<()> {
    let shutdown = Shutdown::install()?;
    let mut scenario = Scenario::from_path(&cli.scenario)?;
    if let Some(d) = cli.duration_s {
        scenario.duration_s = d;
        scenario.validate()?;
    }
    let world = scenario.world_name(cli.world.as_deref())?;
    let session = cli.zenoh.open()?;
    let options = SimOptions {
        wait_for_leader: !cli.no_wait_leader,
        snapshots: cli.snapshots.as_ref().map_or(0, |_| cli.snapshot_count),
        frames_per_s: cli.frames.as_ref().map(|_| cli.frames_per_s),
        paced: cli.paced,
    };
    anyhow::ensure!(
        cli.frames_per_s > 0.0 && cli.frames_per_s <= 120.0,
        "--frames-per-s {}: between 0 and 120",
        cli.frames_per_s
    );
    let out = serve(&session, &Keys::new(world), &scenario, &options, &shutdown)?;
    let report = out.report;
    if let Some(path) = &cli.snapshots {
        write(path, serde_json::to_string(&out.snapshots)?)?;
    }
    if let Some(path) = &cli.frames {
        write(path, serde_json::to_string(&out.frames)?)?;
    }
    if let Some(path) = &cli.report {
        write(path, serde_json::to_string_pretty(&report)?)?;
    }
    std::thread::sleep(std::time::Duration::from_millis(200));
    let _ = zenoh::Wait::wait(session.close());
    if !report.completed {
        anyhow::bail!(
            "run not completed: {}",
            report.stop_reason.unwrap_or_default()
        );
    }
    Ok(())
}
