//! Rigid-body dynamics of one leg on a fixed trunk, for the swing-leg feed-forward: the joint
//! space mass matrix M(q) and the Coriolis/centrifugal torques C(q, q̇) q̇, from the robot
//! description's link masses, centres of mass and inertias (and the joints' armature).
//!
//! M(q) = Σ_links m Jᵥᵀ Jᵥ + J_ωᵀ R I Rᵀ J_ω + diag(armature); C(q, q̇) q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q,
//! both derivatives by central differences (M is smooth and 3×3, so this is cheap and exact to
//! ≈ 1e-8).

use crate::kinematics::LegKinematics;
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::robot::{LinkInertia, RobotDescription};

/// The dynamics model of the four legs.
#[derive(Debug, Clone)]
pub struct LegDynamics {
    kin: LegKinematics,
    links: [LinkInertia; 3],
    armature: f64,
}

/// Step of the central differences.
const H: f64 = 1e-5;

impl LegDynamics {
    /// The model of `robot`.
    pub fn new(robot: &RobotDescription) -> Self {
        Self {
            kin: LegKinematics::new(robot),
            links: [robot.hip, robot.thigh, robot.calf],
            armature: robot.joint_armature_kg_m2,
        }
    }

    /// Joint-space mass matrix of `leg` at `q` (trunk fixed).
    pub fn mass_matrix(&self, leg: usize, q: [f64; 3]) -> Matrix3<f64> {
        let [hip, thigh_origin, knee, _] = self.kin.joint_positions(leg, q);
        let (coms, rots) = self.kin.link_coms(leg, q, self.links.each_ref());
        let (ex, ey) = (Vector3::x(), rots[0] * Vector3::y());
        // Joint origins and axes; link i moves with joints 0..=i.
        let origins = [hip, thigh_origin, knee];
        let axes = [ex, ey, ey];
        let mut m = Matrix3::from_diagonal_element(self.armature);
        for (i, link) in self.links.iter().enumerate() {
            let mut jv = Matrix3::zeros();
            let mut jw = Matrix3::zeros();
            for j in 0..=i {
                jv.set_column(j, &axes[j].cross(&(coms[i] - origins[j])));
                jw.set_column(j, &axes[j]);
            }
            let inertia = rots[i]
                * Matrix3::from_diagonal(&Vector3::from(link.inertia_kg_m2))
                * rots[i].transpose();
            m += link.mass_kg * jv.transpose() * jv + jw.transpose() * inertia * jw;
        }
        m
    }

    /// Coriolis and centrifugal torques C(q, q̇) q̇ of `leg`.
    pub fn bias(&self, leg: usize, q: [f64; 3], dq: [f64; 3]) -> Vector3<f64> {
        let v = Vector3::from(dq);
        let at = |d: Vector3<f64>| {
            let p = Vector3::from(q) + d;
            self.mass_matrix(leg, [p.x, p.y, p.z])
        };
        let m_dot = (at(v * H) - at(-v * H)) / (2.0 * H);
        let mut grad = Vector3::zeros();
        for k in 0..3 {
            let mut e = Vector3::zeros();
            e[k] = H;
            grad[k] = (v.dot(&(at(e) * v)) - v.dot(&(at(-e) * v))) / (2.0 * H);
        }
        m_dot * v - 0.5 * grad
    }

