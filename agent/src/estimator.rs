//! The state estimate of one robot from its own sensors.
//!
//! Orientation and angular velocity come from the IMU, joint states from the encoders. The base
//! position and linear velocity are the simulator's ground truth (`SensorFrame.ground_truth`),
//! standing in for a state estimator (leg odometry + IMU fusion is not implemented).

use crate::geometry::{rotation_from_wxyz, rpy_from_wxyz};
use crate::kinematics::LegKinematics;
use crate::model::BodyModel;
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::robot::RobotDescription;

/// Everything the controllers need about the robot at one tick.
#[derive(Debug, Clone)]
pub struct Estimate {
    /// Simulated time of the frame.
    pub t_s: f64,
    /// Trunk → world rotation.
    pub rot: Matrix3<f64>,
    /// Roll, pitch, yaw.
    pub rpy: Vector3<f64>,
    /// Angular velocity in the trunk frame.
    pub omega_b: Vector3<f64>,
    /// Trunk origin in the world (ground truth stand-in).
    pub base_pos: Vector3<f64>,
    /// Trunk origin velocity in the world (ground truth stand-in).
    pub base_vel: Vector3<f64>,
    /// Whole-body CoM in the world.
    pub com: Vector3<f64>,
    /// CoM velocity in the world.
    pub com_vel: Vector3<f64>,
    /// Leg joint angles per leg.
    pub q: [[f64; 3]; 4],
    /// Leg joint velocities per leg.
    pub dq: [[f64; 3]; 4],
    /// Foot positions in the trunk frame.
    pub feet_b: [Vector3<f64>; 4],
    /// Foot Jacobians in the trunk frame.
    pub jac: [Matrix3<f64>; 4],
    /// Foot positions in the world.
    pub feet_w: [Vector3<f64>; 4],
    /// Contact switches.
    pub contact: [bool; 4],
    /// The ground's force on each foot in the world: the foot force sensors (trunk frame)
    /// rotated by the IMU attitude.
    pub foot_force_w: [Vector3<f64>; 4],
}

/// Builds the estimate of one frame.
pub fn estimate(frame: &SensorFrame, kin: &LegKinematics, model: &BodyModel) -> Estimate {
    let rot = rotation_from_wxyz(frame.imu.quat_wxyz);
    let omega_b = Vector3::from(frame.imu.gyro_rad_s);
    let base_pos = Vector3::from(frame.ground_truth.pos_m);
    let base_vel = Vector3::from(frame.ground_truth.lin_vel_m_s);
    let com_b = model.com_offset_b;
    let com = base_pos + rot * com_b;
    let com_vel = base_vel + rot * omega_b.cross(&com_b);
    let q: [[f64; 3]; 4] =
        std::array::from_fn(|l| std::array::from_fn(|j| frame.leg_q_rad[3 * l + j]));
    let dq: [[f64; 3]; 4] =
        std::array::from_fn(|l| std::array::from_fn(|j| frame.leg_dq_rad_s[3 * l + j]));
    let (feet_b, jac) = kin.all_feet(&q);
    Estimate {
        t_s: frame.sim_time_s,
        rot,
        rpy: rpy_from_wxyz(frame.imu.quat_wxyz),
        omega_b,
        base_pos,
        base_vel,
        com,
        com_vel,
        q,
        dq,
        feet_b,
        jac,
        feet_w: feet_b.map(|p| base_pos + rot * p),
        contact: frame.foot_contact,
        foot_force_w: frame.foot_force_b_n.map(|f| rot * Vector3::from(f)),
    }
}

/// A robot standing still at the origin in its home pose at time `t` (all feet down): the
/// synthetic state of the MPC's tests, benchmark and QP dump.
pub fn standing_estimate(robot: &RobotDescription, model: &BodyModel, t: f64) -> Estimate {
    let kin = LegKinematics::new(robot);
    let base = Vector3::new(0.0, 0.0, robot.home_base_height_m());
    let q = [robot.home_q_rad; 4];
    let (feet_b, jac) = kin.all_feet(&q);
    Estimate {
        t_s: t,
        rot: Matrix3::identity(),
        rpy: Vector3::zeros(),
        omega_b: Vector3::zeros(),
        base_pos: base,
        base_vel: Vector3::zeros(),
        com: base + model.com_offset_b,
        com_vel: Vector3::zeros(),
        q,
        dq: [[0.0; 3]; 4],
        feet_b,
        jac,
        feet_w: feet_b.map(|p| base + p),
        contact: [true; 4],
        // The MPC does not read the foot force sensors.
        foot_force_w: [Vector3::zeros(); 4],
    }
}
