//! The feet's 3-axis force readings (`SensorFrame::foot_force_b_n`) against the physics: a robot
//! held in its home pose on flat ground carries its weight on its feet, each foot's force is the
//! touch sensor's normal force and lies inside the friction cone, and the trunk-frame reading is
//! the world force seen from the trunk. The readings are the simulator's exact ones
//! (`[sensors] model = "exact"`): the physics, not the noise model, is under test.

use nalgebra::{UnitQuaternion, Vector3};
use pacc_protocol::scenario::Scenario;
use pacc_sim::world::World;

#[test]
fn a_standing_robot_carries_its_weight_on_the_foot_force_readings() {
    let scenario = Scenario::from_toml(
        "name = \"f\"\nduration_s = 2.0\n[[robots]]\nid = 0\nrole = \"leader\"\n[sensors]\nmodel = \"exact\"\n",
    )
    .unwrap();
    let mut world = World::new(&scenario).unwrap();
    let home = scenario.robot.home_q_rad;
    let (kp, kd) = (150.0, 4.0);
    for tick in 0..(1.5 / scenario.control_dt_s) as u64 {
        let f = world.sensor_frame(0, tick);
        let tau: Vec<f64> = (0..12)
            .map(|i| kp * (home[i % 3] - f.leg_q_rad[i]) - kd * f.leg_dq_rad_s[i])
            .collect();
        world.set_torques(0, &tau);
        world.step_tick();
    }
    let frame = world.sensor_frame(0, 0);
    let world_f = world.foot_forces_world(0);
    let weight = world.robot_mass(0) * 9.81;
    let total: f64 = world_f.iter().map(|f| f[2]).sum();
    assert!(
        (total - weight).abs() < 0.02 * weight,
        "feet carry {total:.1} N of a {weight:.1} N robot"
    );
    let q = frame.imu.quat_wxyz;
    let rot = UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]));
    for (leg, w) in world_f.iter().enumerate() {
        let w = Vector3::from(*w);
        assert!(w.z > 0.1 * weight, "leg {leg}: {w} carries too little");
        // Flat ground: the normal force is the vertical one, as the touch sensor reads it.
        assert!(
            (w.z - frame.foot_force_n[leg]).abs() < 0.02 * w.z,
            "leg {leg}: {:.2} N vertical against {:.2} N on the touch sensor",
            w.z,
            frame.foot_force_n[leg]
        );
        let mu = scenario.robot.foot_friction;
        assert!(w.xy().norm() <= mu * w.z, "leg {leg}: {w} outside the cone");
        let b = Vector3::from(frame.foot_force_b_n[leg]);
        assert!(
            (rot * b - w).norm() < 1e-9 * w.norm().max(1.0),
            "leg {leg}: trunk-frame {b} is not world {w} seen from the trunk"
        );
    }
}
