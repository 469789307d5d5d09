//! Analytic kinematics of the Aliengo-class leg, from the robot description the agent is
//! configured with (it does not link MuJoCo). Trunk frame: x forward, y left, z up.
//!
//! Foot position of leg `i` with joints q = (hip, thigh, calf):
//! p = h_i + R_x(q₀) [ (0, s_y l_off, 0) + R_y(q₁) ( (0, 0, −l_thigh) + R_y(q₂) (0, 0, −l_calf) ) ]

use crate::geometry::{rot_x, rot_y};
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::robot::{leg_sign_x, leg_sign_y, LinkInertia, RobotDescription};

/// Kinematic model of the four legs.
#[derive(Debug, Clone)]
pub struct LegKinematics {
    hips: [Vector3<f64>; 4],
    offset_y: f64,
    thigh: f64,
    calf: f64,
}

impl LegKinematics {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        Self {
            hips: std::array::from_fn(|leg| Vector3::from(robot.hip_position(leg))),
            offset_y: robot.thigh_offset_y_m,
            thigh: robot.thigh_length_m,
            calf: robot.calf_length_m,
        }
    }

    /// Hip joint position of `leg` in the trunk frame.
    pub fn hip_position(&self, leg: usize) -> Vector3<f64> {
        self.hips[leg]
    }

    /// Foot (sphere centre) position of `leg` in the trunk frame.
    pub fn foot_position(&self, leg: usize, q: [f64; 3]) -> Vector3<f64> {
        self.foot_and_jacobian(leg, q).0
    }

    /// Angular velocity of a calf (and its foot sphere) relative to the trunk, trunk frame, for
    /// joint angles `q` and rates `dq`: the hip turns about x, thigh and knee about y after it.
    pub fn calf_rate(q: [f64; 3], dq: [f64; 3]) -> Vector3<f64> {
        Vector3::x() * dq[0] + rot_x(q[0]) * Vector3::y() * (dq[1] + dq[2])
    }

    /// Hip joint, thigh joint, calf joint (knee) and foot positions of `leg` in the trunk frame.
    pub fn joint_positions(&self, leg: usize, q: [f64; 3]) -> [Vector3<f64>; 4] {
        let hip = self.hips[leg];
        let rx = rot_x(q[0]);
        let ry1 = rot_y(q[1]);
        let thigh_origin = hip + rx * Vector3::new(0.0, leg_sign_y(leg) * self.offset_y, 0.0);
        let knee = thigh_origin + rx * ry1 * Vector3::new(0.0, 0.0, -self.thigh);
        let foot = knee + rx * ry1 * rot_y(q[2]) * Vector3::new(0.0, 0.0, -self.calf);
        [hip, thigh_origin, knee, foot]
    }

    /// Centres of mass of `leg`'s hip, thigh and calf links (`links`, given for a left front leg
    /// and mirrored here as the simulator's bodies place them) in the trunk frame, with the
    /// links' rotations R_x(q₀), R_x(q₀) R_y(q₁), R_x(q₀) R_y(q₁) R_y(q₂).
    pub fn link_coms(
        &self,
        leg: usize,
        q: [f64; 3],
        links: [&LinkInertia; 3],
    ) -> ([Vector3<f64>; 3], [Matrix3<f64>; 3]) {
        let (sx, sy) = (leg_sign_x(leg), leg_sign_y(leg));
        let [hip, thigh_origin, knee, _] = self.joint_positions(leg, q);
        let rx = rot_x(q[0]);
        let r1 = rx * rot_y(q[1]);
        let r2 = r1 * rot_y(q[2]);
        let [h, t, c] = links.map(|l| l.com_m);
        (
            [
                hip + rx * Vector3::new(sx * h[0], sy * h[1], h[2]),
                thigh_origin + r1 * Vector3::new(t[0], sy * t[1], t[2]),
                knee + r2 * Vector3::from(c),
            ],
            [rx, r1, r2],
        )
    }

    /// Foot positions and Jacobians of all four legs for joint angles `q` (per leg).
    pub fn all_feet(&self, q: &[[f64; 3]; 4]) -> ([Vector3<f64>; 4], [Matrix3<f64>; 4]) {
        let mut feet = [Vector3::zeros(); 4];
        let mut jac = [Matrix3::zeros(); 4];
        for leg in 0..4 {
            (feet[leg], jac[leg]) = self.foot_and_jacobian(leg, q[leg]);
        }
        (feet, jac)
    }

    /// Foot position and its Jacobian ∂p/∂q (3×3, trunk frame).
    pub fn foot_and_jacobian(&self, leg: usize, q: [f64; 3]) -> (Vector3<f64>, Matrix3<f64>) {
        let [hip, thigh_origin, calf_origin, foot] = self.joint_positions(leg, q);
        let rx = rot_x(q[0]);
        let ex = Vector3::x();
        let ey = rx * Vector3::y();
        let j = Matrix3::from_columns(&[
            ex.cross(&(foot - hip)),
            ey.cross(&(foot - thigh_origin)),
            ey.cross(&(foot - calf_origin)),
        ]);
        (foot, j)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn home_pose_foot_is_under_the_thigh_joint() {
        let r = RobotDescription::aliengo();
        let k = LegKinematics::new(&r);
        let p = k.foot_position(0, r.home_q_rad);
        assert!(
            (p.x - 0.2399).abs() < 1e-9 && (p.y - (0.051 + 0.083)).abs() < 1e-9,
            "{p}"
        );
        assert!((-p.z + r.foot_radius_m - r.home_base_height_m()).abs() < 1e-12);
        let p_rr = k.foot_position(3, r.home_q_rad);
        assert!((p_rr.x + 0.2399).abs() < 1e-9 && (p_rr.y + 0.134).abs() < 1e-9);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let k = LegKinematics::new(&RobotDescription::aliengo());
        let mut seed = 12345u64;
        let mut rnd = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed as f64 / u64::MAX as f64) * 2.0 - 1.0
        };
        for leg in 0..4 {
            for _ in 0..50 {
                let q = [0.8 * rnd(), 0.9 + 1.0 * rnd(), -1.7 + 0.9 * rnd()];
                let (_, j) = k.foot_and_jacobian(leg, q);
                for c in 0..3 {
                    let h = 1e-6;
                    let (mut qp, mut qm) = (q, q);
                    qp[c] += h;
                    qm[c] -= h;
                    let fd = (k.foot_position(leg, qp) - k.foot_position(leg, qm)) / (2.0 * h);
                    assert!((fd - j.column(c)).norm() < 1e-7, "leg {leg} col {c}");
                }
            }
        }
    }
}
