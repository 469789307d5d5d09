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

/// Swing leg: Cartesian PD towards `p_des`/`v_des` (world) plus the weight of the leg.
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
    j.transpose() * f
}

/// Clips each leg's torques to `fraction` of the limits.
pub fn clip(tau: &mut [f64; 12], limits: [f64; 3], fraction: f64) {
    for (i, t) in tau.iter_mut().enumerate() {
        let l = limits[i % 3] * fraction;
        *t = t.clamp(-l, l);
    }
}
