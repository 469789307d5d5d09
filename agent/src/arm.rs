//! The PACC arm in the agent (paper Sec. II, III-C-1): forward kinematics and Jacobian from
//! Table I, the tip-force estimate of eq. (6)–(8) from the encoders and the Table II springs
//! and dampers (with the gravity torque of the links), and the arm angles the follower guidance
//! reads (θ: third link to gravity, ψ: joint 1).
//!
//! Geometry (same as the sim-server's MJCF): in the mounting frame (x towards the hook side, z
//! up), joint 1 turns about the vertical post AB at B, joint 2 (about y after joint 1) sits at C,
//! joint 3 (about y) at D, the hook is E. Positive pitch lowers the arm (rotation about +y).
//! A back mount is the front mount turned by π about z.

use crate::geometry::{rot_y, rot_z, GRAVITY_M_S2};
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::robot::ArmDescription;
use pacc_protocol::scenario::ArmMount;

/// Kinematic and impedance model of one robot's arm.
#[derive(Debug, Clone)]
pub struct ArmModel {
    mount: Vector3<f64>,
    mount_rot: Matrix3<f64>,
    b: Vector3<f64>,
    bc: Vector3<f64>,
    cd: Vector3<f64>,
    de: Vector3<f64>,
    link_mass: [f64; 3],
    k_s: [f64; 3],
    k_d: [f64; 3],
    q0: [f64; 3],
}

/// Positions of the joints and the hook for one configuration (trunk frame).
#[derive(Debug, Clone, Copy)]
pub struct ArmPose {
    /// Joint 1 (at B), joint 2 (at C), joint 3 (at D).
    pub joints: [Vector3<f64>; 3],
    /// Joint axes.
    pub axes: [Vector3<f64>; 3],
    /// Hook E.
    pub tip: Vector3<f64>,
}

/// The tip-force estimate and its wrench at the CoM.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmWrench {
    /// f̂_ee in the trunk frame, eq. (6): the force the payload applies on the hook.
    pub f_tip_b: Vector3<f64>,
    /// f_ext in the world, eq. (8).
    pub f_world: Vector3<f64>,
    /// τ_ext in the world about the CoM, eq. (8).
    pub tau_world: Vector3<f64>,
    /// Hook position in the world.
    pub tip_world: Vector3<f64>,
    /// Hook position relative to the CoM in the trunk frame (p_ee^B).
    pub tip_rel_com_b: Vector3<f64>,
    /// Cartesian stiffness diagonal (x, y) of eq. (14) in the world frame.
    pub k_bar_xy: [f64; 2],
    /// The payload's gravity stiffness at the hook, W/DE: the weight the hook carries over the
    /// third link's length (beyond the paper's eq. (14)).
    pub k_gravity: f64,
}

impl ArmModel {
    /// The model of `arm` mounted at `mount`.
    pub fn new(arm: &ArmDescription, mount: ArmMount) -> Self {
        let [_, b, c, d, e] = arm.zero_pose_points().map(Vector3::from);
        let (mount_pos, mount_rot) = match mount {
            ArmMount::Front => (Vector3::from(arm.mount_m), Matrix3::identity()),
            ArmMount::Back => (
                Vector3::new(-arm.mount_m[0], arm.mount_m[1], arm.mount_m[2]),
                rot_z(std::f64::consts::PI),
            ),
        };
        Self {
            mount: mount_pos,
            mount_rot,
            b,
            bc: c - b,
            cd: d - c,
            de: e - d,
            link_mass: [
                arm.link_mass_kg[1],
                arm.link_mass_kg[2],
                arm.link_mass_kg[3],
            ],
            k_s: arm.stiffness_nm_per_rad,
            k_d: arm.damping_nm_s_per_rad,
            q0: arm.spring_ref_rad,
        }
    }

