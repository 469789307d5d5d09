//! The sim-server's run loop: publishes each robot's sensors on its own key, applies the
//! commands it gets back, steps the physics in lockstep or real time, and reports.
//!
//! [`run`] takes its I/O injected: a [`Bus`] (the agents, the leader, the wall clock) and a
//! [`SimWorld`] (the physics); [`serve`] runs it over Zenoh on a MuJoCo [`World`].
//! - `intake`: commands decoded, checked and taken into each robot's slot.
//! - `lockstep`: a tick waits for every live agent's command for it.
//! - `realtime`: a tick lasts its period of wall time; stale commands are damped.
//! - `episode`: the startup wait, what is observed after each step, the report.
//! - `zenoh_bus`: [`ZenohBus`], the [`Bus`] over a Zenoh session.

mod bus;
mod episode;
mod intake;
mod lockstep;
mod realtime;
#[cfg(test)]
mod tests;
mod zenoh_bus;

pub use bus::{Bus, Event, SimWorld};
pub use intake::{command_event, human_window_event};
pub use zenoh_bus::ZenohBus;

use crate::circuit::CircuitProgress;
use crate::stats::StatsAccumulator;
use crate::world::{SnapshotFile, World};
use anyhow::{Context, Result};
use intake::{Intake, RobotSlot};
use pacc_protocol::keys::Keys;
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::report::{PayloadStats, SimReport};
use pacc_protocol::messages::scene::SceneModel;
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use pacc_protocol::scenario::{Payload, Scenario, StepMode};
use pacc_runtime::process::Shutdown;
use std::time::{Duration, Instant};

/// Options of one sim-server run.
#[derive(Debug, Clone)]
pub struct SimOptions {
    /// Wait for the leader's liveliness token before tick 0.
    pub wait_for_leader: bool,
    /// Record this many evenly spaced snapshots of the run (0: none).
    pub snapshots: usize,
    /// Record the state this many times a simulated second, for a video (None: not).
    pub frames_per_s: Option<f64>,
    /// Lockstep never faster than the wall clock: n ticks last at least n − 1 control periods
    /// (an operator or a live viewer at real speed); a slow machine slows the run down.
    pub paced: bool,
}

/// What a run returns besides its report.
pub struct RunOutput {
    /// The end-of-run report.
    pub report: SimReport,
    /// Recorded snapshots with the world's MJCF.
    pub snapshots: SnapshotFile,
    /// The states recorded for a video, with the world's MJCF.
    pub frames: SnapshotFile,
}

/// Builds the MuJoCo world of `scenario` and runs it over `session` until its duration, a
/// shutdown request, or a startup failure.
pub fn serve(
    session: &zenoh::Session,
    keys: &Keys,
    scenario: &Scenario,
    options: &SimOptions,
    shutdown: &Shutdown,
) -> Result<RunOutput> {
    let mut world = World::new(scenario).context("building the world")?;
    let mut bus = ZenohBus::open(session, keys, scenario, &world.robot_ids())?;
    run(&mut bus, &mut world, keys, scenario, options, shutdown)
}

/// Runs `scenario` on `world` with the agents and the leader behind `bus`, until its duration,
/// a shutdown request, or a startup failure.
pub fn run<B: Bus, W: SimWorld>(
    bus: &mut B,
    world: &mut W,
    keys: &Keys,
    scenario: &Scenario,
    options: &SimOptions,
    shutdown: &Shutdown,
) -> Result<RunOutput> {
    let intake = Intake::new(&world.robot_ids(), scenario, keys)?;
    let snapshots = SnapshotFile {
        xml: world.xml().to_string(),
        snapshots: Vec::new(),
    };
    let frames = snapshots.clone();
    let now = bus.now();
    let mut sim = Loop {
        has_human: world.has_human(),
        bus,
        world,
        scenario,
        shutdown,
        intake,
        payload_stats: payload_stats(&scenario.payload),
        circuit: CircuitProgress::new(&scenario.terrain),
        scene: (None, 0.0),
        snapshot_ticks: snapshot_ticks(scenario.total_ticks(), options.snapshots),
        snapshots,
        paced: options.paced,
        frames: (options.frames_per_s.map(|f| 1.0 / f), 0.0, frames),
        next_wall: now,
        max_wait: Duration::ZERO,
        lockstep_timeouts: 0,
    };
    let startup = sim.wait_for_start(options.wait_for_leader);
    let started = sim.bus.now();
    sim.next_wall = started;
    let (ticks, stop_reason) = match startup {
        Some(reason) => (0, Some(reason)),
        None => sim.run_ticks()?,
    };
    sim.finish(ticks, stop_reason, started)
}

/// The ticks at which `n` evenly spaced snapshots of a `total`-tick run are taken.
fn snapshot_ticks(total: u64, n: usize) -> Vec<u64> {
    let n = n as u64;
    (0..n)
        .map(|i| {
            if n > 1 {
                i * (total.saturating_sub(1)) / (n - 1)
            } else {
                0
            }
        })
        .collect()
}

/// The payload's statistics before the first tick (none without a payload).
fn payload_stats(payload: &Payload) -> Option<PayloadStats> {
    match payload {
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
    }
}