    /// Joint torques M q̈ + C q̇ that give `leg`'s foot the acceleration `acc_b` (trunk frame)
    /// at joint velocities `dq`, with foot Jacobian `jac`: q̈ = J⁻¹ (a − J̇ q̇). None where J is
    /// singular (a stretched leg).
    pub fn feed_forward(
        &self,
        leg: usize,
        q: [f64; 3],
        dq: [f64; 3],
        jac: &Matrix3<f64>,
        acc_b: &Vector3<f64>,
    ) -> Option<Vector3<f64>> {
        let v = Vector3::from(dq);
        let j_at = |d: Vector3<f64>| {
            let p = Vector3::from(q) + d;
            self.kin.foot_and_jacobian(leg, [p.x, p.y, p.z]).1
        };
        let j_dot_v = (j_at(v * H) - j_at(-v * H)) / (2.0 * H) * v;
        let ddq = jac.try_inverse()? * (acc_b - j_dot_v);
        Some(self.mass_matrix(leg, q) * ddq + self.bias(leg, q, dq))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::{rot_x, rot_y};

    fn model() -> (RobotDescription, LegDynamics) {
        let r = RobotDescription::aliengo();
        let d = LegDynamics::new(&r);
        (r, d)
    }

    #[test]
    fn mass_matrix_is_symmetric_positive_definite_and_its_energy_matches_the_links() {
        let (r, d) = model();
        for leg in 0..4 {
            for q in [r.home_q_rad, [0.3, 0.2, -2.2], [-0.4, 1.4, -1.0]] {
                let m = d.mass_matrix(leg, q);
                assert!((m - m.transpose()).norm() < 1e-12);
                let eig = m.symmetric_eigenvalues();
                assert!(eig.min() > 0.0, "{eig}");
                // Kinetic energy ½ q̇ᵀ M q̇ against the calf's point-mass energy alone: M must
                // hold at least that much for a knee-only motion.
                let dq = Vector3::new(0.0, 0.0, 1.0);
                let kin = LegKinematics::new(&r);
                let [_, _, knee, _] = kin.joint_positions(leg, q);
                let rx = rot_x(q[0]);
                let r2 = rx * rot_y(q[1]) * rot_y(q[2]);
                let com = knee + r2 * Vector3::from(r.calf.com_m);
                let lever = (com - knee).norm();
                let point = r.calf.mass_kg * lever * lever;
                let e = dq.dot(&(m * dq));
                assert!(e >= point + r.joint_armature_kg_m2 - 1e-12, "{e} < {point}");
            }
        }
    }

    #[test]
    fn bias_vanishes_at_rest_and_is_quadratic_in_the_velocity() {
        let (r, d) = model();
        let q = r.home_q_rad;
        assert!(d.bias(0, q, [0.0; 3]).norm() < 1e-9);
        let b1 = d.bias(1, q, [1.0, -2.0, 3.0]);
        let b2 = d.bias(1, q, [2.0, -4.0, 6.0]);
        assert!(b1.norm() > 1e-3);
        assert!(
            (b2 - 4.0 * b1).norm() < 1e-5 * b2.norm().max(1.0),
            "{b1} {b2}"
        );
        // Power balance: q̇ᵀ (C q̇ − ½ Ṁ q̇) = 0 (Ṁ − 2C is skew).
        let dq = Vector3::new(1.0, -2.0, 3.0);
        let at = |s: f64| {
            let p = Vector3::from(q) + dq * s;
            d.mass_matrix(1, [p.x, p.y, p.z])
        };
        let m_dot = (at(1e-5) - at(-1e-5)) / 2e-5;
        let p = dq.dot(&b1) - 0.5 * dq.dot(&(m_dot * dq));
        assert!(p.abs() < 1e-5, "{p}");
    }

    #[test]
    fn feed_forward_of_zero_acceleration_at_rest_is_zero() {
        let (r, d) = model();
        let kin = LegKinematics::new(&r);
        let q = r.home_q_rad;
        let (_, j) = kin.foot_and_jacobian(2, q);
        let tau = d
            .feed_forward(2, q, [0.0; 3], &j, &Vector3::zeros())
            .unwrap();
        assert!(tau.norm() < 1e-9);
        // A lateral foot acceleration needs a hip (abduction) torque first of all.
        let tau = d
            .feed_forward(2, q, [0.0; 3], &j, &Vector3::new(0.0, 10.0, 0.0))
            .unwrap();
        assert!(tau[0].abs() > tau[1].abs(), "{tau}");
    }
}