    /// Joint and hook positions for `q` (trunk frame).
    pub fn pose(&self, q: [f64; 3]) -> ArmPose {
        let r1 = self.mount_rot * rot_z(q[0]);
        let r2 = r1 * rot_y(q[1]);
        let r3 = r2 * rot_y(q[2]);
        let j1 = self.mount + self.mount_rot * self.b;
        let j2 = j1 + r1 * self.bc;
        let j3 = j2 + r2 * self.cd;
        let tip = j3 + r3 * self.de;
        let ez = self.mount_rot * Vector3::z();
        let ey = r1 * Vector3::y();
        ArmPose {
            joints: [j1, j2, j3],
            axes: [ez, ey, ey],
            tip,
        }
    }

    /// Hook Jacobian ∂p_E/∂q (trunk frame).
    pub fn jacobian(&self, pose: &ArmPose) -> Matrix3<f64> {
        Matrix3::from_columns(&[
            pose.axes[0].cross(&(pose.tip - pose.joints[0])),
            pose.axes[1].cross(&(pose.tip - pose.joints[1])),
            pose.axes[2].cross(&(pose.tip - pose.joints[2])),
        ])
    }

    /// Generalized gravity torque τ_g on the three joints with gravity `g_b` in the trunk frame.
    pub fn gravity_torque(&self, pose: &ArmPose, g_b: &Vector3<f64>) -> Vector3<f64> {
        let ends = [pose.joints[1], pose.joints[2], pose.tip];
        let starts = pose.joints;
        let mut tau = Vector3::zeros();
        for link in 0..3 {
            let com = (starts[link] + ends[link]) * 0.5;
            let w = self.link_mass[link] * g_b;
            for j in 0..=link {
                tau[j] += pose.axes[j].cross(&(com - pose.joints[j])).dot(&w);
            }
        }
        tau
    }

    /// Eq. (6), (7): f̂_ee = −(J_eeᵀ)⁻¹ (τ_g + τ_s + τ_d), τ_s = −k_s (q − q_a0), τ_d = −k_d q̇,
    /// in the trunk frame; `rot` is trunk → world.
    pub fn tip_force(
        &self,
        q: [f64; 3],
        dq: [f64; 3],
        rot: &Matrix3<f64>,
    ) -> Option<(ArmPose, Vector3<f64>)> {
        let pose = self.pose(q);
        let j = self.jacobian(&pose);
        let g_b = rot.transpose() * Vector3::new(0.0, 0.0, -GRAVITY_M_S2);
        let tau_g = self.gravity_torque(&pose, &g_b);
        let tau_s = Vector3::from_fn(|i, _| -self.k_s[i] * (q[i] - self.q0[i]));
        let tau_d = Vector3::from_fn(|i, _| -self.k_d[i] * dq[i]);
        let jt_inv = j.transpose().try_inverse()?;
        Some((pose, -(jt_inv * (tau_g + tau_s + tau_d))))
    }

    /// Eq. (8) and (14): the tip force as a wrench at the CoM in the world, with the hook's
    /// world-frame Cartesian stiffness diagonal k̄_s = (J_eeᵀ R_Bᵀ)⁻¹ k_s (R_B J_ee)⁻¹.
    pub fn wrench(
        &self,
        q: [f64; 3],
        dq: [f64; 3],
        rot: &Matrix3<f64>,
        base_pos: &Vector3<f64>,
        com_offset_b: &Vector3<f64>,
    ) -> Option<ArmWrench> {
        let (pose, f_b) = self.tip_force(q, dq, rot)?;
        let rel = pose.tip - com_offset_b;
        let jw = rot * self.jacobian(&pose);
        let jw_inv = jw.try_inverse()?;
        let k = jw_inv.transpose() * Matrix3::from_diagonal(&Vector3::from(self.k_s)) * jw_inv;
        let f_world = rot * f_b;
        Some(ArmWrench {
            f_tip_b: f_b,
            f_world,
            tau_world: rot * rel.cross(&f_b),
            tip_world: base_pos + rot * pose.tip,
            tip_rel_com_b: rel,
            k_bar_xy: [k[(0, 0)], k[(1, 1)]],
            k_gravity: (-f_world.z).max(0.0) / self.de.norm(),
        })
    }

