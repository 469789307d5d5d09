//! The single-rigid-body model of the robot the MPC and the estimator use: total mass, the
//! whole-body CoM offset from the trunk origin, and the inertia (from the robot description).

use crate::kinematics::LegKinematics;
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::controller::SupportModel;
use pacc_protocol::robot::{ArmDescription, RobotDescription};
use pacc_protocol::scenario::ArmMount;

/// Rigid-body numbers of one robot with its arm.
#[derive(Debug, Clone)]
pub struct BodyModel {
    /// Total mass m (robot + arm).
    pub mass_kg: f64,
    /// Whole-body CoM in the trunk frame, legs at home and arm at zero.
    pub com_offset_b: Vector3<f64>,
    /// Inertia about the CoM in the trunk frame (the MPC's I).
    pub inertia_b: Matrix3<f64>,
    /// Home foot positions relative to the CoM in the trunk frame, p_c of eq. (1): the home
    /// pose's feet, centred on the trunk origin or (`SupportModel::Centred`) on the CoM.
    pub home_feet_b: [Vector3<f64>; 4],
    /// Hip (first leg joint) positions in the trunk frame, from the trunk origin.
    pub hips_b: [Vector3<f64>; 4],
    /// Torque limits per leg joint (hip, thigh, calf).
    pub torque_limit_nm: [f64; 3],
    /// Mass of thigh + calf, for swing-leg gravity compensation.
    pub leg_swing_mass_kg: f64,
    /// Friction coefficient of the friction pyramid.
    pub mu: f64,
    /// Foot sphere radius.
    pub foot_radius_m: f64,
}

impl BodyModel {
    /// The model of `robot` with `arm` mounted at `mount` ([`SupportModel::Legacy`]).
    pub fn new(robot: &RobotDescription, arm: &ArmDescription, mount: ArmMount) -> Self {
        Self::with_support(robot, arm, mount, SupportModel::Legacy)
    }

    /// The model of `robot` with `arm` mounted at `mount`, its CoM and home footholds as
    /// `support` says.
    pub fn with_support(
        robot: &RobotDescription,
        arm: &ArmDescription,
        mount: ArmMount,
        support: SupportModel,
    ) -> Self {
        let kin = LegKinematics::new(robot);
        let mut m = robot.trunk.mass_kg;
        let mut mc = Vector3::from(robot.trunk.com_m) * robot.trunk.mass_kg;
        let q = robot.home_q_rad;
        for leg in 0..4 {
            let [_, thigh_origin, knee, foot] = kin.joint_positions(leg, q);
            let ([hip_com, link_thigh, link_calf], _) =
                kin.link_coms(leg, q, [&robot.hip, &robot.thigh, &robot.calf]);
            let (thigh_com, calf_com) = match support {
                // Thigh and calf centres approximated halfway along each segment.
                SupportModel::Legacy => ((thigh_origin + knee) * 0.5, (knee + foot) * 0.5),
                // Each link's own CoM, as the simulator's bodies place it.
                SupportModel::Centred => (link_thigh, link_calf),
            };
            m += robot.hip.mass_kg + robot.thigh.mass_kg + robot.calf.mass_kg;
            mc += hip_com * robot.hip.mass_kg
                + thigh_com * robot.thigh.mass_kg
                + calf_com * robot.calf.mass_kg;
        }
        let pts = arm.zero_pose_points();
        let sign = match mount {
            ArmMount::Front => 1.0,
            ArmMount::Back => -1.0,
        };
        let mount_b = Vector3::new(sign * arm.mount_m[0], arm.mount_m[1], arm.mount_m[2]);
        for (j, mass) in arm.link_mass_kg.iter().enumerate() {
            let mid = (Vector3::from(pts[j]) + Vector3::from(pts[j + 1])) * 0.5;
            let c = mount_b + Vector3::new(sign * mid.x, mid.y, mid.z);
            m += mass;
            mc += c * *mass;
        }
        let com = mc / m;
        // Eq. (1)'s home footholds: the home pose's feet relative to the CoM, spread around the
        // trunk origin (legacy) or centred on the CoM.
        let centre = match support {
            SupportModel::Legacy => com,
            SupportModel::Centred => Vector3::new(0.0, 0.0, com.z),
        };
        let home_feet_b =
            std::array::from_fn(|leg| kin.foot_position(leg, robot.home_q_rad) - centre);
        let i = robot.mpc_inertia_kg_m2;
        Self {
            mass_kg: m,
            com_offset_b: com,
            inertia_b: Matrix3::new(
                i[0][0], i[0][1], i[0][2], i[1][0], i[1][1], i[1][2], i[2][0], i[2][1], i[2][2],
            ),
            home_feet_b,
            hips_b: std::array::from_fn(|leg| kin.hip_position(leg)),
            torque_limit_nm: robot.torque_limit_nm,
            leg_swing_mass_kg: robot.thigh.mass_kg + robot.calf.mass_kg,
            mu: robot.controller_friction,
            foot_radius_m: robot.foot_radius_m,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arm_mount_shifts_the_com_towards_the_arm() {
        let r = RobotDescription::aliengo();
        let a = ArmDescription::pacc();
        let front = BodyModel::new(&r, &a, ArmMount::Front);
        let back = BodyModel::new(&r, &a, ArmMount::Back);
        assert!((front.mass_kg - (r.mass_kg() + a.mass_kg())).abs() < 1e-9);
        assert!(
            front.com_offset_b.x > back.com_offset_b.x + 0.03,
            "{} {}",
            front.com_offset_b,
            back.com_offset_b
        );
        assert!(front.com_offset_b.x.abs() < 0.06 && front.com_offset_b.z.abs() < 0.05);
    }

    /// With `SupportModel::Centred`, eq. (1)'s home footholds keep the hips' spread but are
    /// centred on the CoM, for either mount (the CoM is ≈ 2 cm off the trunk origin either way).
    #[test]
    fn home_footholds_are_centred_on_the_com() {
        let r = RobotDescription::aliengo();
        let a = ArmDescription::pacc();
        let kin = LegKinematics::new(&r);
        for mount in [ArmMount::Front, ArmMount::Back] {
            let m = BodyModel::with_support(&r, &a, mount, SupportModel::Centred);
            assert!(m.com_offset_b.x.abs() > 0.01, "{}", m.com_offset_b);
            let centroid = m.home_feet_b.iter().fold(Vector3::zeros(), |s, f| s + f) / 4.0;
            assert!(centroid.xy().norm() < 1e-9, "{mount:?}: {centroid}");
            for (leg, f) in m.home_feet_b.iter().enumerate() {
                let p = kin.foot_position(leg, r.home_q_rad);
                assert!((f.xy() - p.xy()).norm() < 1e-9, "spread of leg {leg}");
                assert!((f.z - (p.z - m.com_offset_b.z)).abs() < 1e-9);
            }
        }
    }
}
