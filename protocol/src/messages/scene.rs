//! The simulated scene for viewers (Foxglove, the video): what every body looks like, once, and
//! where every body is, every few ticks. Sim ground truth on `pacc/<world>/diag/scene/…`: no
//! agent subscribes.

use crate::ids::RobotId;
use serde::{Deserialize, Serialize};

/// A geom's shape, with MuJoCo's sizes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum GeomShape {
    /// An infinite plane (drawn as a square of this half size).
    Plane {
        /// Half size of the square drawn.
        half_m: f64,
    },
    /// A sphere.
    Sphere {
        /// Radius.
        radius_m: f64,
    },
    /// A capsule along its z axis.
    Capsule {
        /// Radius.
        radius_m: f64,
        /// Half length of the cylinder part.
        half_length_m: f64,
    },
    /// An ellipsoid.
    Ellipsoid {
        /// Semi-axes.
        radii_m: [f64; 3],
    },
    /// A cylinder along its z axis.
    Cylinder {
        /// Radius.
        radius_m: f64,
        /// Half length.
        half_length_m: f64,
    },
    /// A box.
    Box {
        /// Half sizes.
        half_m: [f64; 3],
    },
}

/// One geom, fixed to a body.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneGeom {
    /// Index of its body in [`SceneModel::bodies`].
    pub body: u16,
    /// Its shape.
    pub shape: GeomShape,
    /// Position in the body's frame.
    pub pos_m: [f64; 3],
    /// Orientation in the body's frame (w, x, y, z).
    pub quat_wxyz: [f64; 4],
    /// Colour (red, green, blue, alpha in 0–1).
    pub rgba: [f32; 4],
}

/// Where a robot's arm hook (its tip) sits on its body.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SceneHook {
    /// The robot.
    pub robot: RobotId,
    /// Index of the body in [`SceneModel::bodies`].
    pub body: u16,
    /// Position in the body's frame.
    pub pos_m: [f64; 3],
}

/// What the scene is made of: the bodies (by name; 0 is the world), their visible geoms and
/// the robots' hooks. Published at the start and once a simulated second, so that a viewer
/// joining late has it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SceneModel {
    /// Body names, in MuJoCo's order (body 0 is the world).
    pub bodies: Vec<String>,
    /// The visible geoms.
    pub geoms: Vec<SceneGeom>,
    /// Each robot's hook.
    pub hooks: Vec<SceneHook>,
}

/// Where every body is at one tick (published with the ground truth).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BodyPoses {
    /// Tick.
    pub tick: u64,
    /// Simulated time.
    pub sim_time_s: f64,
    /// Per body of [`SceneModel::bodies`]: position (x, y, z) then orientation (w, x, y, z), in
    /// the world.
    pub poses: Vec<[f32; 7]>,
}

impl SceneModel {
    /// Checks the message: finite sizes and poses, every geom on a listed body.
    pub fn validate(&self) -> Result<(), String> {
        for (i, g) in self.geoms.iter().enumerate() {
            if usize::from(g.body) >= self.bodies.len() {
                return Err(format!(
                    "geom {i} on body {} of {}",
                    g.body,
                    self.bodies.len()
                ));
            }
            let sizes: Vec<f64> = match g.shape {
                GeomShape::Plane { half_m } => vec![half_m],
                GeomShape::Sphere { radius_m } => vec![radius_m],
                GeomShape::Capsule {
                    radius_m,
                    half_length_m,
                }
                | GeomShape::Cylinder {
                    radius_m,
                    half_length_m,
                } => vec![radius_m, half_length_m],
                GeomShape::Ellipsoid { radii_m } => radii_m.to_vec(),
                GeomShape::Box { half_m } => half_m.to_vec(),
            };
            let finite = super::all_finite(&sizes)
                && super::all_finite(&g.pos_m)
                && super::all_finite(&g.quat_wxyz)
                && g.rgba.iter().all(|c| c.is_finite());
            if !finite || sizes.iter().any(|s| *s < 0.0) {
                return Err(format!("geom {i}: a size, pose or colour is not finite"));
            }
        }
        for h in &self.hooks {
            if usize::from(h.body) >= self.bodies.len() || !super::all_finite(&h.pos_m) {
                return Err(format!("robot {}'s hook: bad body or position", h.robot));
            }
        }
        Ok(())
    }
}

impl BodyPoses {
    /// Checks the message: finite poses.
    pub fn validate(&self) -> Result<(), String> {
        match self
            .poses
            .iter()
            .position(|p| p.iter().any(|v| !v.is_finite()))
        {
            Some(i) => Err(format!("body {i}: pose not finite")),
            None => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn model() -> SceneModel {
        SceneModel {
            bodies: vec!["world".into(), "r0_trunk".into()],
            geoms: vec![SceneGeom {
                body: 1,
                shape: GeomShape::Sphere { radius_m: 0.02 },
                pos_m: [0.0; 3],
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
                rgba: [1.0; 4],
            }],
            hooks: vec![SceneHook {
                robot: RobotId(0),
                body: 1,
                pos_m: [0.5, 0.0, 0.2],
            }],
        }
    }

    #[test]
    fn a_geom_or_hook_off_the_bodies_or_a_bad_number_is_refused() {
        assert_eq!(model().validate(), Ok(()));
        let mut m = model();
        m.geoms[0].body = 2;
        assert!(m.validate().unwrap_err().contains("geom 0"));
        let mut m = model();
        m.geoms[0].shape = GeomShape::Sphere { radius_m: -1.0 };
        assert!(m.validate().is_err());
        let mut m = model();
        m.hooks[0].pos_m[1] = f64::NAN;
        assert!(m.validate().unwrap_err().contains("hook"));
        let p = BodyPoses {
            tick: 1,
            sim_time_s: 0.002,
            poses: vec![[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0], [f32::NAN; 7]],
        };
        assert_eq!(p.validate(), Err("body 1: pose not finite".into()));
    }
}
