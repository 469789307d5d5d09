//! The state estimate of one robot from its own sensors only.
//!
//! Attitude and angular velocity are the IMU's (its own filter). The base position and linear
//! velocity come from the leg odometry Kalman filter ([`crate::leg_odometry`]): the IMU's
//! acceleration predicts, the stance feet (leg kinematics from the encoders) correct. A foot's
//! contact confidence is the product of
//! - its force sensor: a ramp between [`TRUST_FORCE_MIN_N`] and [`TRUST_FORCE_FULL_N`];
//! - the gait's schedule: none in swing, ramped out over the last [`TRUST_RAMP_OUT_S`] before
//!   the scheduled lift-off;
//! - the time on the ground: ramped in (quadratically) over [`TRUST_RAMP_IN_S`] after the foot
//!   took load, so the touch-down's impact (the foot still sinking and bouncing) does not count
//!   as standing.
//!
//! The filter starts once three feet carry load, from the scenario's start (x, y) and the height
//! the stance feet give on level ground; before that the height is the lowest foot's.

use crate::geometry::{rotation_from_wxyz, rpy_from_wxyz};
use crate::kinematics::LegKinematics;
use crate::leg_odometry::{LegOdometry, OdometryInput, OdometryNoise};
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
    /// Trunk origin in the world (estimated).
    pub base_pos: Vector3<f64>,
    /// Trunk origin velocity in the world (estimated).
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

/// Below this foot force a foot carries no weight: no contact confidence.
pub const TRUST_FORCE_MIN_N: f64 = 10.0;
/// From this foot force on, full contact confidence.
pub const TRUST_FORCE_FULL_N: f64 = 40.0;
/// Contact confidence grows (as the square of the time) over this long after a foot took load…
pub const TRUST_RAMP_IN_S: f64 = 0.25;
/// …and falls over this long before the gait lifts it.
pub const TRUST_RAMP_OUT_S: f64 = 0.05;
/// A gap between frames longer than this restarts the filter.
const MAX_GAP_S: f64 = 0.1;

/// The running state estimator of one robot.
#[derive(Debug, Clone)]
pub struct StateEstimator {
    kin: LegKinematics,
    model: BodyModel,
    foot_radius_m: f64,
    start_xy: [f64; 2],
    noise: OdometryNoise,
    filter: Option<LegOdometry>,
    last_t: Option<f64>,
    /// Per leg: since when its foot has carried load while scheduled on the ground.
    loaded_since: [Option<f64>; 4],
}

impl StateEstimator {
    /// The estimator of a robot of `robot`'s geometry whose trunk starts over `start_xy`.
    pub fn new(robot: &RobotDescription, model: BodyModel, start_xy: [f64; 2]) -> Self {
        Self {
            kin: LegKinematics::new(robot),
            model,
            foot_radius_m: robot.foot_radius_m,
            start_xy,
            noise: OdometryNoise::default(),
            filter: None,
            last_t: None,
            loaded_since: [None; 4],
        }
    }

    /// The estimate of `frame`; `stance_left_s`: per leg, the time the gait keeps it on the
    /// ground (None: in swing; a foot searching for the ground counts as on it).
    pub fn update(&mut self, frame: &SensorFrame, stance_left_s: [Option<f64>; 4]) -> Estimate {
        let mut est = kinematic_estimate(frame, &self.kin);
        let t = frame.sim_time_s;
        let trust: [f64; 4] = std::array::from_fn(|leg| {
            let f = frame.foot_force_n[leg];
            let force = (f - TRUST_FORCE_MIN_N) / (TRUST_FORCE_FULL_N - TRUST_FORCE_MIN_N);
            let Some(left) = stance_left_s[leg].filter(|_| f > TRUST_FORCE_MIN_N) else {
                self.loaded_since[leg] = None;
                return 0.0;
            };
            let since = *self.loaded_since[leg].get_or_insert(t);
            let ramp_in = ((t - since) / TRUST_RAMP_IN_S).clamp(0.0, 1.0).powi(2);
            let ramp_out = left / TRUST_RAMP_OUT_S;
            force.min(ramp_in).min(ramp_out).clamp(0.0, 1.0)
        });
        let feet_vel_b: [Vector3<f64>; 4] =
            std::array::from_fn(|leg| est.jac[leg] * Vector3::from(est.dq[leg]));
        let up_r = Vector3::new(0.0, 0.0, self.foot_radius_m);
        let feet_roll_w: [Vector3<f64>; 4] = std::array::from_fn(|leg| {
            let calf = est.omega_b + LegKinematics::calf_rate(est.q[leg], est.dq[leg]);
            (est.rot * calf).cross(&up_r)
        });
        let input = OdometryInput {
            rot: est.rot,
            omega_b: est.omega_b,
            accel_b: Vector3::from(frame.imu.accel_m_s2),
            feet_b: est.feet_b,
            feet_vel_b,
            feet_roll_w,
            trust,
        };
        let dt = self.last_t.map(|t0| frame.sim_time_s - t0);
        self.last_t = Some(frame.sim_time_s);
        if dt.is_none_or(|dt| dt <= 0.0 || dt > MAX_GAP_S) {
            self.filter = None;
        }
        match (&mut self.filter, dt) {
            (Some(f), Some(dt)) => f.step(dt, &input),
            _ => {
                let loaded: Vec<usize> = (0..4)
                    .filter(|l| frame.foot_force_n[*l] >= TRUST_FORCE_FULL_N)
                    .collect();
                if loaded.len() >= 3 {
                    let z = self.ground_height(&est, &loaded);
                    let p0 = Vector3::new(self.start_xy[0], self.start_xy[1], z);
                    self.filter = Some(LegOdometry::new(p0, &input, self.noise));
                }
            }
        }
        let (pos, vel) = match &self.filter {
            Some(f) => (f.position(), f.velocity()),
            None => {
                let lowest = est
                    .feet_b
                    .iter()
                    .map(|p| (est.rot * p).z)
                    .fold(f64::INFINITY, f64::min);
                let z = self.foot_radius_m - lowest;
                (
                    Vector3::new(self.start_xy[0], self.start_xy[1], z),
                    Vector3::zeros(),
                )
            }
        };
        est.set_base(pos, vel, &self.model);
        est
    }

