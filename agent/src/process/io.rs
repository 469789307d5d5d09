//! What the process loop reads and writes, injected by its caller: the bus (Zenoh in the
//! `pacc-agent` binary, a script in tests) and the clock (wall time, or a fake one in tests).

use pacc_protocol::messages::agent_to_sim::JointCommand;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{AgentReport, Telemetry};
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use std::time::{Duration, Instant};
use thiserror::Error;

/// One thing arriving for this agent, decoded and validated by the bus.
// Frames move by value once per tick; boxing them would only add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone)]
pub enum Event {
    /// A sensor frame or the shutdown message from the sim-server.
    Sim(SimToAgent),
    /// A velocity window from the leader.
    Window(VelocityWindow),
    /// A message refused (undecodable, invalid, or for another robot): its key and why.
    Refused {
        /// The key it came on.
        key: String,
        /// Why it was refused.
        reason: String,
    },
    /// The sim-server's liveliness token appeared (true) or went away (false).
    SimAlive(bool),
}

/// The subscribers are gone: no event will ever come again.
#[derive(Debug, Error, Clone, Copy, PartialEq, Eq)]
#[error("subscribers closed")]
pub struct Closed;

/// A message could not be published.
#[derive(Debug, Error, Clone, PartialEq, Eq)]
#[error("{0}")]
pub struct BusError(pub String);

/// This robot's messages in and out.
pub trait Bus {
    /// The next event, waiting at most `timeout` (None when none came).
    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, Closed>;
    /// The next event already queued, without waiting.
    fn try_next(&mut self) -> Option<Event>;
    /// Publishes a joint command.
    fn put_command(&mut self, command: &JointCommand) -> Result<(), BusError>;
    /// Publishes telemetry (best effort).
    fn put_telemetry(&mut self, telemetry: &Telemetry);
    /// Publishes the end-of-run report.
    fn put_report(&mut self, report: &AgentReport) -> Result<(), BusError>;
    /// A refused message was counted (the `n`-th): the bus logs it as it sees fit.
    fn refused(&mut self, key: &str, reason: &str, n: u64);
}

/// Wall time as the loop sees it (staleness, resync, the wait for a velocity window).
pub trait Clock {
    /// Now.
    fn now(&self) -> Instant;
    /// Time since `t` (zero if `t` is later).
    fn since(&self, t: Instant) -> Duration {
        self.now().saturating_duration_since(t)
    }
}

/// The system's monotonic clock.
#[derive(Debug, Clone, Copy, Default)]
pub struct SystemClock;

impl Clock for SystemClock {
    fn now(&self) -> Instant {
        Instant::now()
    }
}