    /// The follower guidance angles: θ, the third link's angle to the gravity vector in the
    /// pendulum plane (positive with the hook away from the robot), and ψ = joint 1.
    pub fn guidance_angles(&self, q: [f64; 3], rot: &Matrix3<f64>) -> (f64, f64) {
        let pose = self.pose(q);
        let u = rot * (pose.tip - pose.joints[2]);
        // The arm's outward direction after joint 1, made horizontal.
        let out = rot * (self.mount_rot * rot_z(q[0]) * Vector3::x());
        let out_h = Vector3::new(out.x, out.y, 0.0);
        let n = out_h.norm().max(1e-9);
        let theta = (u.dot(&out_h) / n).atan2(-u.z);
        (theta, q[0])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arm() -> ArmModel {
        ArmModel::new(&ArmDescription::pacc(), ArmMount::Front)
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let a = arm();
        for q in [[0.0, 0.0, 0.0], [0.3, -0.4, 0.5], [-0.8, 0.6, -0.9]] {
            let j = a.jacobian(&a.pose(q));
            for c in 0..3 {
                let (mut qp, mut qm) = (q, q);
                qp[c] += 1e-6;
                qm[c] -= 1e-6;
                let fd = (a.pose(qp).tip - a.pose(qm).tip) / 2e-6;
                assert!((fd - j.column(c)).norm() < 1e-8, "{q:?} col {c}");
            }
        }
    }

    #[test]
    fn static_force_round_trips_through_the_estimate() {
        // A known tip force held in equilibrium by the springs: q such that
        // τ_g + τ_s + Jᵀ f = 0. Solve for the spring reference that makes q an equilibrium,
        // then the estimate must give f back.
        let desc = ArmDescription::pacc();
        let q = [0.2, 0.5, -0.3];
        let f = Vector3::new(5.0, -2.0, -30.0);
        let rot = Matrix3::identity();
        let base = arm();
        let pose = base.pose(q);
        let g = base.gravity_torque(&pose, &Vector3::new(0.0, 0.0, -GRAVITY_M_S2));
        let jt_f = base.jacobian(&pose).transpose() * f;
        // τ_s = −k (q − q0) = −(τ_g + Jᵀf)  ⇒  q0 = q − (τ_g + Jᵀf)/k
        let mut d = desc.clone();
        for i in 0..3 {
            d.spring_ref_rad[i] = q[i] - (g[i] + jt_f[i]) / desc.stiffness_nm_per_rad[i];
        }
        let a = ArmModel::new(&d, ArmMount::Front);
        let (_, est) = a.tip_force(q, [0.0; 3], &rot).unwrap();
        assert!((est - f).norm() < 1e-9, "{est} vs {f}");
        // The 30 N the hook carries, over DE, is the payload's gravity stiffness.
        let w = a
            .wrench(q, [0.0; 3], &rot, &Vector3::zeros(), &Vector3::zeros())
            .unwrap();
        let de = ArmDescription::pacc().segment_m[3];
        assert!((w.k_gravity - 30.0 / de).abs() < 1e-6, "{}", w.k_gravity);
        // Damping: a joint velocity adds −J⁻ᵀ τ_d.
        let (_, moving) = a.tip_force(q, [0.0, 0.1, 0.0], &rot).unwrap();
        assert!((moving - est).norm() > 0.01);
    }

    #[test]
    fn hanging_third_link_points_at_gravity_and_back_mount_mirrors() {
        let a = arm();
        let (theta, psi) = a.guidance_angles([0.0; 3], &Matrix3::identity());
        // Zero position: DE is 4.5° from vertical, hook outwards.
        assert!(
            (theta.to_degrees() - 4.5).abs() < 0.2,
            "{}",
            theta.to_degrees()
        );
        assert_eq!(psi, 0.0);
        // Joint 3 rotates the link: positive pitch lowers the hook towards the robot side.
        let (t2, _) = a.guidance_angles([0.0, 0.0, -0.3], &Matrix3::identity());
        assert!(t2 > theta, "{t2} {theta}");
        let back = ArmModel::new(&ArmDescription::pacc(), ArmMount::Back);
        let pf = a.pose([0.0; 3]).tip;
        let pb = back.pose([0.0; 3]).tip;
        assert!((pf.x + pb.x).abs() < 1e-12 && (pf.z - pb.z).abs() < 1e-12 && pf.x > 0.4);
    }
}
