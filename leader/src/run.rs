//! The leader's loop: on every clock tick (and at least every 50 ms) publish the windows that
//! cover the next ticks; follow the sim-server's clock through restarts; close a waypoint loop
//! on the leader robot's true pose (the operator's eyes, not the robot's estimate); stop when the run is finished. The bus (Zenoh in the
//! binary) is behind [`Bus`], so that the loop is tested without a network.

use crate::plan::{Plan, Route, LOOKAHEAD_TICKS};
use crate::teleop::apply_keys;
use anyhow::Result;
use pacc_protocol::decode;
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::GroundTruth;
use pacc_protocol::scenario::{Pose2, Scenario};
use pacc_runtime::process::{BadMessages, Shutdown};
use std::time::Duration;

/// Teleop windows are short so that a key press takes effect quickly.
pub const TELEOP_WINDOW_TICKS: u64 = 25;
/// The longest wait between two publications.
pub const PUBLISH_EVERY: Duration = Duration::from_millis(50);

/// What the leader hears.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// The sim-server's clock.
    Clock(Clock),
    /// The leader robot's reported pose (tick, pose).
    Pose(u64, Pose2),
    /// Teleop keys, as they were pressed.
    Keys(String),
    /// The gamepad's command (vx, vy, yaw rate) after one of its events.
    Pad([f64; 3]),
    /// The remote operator's command (vx, vy, yaw rate, clamped), or zero from its dead-man
    /// ([`crate::remote`]).
    Remote([f64; 3]),
    /// A message that did not decode, or was not usable: key and reason.
    Bad(String, String),
}

/// The event of a clock sample on `key`.
pub fn clock_event(key: &str, bytes: &[u8]) -> Event {
    match decode::<Clock>(bytes) {
        Ok(c) => Event::Clock(c),
        Err(e) => Event::Bad(key.to_string(), e.to_string()),
    }
}

/// The event of a ground-truth sample of the leader robot on `key`: its pose, if finite.
pub fn pose_event(key: &str, bytes: &[u8]) -> Event {
    match decode::<GroundTruth>(bytes) {
        Ok(g)
            if g.base_pos_m
                .iter()
                .chain(&g.base_rpy_rad)
                .all(|v| v.is_finite()) =>
        {
            Event::Pose(
                g.tick,
                Pose2 {
                    x_m: g.base_pos_m[0],
                    y_m: g.base_pos_m[1],
                    yaw_rad: g.base_rpy_rad[2],
                },
            )
        }
        Ok(_) => Event::Bad(key.to_string(), "non-finite pose".into()),
        Err(e) => Event::Bad(key.to_string(), e.to_string()),
    }
}

/// What a wait on the bus gave.
#[derive(Debug, Clone, PartialEq)]
pub enum Received {
    /// An event.
    Event(Event),
    /// Nothing within the wait.
    Timeout,
    /// Nothing can come any more.
    Closed,
}

/// The leader's side of the network.
pub trait Bus {
    /// The next event, waiting up to `timeout`.
    fn recv(&mut self, timeout: Duration) -> Received;
    /// The next event if one is there.
    fn try_recv(&mut self) -> Option<Event>;
    /// Publishes `w` on every target; returns the number of messages put.
    fn publish(&mut self, w: &VelocityWindow) -> Result<u64>;
}

/// What a leader run did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Summary {
    /// Messages put.
    pub published: u64,
    /// Messages refused.
    pub bad: u64,
    /// Blocks of a closed-loop plan computed from a pose other than the scheduled one.
    pub feedback_gaps: u64,
}

/// The leader's state between events.
pub struct Leader<'a> {
    scenario: &'a Scenario,
    start: Pose2,
    teleop: bool,
    plan: Plan,
    tick: u64,
    teleop_cmd: [f64; 3],
    bad: BadMessages,
}

