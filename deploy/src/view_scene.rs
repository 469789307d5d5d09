//! What the 3D view draws, as Foxglove scene entities: each body's geoms in its own frame, and
//! per robot its estimated arm force (an arrow at the hook), ZMP (a sphere) and support polygon
//! (a line loop through the stance feet). Pure functions of the messages.

use foxglove::messages::{
    line_primitive, ArrowPrimitive, Color, CubePrimitive, CylinderPrimitive, LinePrimitive, Point3,
    Pose, Quaternion, SceneEntity, SceneUpdate, SpherePrimitive, Vector3,
};
use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::messages::scene::{BodyPoses, GeomShape, SceneModel};
use pacc_protocol::RobotId;

/// The arm force's arrow is this long per newton.
pub const ARROW_M_PER_N: f64 = 0.01;
/// The feet in the order of a support polygon's boundary (FL, FR, RR, RL).
const POLYGON_ORDER: [usize; 4] = [0, 1, 3, 2];

fn v3(x: f64, y: f64, z: f64) -> Option<Vector3> {
    Some(Vector3 { x, y, z })
}

fn pose(p: [f64; 3], q_wxyz: [f64; 4]) -> Option<Pose> {
    Some(Pose {
        position: v3(p[0], p[1], p[2]),
        orientation: Some(Quaternion {
            w: q_wxyz[0],
            x: q_wxyz[1],
            y: q_wxyz[2],
            z: q_wxyz[3],
        }),
    })
}

fn color(rgba: [f32; 4]) -> Option<Color> {
    Some(Color {
        r: f64::from(rgba[0]),
        g: f64::from(rgba[1]),
        b: f64::from(rgba[2]),
        a: f64::from(rgba[3]),
    })
}

/// The point `dz` from `p` along the z axis of the frame oriented by `q` (w, x, y, z).
fn along_z(p: [f64; 3], q: [f64; 4], dz: f64) -> [f64; 3] {
    let d = rotate(q, [0.0, 0.0, dz]);
    [0, 1, 2].map(|k| p[k] + d[k])
}

/// One entity per body that has geoms, in the body's frame (`frame_locked`: it moves with
/// the body's transform). A capsule is a cylinder and two spheres; a plane a thin square.
pub fn body_entities(m: &SceneModel) -> Vec<SceneEntity> {
    let mut entities: Vec<SceneEntity> = Vec::new();
    for g in &m.geoms {
        let Some(name) = m.bodies.get(usize::from(g.body)) else {
            continue;
        };
        if entities.last().is_none_or(|e| &e.id != name) {
            entities.push(SceneEntity {
                frame_id: name.clone(),
                id: name.clone(),
                frame_locked: true,
                ..Default::default()
            });
        }
        let e = entities.last_mut().expect("pushed above");
        let (p, q, c) = (g.pos_m, g.quat_wxyz, color(g.rgba));
        match g.shape {
            GeomShape::Box { half_m: h } => e.cubes.push(CubePrimitive {
                pose: pose(p, q),
                size: v3(2.0 * h[0], 2.0 * h[1], 2.0 * h[2]),
                color: c,
            }),
            GeomShape::Plane { half_m } => e.cubes.push(CubePrimitive {
                pose: pose(along_z(p, q, -0.0005), q),
                size: v3(2.0 * half_m, 2.0 * half_m, 0.001),
                color: c,
            }),
            GeomShape::Sphere { radius_m: r } => e.spheres.push(SpherePrimitive {
                pose: pose(p, q),
                size: v3(2.0 * r, 2.0 * r, 2.0 * r),
                color: c,
            }),
            GeomShape::Ellipsoid { radii_m: r } => e.spheres.push(SpherePrimitive {
                pose: pose(p, q),
                size: v3(2.0 * r[0], 2.0 * r[1], 2.0 * r[2]),
                color: c,
            }),
            GeomShape::Cylinder {
                radius_m: r,
                half_length_m: h,
            } => e.cylinders.push(cylinder(p, q, r, h, c)),
            GeomShape::Capsule {
                radius_m: r,
                half_length_m: h,
            } => {
                e.cylinders.push(cylinder(p, q, r, h, c));
                for end in [-h, h] {
                    e.spheres.push(SpherePrimitive {
                        pose: pose(along_z(p, q, end), q),
                        size: v3(2.0 * r, 2.0 * r, 2.0 * r),
                        color: c,
                    });
                }
            }
        }
    }
    entities
}

