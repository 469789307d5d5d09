//! The agent process loop, with its I/O injected: [`run`] takes the bus, the clock and the
//! shutdown request, as mini-redis's `server::run(listener, shutdown)`, so it runs in tests
//! without Zenoh. The `pacc-agent` binary only adapts Zenoh to [`Bus`].
//!
//! Faults it survives without exiting:
//!
//! - **The sim-server goes away and comes back** (or a new episode starts: the tick goes
//!   backwards): the agent starts afresh from the next frame (new controller state, new MPC
//!   thread).
//! - **Stale sensor data in real time** (no frame for `4 × stale_command_s`, at least 0.2 s, e.g.
//!   a cut link; the sim-server puts the robot in its safe mode already after
//!   `stale_command_s`): the agent makes its robot safe (publishes a `Damp` command: the robot
//!   sits down) and counts the event. When frames have kept coming for [`RESYNC`] it
//!   re-initialises from the current state.
//! - **Frames resume after a gap** of more than [`GAP_S`] of simulated time (in lockstep:
//!   the link was down, e.g. the router restarted, and the sim-server went on without this
//!   agent): it re-initialises from the current state.
//! - **Joining a running episode** (a restarted agent, or one whose data was stale): the agent
//!   first stands the robot up (see [`Supervisor`]), then walks again with a fresh controller.
//!
//! In real time only the newest queued sensor frame is answered; older ones are skipped.

mod io;
mod link;
mod report;
mod supervisor;
mod worker;

pub use io::{Bus, BusError, Clock, Closed, Event, SystemClock};
pub use link::{Admit, Link, GAP_S, JOIN_AFTER_S};
pub use report::{build as build_report, Counters};
pub use supervisor::{Mode, Supervisor, Tick};
pub use worker::{MpcWorker, PLAN_WAIT};

use crate::node::AgentError;
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::report::AgentReport;
use pacc_protocol::messages::sim_to_agent::{SensorFrame, SimToAgent};
use std::time::Duration;
use thiserror::Error;

/// After stale sensor data, frames must keep coming for this long (wall time) before the agent
/// re-initialises from the newest; the robot stays safe meanwhile.
pub const RESYNC: Duration = Duration::from_millis(100);
/// How long the loop waits for an event before checking shutdown and staleness again.
pub const POLL: Duration = Duration::from_millis(5);

