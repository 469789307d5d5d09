//! The sim-server's run loop: publishes each robot's sensors on its own key, applies the
//! commands it gets back, steps the physics in lockstep or real time, and reports.

use crate::stats::{rpy, StatsAccumulator};
use crate::world::World;
use anyhow::{Context, Result};
use pacc_runtime::process::{BadMessages, Shutdown};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{GroundTruth, PayloadStats, PayloadTruth, SimReport};
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use pacc_protocol::scenario::Payload;
use pacc_protocol::scenario::{Scenario, StepMode};
use pacc_protocol::{decode, encode, RobotId};
use std::collections::{BTreeSet, HashMap};
use std::sync::mpsc;
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::sample::SampleKind;
use zenoh::Wait;

/// Damping gain of the safe mode.
pub const DAMP_KD_NM_S_PER_RAD: f64 = 5.0;
/// Ground truth is published every this many ticks.
pub const GROUND_TRUTH_EVERY_TICKS: u64 = 10;

/// Options of one sim-server run.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Wait for the leader's liveliness token before tick 0.
    pub wait_for_leader: bool,
    /// Record this many evenly spaced snapshots of the run (0: none).
    pub snapshots: usize,
}

/// What a run returns besides its report.
pub struct RunOutput {
    /// The end-of-run report.
    pub report: SimReport,
    /// Recorded snapshots with the world's MJCF.
    pub snapshots: crate::world::SnapshotFile,
}

enum Event {
    /// A command and when the subscriber received it.
    Command(RobotId, JointCommand, Instant),
    HumanWindow(VelocityWindow),
    Bad(Option<RobotId>, String, String),
    AgentAlive(RobotId, bool),
    LeaderAlive(bool),
}

struct RobotSlot {
    id: RobotId,
    stats: StatsAccumulator,
    live: bool,
    last: Option<(JointCommand, Instant)>,
    pending: Option<JointCommand>,
    /// Tick at which the agent's liveliness token disappeared, until the robot is first damped.
    lost_at: Option<u64>,
    /// Tick at which the agent came (back) up mid-run, until its first command.
    rejoined_at: Option<u64>,
    /// Lockstep: publish this tick's frame again (the agent came up after it went out).
    resend: bool,
    /// Real time: the robot is damped for stale commands since this tick.
    stale_since: Option<u64>,
    /// Whether any command of this robot was ever applied.
    commanded: bool,
    /// Lockstep: the tick of the latest sensor frame sent and when it went out (for the round
    /// trip to that tick's command).
    sent_at: Option<(u64, Instant)>,
}

