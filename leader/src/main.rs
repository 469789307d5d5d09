//! `pacc-leader`: publishes the operator's velocity commands as tick windows.
use anyhow::{Context, Result};
use clap::Parser;
use pacc_runtime::net::ZenohArgs;
use pacc_runtime::process::{init_logging, BadMessages, Shutdown};
use pacc_leader::feedback::FeedbackPlan;
use pacc_leader::script::Script;
use pacc_leader::teleop::apply_keys;
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::scenario::{LeaderInput, LeaderKind, Pose2, Scenario};
use pacc_protocol::{decode, encode, RobotId};
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Duration;
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// Ticks ahead of the sim's clock that the leader covers with windows.
const LOOKAHEAD_TICKS: u64 = 100;
/// Teleop windows are short so that a key press takes effect quickly.
const TELEOP_WINDOW_TICKS: u64 = 25;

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
    #[command(flatten)]
    zenoh: ZenohArgs,
}

enum Event {
    Clock(Clock),
    /// The leader robot's reported pose (tick, pose).
    Pose(u64, Pose2),
    Keys(String),
    Bad(String, String),
}

/// What the windows come from.
enum Plan {
    /// Segments, or the human's waypoints: a function of the tick.
    Script(Script),
    /// A robot leader's waypoints, closed loop on its telemetry.
    Feedback(FeedbackPlan),
}

impl Plan {
    fn new(scenario: &Scenario, start: Pose2) -> Self {
        let spec = &scenario.leader;
        if spec.kind == LeaderKind::Robot && !spec.waypoints.is_empty() {
            Plan::Feedback(FeedbackPlan::new(
                spec,
                start,
                scenario.control_dt_s,
                scenario.controller.telemetry_every_ticks,
            ))
        } else {
            Plan::Script(Script::new(spec, start, scenario.control_dt_s))
        }
    }

    fn windows(&mut self, tick: u64) -> Vec<VelocityWindow> {
        match self {
            Plan::Script(s) => s.windows(tick, LOOKAHEAD_TICKS),
            Plan::Feedback(f) => {
                let target = f.target();
                f.advance(tick);
                if f.target() != target {
                    tracing::info!(tick, waypoint = ?f.target(), gaps = f.gaps(), "waypoint reached");
                }
                f.windows(tick, LOOKAHEAD_TICKS)
            }
        }
    }
}

