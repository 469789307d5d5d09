//! Low-level control at every control tick: stance legs τ = −Jᵀ R_Wᵀ f (the MPC's GRF), swing
//! legs Cartesian PD on the spline plus feed-forward (leg weight), torques clipped.

use crate::estimator::Estimate;
use crate::geometry::GRAVITY_M_S2;
use nalgebra::Vector3;
pub use pacc_protocol::controller::LowLevelGains;

/// Stance leg: the joint torques that make `leg` push the ground with the GRF `f_world`.
pub fn stance_torques(est: &Estimate, leg: usize, f_world: &Vector3<f64>) -> Vector3<f64> {
    -(est.jac[leg].transpose() * (est.rot.transpose() * f_world))
}

/// Swing leg: Cartesian PD towards `p_des`/`v_des` (world) plus the weight of the leg, and the
/// thigh guard.
pub fn swing_torques(
    est: &Estimate,
    leg: usize,
    p_des_w: &Vector3<f64>,
    v_des_w: &Vector3<f64>,
    gains: &LowLevelGains,
    leg_mass_kg: f64,
) -> Vector3<f64> {
    let rt = est.rot.transpose();
    let p_des_b = rt * (p_des_w - est.base_pos);
    // Desired foot velocity relative to the trunk, in the trunk frame.
    let v_des_b = rt * (v_des_w - est.base_vel) - est.omega_b.cross(&p_des_b);
    let j = &est.jac[leg];
    let v_b = j * Vector3::from(est.dq[leg]);
    let gravity_b = rt * Vector3::new(0.0, 0.0, leg_mass_kg * GRAVITY_M_S2);
    let f = gains.kp_swing_n_per_m * (p_des_b - est.feet_b[leg])
        + gains.kd_swing_n_s_per_m * (v_des_b - v_b)
        + gravity_b;
    j.transpose() * f + thigh_guard(est, leg, gains)
}

/// The thigh guard's torques on `leg` (zero within `swing_thigh_guard_rad`): a spring beyond the
/// guard angle, and a damper while the thigh still turns further back. The Cartesian PD's grip
/// of the thigh scales with the square of the foot's lever about it, so a leg folded with the
/// foot near the hip barely holds its thigh; a thigh swinging back fast then carries on over the
/// top, the knee above the hip, and the foot never comes down.
fn thigh_guard(est: &Estimate, leg: usize, gains: &LowLevelGains) -> Vector3<f64> {
    let (q, dq) = (est.q[leg][1], est.dq[leg][1]);
    match gains.swing_thigh_guard_rad {
        Some(guard) if q > guard => Vector3::new(
            0.0,
            -THIGH_GUARD_NM_PER_RAD * (q - guard) - THIGH_GUARD_NM_S_PER_RAD * dq.max(0.0),
            0.0,
        ),
        _ => Vector3::zeros(),
    }
}

/// The thigh guard's stiffness and damping: at 13 rad/s the damper alone asks for 26 N m, most of
/// the thigh's 31.8 N m.
const THIGH_GUARD_NM_PER_RAD: f64 = 40.0;
const THIGH_GUARD_NM_S_PER_RAD: f64 = 2.0;

/// Clips each leg's torques to `fraction` of the limits; returns which joints were clipped.
pub fn clip(tau: &mut [f64; 12], limits: [f64; 3], fraction: f64) -> [bool; 12] {
    std::array::from_fn(|i| {
        let l = limits[i % 3] * fraction;
        let clipped = tau[i].abs() > l;
        tau[i] = tau[i].clamp(-l, l);
        clipped
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimator::estimate_at;
    use crate::kinematics::LegKinematics;
    use crate::model::BodyModel;
    use crate::test_support::upright_frame;
    use pacc_protocol::robot::{ArmDescription, RobotDescription};
    use pacc_protocol::scenario::ArmMount;

    /// The guard is off without an angle and within it; beyond it, spring and damper on the
    /// thigh alone, the damper only while the thigh turns further back.
    #[test]
    fn thigh_guard_turns_back_only_a_thigh_beyond_its_angle() {
        let robot = RobotDescription::aliengo();
        let model = BodyModel::new(&robot, &ArmDescription::pacc(), ArmMount::Back);
        let kin = LegKinematics::new(&robot);
        let guard = |q1: f64, dq1: f64, angle: Option<f64>| {
            let mut frame = upright_frame(0.0, [0.0, q1, -2.7]);
            frame.leg_dq_rad_s[1] = dq1;
            let est = estimate_at(
                &frame,
                &kin,
                &model,
                Vector3::new(0.0, 0.0, 0.337),
                Vector3::zeros(),
            );
            let gains = LowLevelGains {
                swing_thigh_guard_rad: angle,
                ..LowLevelGains::default()
            };
            thigh_guard(&est, 0, &gains)
        };
        assert_eq!(guard(2.8, 10.0, None), Vector3::zeros());
        assert_eq!(guard(2.5, 10.0, Some(2.6)), Vector3::zeros());
        let t = guard(2.8, 10.0, Some(2.6));
        assert!(
            (t - Vector3::new(0.0, -40.0 * 0.2 - 2.0 * 10.0, 0.0)).norm() < 1e-9,
            "{t}"
        );
        let t = guard(2.8, -3.0, Some(2.6));
        assert!(
            (t - Vector3::new(0.0, -40.0 * 0.2, 0.0)).norm() < 1e-9,
            "{t}"
        );
    }

    #[test]
    fn clip_bounds_each_joint_and_reports_the_clipped_ones() {
        let limits = [35.0, 35.0, 44.0];
        let mut tau = [0.0; 12];
        tau[0] = 40.0; // hip over 0.9 · 35 = 31.5
        tau[2] = -39.0; // knee within 0.9 · 44 = 39.6
        tau[5] = -41.0; // knee over
        tau[7] = 31.5; // thigh exactly at the bound: not clipped
        let clipped = clip(&mut tau, limits, 0.9);
        assert!((tau[0] - 31.5).abs() < 1e-12 && tau[2] == -39.0);
        assert!((tau[5] + 39.6).abs() < 1e-12 && tau[7] == 31.5);
        let which: Vec<usize> = (0..12).filter(|&i| clipped[i]).collect();
        assert_eq!(which, vec![0, 5]);
    }
}
