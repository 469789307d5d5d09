//! The scene the sim-server publishes for viewers: every body and its visible geoms, each
//! robot's hook on its body, and body poses that are the simulation's state now (not the
//! kinematics MuJoCo left from before the last step).

use pacc_protocol::messages::scene::GeomShape;
use pacc_protocol::scenario::Scenario;
use pacc_sim::world::World;

fn pair() -> Scenario {
    Scenario::from_toml(
        "name = \"p\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"back\"\n[[robots]]\nid = 1\nrole = \"follower\"\nstart = { x_m = -1.6 }\n[payload]\nkind = \"rigid_bar\"\nmass_kg = 7.0\n[sensors]\nmodel = \"exact\"\n",
    )
    .unwrap()
}

#[test]
fn the_model_lists_every_body_its_geoms_and_the_hooks() {
    let w = World::new(&pair()).unwrap();
    let m = w.scene_model();
    m.validate().unwrap();
    assert_eq!(m.bodies[0], "world");
    for id in [0, 1] {
        let trunk = m
            .bodies
            .iter()
            .position(|b| b == &format!("r{id}_trunk"))
            .expect("trunk body");
        assert!(
            m.geoms
                .iter()
                .any(|g| usize::from(g.body) == trunk && matches!(g.shape, GeomShape::Box { .. })),
            "robot {id}'s trunk is a box"
        );
        let hook = m.hooks.iter().find(|h| h.robot.0 == id).expect("hook");
        assert!(m.bodies[usize::from(hook.body)].starts_with(&format!("r{id}_")));
    }
    // Feet (spheres), the floor (a plane), the bar (a capsule or a box): all drawn.
    let spheres = m
        .geoms
        .iter()
        .filter(|g| matches!(g.shape, GeomShape::Sphere { .. }))
        .count();
    assert!(spheres >= 8, "{spheres} spheres");
    assert!(m
        .geoms
        .iter()
        .any(|g| matches!(g.shape, GeomShape::Plane { .. })));
}

#[test]
fn body_poses_are_the_state_after_the_step() {
    let s = pair();
    let mut w = World::new(&s).unwrap();
    let m = w.scene_model();
    let trunk = m.bodies.iter().position(|b| b == "r0_trunk").unwrap();
    for tick in 0..50 {
        w.set_torques(0, &[0.0; 12]);
        w.set_torques(1, &[0.0; 12]);
        w.step_tick();
        let p = w.body_poses(tick);
        assert_eq!(p.poses.len(), m.bodies.len());
        let truth = w.base_pose(0);
        let got = p.poses[trunk];
        for k in 0..3 {
            assert!(
                (f64::from(got[k]) - truth.pos_m[k]).abs() < 1e-6,
                "tick {tick}: {got:?} vs {truth:?}"
            );
        }
        for k in 0..4 {
            assert!((f64::from(got[3 + k]) - truth.quat_wxyz[k]).abs() < 1e-6);
        }
    }
}
