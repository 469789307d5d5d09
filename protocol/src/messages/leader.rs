//! Leader → agent (`pacc/<world>/robot/<id>/cmd_vel`) and leader → sim (`pacc/<world>/human/cmd_vel`);
//! operator → leader (`pacc/<world>/operator/cmd_vel`): a remote operator's velocity command
//! (Foxglove's Teleop panel, through the launcher), with the limits every teleop path clamps to.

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

/// Limit of the operator's forward command (keys, gamepad, remote), m/s.
pub const MAX_VX_M_S: f64 = 0.5;
/// Limit of the operator's lateral command, m/s.
pub const MAX_VY_M_S: f64 = 0.2;
/// Limit of the operator's heading-rate command, rad/s.
pub const MAX_YAW_RATE_RAD_S: f64 = 0.6;

/// A remote operator's velocity command for the leader (`pacc/<world>/operator/cmd_vel`).
///
/// Unlike a [`VelocityWindow`] it carries no ticks: the operator does not know the
/// simulation's clock. It holds from its arrival until the next one, and a leader driven
/// remotely (`pacc-leader --remote`) drops it to zero when none came for a while (its
/// dead-man timeout), so that a lost operator stops the robot.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct OperatorCommand {
    /// Forward velocity in the horizontal frame.
    pub vx_m_s: f64,
    /// Lateral velocity in the horizontal frame.
    pub vy_m_s: f64,
    /// Heading rate.
    pub yaw_rate_rad_s: f64,
}

impl OperatorCommand {
    /// Checks finite values (any size: the receiver clamps with [`Self::clamped`]).
    pub fn validate(&self) -> Result<(), String> {
        if !all_finite(&self.as_array()) {
            return Err("non-finite velocity".into());
        }
        Ok(())
    }

    /// The command within the teleop limits ([`MAX_VX_M_S`], [`MAX_VY_M_S`],
    /// [`MAX_YAW_RATE_RAD_S`]); a non-finite value stays non-finite (validate first).
    pub fn clamped(self) -> Self {
        Self {
            vx_m_s: self.vx_m_s.clamp(-MAX_VX_M_S, MAX_VX_M_S),
            vy_m_s: self.vy_m_s.clamp(-MAX_VY_M_S, MAX_VY_M_S),
            yaw_rate_rad_s: self
                .yaw_rate_rad_s
                .clamp(-MAX_YAW_RATE_RAD_S, MAX_YAW_RATE_RAD_S),
        }
    }

    /// `[vx, vy, yaw rate]`, the leader's teleop command.
    pub fn as_array(&self) -> [f64; 3] {
        [self.vx_m_s, self.vy_m_s, self.yaw_rate_rad_s]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn operator_commands_refuse_non_finite_values_and_clamp_to_the_limits() {
        let ok = OperatorCommand {
            vx_m_s: 0.3,
            vy_m_s: -0.1,
            yaw_rate_rad_s: 0.2,
        };
        assert_eq!(ok.validate(), Ok(()));
        assert_eq!(ok.clamped(), ok);
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            for i in 0..3 {
                let mut v = ok.as_array();
                v[i] = bad;
                let c = OperatorCommand {
                    vx_m_s: v[0],
                    vy_m_s: v[1],
                    yaw_rate_rad_s: v[2],
                };
                assert!(c.validate().is_err(), "slot {i} = {bad} accepted");
            }
        }
        let big = OperatorCommand {
            vx_m_s: 9.0,
            vy_m_s: -9.0,
            yaw_rate_rad_s: -9.0,
        };
        assert_eq!(
            big.clamped().as_array(),
            [MAX_VX_M_S, -MAX_VY_M_S, -MAX_YAW_RATE_RAD_S]
        );
    }

    #[test]
    fn operator_command_layout_is_three_f64() {
        let c = OperatorCommand {
            vx_m_s: 0.5,
            vy_m_s: -2.0,
            yaw_rate_rad_s: 0.0,
        };
        let mut expected = crate::PROTOCOL_VERSION.to_le_bytes().to_vec();
        expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xe0, 0x3f]);
        expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0x00, 0xc0]);
        expected.extend_from_slice(&[0; 8]);
        let bytes = crate::encode(&c);
        assert_eq!(bytes, expected);
        assert_eq!(crate::decode::<OperatorCommand>(&bytes), Ok(c));
    }
}
