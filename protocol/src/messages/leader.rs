//! Leader → agent (`pacc/<world>/robot/<id>/cmd_vel`) and leader → sim (`pacc/<world>/human/cmd_vel`).

use super::all_finite;
use serde::{Deserialize, Serialize};

/// A velocity command valid over a window of control ticks `[from_tick, until_tick)`.
///
/// Stamping commands with the ticks they hold for (rather than "latest wins") keeps lockstep runs
/// deterministic: an agent in lockstep answers tick `k` only once it holds a window covering
/// `k`, whatever the order in which Zenoh delivered the leader's and the sim's messages. In
/// real-time mode the latest window covering the current tick is used, and a robot with no
/// covering window stops.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct VelocityWindow {
    /// First tick the command holds for.
    pub from_tick: u64,
    /// First tick after the window.
    pub until_tick: u64,
    /// Forward velocity in the horizontal frame.
    pub vx_m_s: f64,
    /// Lateral velocity in the horizontal frame.
    pub vy_m_s: f64,
    /// Heading rate.
    pub yaw_rate_rad_s: f64,
}

impl VelocityWindow {
    /// Checks finite values and a non-empty window.
    pub fn validate(&self) -> Result<(), String> {
        if self.until_tick <= self.from_tick {
            return Err(format!(
                "empty window [{}, {})",
                self.from_tick, self.until_tick
            ));
        }
        if !all_finite(&[self.vx_m_s, self.vy_m_s, self.yaw_rate_rad_s]) {
            return Err("non-finite velocity".into());
        }
        Ok(())
    }

    /// Whether the window holds for `tick`.
    pub fn covers(&self, tick: u64) -> bool {
        self.from_tick <= tick && tick < self.until_tick
    }
}
