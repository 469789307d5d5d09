//! `pacc run`: one host's run of a scenario. Starts `pacc-sim`, one `pacc-agent` per robot and
//! `pacc-leader` as separate OS processes (each with its own Zenoh session), records the reports
//! they publish, shows progress, stops them at the end or on Ctrl-C, and writes
//! `<out>/metrics.json` and `<out>/logs/<process>.log`.
//!
//! Networking by default: the launcher's session listens on a free loopback port; every child is
//! a Zenoh peer that connects to it, listens on loopback itself, and finds the other peers by
//! gossip, with multicast scouting off (nothing leaves the host). With `--zenoh-config FILE`
//! every process uses that file instead.

use crate::metrics::{Metrics, ProcessOutcome};
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::{BadMessages, Shutdown};
use crate::recorder::Recorder;
use anyhow::{bail, Context, Result};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::report::{
    AgentReport, GroundTruth, PayloadTruth, SimReport, Telemetry,
};
use pacc_protocol::scenario::Scenario;
use pacc_protocol::{decode, WorldName};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{mpsc, Arc};
use std::time::{Duration, Instant};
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

struct Proc {
    name: String,
    log: String,
    child: Child,
    exit: Option<Option<i32>>,
}

impl Proc {
    fn poll(&mut self) -> Option<Option<i32>> {
        if self.exit.is_none() {
            if let Ok(Some(status)) = self.child.try_wait() {
                self.exit = Some(status.code());
            }
        }
        self.exit
    }

    fn terminate(&mut self) {
        if self.poll().is_none() {
            // SIGTERM on the real pid: the child flushes its log and exits cleanly.
            let pid = self.child.id() as libc::pid_t;
            // SAFETY: kill(2) with a pid we spawned and have not reaped.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
    }
}

enum Record {
    Telemetry(Box<Telemetry>),
    Payload(PayloadTruth),
    Truth(GroundTruth),
    Sim(SimReport),
    Agent(AgentReport),
    Clock(Clock),
    /// A message that did not decode: key and reason (counted and logged by the recorder).
    Bad(String, String),
}

/// A subscriber callback that decodes `T` and forwards it as a record, or forwards a `Bad`.
fn forward<T: serde::de::DeserializeOwned + 'static>(
    tx: mpsc::Sender<Record>,
    wrap: fn(T) -> Record,
) -> impl Fn(zenoh::sample::Sample) + Send + Sync + 'static {
    let tx = std::sync::Mutex::new(tx);
    move |s| {
        let rec = match decode::<T>(&s.payload().to_bytes()) {
            Ok(v) => wrap(v),
            Err(e) => Record::Bad(s.key_expr().as_str().to_string(), e.to_string()),
        };
        if let Ok(tx) = tx.lock() {
            let _ = tx.send(rec);
        }
    }
}

fn default_world(name: &str) -> String {
    let clean: String = name
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '_' {
                c
            } else {
                '_'
            }
        })
        .take(36)
        .collect();
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.subsec_nanos())
        .unwrap_or(0);
    // Runs side by side in one process (`pacc sweep --jobs`) get distinct names even if they
    // start within the same nanosecond.
    static RUNS: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let run = RUNS.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    format!("{clean}-{}-{nanos}-{run}", std::process::id())
}

fn find_bin(dir: &Path, name: &str) -> Result<PathBuf> {
    let p = dir.join(name);
    if !p.exists() {
        bail!(
            "{} not found in {} (build the workspace first: cargo build --release --workspace)",
            name,
            dir.display()
        );
    }
    Ok(p)
}

