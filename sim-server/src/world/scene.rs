//! The scene for viewers: what every body looks like (from the compiled model) and where every
//! body is (from the simulation state).

use super::World;
use mujoco_rs::prelude::*;
use pacc_protocol::messages::scene::{BodyPoses, GeomShape, SceneGeom, SceneHook, SceneModel};

/// A plane is drawn as a square of this half size.
const PLANE_HALF_M: f64 = 10.0;

impl World {
    /// The bodies by name and their visible geoms (those of an alpha above zero; a mesh or a
    /// height field is left out).
    pub fn scene_model(&self) -> SceneModel {
        let m = self.data.model();
        let nbody = m.ffi().nbody as usize;
        let bodies = (0..nbody)
            .map(|b| {
                m.id_to_name(MjtObjBase::mjOBJ_BODY, b)
                    .filter(|n| !n.is_empty())
                    .map(str::to_string)
                    .unwrap_or_else(|| format!("body{b}"))
            })
            .collect();
        let mut geoms = Vec::new();
        for g in 0..m.ffi().ngeom as usize {
            let s = m.geom_size()[g];
            let shape = match m.geom_type()[g] {
                MjtGeomBase::mjGEOM_PLANE => GeomShape::Plane {
                    half_m: if s[0] > 0.0 { s[0] } else { PLANE_HALF_M },
                },
                MjtGeomBase::mjGEOM_SPHERE => GeomShape::Sphere { radius_m: s[0] },
                MjtGeomBase::mjGEOM_CAPSULE => GeomShape::Capsule {
                    radius_m: s[0],
                    half_length_m: s[1],
                },
                MjtGeomBase::mjGEOM_ELLIPSOID => GeomShape::Ellipsoid { radii_m: s },
                MjtGeomBase::mjGEOM_CYLINDER => GeomShape::Cylinder {
                    radius_m: s[0],
                    half_length_m: s[1],
                },
                MjtGeomBase::mjGEOM_BOX => GeomShape::Box { half_m: s },
                _ => continue,
            };
            let mat = m.geom_matid()[g];
            let rgba = if mat >= 0 {
                m.mat_rgba()[mat as usize]
            } else {
                m.geom_rgba()[g]
            };
            if rgba[3] <= 0.0 {
                continue;
            }
            geoms.push(SceneGeom {
                body: m.geom_bodyid()[g] as u16,
                shape,
                pos_m: m.geom_pos()[g],
                quat_wxyz: m.geom_quat()[g],
                rgba,
            });
        }
        let hooks = self
            .robots
            .iter()
            .zip(self.robot_ids())
            .map(|(r, robot)| SceneHook {
                robot,
                body: m.site_bodyid()[r.hook_site] as u16,
                pos_m: m.site_pos()[r.hook_site],
            })
            .collect();
        SceneModel {
            bodies,
            geoms,
            hooks,
        }
    }

    /// Where every body is now. After a step MuJoCo's body poses are those of the positions
    /// before it; these are the kinematics of the positions now.
    pub fn body_poses(&mut self, tick: u64) -> BodyPoses {
        let v = &mut self.view_data;
        v.qpos_mut().copy_from_slice(self.data.qpos());
        v.mocap_pos_mut().copy_from_slice(self.data.mocap_pos());
        v.mocap_quat_mut().copy_from_slice(self.data.mocap_quat());
        v.kinematics();
        let poses = v
            .xpos()
            .iter()
            .zip(v.xquat())
            .map(|(p, q)| [p[0], p[1], p[2], q[0], q[1], q[2], q[3]].map(|v| v as f32))
            .collect();
        BodyPoses {
            tick,
            sim_time_s: self.time_s(),
            poses,
        }
    }
}
