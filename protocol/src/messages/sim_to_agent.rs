//! Sim-server (or hardware driver) → agent, on `pacc/<world>/robot/<id>/sensors`.

use super::{all_finite, N_ARM_JOINTS, N_LEGS, N_LEG_JOINTS};
use crate::ids::RobotId;
use serde::{Deserialize, Serialize};

/// What the sim-server sends on a robot's sensor key.
// Not boxed: one frame per tick, moved once; a Box would only add an allocation.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum SimToAgent {
    /// One control tick's sensor readings.
    Sensors(SensorFrame),
    /// The run is over (or the sim-server is going down): the agent stops its robot and exits.
    Shutdown {
        /// Why the run ended, for the agent's log.
        reason: String,
    },
}

/// The IMU of the trunk.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    /// Orientation of the trunk in the world, quaternion (w, x, y, z).
    pub quat_wxyz: [f64; 4],
    /// Angular velocity in the trunk frame.
    pub gyro_rad_s: [f64; 3],
    /// Specific force (acceleration minus gravity) in the trunk frame.
    pub accel_m_s2: [f64; 3],
}

/// One control tick's readings of one robot, taken after the physics of tick `tick - 1`: what
/// the robot's own sensors give (no position, no linear velocity: the agent estimates them).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SensorFrame {
    /// The robot these readings belong to.
    pub robot: RobotId,
    /// The control tick; the agent echoes it in its command.
    pub tick: u64,
    /// Simulated time of the readings.
    pub sim_time_s: f64,
    /// Leg joint positions, legs FL, FR, RL, RR, joints hip, thigh, calf.
    pub leg_q_rad: [f64; N_LEG_JOINTS],
    /// Leg joint velocities, same order.
    pub leg_dq_rad_s: [f64; N_LEG_JOINTS],
    /// Leg joint torques (from the motor currents), same order.
    pub leg_tau_nm: [f64; N_LEG_JOINTS],
    /// PACC arm encoders: joint 1 (yaw), joint 2 (pitch), joint 3 (pitch).
    pub arm_q_rad: [f64; N_ARM_JOINTS],
    /// PACC arm joint velocities (differentiated encoders).
    pub arm_dq_rad_s: [f64; N_ARM_JOINTS],
    /// The trunk IMU.
    pub imu: Imu,
    /// Foot contact switches, legs FL, FR, RL, RR.
    pub foot_contact: [bool; N_LEGS],
    /// Normal force on each foot's touch sensor.
    pub foot_force_n: [f64; N_LEGS],
    /// The ground's force on each foot (x, y, z in the trunk frame), summed over the foot's
    /// contacts: a 3-axis foot force sensor. Its direction tells an edge from a flat landing
    /// (the force of an edge leans away from it); on hardware without foot sensors it is
    /// estimated from the leg's joint torques.
    pub foot_force_b_n: [[f64; 3]; N_LEGS],
}

impl SensorFrame {
    /// Checks what decoding cannot: every number finite and a unit-norm quaternion.
    pub fn validate(&self) -> Result<(), String> {
        let foot_force_b = self.foot_force_b_n.as_flattened();
        let groups: [(&str, &[f64]); 10] = [
            ("leg_q_rad", &self.leg_q_rad),
            ("leg_dq_rad_s", &self.leg_dq_rad_s),
            ("leg_tau_nm", &self.leg_tau_nm),
            ("arm_q_rad", &self.arm_q_rad),
            ("arm_dq_rad_s", &self.arm_dq_rad_s),
            ("imu.quat_wxyz", &self.imu.quat_wxyz),
            ("imu.gyro_rad_s", &self.imu.gyro_rad_s),
            ("imu.accel_m_s2", &self.imu.accel_m_s2),
            ("foot_force_n", &self.foot_force_n),
            ("foot_force_b_n", foot_force_b),
        ];
        for (name, values) in groups {
            if !all_finite(values) {
                return Err(format!("{name} holds a non-finite value"));
            }
        }
        if !self.sim_time_s.is_finite() {
            return Err("sim_time_s is not finite".into());
        }
        let n: f64 = self.imu.quat_wxyz.iter().map(|v| v * v).sum::<f64>().sqrt();
        if (n - 1.0).abs() > 1e-3 {
            return Err(format!("imu.quat_wxyz has norm {n}, expected 1"));
        }
        Ok(())
    }
}