/// Renders the recorded snapshots into a numbered strip with `pacc-snapshots` (offscreen GL). A
/// machine without EGL loses only the picture: failures are logged, the run stands.
fn render_snapshots(bin_dir: &Path, json: &Path, png: &Path) {
    if !json.exists() {
        return;
    }
    let bin = bin_dir.join("pacc-snapshots");
    match Command::new(&bin).arg(json).arg("--out").arg(png).output() {
        Ok(o) if o.status.success() => tracing::info!("snapshots: {}", png.display()),
        Ok(o) => tracing::warn!(
            "snapshots not rendered ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => tracing::warn!("snapshots not rendered: {} ({e})", bin.display()),
    }
}

/// Held from a loopback port's pick to the launcher's peer listening on it.
static PORT_PICK: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Runs a scenario; returns the metrics (also written to `<out>/metrics.json`).
pub fn run(args: &RunArgs, shutdown: &Shutdown) -> Result<Metrics> {
    let mut scenario = Scenario::from_path(&args.scenario)?;
    if let Some(d) = args.launch.duration_s {
        scenario.duration_s = d;
        scenario.validate()?;
    }
    let scenario_path = std::fs::canonicalize(&args.scenario)?;
    let world = WorldName::new(
        args.world
            .clone()
            .unwrap_or_else(|| default_world(&scenario.name)),
    )?;
    let keys = Keys::new(world.clone());
    let bin_dir = match &args.launch.bin_dir {
        Some(d) => d.clone(),
        None => std::env::current_exe()?
            .parent()
            .context("launcher has no folder")?
            .to_path_buf(),
    };
    let bins = [
        find_bin(&bin_dir, "pacc-sim")?,
        find_bin(&bin_dir, "pacc-agent")?,
        find_bin(&bin_dir, "pacc-leader")?,
    ];
    std::fs::create_dir_all(args.out.join("logs"))
        .with_context(|| format!("creating {}", args.out.display()))?;

    // Side by side (`pacc sweep --jobs`): no other run of this process may take the port between
    // its pick and this peer listening on it (another process's connection still can: the pick
    // is retried).
    let pick = PORT_PICK.lock().unwrap_or_else(|e| e.into_inner());
    let (session, child_net) = match &args.launch.zenoh_config {
        Some(file) => {
            let z = ZenohArgs {
                zenoh_config: Some(std::fs::canonicalize(file)?),
                ..Default::default()
            };
            (z.open()?, z)
        }
        None => {
            let listen_on = |port: u16| ZenohArgs {
                mode: Some("peer".into()),
                listen: vec![format!("tcp/127.0.0.1:{port}")],
                no_multicast: true,
                ..Default::default()
            };
            let (port, session) = match args.port {
                Some(p) => (p, listen_on(p).open()?),
                // Another process may take a picked port first: pick again.
                None => pacc_runtime::net::open_on_a_free_port(pacc_runtime::net::free_loopback_port, |p| {
                    listen_on(p).open()
                })?,
            };
            (
                session,
                ZenohArgs {
                    mode: Some("peer".into()),
                    connect: vec![format!("tcp/127.0.0.1:{port}")],
                    listen: vec!["tcp/127.0.0.1:0".into()],
                    no_multicast: true,
                    ..Default::default()
                },
            )
        }
    };
    drop(pick);
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let (tx, rx) = mpsc::channel::<Record>();
    let t1 = tx.clone();
    let _sim_report = session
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
        .map_err(z)?;
    let t2 = tx.clone();
    let _agent_reports = session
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
        .map_err(z)?;
    let t3 = tx.clone();
    let _clock = session
        .declare_subscriber(keys.clock())
        .callback(forward::<Clock>(t3, Record::Clock))
        .wait()
        .map_err(z)?;
    let t4 = tx.clone();
    let _telemetry = session
        .declare_subscriber(keys.every_robot(RobotChannel::Telemetry))
        .callback(forward::<Telemetry>(t4, |t| Record::Telemetry(Box::new(t))))
        .wait()
        .map_err(z)?;
    let t5 = tx.clone();
    let _truth = session
        .declare_subscriber(keys.every_ground_truth())
        .callback(forward::<GroundTruth>(t5, Record::Truth))
        .wait()
        .map_err(z)?;
    let t6 = tx.clone();
    let _payload = session
        .declare_subscriber(keys.payload_truth())
        .callback(forward::<PayloadTruth>(t6, Record::Payload))
        .wait()
        .map_err(z)?;
    drop(tx);
    let mut recorder = Recorder::new(&args.out);

    let common = |extra: &[String]| -> Vec<String> {
        let mut v = vec![
            "--scenario".to_string(),
            scenario_path.display().to_string(),
            "--world".to_string(),
            world.to_string(),
        ];
        v.extend_from_slice(extra);
        v.extend(child_net.to_flags());
        v
    };
    let spawn = |name: &str, bin: &Path, argv: Vec<String>, stdin: Stdio| -> Result<Proc> {
        let log_rel = format!("logs/{name}.log");
        let log = File::create(args.out.join(&log_rel))?;
        let child = Command::new(bin)
            .args(&argv)
            .stdin(stdin)
            .stdout(log.try_clone()?)
            .stderr(log)
            .spawn()
            .with_context(|| format!("starting {}", bin.display()))?;
        Ok(Proc {
            name: name.to_string(),
            log: log_rel,
            child,
            exit: None,
        })
    };
    let mut procs = Vec::new();
    let snapshots_json = std::path::absolute(args.out.join("snapshots.json"))?;
    let mut sim_extra = vec![
        "--snapshots".to_string(),
        snapshots_json.display().to_string(),
    ];
    if let Some(d) = args.launch.duration_s {
        sim_extra.extend(["--duration-s".to_string(), d.to_string()]);
    }
    procs.push(spawn("sim", &bins[0], common(&sim_extra), Stdio::null())?);
    for r in &scenario.robots {
        let name = format!("agent-{}", r.id);
        procs.push(spawn(
            &name,
            &bins[1],
            common(&["--robot-id".into(), r.id.to_string()]),
            Stdio::null(),
        )?);
    }
    let leader_extra: Vec<String> = if args.teleop {
        vec!["--teleop".into()]
    } else {
        vec![]
    };
    let leader_stdin = if args.teleop {
        Stdio::inherit()
    } else {
        Stdio::null()
    };
    procs.push(spawn(
        "leader",
        &bins[2],
        common(&leader_extra),
        leader_stdin,
    )?);
    tracing::info!(world = %world, processes = procs.len(), out = %args.out.display(), "started");

    let total = scenario.total_ticks();
    let bar = if args.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        indicatif::ProgressBar::new(total)
    };
    bar.set_length(total);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} ticks  {msg}")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let last_tick = Arc::new(AtomicU64::new(0));
    let mut sim_report = None;
    let mut agent_reports: Vec<AgentReport> = Vec::new();
    let mut problem: Option<String> = None;
    let mut interrupted_at: Option<Instant> = None;
    let mut recorder_bad = BadMessages::default();
    let mut handle = |rec: Record,
                      sim_report: &mut Option<SimReport>,
                      agents: &mut Vec<AgentReport>| match rec {
        Record::Telemetry(t) => recorder.telemetry(&t),
        Record::Truth(g) => recorder.ground_truth(&g),
        Record::Payload(p) => recorder.payload(&p),
        Record::Sim(r) => *sim_report = Some(r),
        Record::Agent(a) => {
            agents.retain(|x| x.robot != a.robot);
            agents.push(a);
        }
        Record::Bad(key, why) => bar.suspend(|| recorder_bad.record(&key, &why)),
        Record::Clock(c) => {
            last_tick.store(c.tick, Ordering::Relaxed);
            bar.set_position(c.tick);
            let state = match c.state {
                RunState::Waiting => "waiting for agents",
                RunState::Running => "running",
                RunState::Finished => "finished",
            };
            bar.set_message(format!("t = {:.2} s  {state}", c.sim_time_s));
        }
    };

    // Run until the sim-server exits.
    loop {
        if let Ok(rec) = rx.recv_timeout(Duration::from_millis(100)) {
            handle(rec, &mut sim_report, &mut agent_reports);
        }
        if shutdown.requested() && interrupted_at.is_none() {
            bar.suspend(|| tracing::warn!("interrupted: stopping the run"));
            problem.get_or_insert_with(|| "interrupted".into());
            interrupted_at = Some(Instant::now());
            procs[0].terminate();
        }
        if procs[0].poll().is_some() {
            break;
        }
        if let Some(at) = interrupted_at {
            if at.elapsed() > Duration::from_secs(10) {
                break;
            }
        }
        if problem.is_none() {
            if let Some(p) = procs[1..]
                .iter_mut()
                .find_map(|p| matches!(p.poll(), Some(c) if c != Some(0)).then_some(p))
            {
                let msg = format!(
                    "{} exited early with code {:?} (see {})",
                    p.name,
                    p.exit.flatten(),
                    p.log
                );
                bar.suspend(|| tracing::error!("{msg}"));
                problem = Some(msg);
                procs[0].terminate();
            }
        }
    }
    // Collect the reports, then let the others finish (they stop on the sim's shutdown message).
    let deadline = Instant::now() + Duration::from_secs(5);
    while Instant::now() < deadline
        && (sim_report.is_none() || agent_reports.len() < scenario.robots.len())
    {
        if let Ok(rec) = rx.recv_timeout(Duration::from_millis(50)) {
            handle(rec, &mut sim_report, &mut agent_reports);
        }
        if procs[1..].iter_mut().all(|p| p.poll().is_some()) && sim_report.is_some() {
            while let Ok(rec) = rx.try_recv() {
                handle(rec, &mut sim_report, &mut agent_reports);
            }
            break;
        }
    }
    bar.finish_and_clear();
    recorder.finish();
    if recorder.write_errors > 0 {
        tracing::warn!(
            errors = recorder.write_errors,
            "some CSV rows could not be written"
        );
    }
    if recorder_bad.count() > 0 {
        tracing::warn!(
            refused = recorder_bad.count(),
            "recorder: messages that did not decode"
        );
    }
    let deadline = Instant::now() + Duration::from_secs(10);
    let mut termed = false;
    while procs.iter_mut().any(|p| p.poll().is_none()) {
        if Instant::now() > deadline {
            for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
                tracing::warn!("{} did not stop: killing it", p.name);
                let _ = p.child.kill();
                let _ = p.child.wait();
                p.exit = Some(None);
            }
            break;
        }
        if !termed && Instant::now() + Duration::from_secs(7) > deadline {
            procs.iter_mut().for_each(Proc::terminate);
            termed = true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let outcomes: Vec<ProcessOutcome> = procs
        .iter()
        .map(|p| ProcessOutcome {
            name: p.name.clone(),
            exit_code: p.exit.flatten(),
            log: p.log.clone(),
        })
        .collect();
    if problem.is_none() {
        if let Some(p) = outcomes.iter().find(|p| p.exit_code != Some(0)) {
            problem = Some(format!(
                "{} exited with code {:?} (see {})",
                p.name, p.exit_code, p.log
            ));
        }
    }
    let sim = match sim_report {
        Some(r) => r,
        None => {
            problem.get_or_insert_with(|| "the sim-server's report never arrived".into());
            SimReport {
                scenario: scenario.name.clone(),
                completed: false,
                stop_reason: None,
                sim_time_s: last_tick.load(Ordering::Relaxed) as f64 * scenario.control_dt_s,
                wall_time_s: 0.0,
                step_mode: scenario.step_mode,
                ticks: last_tick.load(Ordering::Relaxed),
                physics_steps: 0,
                bad_messages_unattributed: 0,
                robots: Vec::new(),
                payload: None,
                circuit_completed: None,
            }
        }
    };
    let mut metrics = Metrics::assemble(world.as_str(), &sim, &agent_reports, outcomes, problem);
    metrics.add_force_analysis(&recorder.force_series, scenario.leader.start_delay_s + 2.0);
    if recorder
        .rows
        .values()
        .any(|r| r.iter().any(|t| t.controller == "walk"))
    {
        let roles = scenario
            .robots
            .iter()
            .map(|r| (r.id, format!("{:?}", r.role).to_lowercase()))
            .collect();
        let margin = scenario.controller.walk.mpc.zmp_margin_m;
        if let Err(e) =
            crate::plots::fig5(&args.out.join("fig5.png"), &recorder.rows, &roles, margin)
        {
            tracing::warn!("plot not written: {e:#}");
        }
    }
    render_snapshots(&bin_dir, &snapshots_json, &args.out.join("snapshots.png"));
    let path = args.out.join("metrics.json");
    std::fs::write(&path, serde_json::to_string_pretty(&metrics)?)
        .with_context(|| format!("writing {}", path.display()))?;
    let _ = session.close().wait();
    Ok(metrics)
}
