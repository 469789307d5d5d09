//! The 3D view's entities: shapes, the hook's position, the markers' geometry.

use super::*;
use crate::recorder::tests::telemetry;
use pacc_protocol::messages::scene::{SceneGeom, SceneHook};

fn close(a: [f64; 3], b: [f64; 3]) -> bool {
    (0..3).all(|k| (a[k] - b[k]).abs() < 1e-9)
}

#[test]
fn the_arrow_rotation_takes_x_onto_the_force() {
    for d in [
        [1.0, 0.0, 0.0],
        [-1.0, 0.0, 0.0],
        [0.0, 0.0, -3.0],
        [-12.0, 1.0, -30.0],
        [0.0, 2.0, 0.0],
    ] {
        let q = x_onto(d).unwrap();
        let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
        assert!(close(rotate(q, [1.0, 0.0, 0.0]), d.map(|c| c / n)), "{d:?}");
    }
    assert_eq!(x_onto([0.0; 3]), None);
}

/// A model with a box and a capsule on body 1, and robot 2's hook on it.
fn model() -> SceneModel {
    let half_turn_about_x = [0.0, 1.0, 0.0, 0.0];
    SceneModel {
        bodies: vec!["world".into(), "r2_link3".into()],
        geoms: vec![
            SceneGeom {
                body: 1,
                shape: GeomShape::Box {
                    half_m: [0.1, 0.2, 0.3],
                },
                pos_m: [0.0; 3],
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
                rgba: [1.0, 0.0, 0.0, 1.0],
            },
            SceneGeom {
                body: 1,
                shape: GeomShape::Capsule {
                    radius_m: 0.02,
                    half_length_m: 0.1,
                },
                pos_m: [0.0, 0.0, 0.5],
                quat_wxyz: half_turn_about_x,
                rgba: [0.0, 1.0, 0.0, 1.0],
            },
        ],
        hooks: vec![SceneHook {
            robot: RobotId(2),
            body: 1,
            pos_m: [1.0, 0.0, 0.0],
        }],
    }
}

#[test]
fn each_body_is_one_entity_in_its_own_frame() {
    let e = body_entities(&model());
    assert_eq!(e.len(), 1);
    let e = &e[0];
    assert_eq!(
        (e.id.as_str(), e.frame_id.as_str()),
        ("r2_link3", "r2_link3")
    );
    assert!(e.frame_locked);
    assert_eq!(
        (e.cubes.len(), e.cylinders.len(), e.spheres.len()),
        (1, 1, 2)
    );
    let size = e.cubes[0].size.unwrap();
    assert_eq!((size.x, size.y, size.z), (0.2, 0.4, 0.6));
    // The capsule's end spheres sit along its own (flipped) z axis.
    let ends: Vec<[f64; 3]> = e
        .spheres
        .iter()
        .map(|s| {
            let p = s.pose.unwrap().position.unwrap();
            [p.x, p.y, p.z]
        })
        .collect();
    assert!(
        close(ends[0], [0.0, 0.0, 0.6]) && close(ends[1], [0.0, 0.0, 0.4]),
        "{ends:?}"
    );
}

#[test]
fn the_hook_follows_its_body() {
    let quarter_turn_about_z = [0.5f64.sqrt(), 0.0, 0.0, 0.5f64.sqrt()];
    let q = quarter_turn_about_z.map(|v| v as f32);
    let poses = BodyPoses {
        tick: 10,
        sim_time_s: 0.02,
        poses: vec![
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [1.0, 2.0, 3.0, q[0], q[1], q[2], q[3]],
        ],
    };
    let p = hook_position(&model(), &poses, RobotId(2)).unwrap();
    assert!((p[0] - 1.0).abs() < 1e-6 && (p[1] - 3.0).abs() < 1e-6 && (p[2] - 3.0).abs() < 1e-6);
    assert_eq!(hook_position(&model(), &poses, RobotId(0)), None);
}

#[test]
fn the_markers_draw_the_force_the_zmp_and_the_stance_polygon() {
    let mut t = telemetry(100);
    t.zmp_xy_m = Some([0.5, 0.0]);
    let u = robot_markers(&t, Some([0.3, 0.0, 0.5]));
    let e = &u.entities[0];
    assert_eq!(e.frame_id, "world");
    // |(-12, 1, -30)| = 32.33 N at 1 cm per newton.
    let a = &e.arrows[0];
    assert!((a.shaft_length + a.head_length - 0.3233).abs() < 1e-3);
    // Stance FL, RL, RR: the loop goes FL, RR, RL.
    let pts: Vec<[f64; 3]> = e.lines[0].points.iter().map(|p| [p.x, p.y, p.z]).collect();
    assert_eq!(pts, vec![t.feet_m[0], t.feet_m[3], t.feet_m[2]]);
    let z = e.spheres[0].pose.unwrap().position.unwrap();
    assert!((z.z - (0.02 + 0.18 + 0.02) / 3.0).abs() < 1e-12);
    // Without a ZMP or a hook, nothing but the entity.
    let bare = robot_markers(&telemetry(100), None);
    assert!(bare.entities[0].arrows.is_empty() && bare.entities[0].lines.is_empty());
}