fn main() -> Result<()> {
    init_logging();
    let cli = Cli::parse();
    let shutdown = Shutdown::install()?;
    let scenario = Scenario::from_path(&cli.scenario)?;
    let keys = Keys::new(scenario.world_name(cli.world.as_deref())?);
    let (targets, start, pose_key) = match scenario.leader.kind {
        LeaderKind::Robot => {
            let ids = scenario.leader_robots();
            let first = *ids.first().context("no leader robot in the scenario")?;
            let start = scenario
                .robot_spec(first)
                .map(|r| r.start)
                .unwrap_or_default();
            let cmd_keys: Vec<String> = ids
                .iter()
                .map(|id| keys.robot(RobotId(*id), RobotChannel::CmdVel))
                .collect();
            let pose_key = keys.robot(RobotId(first), RobotChannel::Telemetry);
            (cmd_keys, start, Some(pose_key))
        }
        LeaderKind::Human => (vec![keys.human_cmd_vel()], Pose2::default(), None),
    };
    let teleop = cli.teleop || scenario.leader.input == LeaderInput::Teleop;
    let mut plan = Plan::new(&scenario, start);
    let session = cli.zenoh.open()?;
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");

    let (tx, rx) = mpsc::channel::<Event>();
    let txc = tx.clone();
    let _clock = session
        .declare_subscriber(keys.clock())
        .callback(move |sample| {
            let ev = match decode::<Clock>(&sample.payload().to_bytes()) {
                Ok(c) => Event::Clock(c),
                Err(e) => Event::Bad(sample.key_expr().to_string(), e.to_string()),
            };
            let _ = txc.send(ev);
        })
        .wait()
        .map_err(z)?;
    // The operator watches the leader robot: its agent's reported pose closes the waypoint loop.
    let _pose = match (&plan, &pose_key) {
        (Plan::Feedback(_), Some(key)) => {
            let txp = tx.clone();
            Some(
                session
                    .declare_subscriber(key)
                    .callback(move |sample| {
                        let key = sample.key_expr().to_string();
                        let ev = match decode::<Telemetry>(&sample.payload().to_bytes()) {
                            Ok(t)
                                if t.com_xy_m.iter().chain([&t.yaw_rad]).all(|v| v.is_finite()) =>
                            {
                                Event::Pose(
                                    t.tick,
                                    Pose2 {
                                        x_m: t.com_xy_m[0],
                                        y_m: t.com_xy_m[1],
                                        yaw_rad: t.yaw_rad,
                                    },
                                )
                            }
                            Ok(_) => Event::Bad(key, "non-finite pose".into()),
                            Err(e) => Event::Bad(key, e.to_string()),
                        };
                        let _ = txp.send(ev);
                    })
                    .wait()
                    .map_err(z)?,
            )
        }
        _ => None,
    };
    if teleop {
        let txk = tx.clone();
        std::thread::spawn(move || {
            eprintln!(
                "teleop: type keys then Enter — w/s forward/back, a/d turn, q/e sideways, x stop"
            );
            let mut line = String::new();
            while std::io::stdin()
                .read_line(&mut line)
                .map(|n| n > 0)
                .unwrap_or(false)
            {
                let _ = txk.send(Event::Keys(line.trim_end_matches('\n').to_string()));
                line.clear();
            }
        });
    }
    drop(tx);
    let mut publishers = Vec::new();
    for target in &targets {
        publishers.push(
            session
                .declare_publisher(target)
                .congestion_control(CongestionControl::Block)
                .wait()
                .map_err(z)?,
        );
    }
    let _token = session
        .liveliness()
        .declare_token(keys.alive_leader())
        .wait()
        .map_err(z)?;
    tracing::info!(?targets, teleop, "leader up");

    let mut bad = BadMessages::default();
    let mut tick = 0u64;
    let mut teleop_cmd = [0.0; 3];
    let mut published = 0u64;
    loop {
        if shutdown.requested() {
            break;
        }
        // Publish on every clock tick and, in any case, every 50 ms (so that a late-connected
        // agent gets its windows even while the sim is waiting).
        let first = match rx.recv_timeout(Duration::from_millis(50)) {
            Ok(ev) => Some(ev),
            Err(mpsc::RecvTimeoutError::Timeout) => None,
            Err(mpsc::RecvTimeoutError::Disconnected) => break,
        };
        let mut finished = false;
        for ev in first
            .into_iter()
            .chain(std::iter::from_fn(|| rx.try_recv().ok()))
        {
            match ev {
                Event::Clock(c) if c.state == RunState::Finished => {
                    tracing::info!(tick = c.tick, "run finished");
                    finished = true;
                }
                // A sim-server that restarted (waiting again, or far behind the tick reached):
                // a new episode, whose windows start from its tick.
                Event::Clock(c)
                    if c.state == RunState::Waiting || c.tick + LOOKAHEAD_TICKS < tick =>
                {
                    if c.tick != tick {
                        tracing::info!(from = tick, to = c.tick, "new episode: clock restarted");
                        plan = Plan::new(&scenario, start);
                    }
                    tick = c.tick;
                }
                Event::Clock(c) => tick = tick.max(c.tick),
                Event::Keys(k) => {
                    teleop_cmd = apply_keys(teleop_cmd, &k);
                    tracing::info!(cmd = ?teleop_cmd, "teleop");
                }
                Event::Pose(t, pose) => {
                    if let Plan::Feedback(f) = &mut plan {
                        f.on_pose(t, pose);
                    }
                }
                Event::Bad(key, why) => bad.record(&key, &why),
            }
        }
        if finished {
            break;
        }
        let windows = if teleop {
            vec![VelocityWindow {
                from_tick: tick,
                until_tick: tick + TELEOP_WINDOW_TICKS,
                vx_m_s: teleop_cmd[0],
                vy_m_s: teleop_cmd[1],
                yaw_rate_rad_s: teleop_cmd[2],
            }]
        } else {
            plan.windows(tick)
        };
        for w in windows {
            let bytes = encode(&w);
            for p in &publishers {
                p.put(bytes.clone()).wait().map_err(z)?;
                published += 1;
            }
        }
    }
    let gaps = match &plan {
        Plan::Feedback(f) => f.gaps(),
        Plan::Script(_) => 0,
    };
    tracing::info!(
        published,
        bad = bad.count(),
        feedback_gaps = gaps,
        "leader stopping"
    );
    let _ = session.close().wait();
    Ok(())
}
