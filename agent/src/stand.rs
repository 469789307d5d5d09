//! Stand controller: joint PD to the home pose plus gravity compensation, the arm left passive.
//!
//! τ = K_p (q_home − q) − K_d q̇ − J(q)ᵀ f,  f = R_Wᵀ (0, 0, m g / 4)
//!
//! where f is the ground reaction each foot must carry for the whole robot (arm included) to be
//! held, expressed in the trunk frame, and −Jᵀf the joint torque that produces it (the paper's
//! stance law τ = −Jᵀf of Sec. III-C, used here with the static force split).

use crate::geometry::{rotation_from_wxyz, GRAVITY_M_S2};
use crate::kinematics::LegKinematics;
use nalgebra::Vector3;
use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::messages::N_LEG_JOINTS;
use pacc_protocol::robot::{ArmDescription, RobotDescription};

/// Gains and model of the stand controller.
#[derive(Debug, Clone)]
pub struct StandController {
    kin: LegKinematics,
    home: [f64; 3],
    kp: f64,
    kd: f64,
    weight_n: f64,
    limits: [f64; 3],
}

impl StandController {
    /// A stand controller for `robot` carrying `arm`.
    pub fn new(robot: &RobotDescription, arm: &ArmDescription, kp: f64, kd: f64) -> Self {
        Self {
            kin: LegKinematics::new(robot),
            home: robot.home_q_rad,
            kp,
            kd,
            weight_n: (robot.mass_kg() + arm.mass_kg()) * GRAVITY_M_S2,
            limits: robot.torque_limit_nm,
        }
    }

    /// Joint torques for one sensor frame, clipped to the actuator limits.
    pub fn torques(&self, frame: &SensorFrame) -> [f64; N_LEG_JOINTS] {
        let r = rotation_from_wxyz(frame.imu.quat_wxyz);
        let f_trunk = r.transpose() * Vector3::new(0.0, 0.0, self.weight_n / 4.0);
        let mut tau = [0.0; N_LEG_JOINTS];
        for leg in 0..4 {
            let q = [
                frame.leg_q_rad[3 * leg],
                frame.leg_q_rad[3 * leg + 1],
                frame.leg_q_rad[3 * leg + 2],
            ];
            let (_, j) = self.kin.foot_and_jacobian(leg, q);
            let ff = -(j.transpose() * f_trunk);
            for k in 0..3 {
                let i = 3 * leg + k;
                let pd = self.kp * (self.home[k] - q[k]) - self.kd * frame.leg_dq_rad_s[i];
                tau[i] = (pd + ff[k]).clamp(-self.limits[k], self.limits[k]);
            }
        }
        tau
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::upright_frame;

    fn frame_at_home(r: &RobotDescription) -> SensorFrame {
        upright_frame(0.0, r.home_q_rad)
    }

    #[test]
    fn at_home_only_gravity_compensation_acts_and_it_supports_the_weight() {
        let r = RobotDescription::aliengo();
        let arm = ArmDescription::pacc();
        let c = StandController::new(&r, &arm, 80.0, 3.0);
        let tau = c.torques(&frame_at_home(&r));
        // With the foot straight under the thigh joint, the thigh carries no torque and the
        // calf torque is +(weight/4) × the horizontal lever of the foot about the calf joint
        // (positive calf torque pushes the foot down).
        let w4 = (r.mass_kg() + arm.mass_kg()) * 9.81 / 4.0;
        let lever = r.thigh_length_m * r.home_q_rad[1].sin();
        for leg in 0..4 {
            assert!(tau[3 * leg + 1].abs() < 1e-9, "thigh {}", tau[3 * leg + 1]);
            assert!(
                (tau[3 * leg + 2] - w4 * lever).abs() < 1e-9,
                "calf {}",
                tau[3 * leg + 2]
            );
        }
    }

    #[test]
    fn pd_pulls_towards_home_and_torques_are_clipped() {
        let r = RobotDescription::aliengo();
        let c = StandController::new(&r, &ArmDescription::pacc(), 80.0, 3.0);
        let mut f = frame_at_home(&r);
        f.leg_q_rad[0] = 0.1;
        let tau = c.torques(&f);
        let base = c.torques(&frame_at_home(&r));
        assert!(tau[0] < base[0], "hip not pulled back");
        f.leg_q_rad[1] = -2.0;
        assert_eq!(c.torques(&f)[1], r.torque_limit_nm[1]);
    }
}
