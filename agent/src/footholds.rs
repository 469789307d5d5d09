//! Nominal footholds, paper eq. (1), (3) and (4).
//!
//! In the horizontal frame H (yaw of the trunk, z up):
//! - eq. (1): p_xy^H = p_c^H + ½ (D_f / f_step) V_f^H + Δp_a, where p_c is the foot's home
//!   position under the hip and V_f the desired velocity. We use the hip's velocity
//!   V_f + ψ̇ × p_c (equal to V_f when not turning) so that turning in place steps sideways.
//!   Δp_a (eq. 2, the arm-force correction) is passed in: zero in the plain MPC.
//! - eq. (3): p_z^H = p_lo,z − (D_f / f_step) V_z, with V_z the desired velocity projected along
//!   the estimated terrain inclination (zero on flat ground).
//! - eq. (4): p_n = R_H^W p_n^H + r + Δt_sw R_H^W V_f, the foothold in the world predicted at
//!   touch-down, `Δt_sw` ahead.

use nalgebra::{Vector2, Vector3};

/// What the nominal foothold of one leg depends on.
#[derive(Debug, Clone, Copy)]
pub struct FootholdInput {
    /// Home foot position p_c^H in the horizontal frame (relative to the CoM).
    pub home_h: Vector2<f64>,
    /// Desired velocity V_f^H (x, y) in the horizontal frame.
    pub vel_h: Vector2<f64>,
    /// Desired heading rate ψ̇.
    pub yaw_rate: f64,
    /// Duty factor D_f.
    pub duty_factor: f64,
    /// Step frequency f_step.
    pub step_frequency_hz: f64,
    /// Arm-force correction Δp_a of eq. (2) (zero in the plain MPC).
    pub delta_pa: Vector2<f64>,
    /// Height of the foot at its last lift-off, p_lo,z.
    pub lift_off_z: f64,
    /// Desired velocity along the terrain inclination, V_z.
    pub vel_z: f64,
}

/// Eq. (1) and (3): the nominal foothold in the horizontal frame (xy relative to the CoM, z absolute).
pub fn nominal_h(i: &FootholdInput) -> Vector3<f64> {
    let hip_vel = i.vel_h + i.yaw_rate * Vector2::new(-i.home_h.y, i.home_h.x);
    let stance_s = i.duty_factor / i.step_frequency_hz;
    let xy = i.home_h + 0.5 * stance_s * hip_vel + i.delta_pa;
    Vector3::new(xy.x, xy.y, i.lift_off_z - stance_s * i.vel_z)
}

/// Eq. (4): the foothold in the world, given the CoM `r`, the heading `yaw` and the remaining
/// swing time, with the CoM and heading predicted at touch-down from the desired velocity.
pub fn world(i: &FootholdInput, r: Vector3<f64>, yaw: f64, remaining_swing_s: f64) -> Vector3<f64> {
    let yaw_td = yaw + i.yaw_rate * remaining_swing_s;
    let (s, c) = yaw_td.sin_cos();
    let (s0, c0) = yaw.sin_cos();
    let rot = |v: Vector2<f64>, s: f64, c: f64| Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y);
    let h = nominal_h(i);
    let xy = rot(h.xy(), s, c) + r.xy() + remaining_swing_s * rot(i.vel_h, s0, c0);
    Vector3::new(xy.x, xy.y, h.z)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(vx: f64) -> FootholdInput {
        FootholdInput {
            home_h: Vector2::new(0.24, 0.134),
            vel_h: Vector2::new(vx, 0.0),
            yaw_rate: 0.0,
            duty_factor: 0.8,
            step_frequency_hz: 0.5,
            delta_pa: Vector2::zeros(),
            lift_off_z: 0.0,
            vel_z: 0.0,
        }
    }

    #[test]
    fn eq1_puts_the_foot_half_a_stance_ahead() {
        // ½ · (0.8 / 0.5 s⁻¹) · 0.2 m/s = 0.16 m ahead of home.
        let p = nominal_h(&input(0.2));
        assert!((p.x - 0.40).abs() < 1e-12 && (p.y - 0.134).abs() < 1e-12 && p.z == 0.0);
    }

    #[test]
    fn eq4_rotates_and_predicts_the_com_at_touch_down() {
        let i = input(0.2);
        let w = world(
            &i,
            Vector3::new(1.0, 2.0, 0.33),
            std::f64::consts::FRAC_PI_2,
            0.1,
        );
        // Facing +y: the foot is 0.40 m ahead (+y) and 0.134 m to the left (−x), plus 0.02 m of travel.
        assert!((w.x - (1.0 - 0.134)).abs() < 1e-12, "{w}");
        assert!((w.y - (2.0 + 0.40 + 0.02)).abs() < 1e-12, "{w}");
    }

    #[test]
    fn turning_steps_feet_around_the_centre() {
        let mut i = input(0.0);
        i.yaw_rate = 0.3;
        let p = nominal_h(&i);
        // A left turn moves the front-left foot backwards-left along the circle: −y·ψ̇, +x·ψ̇.
        assert!(p.x < 0.24 && p.y > 0.134);
    }
}