/// Runs the scenario until its duration, a shutdown request, or a startup failure.
pub fn run(
    session: &zenoh::Session,
    keys: &Keys,
    scenario: &Scenario,
    options: &SimOptions,
    shutdown: &Shutdown,
) -> Result<RunOutput> {
    let mut world = World::new(scenario).context("building the world")?;
    let total_ticks = scenario.total_ticks();
    let n_snap = options.snapshots as u64;
    let snapshot_ticks: Vec<u64> = (0..n_snap)
        .map(|i| {
            if n_snap > 1 {
                i * (total_ticks.saturating_sub(1)) / (n_snap - 1)
            } else {
                0
            }
        })
        .collect();
    let mut snapshots = crate::world::SnapshotFile {
        xml: world.xml().to_string(),
        snapshots: Vec::new(),
    };
    let (tx, rx) = mpsc::channel::<Event>();

    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    let cmd_keys = keys.clone();
    let txc = tx.clone();
    let _commands = session
        .declare_subscriber(keys.every_robot(RobotChannel::Command))
        .callback(move |sample| {
            let key = sample.key_expr().as_str().to_string();
            let Some((id, _)) = cmd_keys.parse_robot(&key) else {
                let _ = txc.send(Event::Bad(None, key, "unparsable key".into()));
                return;
            };
            let event = match decode::<JointCommand>(&sample.payload().to_bytes()) {
                Err(e) => Event::Bad(Some(id), key, e.to_string()),
                Ok(c) if c.robot != id => Event::Bad(
                    Some(id),
                    key,
                    format!("robot {} on robot {id}'s key", c.robot),
                ),
                Ok(c) => match c.validate() {
                    Err(e) => Event::Bad(Some(id), key, e),
                    Ok(()) => Event::Command(id, c, Instant::now()),
                },
            };
            let _ = txc.send(event);
        })
        .wait()
        .map_err(z)?;
    let alive_keys = keys.clone();
    let txa = tx.clone();
    let _agents = session
        .liveliness()
        .declare_subscriber(keys.every_alive_agent())
        .history(true)
        .callback(move |sample| {
            if let Some(id) = alive_keys.parse_alive_agent(sample.key_expr().as_str()) {
                let _ = txa.send(Event::AgentAlive(id, sample.kind() == SampleKind::Put));
            }
        })
        .wait()
        .map_err(z)?;
    let txl = tx.clone();
    let _leader = session
        .liveliness()
        .declare_subscriber(keys.alive_leader())
        .history(true)
        .callback(move |sample| {
            let _ = txl.send(Event::LeaderAlive(sample.kind() == SampleKind::Put));
        })
        .wait()
        .map_err(z)?;
    let txh = tx.clone();
    let human_key = keys.human_cmd_vel();
    let _human = session
        .declare_subscriber(&human_key)
        .callback(move |sample| {
            let ev = match decode::<VelocityWindow>(&sample.payload().to_bytes()) {
                Err(e) => Event::Bad(None, sample.key_expr().as_str().to_string(), e.to_string()),
                Ok(w) => match w.validate() {
                    Err(e) => Event::Bad(None, sample.key_expr().as_str().to_string(), e),
                    Ok(()) => Event::HumanWindow(w),
                },
            };
            let _ = txh.send(ev);
        })
        .wait()
        .map_err(z)?;
    drop(tx);

    let block = CongestionControl::Block;
    // Lockstep must not lose a frame; in real time a frame that cannot go out (a cut link) is
    // dropped rather than stalling the clock of every robot.
    let per_tick = match scenario.step_mode {
        StepMode::Lockstep => CongestionControl::Block,
        StepMode::RealTime => CongestionControl::Drop,
    };
    let mut sensor_pubs = Vec::new();
    let mut truth_pubs = Vec::new();
    let mut slots = Vec::new();
    for id in world.robot_ids() {
        sensor_pubs.push(
            session
                .declare_publisher(keys.robot(id, RobotChannel::Sensors))
                .congestion_control(per_tick)
                .wait()
                .map_err(z)?,
        );
        truth_pubs.push(
            session
                .declare_publisher(keys.ground_truth(id))
                .wait()
                .map_err(z)?,
        );
        let role = scenario
            .robot_spec(id.0)
            .map(|r| r.role)
            .context("robot missing from scenario")?;
        slots.push(RobotSlot {
            id,
            stats: StatsAccumulator::new(id, role),
            live: false,
            last: None,
            pending: None,
            lost_at: None,
            rejoined_at: None,
            resend: false,
            stale_since: None,
            commanded: false,
            sent_at: None,
        });
    }
    let index: HashMap<RobotId, usize> = slots.iter().enumerate().map(|(i, s)| (s.id, i)).collect();
    let clock_pub = session
        .declare_publisher(keys.clock())
        .congestion_control(per_tick)
        .wait()
        .map_err(z)?;
    let payload_pub = session
        .declare_publisher(keys.payload_truth())
        .wait()
        .map_err(z)?;
    let has_human = world.has_human();
    let mut human_windows: std::collections::VecDeque<VelocityWindow> =
        std::collections::VecDeque::new();
    let mut payload_stats = match &scenario.payload {
        Payload::None => None,
        p => Some(PayloadStats {
            kind: match p {
                Payload::RigidBar { .. } => "rigid_bar".into(),
                _ => "rope".into(),
            },
            min_height_m: f64::INFINITY,
            min_clearance_m: f64::INFINITY,
            touched_ground: false,
            touching_ticks: 0,
        }),
    };
    let mut circuit = crate::stats::CircuitProgress::new(&scenario.terrain);
    let _token = session
        .liveliness()
        .declare_token(keys.alive_sim())
        .wait()
        .map_err(z)?;

    let total = scenario.total_ticks();
    let clock = |tick: u64, state: RunState| Clock {
        tick,
        sim_time_s: tick as f64 * scenario.control_dt_s,
        control_dt_s: scenario.control_dt_s,
        step_mode: scenario.step_mode,
        state,
        total_ticks: total,
    };
    let mut unattributed = BadMessages::default();
    let mut bad_log = BadMessages::default();
    let mut leader_live = false;

    let mut handle = |event: Event,
                      slots: &mut Vec<RobotSlot>,
                      leader_live: &mut bool,
                      human: &mut std::collections::VecDeque<VelocityWindow>,
                      tick: u64,
                      running: bool| match event {
        Event::HumanWindow(w) => {
            human.push_back(w);
            while human.len() > 4096 || human.front().is_some_and(|f| f.until_tick + 2000 < tick) {
                human.pop_front();
            }
        }
        Event::Command(id, c, received) => {
            if let Some(&i) = index.get(&id) {
                let s = &mut slots[i];
                if let Some((sent_tick, sent)) = s.sent_at {
                    if running && sent_tick == tick && c.tick == tick && s.pending.is_none() {
                        let us = received.saturating_duration_since(sent).as_secs_f64() * 1e6;
                        s.stats.round_trip_us.push(us);
                    }
                }
                let answers = scenario.step_mode == StepMode::RealTime || c.tick == tick;
                if answers && running {
                    if let Some(since) = s.rejoined_at.take() {
                        tracing::warn!(
                            robot = %id,
                            rejoined_tick = since,
                            tick,
                            command_tick = c.tick,
                            "robot commanded again after its agent rejoined"
                        );
                    }
                }
                if scenario.step_mode == StepMode::Lockstep && c.tick == tick {
                    s.pending = Some(c.clone());
                }
                s.last = Some((c, received));
            } else {
                unattributed.record(
                    &keys.robot(id, RobotChannel::Command),
                    "robot not in the scenario",
                );
            }
        }
        Event::Bad(id, key, why) => {
            match id.and_then(|id| index.get(&id)) {
                Some(&i) => slots[i].stats.bad_messages += 1,
                None => unattributed.record(&key, &why),
            }
            bad_log.record(&key, &why);
        }
        Event::AgentAlive(id, up) => {
            if let Some(&i) = index.get(&id) {
                let s = &mut slots[i];
                if s.live != up {
                    match (up, running) {
                        (true, false) => tracing::info!(robot = %id, "agent up"),
                        (false, false) => {
                            tracing::warn!(robot = %id, "agent gone before the start")
                        }
                        (true, true) => {
                            tracing::warn!(robot = %id, tick, "agent rejoined");
                            s.rejoined_at = Some(tick);
                            s.resend = true;
                        }
                        (false, true) => {
                            tracing::warn!(robot = %id, tick, "agent liveliness lost");
                            s.lost_at = Some(tick);
                            s.rejoined_at = None;
                            // Never hold a dead agent's torques, nor apply them to its successor.
                            s.last = None;
                            s.pending = None;
                        }
                    }
                }
                s.live = up;
            }
        }
        Event::LeaderAlive(up) => *leader_live = up,
    };

    // Startup: wait for every agent (and the leader) to be up.
    let deadline = Instant::now() + Duration::from_secs_f64(scenario.startup_timeout_s);
    let mut stop_reason = None;
    tracing::info!(robots = slots.len(), "waiting for agents");
    loop {
        if slots.iter().all(|s| s.live) && (leader_live || !options.wait_for_leader) {
            break;
        }
        if shutdown.requested() {
            stop_reason = Some("interrupted during startup".to_string());
            break;
        }
        if Instant::now() > deadline {
            let missing: Vec<String> = slots
                .iter()
                .filter(|s| !s.live)
                .map(|s| format!("agent {}", s.id))
                .collect();
            let mut who = missing.join(", ");
            if options.wait_for_leader && !leader_live {
                who = if who.is_empty() {
                    "leader".into()
                } else {
                    format!("{who}, leader")
                };
            }
            stop_reason = Some(format!(
                "startup timeout after {} s waiting for {who}",
                scenario.startup_timeout_s
            ));
            break;
        }
        let _ = clock_pub.put(encode(&clock(0, RunState::Waiting))).wait();
        if let Ok(ev) = rx.recv_timeout(Duration::from_millis(100)) {
            handle(
                ev,
                &mut slots,
                &mut leader_live,
                &mut human_windows,
                0,
                false,
            );
        }
    }

    let started = Instant::now();
    let mut ticks = 0;
    let timeout = Duration::from_secs_f64(scenario.lockstep_timeout_s);
    let stale = Duration::from_secs_f64(scenario.stale_command_s);
    let period = Duration::from_secs_f64(scenario.control_dt_s);
    let stale_ticks = (scenario.stale_command_s / scenario.control_dt_s).ceil() as u64;
    let mut max_wait = Duration::ZERO;
    // Lockstep ticks whose wait ended on `lockstep_timeout_s` rather than on every live agent's
    // answer (an agent's death ends the wait through its liveliness, not through a timeout).
    let mut lockstep_timeouts = 0u64;
    let mut next_wall = Instant::now();
    if stop_reason.is_none() {
        tracing::info!(total_ticks = total, mode = ?scenario.step_mode, "running");
        for tick in 0..total {
            if shutdown.requested() {
                stop_reason = Some("interrupted".into());
                break;
            }
            clock_pub
                .put(encode(&clock(tick, RunState::Running)))
                .wait()
                .map_err(z)?;
            for (i, p) in sensor_pubs.iter().enumerate() {
                let frame = encode(&SimToAgent::Sensors(world.sensor_frame(i, tick)));
                if scenario.step_mode == StepMode::Lockstep {
                    slots[i].sent_at = Some((tick, Instant::now()));
                }
                p.put(frame).wait().map_err(z)?;
            }
            match scenario.step_mode {
                StepMode::Lockstep => {
                    let tick_start = Instant::now();
                    // While a robot's agent is gone, its robot lies damped and nothing answers
                    // for it: the run goes on at real time (not at the physics' speed), as the
                    // robot's world would, so a restarted agent finds the episode still running.
                    let not_before = if slots.iter().any(|s| !s.live) {
                        next_wall += period;
                        Some(next_wall)
                    } else {
                        next_wall = tick_start;
                        None
                    };
                    let deadline = (tick_start + timeout).max(not_before.unwrap_or(tick_start));
                    loop {
                        while let Ok(ev) = rx.try_recv() {
                            handle(
                                ev,
                                &mut slots,
                                &mut leader_live,
                                &mut human_windows,
                                tick,
                                true,
                            );
                        }
                        // An agent that came up after this tick's frame went out gets it again
                        // (its subscriber is declared before its token, so it is in place now).
                        for (i, s) in slots.iter_mut().enumerate() {
                            if std::mem::take(&mut s.resend) {
                                let frame =
                                    encode(&SimToAgent::Sensors(world.sensor_frame(i, tick)));
                                s.sent_at = Some((tick, Instant::now()));
                                sensor_pubs[i].put(frame).wait().map_err(z)?;
                            }
                        }
                        let human_ready = !has_human
                            || !leader_live
                            || human_windows.iter().any(|w| w.covers(tick));
                        let now = Instant::now();
                        let paced = not_before.is_none_or(|t| now >= t);
                        if paced
                            && human_ready
                            && slots.iter().all(|s| !s.live || s.pending.is_some())
                        {
                            break;
                        }
                        if now >= deadline {
                            // Past `not_before` too: someone live did not answer.
                            lockstep_timeouts += 1;
                            break;
                        }
                        if shutdown.requested() {
                            break;
                        }
                        let wake = match not_before {
                            Some(t) if !paced => t,
                            _ => deadline,
                        };
                        if let Ok(ev) = rx.recv_timeout(wake - now) {
                            handle(
                                ev,
                                &mut slots,
                                &mut leader_live,
                                &mut human_windows,
                                tick,
                                true,
                            );
                        }
                    }
                    let waited = tick_start.elapsed();
                    max_wait = max_wait.max(waited);
                    for (i, s) in slots.iter_mut().enumerate() {
                        match s.pending.take() {
                            Some(c) => apply(&mut world, i, &mut s.commanded, &mut s.stats, &c),
                            None => {
                                s.stats.missed_ticks += 1;
                                // Hold the last command of a live agent; damp a robot whose agent is gone.
                                match (&s.last, s.live) {
                                    (Some((c, _)), true) => {
                                        apply(&mut world, i, &mut s.commanded, &mut s.stats, c)
                                    }
                                    _ => damp(&mut world, i, s, tick, scenario, waited),
                                }
                            }
                        }
                    }
                }
                StepMode::RealTime => {
                    next_wall += period;
                    loop {
                        let now = Instant::now();
                        if now >= next_wall {
                            break;
                        }
                        if let Ok(ev) = rx.recv_timeout(next_wall - now) {
                            handle(
                                ev,
                                &mut slots,
                                &mut leader_live,
                                &mut human_windows,
                                tick,
                                true,
                            );
                        }
                    }
                    while let Ok(ev) = rx.try_recv() {
                        handle(
                            ev,
                            &mut slots,
                            &mut leader_live,
                            &mut human_windows,
                            tick,
                            true,
                        );
                    }
                    let now = Instant::now();
                    for (i, s) in slots.iter_mut().enumerate() {
                        s.resend = false;
                        // Fresh: received within `stale_command_s` of wall time and computed from
                        // a frame at most that much simulated time old (a burst of commands
                        // queued behind a cut link is not fresh).
                        let fresh = s.live
                            && s.last.as_ref().is_some_and(|(c, at)| {
                                now.duration_since(*at) <= stale
                                    && tick.saturating_sub(c.tick) <= stale_ticks
                            });
                        match &s.last {
                            Some((c, _)) if fresh => {
                                if let Some(since) = s.stale_since.take() {
                                    let pos = world.base_pose(i).pos_m;
                                    tracing::warn!(
                                        robot = %s.id,
                                        tick,
                                        stale_since = since,
                                        stale_ticks = tick - since,
                                        x_m = pos[0],
                                        y_m = pos[1],
                                        z_m = pos[2],
                                        "commands fresh again: robot driven by its agent"
                                    );
                                }
                                if c.tick != tick {
                                    s.stats.missed_ticks += 1;
                                }
                                apply(&mut world, i, &mut s.commanded, &mut s.stats, c)
                            }
                            last => {
                                if s.stale_since.is_none() && s.commanded {
                                    let pos = world.base_pose(i).pos_m;
                                    tracing::warn!(
                                        robot = %s.id,
                                        tick,
                                        last_command_tick = last.as_ref().map(|(c, _)| c.tick),
                                        live = s.live,
                                        x_m = pos[0],
                                        y_m = pos[1],
                                        "commands stale: damping"
                                    );
                                    s.stale_since = Some(tick);
                                }
                                s.stats.missed_ticks += 1;
                                damp(&mut world, i, s, tick, scenario, Duration::ZERO);
                            }
                        }
                    }
                }
            }
            if has_human {
                // The latest window covering this tick; none (leader gone or late): the human stops.
                let cmd = human_windows
                    .iter()
                    .rev()
                    .find(|w| w.covers(tick))
                    .map_or([0.0; 3], |w| [w.vx_m_s, w.vy_m_s, w.yaw_rate_rad_s]);
                world.move_human(cmd, scenario.control_dt_s);
            }
            if snapshot_ticks.contains(&tick) {
                snapshots.snapshots.push(world.snapshot());
            }
            world.step_tick();
            ticks = tick + 1;
            let hook_forces = world.hook_forces();
            if let Some(ps) = world.payload_state() {
                if let Some(st) = payload_stats.as_mut() {
                    st.min_height_m = st.min_height_m.min(ps.bottom_z_m);
                    st.min_clearance_m = st.min_clearance_m.min(ps.clearance_m);
                    if ps.touching_ground {
                        st.touched_ground = true;
                        st.touching_ticks += 1;
                    }
                }
                if ticks.is_multiple_of(GROUND_TRUTH_EVERY_TICKS) {
                    let pt = PayloadTruth {
                        tick: ticks,
                        sim_time_s: world.time_s(),
                        pos_m: ps.pos_m,
                        bottom_z_m: ps.bottom_z_m,
                        clearance_m: ps.clearance_m,
                        touching_ground: ps.touching_ground,
                        human: world.human_pose(),
                    };
                    let _ = payload_pub.put(encode(&pt)).wait();
                }
            }
            let mut leader_pos = None;
            for (i, s) in slots.iter_mut().enumerate() {
                let pose = world.base_pose(i);
                s.stats.observe(&pose, world.time_s());
                if scenario.leader_robot() == Some(s.id.0)
                    || (i == 0 && scenario.leader_robot().is_none())
                {
                    leader_pos = Some(pose.pos_m);
                }
                if ticks.is_multiple_of(GROUND_TRUTH_EVERY_TICKS) {
                    let gt = GroundTruth {
                        robot: s.id,
                        tick: ticks,
                        sim_time_s: world.time_s(),
                        base_pos_m: pose.pos_m,
                        base_rpy_rad: rpy(pose.quat_wxyz),
                        base_lin_vel_m_s: pose.lin_vel_m_s,
                        hook_force_world_n: hook_forces.iter().find_map(|(c, f)| {
                            (*c == crate::mjcf::Carrier::Robot(s.id.0)).then_some(*f)
                        }),
                    };
                    let _ = truth_pubs[i].put(encode(&gt)).wait();
                }
            }
            if let Some(p) = leader_pos {
                circuit.observe(p, slots.iter().any(|s| s.stats.fell()));
            }
        }
    }
    let wall = started.elapsed().as_secs_f64();
    let completed = stop_reason.is_none() && ticks == total;
    let reason = stop_reason.clone().unwrap_or_else(|| "run complete".into());
    let _ = clock_pub
        .put(encode(&clock(ticks, RunState::Finished)))
        .wait();
    for p in &sensor_pubs {
        let _ = p
            .put(encode(&SimToAgent::Shutdown {
                reason: reason.clone(),
            }))
            .wait();
    }
    let robots: Vec<_> = slots
        .iter()
        .enumerate()
        .map(|(i, s)| s.stats.finish(world.robot_qpos(i)))
        .collect();
    let report = SimReport {
        scenario: scenario.name.clone(),
        completed,
        stop_reason,
        sim_time_s: world.time_s(),
        wall_time_s: wall,
        step_mode: scenario.step_mode,
        ticks,
        physics_steps: world.physics_steps(),
        bad_messages_unattributed: unattributed.count(),
        robots,
        payload: payload_stats,
        circuit_completed: circuit.completed(),
    };
    session
        .put(keys.sim_report(), encode(&report))
        .congestion_control(block)
        .wait()
        .map_err(z)?;
    let live: BTreeSet<RobotId> = slots.iter().filter(|s| s.live).map(|s| s.id).collect();
    tracing::info!(
        ticks,
        sim_time_s = report.sim_time_s,
        wall_time_s = wall,
        max_lockstep_wait_ms = max_wait.as_secs_f64() * 1e3,
        lockstep_timeouts,
        steps_per_s = report.physics_steps as f64 / wall.max(1e-9),
        live_agents = ?live,
        "finished: {reason}"
    );
    Ok(RunOutput { report, snapshots })
}

