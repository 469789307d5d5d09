//! The agent's analytic leg kinematics (it does not link MuJoCo) against MuJoCo's own forward
//! kinematics and Jacobians of the world the sim-server builds, for random joint angles and
//! random trunk poses.

use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use pacc_agent::kinematics::LegKinematics;
use pacc_protocol::scenario::Scenario;
use pacc_sim::world::World;

#[test]
fn foot_positions_and_jacobians_match_mujoco() {
    let scenario = Scenario::from_toml(
        "name = \"k\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\n",
    )
    .unwrap();
    let mut world = World::new(&scenario).unwrap();
    let kin = LegKinematics::new(&scenario.robot);
    let mut seed = 0x9e3779b97f4a7c15u64;
    let mut rnd = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for _ in 0..200 {
        let q: [f64; 12] = std::array::from_fn(|i| match i % 3 {
            0 => 1.0 * rnd(),
            1 => 0.9 + 1.2 * rnd(),
            _ => -1.7 + 0.9 * rnd(),
        });
        let rot = UnitQuaternion::from_euler_angles(0.4 * rnd(), 0.4 * rnd(), 3.0 * rnd());
        let pos = Vector3::new(rnd(), rnd(), 0.5 + 0.2 * rnd());
        world.set_configuration(0, pos.into(), [rot.w, rot.i, rot.j, rot.k], &q);
        let r = rot.to_rotation_matrix().into_inner();
        for leg in 0..4 {
            let ql = [q[3 * leg], q[3 * leg + 1], q[3 * leg + 2]];
            let (p_b, j_b) = kin.foot_and_jacobian(leg, ql);
            let p_w = pos + r * p_b;
            let mj = Vector3::from(world.foot_position(0, leg));
            assert!(
                (p_w - mj).norm() < 1e-9,
                "leg {leg} q {ql:?}: analytic {p_w} vs MuJoCo {mj}"
            );
            let jm = world.foot_jacobian(0, leg);
            let jm = Matrix3::from_fn(|i, j| jm[i][j]);
            assert!(
                (r * j_b - jm).norm() < 1e-9,
                "leg {leg} Jacobian differs:\n{}\nvs\n{jm}",
                r * j_b
            );
        }
    }
}

/// The agent's body model (the CoM offset in the trunk frame, which the MPC balances and the
/// footholds are placed around) against MuJoCo's whole-robot centre of mass, with the legs at
/// the home pose and the arm at its zero position, for an arm at the front and at the back:
/// `SupportModel::Centred` (each link's own CoM) within 1 mm, the legacy model (leg links at
/// mid-segment) within 1 cm.
#[test]
fn body_model_centre_of_mass_matches_mujoco_for_either_arm_mount() {
    use pacc_agent::model::BodyModel;
    use pacc_protocol::controller::SupportModel;
    use pacc_protocol::scenario::ArmMount;
    for (mount, name) in [(ArmMount::Front, "front"), (ArmMount::Back, "back")] {
        let scenario = Scenario::from_toml(&format!(
            "name = \"c\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"{name}\"\n"
        ))
        .unwrap();
        let mut world = World::new(&scenario).unwrap();
        let home: [f64; 12] = std::array::from_fn(|j| scenario.robot.home_q_rad[j % 3]);
        world.set_configuration(0, [0.0, 0.0, 0.6], [1.0, 0.0, 0.0, 0.0], &home);
        let mj = Vector3::from(world.robot_com(0)) - Vector3::new(0.0, 0.0, 0.6);
        for (support, tol) in [(SupportModel::Centred, 1e-3), (SupportModel::Legacy, 1e-2)] {
            let model = BodyModel::with_support(&scenario.robot, &scenario.arm, mount, support);
            let err = (model.com_offset_b - mj).norm();
            println!("{name} mount, {support:?}: CoM error {:.1} mm", err * 1e3);
            assert!(
                err < tol,
                "{name} mount, {support:?}: model CoM {} vs MuJoCo {mj}",
                model.com_offset_b
            );
        }
    }
}
