//! Agent → sim-server (or hardware driver), on `pacc/<world>/robot/<id>/command`.

use super::{all_finite, N_LEG_JOINTS};
use crate::ids::RobotId;
use serde::{Deserialize, Serialize};

/// How the robot's joints are to be driven.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum CommandMode {
    /// Apply `tau_nm` (clipped to the actuator limits).
    Torque,
    /// Ignore `tau_nm`; the robot's safe mode: its driver sits it down under damping (a soft
    /// pull of every leg joint to the crouch pose).
    Damp,
}

/// One control tick's joint command.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointCommand {
    /// The robot commanded; must match the key.
    pub robot: RobotId,
    /// The tick of the sensor frame this command answers.
    pub tick: u64,
    /// Torque or damping.
    pub mode: CommandMode,
    /// Leg joint torques, FL, FR, RL, RR × hip, thigh, calf (12 values in torque mode).
    pub tau_nm: Vec<f64>,
}

impl JointCommand {
    /// Checks what decoding cannot: 12 finite torques in torque mode.
    pub fn validate(&self) -> Result<(), String> {
        if self.mode == CommandMode::Torque {
            if self.tau_nm.len() != N_LEG_JOINTS {
                return Err(format!(
                    "tau_nm has {} values, expected {N_LEG_JOINTS}",
                    self.tau_nm.len()
                ));
            }
            if !all_finite(&self.tau_nm) {
                return Err("tau_nm holds a non-finite value".into());
            }
        }
        Ok(())
    }
}