    /// The trunk height over level ground at z = 0 that the feet `legs` give (their mean).
    fn ground_height(&self, est: &Estimate, legs: &[usize]) -> f64 {
        let n = legs.len().max(1) as f64;
        self.foot_radius_m
            - legs
                .iter()
                .map(|l| (est.rot * est.feet_b[*l]).z)
                .sum::<f64>()
                / n
    }
}

impl Estimate {
    /// Puts the trunk at `pos` moving at `vel`: the CoM and the feet follow.
    fn set_base(&mut self, pos: Vector3<f64>, vel: Vector3<f64>, model: &BodyModel) {
        let com_b = model.com_offset_b;
        self.base_pos = pos;
        self.base_vel = vel;
        self.com = pos + self.rot * com_b;
        self.com_vel = vel + self.rot * self.omega_b.cross(&com_b);
        self.feet_w = self.feet_b.map(|p| pos + self.rot * p);
    }
}

/// The estimate of `frame` with the trunk at the world origin at rest (the caller places it).
fn kinematic_estimate(frame: &SensorFrame, kin: &LegKinematics) -> Estimate {
    let rot = rotation_from_wxyz(frame.imu.quat_wxyz);
    let q: [[f64; 3]; 4] =
        std::array::from_fn(|l| std::array::from_fn(|j| frame.leg_q_rad[3 * l + j]));
    let dq: [[f64; 3]; 4] =
        std::array::from_fn(|l| std::array::from_fn(|j| frame.leg_dq_rad_s[3 * l + j]));
    let (feet_b, jac) = kin.all_feet(&q);
    Estimate {
        t_s: frame.sim_time_s,
        rot,
        rpy: rpy_from_wxyz(frame.imu.quat_wxyz),
        omega_b: Vector3::from(frame.imu.gyro_rad_s),
        base_pos: Vector3::zeros(),
        base_vel: Vector3::zeros(),
        com: Vector3::zeros(),
        com_vel: Vector3::zeros(),
        q,
        dq,
        feet_b,
        jac,
        feet_w: feet_b,
        contact: frame.foot_contact,
        foot_force_w: frame.foot_force_b_n.map(|f| rot * Vector3::from(f)),
    }
}

/// The estimate of one frame with the trunk placed at `base_pos` moving at `base_vel` (tests).
#[cfg(test)]
pub(crate) fn estimate_at(
    frame: &SensorFrame,
    kin: &LegKinematics,
    model: &BodyModel,
    base_pos: Vector3<f64>,
    base_vel: Vector3<f64>,
) -> Estimate {
    let mut est = kinematic_estimate(frame, kin);
    est.set_base(base_pos, base_vel, model);
    est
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::upright_frame;
    use pacc_protocol::robot::ArmDescription;
    use pacc_protocol::scenario::ArmMount;

    fn estimator() -> (StateEstimator, RobotDescription) {
        let robot = RobotDescription::aliengo();
        let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Front);
        (StateEstimator::new(&robot, model, [1.5, -0.5]), robot)
    }

    #[test]
    fn a_standing_robot_is_estimated_where_it_was_put_at_its_standing_height() {
        let (mut e, robot) = estimator();
        let q = robot.home_q_rad;
        let mut est = e.update(&upright_frame(0.0, q), [Some(f64::INFINITY); 4]);
        for k in 1..500 {
            est = e.update(
                &upright_frame(k as f64 * 0.002, q),
                [Some(f64::INFINITY); 4],
            );
        }
        let h = robot.home_base_height_m();
        assert!(
            (est.base_pos - Vector3::new(1.5, -0.5, h)).norm() < 1e-3,
            "{}",
            est.base_pos
        );
        assert!(est.base_vel.norm() < 1e-3, "{}", est.base_vel);
        assert!((est.feet_w[0].z - robot.foot_radius_m).abs() < 1e-3);
    }

    #[test]
    fn the_filter_waits_for_three_loaded_feet_and_ignores_a_swinging_leg() {
        let (mut e, robot) = estimator();
        let q = robot.home_q_rad;
        let mut frame = upright_frame(0.0, q);
        frame.foot_force_n = [0.0; 4];
        e.update(&frame, [Some(f64::INFINITY); 4]);
        assert!(e.filter.is_none(), "started in the air");
        // Standing, then a leg in swing moving fast: its velocity is no measurement.
        for k in 1..300 {
            let mut f = upright_frame(k as f64 * 0.002, q);
            f.leg_dq_rad_s[3..6].copy_from_slice(&[0.0, 5.0, -5.0]);
            let est = e.update(&f, [Some(1.0), None, Some(1.0), Some(1.0)]);
            assert!(est.base_vel.norm() < 0.02, "{k}: {}", est.base_vel);
        }
        assert!(e.filter.is_some());
    }
}
