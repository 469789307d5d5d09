//! Fixtures shared by the unit tests of the library.

use pacc_protocol::messages::sim_to_agent::{Imu, SensorFrame};
use pacc_protocol::RobotId;

/// A sensor frame of robot 0 at time `t` (2 ms ticks): trunk level at 0.337 m and at rest, every
/// leg at joint angles `q`, all four feet in contact carrying 60 N, the arm at zero.
pub fn upright_frame(t: f64, q: [f64; 3]) -> SensorFrame {
    SensorFrame {
        robot: RobotId(0),
        tick: (t / 0.002).round() as u64,
        sim_time_s: t,
        leg_q_rad: std::array::from_fn(|i| q[i % 3]),
        leg_dq_rad_s: [0.0; 12],
        leg_tau_nm: [0.0; 12],
        arm_q_rad: [0.0; 3],
        arm_dq_rad_s: [0.0; 3],
        imu: Imu {
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            gyro_rad_s: [0.0; 3],
            accel_m_s2: [0.0, 0.0, 9.81],
        },
        foot_contact: [true; 4],
        foot_force_n: [60.0; 4],
        foot_force_b_n: [[0.0, 0.0, 60.0]; 4],
    }
}