/// The state of one run.
struct Loop<'a, B, W> {
    bus: &'a mut B,
    world: &'a mut W,
    scenario: &'a Scenario,
    shutdown: &'a Shutdown,
    intake: Intake,
    has_human: bool,
    payload_stats: Option<PayloadStats>,
    circuit: CircuitProgress,
    /// The scene's model (published once a simulated second) and when it is next due.
    scene: (Option<SceneModel>, f64),
    snapshot_ticks: Vec<u64>,
    snapshots: SnapshotFile,
    /// Lockstep at most at real speed ([`SimOptions::paced`]).
    paced: bool,
    /// The video's states: the period (None: none recorded), when the next is due, the states.
    frames: (Option<f64>, f64, SnapshotFile),
    /// When the next tick may start: real time, and lockstep while an agent is gone.
    next_wall: Instant,
    /// Lockstep: the longest wait for a tick's commands.
    max_wait: Duration,
    /// Lockstep ticks whose wait ended on `lockstep_timeout_s` rather than on every live
    /// agent's answer (an agent's death ends the wait through its liveliness, not a timeout).
    lockstep_timeouts: u64,
}

impl<B: Bus, W: SimWorld> Loop<'_, B, W> {
    /// The clock message of `tick` in `state`.
    fn clock(&self, tick: u64, state: RunState) -> Clock {
        let s = self.scenario;
        Clock {
            tick,
            sim_time_s: tick as f64 * s.control_dt_s,
            control_dt_s: s.control_dt_s,
            step_mode: s.step_mode,
            state,
            total_ticks: s.total_ticks(),
        }
    }

    /// Takes in every event already received.
    fn drain(&mut self, tick: u64) {
        while let Some(ev) = self.bus.try_recv() {
            self.intake.handle(ev, tick, true);
        }
    }

    /// Waits at most `timeout` for one event and takes it in.
    fn wait_event(&mut self, timeout: Duration, tick: u64, running: bool) {
        if let Some(ev) = self.bus.recv_timeout(timeout) {
            self.intake.handle(ev, tick, running);
        }
    }

    /// Steps every tick of the run: the number of ticks stepped, and why it stopped early.
    fn run_ticks(&mut self) -> Result<(u64, Option<String>)> {
        let total = self.scenario.total_ticks();
        let mut ticks = 0;
        tracing::info!(total_ticks = total, mode = ?self.scenario.step_mode, "running");
        for tick in 0..total {
            if self.shutdown.requested() {
                return Ok((ticks, Some("interrupted".into())));
            }
            self.bus
                .publish_clock(&self.clock(tick, RunState::Running))?;
            for i in 0..self.intake.slots.len() {
                let frame = SimToAgent::Sensors(self.world.sensor_frame(i, tick));
                if self.scenario.step_mode == StepMode::Lockstep {
                    self.intake.slots[i].sent_at = Some((tick, self.bus.now()));
                }
                self.bus.publish_sensors(i, &frame)?;
            }
            match self.scenario.step_mode {
                StepMode::Lockstep => self.lockstep_tick(tick)?,
                StepMode::RealTime => self.realtime_tick(tick),
            }
            if self.has_human {
                let cmd = self.intake.human_command(tick);
                self.world.move_human(cmd, self.scenario.control_dt_s);
            }
            if self.snapshot_ticks.contains(&tick) {
                self.snapshots.snapshots.push(self.world.snapshot());
            }
            if let (Some(period), due, frames) = &mut self.frames {
                // A hair early: frames due on a tick are not pushed to the next by rounding.
                if self.world.time_s() >= *due - 1e-9 {
                    frames.snapshots.push(self.world.snapshot());
                    *due += *period;
                }
            }
            self.world.step_tick();
            ticks = tick + 1;
            self.observe(ticks);
        }
        Ok((ticks, None))
    }
}

/// Puts robot `i` in the safe mode for this tick (it sits down under damping). The first tick after its agent's
/// liveliness was lost is logged with the detection latency (ticks and simulated seconds from
/// the loss) and the wall time the tick waited.
fn damp<W: SimWorld>(
    world: &mut W,
    i: usize,
    s: &mut RobotSlot,
    tick: u64,
    scenario: &Scenario,
    waited: Duration,
) {
    world.sit_down(i);
    s.stats.safe_tick();
    if let Some(lost) = s.lost_at.take() {
        let ticks = tick.saturating_sub(lost);
        tracing::warn!(
            robot = %s.id,
            lost_tick = lost,
            damped_tick = tick,
            latency_ticks = ticks,
            latency_s = ticks as f64 * scenario.control_dt_s,
            tick_wait_ms = waited.as_secs_f64() * 1e3,
            "robot in the safe mode after its agent was lost"
        );
    }
}

/// Applies `c` to robot `i`. Takes the slot's fields rather than the slot, so that the slot's
/// own last command can be applied without a copy.
fn apply<W: SimWorld>(
    world: &mut W,
    i: usize,
    commanded: &mut bool,
    stats: &mut StatsAccumulator,
    c: &JointCommand,
) {
    *commanded = true;
    match c.mode {
        CommandMode::Torque => {
            world.set_torques(i, &c.tau_nm);
            stats.driven_tick();
        }
        CommandMode::Damp => {
            world.sit_down(i);
            stats.safe_tick();
        }
    }
}