/// Puts robot `i` in damping mode for this tick. The first damped tick after its agent's
/// liveliness was lost is logged with the detection latency (ticks and simulated seconds from
/// the loss) and the wall time the tick waited.
fn damp(
    world: &mut World,
    i: usize,
    s: &mut RobotSlot,
    tick: u64,
    scenario: &Scenario,
    waited: Duration,
) {
    world.set_damping(i, DAMP_KD_NM_S_PER_RAD);
    s.stats.damped_ticks += 1;
    if let Some(lost) = s.lost_at.take() {
        let ticks = tick.saturating_sub(lost);
        tracing::warn!(
            robot = %s.id,
            lost_tick = lost,
            damped_tick = tick,
            latency_ticks = ticks,
            latency_s = ticks as f64 * scenario.control_dt_s,
            tick_wait_ms = waited.as_secs_f64() * 1e3,
            "robot damped after its agent was lost"
        );
    }
}

/// Applies `c` to robot `i`. Takes the slot's fields rather than the slot, so that the slot's
/// own last command can be applied without a copy.
fn apply(
    world: &mut World,
    i: usize,
    commanded: &mut bool,
    stats: &mut StatsAccumulator,
    c: &JointCommand,
) {
    *commanded = true;
    match c.mode {
        CommandMode::Torque => world.set_torques(i, &c.tau_nm),
        CommandMode::Damp => {
            world.set_damping(i, DAMP_KD_NM_S_PER_RAD);
            stats.damped_ticks += 1;
        }
    }
}