impl<'a> Leader<'a> {
    /// The leader of `scenario` on `route`; `teleop`: the terminal's keys drive it.
    pub fn new(scenario: &'a Scenario, route: &Route, teleop: bool) -> Self {
        Self {
            scenario,
            start: route.start,
            teleop,
            plan: Plan::new(scenario, route.start),
            tick: 0,
            teleop_cmd: [0.0; 3],
            bad: BadMessages::default(),
        }
    }

    /// Takes one event; returns whether the run is finished.
    pub fn on_event(&mut self, ev: Event) -> bool {
        match ev {
            Event::Clock(c) if c.state == RunState::Finished => {
                tracing::info!(tick = c.tick, "run finished");
                return true;
            }
            // A sim-server that restarted (waiting again, or far behind the tick reached):
            // a new episode, whose windows start from its tick.
            Event::Clock(c)
                if c.state == RunState::Waiting || c.tick + LOOKAHEAD_TICKS < self.tick =>
            {
                if c.tick != self.tick {
                    tracing::info!(
                        from = self.tick,
                        to = c.tick,
                        "new episode: clock restarted"
                    );
                    self.plan = Plan::new(self.scenario, self.start);
                }
                self.tick = c.tick;
            }
            Event::Clock(c) => self.tick = self.tick.max(c.tick),
            Event::Keys(k) => {
                self.teleop_cmd = apply_keys(self.teleop_cmd, &k);
                tracing::info!(cmd = ?self.teleop_cmd, "teleop");
            }
            Event::Pad(cmd) if cmd != self.teleop_cmd => {
                self.teleop_cmd = cmd;
                tracing::info!(cmd = ?self.teleop_cmd, "teleop (gamepad)");
            }
            Event::Pad(_) => {}
            Event::Remote(cmd) if cmd != self.teleop_cmd => {
                self.teleop_cmd = cmd;
                tracing::info!(cmd = ?self.teleop_cmd, "teleop (remote)");
            }
            Event::Remote(_) => {}
            Event::Pose(t, pose) => self.plan.on_pose(t, pose),
            Event::Bad(key, why) => self.bad.record(&key, &why),
        }
        false
    }

    /// The windows to publish now.
    pub fn windows(&mut self) -> Vec<VelocityWindow> {
        if self.teleop {
            vec![VelocityWindow {
                from_tick: self.tick,
                until_tick: self.tick + TELEOP_WINDOW_TICKS,
                vx_m_s: self.teleop_cmd[0],
                vy_m_s: self.teleop_cmd[1],
                yaw_rate_rad_s: self.teleop_cmd[2],
            }]
        } else {
            self.plan.windows(self.tick)
        }
    }

    /// The tick reached.
    pub fn tick(&self) -> u64 {
        self.tick
    }
}

/// Runs the leader of `scenario` on `bus` until the run is finished, the bus closes or
/// shutdown is requested.
pub fn run(
    scenario: &Scenario,
    route: &Route,
    teleop: bool,
    bus: &mut impl Bus,
    shutdown: &Shutdown,
) -> Result<Summary> {
    let mut leader = Leader::new(scenario, route, teleop);
    let mut published = 0u64;
    loop {
        if shutdown.requested() {
            break;
        }
        // Publish on every clock tick and, in any case, every 50 ms (so that a late-connected
        // agent gets its windows even while the sim is waiting).
        let first = match bus.recv(PUBLISH_EVERY) {
            Received::Event(ev) => Some(ev),
            Received::Timeout => None,
            Received::Closed => break,
        };
        let mut finished = false;
        let mut next = first.or_else(|| bus.try_recv());
        while let Some(ev) = next {
            finished |= leader.on_event(ev);
            next = bus.try_recv();
        }
        if finished {
            break;
        }
        for w in leader.windows() {
            published += bus.publish(&w)?;
        }
    }
    let summary = Summary {
        published,
        bad: leader.bad.count(),
        feedback_gaps: leader.plan.gaps(),
    };
    tracing::info!(
        published = summary.published,
        bad = summary.bad,
        feedback_gaps = summary.feedback_gaps,
        "leader stopping"
    );
    Ok(summary)
}

#[cfg(test)]
#[path = "run_tests.rs"]
mod tests;