/// Why the loop stopped with an error.
#[derive(Debug, Error)]
pub enum RunError {
    /// The controller could not be configured.
    #[error(transparent)]
    Agent(#[from] AgentError),
    /// The MPC thread could not be started.
    #[error("starting the MPC thread")]
    MpcStart(#[source] std::io::Error),
    /// Lockstep: the plan due at a tick did not come.
    #[error("the MPC thread did not answer within 10 s")]
    MpcTimeout,
    /// The MPC thread is gone.
    #[error("the MPC thread stopped")]
    MpcStopped,
    /// A joint command could not be published.
    #[error(transparent)]
    Command(#[from] BusError),
    /// The report could not be published.
    #[error("publishing the report")]
    Report(#[source] BusError),
}

/// How the loop ended.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// Why: the sim-server's shutdown reason, "interrupted", or "subscribers closed".
    pub reason: String,
    /// The report published.
    pub report: AgentReport,
    /// What the loop counted.
    pub counters: Counters,
}

/// A sensor frame or the shutdown message, once the other events are handled.
// Frames move by value once per tick; boxing them would only add an allocation.
#[allow(clippy::large_enum_variant)]
enum Sim {
    Frame(SensorFrame),
    Shutdown(String),
}

/// The loop's state besides the supervisor.
struct Loop<'a, B: Bus, C: Clock> {
    bus: &'a mut B,
    clock: &'a C,
    sup: Supervisor,
    link: Link,
    n: Counters,
}

impl<B: Bus, C: Clock> Loop<'_, B, C> {
    /// Handles refused messages, velocity windows and liveliness; passes sim messages on.
    fn absorb(&mut self, ev: Event) -> Option<Sim> {
        match ev {
            Event::Refused { key, reason } => {
                self.n.bad += 1;
                self.bus.refused(&key, &reason, self.n.bad);
                None
            }
            Event::Window(w) => {
                self.sup.on_window(w);
                None
            }
            Event::SimAlive(up) => {
                self.link.on_sim_alive(up);
                None
            }
            Event::Sim(SimToAgent::Shutdown { reason }) => Some(Sim::Shutdown(reason)),
            Event::Sim(SimToAgent::Sensors(f)) => Some(Sim::Frame(f)),
        }
    }

    /// Real time: no frame for `stale_after` makes the robot safe (checked on every event, not
    /// only on silence: windows may keep coming from a leader the sim-server cannot reach).
    fn check_stale(&mut self, stale_after: Duration) {
        let stale_for = self.link.last_frame_at.map(|t| self.clock.since(t));
        if self.sup.lockstep() || self.sup.is_safe() || stale_for.is_none_or(|d| d <= stale_after) {
            return;
        }
        self.sup.make_safe();
        self.n.stale_events += 1;
        let tick = self.link.last_tick.unwrap_or(0);
        tracing::warn!(
            last_tick = tick,
            stale_ms = stale_for.unwrap_or_default().as_secs_f64() * 1e3,
            count = self.n.stale_events,
            "sensor data stale: robot made safe (it sits down)"
        );
        let safe = JointCommand {
            robot: self.sup.id(),
            tick,
            mode: CommandMode::Damp,
            tau_nm: Vec::new(),
        };
        let _ = self.bus.put_command(&safe);
    }

    /// One sensor frame: the newest in real time, resync, episode restart, the lockstep
    /// leader's wait for its velocity window, then the answer.
    fn on_frame(&mut self, mut frame: SensorFrame, cmd_vel_wait: Duration) -> Step {
        let mut pending_shutdown = None;
        if !self.sup.lockstep() {
            // Real time: answer only the newest frame that has arrived.
            while let Some(ev) = self.bus.try_next() {
                match self.absorb(ev) {
                    Some(Sim::Shutdown(reason)) => pending_shutdown = Some(reason),
                    Some(Sim::Frame(newer)) => {
                        self.n.skipped += 1;
                        frame = newer;
                    }
                    None => {}
                }
            }
        }
        if let Some(reason) = pending_shutdown {
            return Step::Stop(reason);
        }
        if self.sup.is_safe() {
            let now = self.clock.now();
            let back = *self.link.back_at.get_or_insert(now);
            if self.clock.since(back) < RESYNC {
                self.n.skipped += 1;
                return Step::Next;
            }
        }
        let restart = match self.link.admit(&frame, self.sup.is_safe()) {
            Admit::Duplicate => {
                self.n.skipped += 1;
                return Step::Next;
            }
            Admit::Answer(restart) => restart,
        };
        if let Some(why) = restart {
            let recover = (frame.sim_time_s >= JOIN_AFTER_S).then_some(&frame);
            let lying = match self.sup.restart(recover) {
                Ok(lying) => lying,
                Err(e) => return Step::Fail(e),
            };
            tracing::warn!(
                tick = frame.tick,
                lying,
                stale_for_s = self
                    .link
                    .last_frame_at
                    .map_or(0.0, |t| self.clock.since(t).as_secs_f64()),
                stand_up_first = recover.is_some(),
                "re-initialising from the current state: {why}"
            );
            self.n.reinits += 1;
            self.link.restarted();
        }
        self.link.answered(&frame);
        self.link.last_frame_at = Some(self.clock.now());

        // Lockstep leader: hold the answer until a velocity window covers this tick.
        let deadline = self.clock.now() + cmd_vel_wait;
        while self.sup.needs_cmd_vel(frame.tick) && pending_shutdown.is_none() {
            let now = self.clock.now();
            if now >= deadline {
                self.n.cmd_vel_timeouts += 1;
                tracing::warn!(
                    tick = frame.tick,
                    "no velocity command for this tick: standing still"
                );
                break;
            }
            let Ok(Some(ev)) = self.bus.next(deadline - now) else {
                continue;
            };
            match self.absorb(ev) {
                Some(Sim::Shutdown(reason)) => pending_shutdown = Some(reason),
                // The sim-server moved on without this tick's answer (it was not waiting for
                // this agent yet, or timed out): answer the newer frame instead.
                Some(Sim::Frame(newer)) if newer.tick > frame.tick => {
                    self.n.skipped += 1;
                    self.link.answered(&newer);
                    frame = newer;
                }
                // The same tick again (sent once more for an agent that just came up), or older.
                Some(Sim::Frame(_)) => self.n.skipped += 1,
                None => {}
            }
        }
        if let Some(reason) = pending_shutdown {
            return Step::Stop(reason);
        }
        let tick = match self.sup.step(&frame) {
            Ok(tick) => tick,
            Err(e) => return Step::Fail(e),
        };
        if let Err(e) = self.bus.put_command(&tick.command) {
            return Step::Fail(e.into());
        }
        self.n.answered += 1;
        if let Some(t) = tick.telemetry {
            self.bus.put_telemetry(&t);
        }
        Step::Next
    }
}

/// What the loop does after a frame.
enum Step {
    Next,
    Stop(String),
    Fail(RunError),
}

/// Runs robot `sup`'s agent until the sim-server shuts it down, `shutdown` says so, or the
/// subscribers close; then publishes the report.
pub fn run<B: Bus, C: Clock>(
    sup: Supervisor,
    bus: &mut B,
    clock: &C,
    shutdown: &dyn Fn() -> bool,
) -> Result<Outcome, RunError> {
    let scenario = sup.scenario();
    let cmd_vel_wait = Duration::from_secs_f64(scenario.lockstep_timeout_s / 2.0);
    let stale_after = Duration::from_secs_f64((4.0 * scenario.stale_command_s).max(0.2));
    let mut l = Loop {
        bus,
        clock,
        sup,
        link: Link::default(),
        n: Counters::default(),
    };
    let reason = loop {
        if shutdown() {
            break "interrupted".to_string();
        }
        let ev = match l.bus.next(POLL) {
            Ok(ev) => ev,
            Err(Closed) => break Closed.to_string(),
        };
        l.check_stale(stale_after);
        let Some(ev) = ev else { continue };
        match l.absorb(ev) {
            None => {}
            Some(Sim::Shutdown(reason)) => break reason,
            Some(Sim::Frame(frame)) => match l.on_frame(frame, cmd_vel_wait) {
                Step::Next => {}
                Step::Stop(reason) => break reason,
                Step::Fail(e) => return Err(e),
            },
        }
    };
    let id = l.sup.id();
    let stats = l.sup.finish();
    let report = build_report(id, &l.n, &stats);
    l.bus.put_report(&report).map_err(RunError::Report)?;
    Ok(Outcome {
        reason,
        report,
        counters: l.n,
    })
}

#[cfg(test)]
mod tests;