fn cylinder(p: [f64; 3], q: [f64; 4], r: f64, h: f64, c: Option<Color>) -> CylinderPrimitive {
    CylinderPrimitive {
        pose: pose(p, q),
        size: v3(2.0 * r, 2.0 * r, 2.0 * h),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: c,
    }
}

/// Where `robot`'s hook is in the world, from its body's pose.
pub fn hook_position(m: &SceneModel, poses: &BodyPoses, robot: RobotId) -> Option<[f64; 3]> {
    let hook = m.hooks.iter().find(|h| h.robot == robot)?;
    let b = poses.poses.get(usize::from(hook.body))?.map(f64::from);
    let q = [b[3], b[4], b[5], b[6]];
    let r = rotate(q, hook.pos_m);
    Some([b[0] + r[0], b[1] + r[1], b[2] + r[2]])
}

/// `v` rotated by the unit quaternion `q` (w, x, y, z).
fn rotate(q: [f64; 4], v: [f64; 3]) -> [f64; 3] {
    let [w, x, y, z] = q;
    let u = [x, y, z];
    let cross = |a: [f64; 3], b: [f64; 3]| {
        [
            a[1] * b[2] - a[2] * b[1],
            a[2] * b[0] - a[0] * b[2],
            a[0] * b[1] - a[1] * b[0],
        ]
    };
    let t = cross(u, v).map(|c| 2.0 * c);
    let ut = cross(u, t);
    [0, 1, 2].map(|k| v[k] + w * t[k] + ut[k])
}

/// The rotation taking +x onto the direction of `d` (w, x, y, z); None for a zero vector.
fn x_onto(d: [f64; 3]) -> Option<[f64; 4]> {
    let n = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
    if n < 1e-9 {
        return None;
    }
    let u = d.map(|c| c / n);
    // Half-way quaternion between +x and u: (1 + x·u, x × u), normalised.
    let (w, x, y, z) = (1.0 + u[0], 0.0, -u[2], u[1]);
    let m = (w * w + x * x + y * y + z * z).sqrt();
    if m < 1e-9 {
        // u = −x: half a turn about z.
        return Some([0.0, 0.0, 0.0, 1.0]);
    }
    Some([w / m, x / m, y / m, z / m])
}

/// A robot's markers in the world frame: its estimated arm force at the hook (if the hook is
/// known), its ZMP and its support polygon (walking only). The ZMP and the feet are the
/// agent's estimates, drawn at the stance feet's mean height.
pub fn robot_markers(t: &Telemetry, hook: Option<[f64; 3]>) -> SceneUpdate {
    let mut e = SceneEntity {
        frame_id: "world".into(),
        id: format!("robot-{}-markers", t.robot),
        ..Default::default()
    };
    let f = t.arm_force_world_n;
    if let (Some(p), Some(q)) = (hook, x_onto(f)) {
        let len = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt() * ARROW_M_PER_N;
        e.arrows.push(ArrowPrimitive {
            pose: pose(p, q),
            shaft_length: 0.8 * len,
            shaft_diameter: 0.01,
            head_length: 0.2 * len,
            head_diameter: 0.025,
            color: color([0.9, 0.1, 0.1, 1.0]),
        });
    }
    let stance: Vec<[f64; 3]> = POLYGON_ORDER
        .iter()
        .filter(|&&l| t.stance[l])
        .map(|&l| t.feet_m[l])
        .collect();
    if let (Some(z), false) = (t.zmp_xy_m, stance.is_empty()) {
        let h = stance.iter().map(|p| p[2]).sum::<f64>() / stance.len() as f64;
        e.spheres.push(SpherePrimitive {
            pose: pose([z[0], z[1], h], [1.0, 0.0, 0.0, 0.0]),
            size: v3(0.03, 0.03, 0.03),
            color: color([0.1, 0.4, 0.9, 1.0]),
        });
        e.lines.push(LinePrimitive {
            r#type: line_primitive::Type::LineLoop as i32,
            pose: pose([0.0; 3], [1.0, 0.0, 0.0, 0.0]),
            thickness: 0.01,
            scale_invariant: false,
            points: stance
                .iter()
                .map(|p| Point3 {
                    x: p[0],
                    y: p[1],
                    z: p[2],
                })
                .collect(),
            color: color([0.1, 0.7, 0.2, 1.0]),
            colors: Vec::new(),
            indices: Vec::new(),
        });
    }
    SceneUpdate {
        deletions: Vec::new(),
        entities: vec![e],
    }
}

#[cfg(test)]
#[path = "view_scene_tests.rs"]
mod tests;
