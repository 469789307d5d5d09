//! Composes the MJCF world of a scenario: N Aliengo-class robots with PACC arms on the ground.
//! Pure string building (no MuJoCo), so it is unit-tested on its own.
//!
//! - `robot`: one robot's trunk, legs, actuators and sensors.
//! - `arm`: the PACC arm on a robot's trunk, and where its hook starts.
//! - `payload`: the carriers and the payload hung on their hooks (bar, rope, frame).
//! - `terrain`: the stairs and rocks of [`crate::circuit`].

mod arm;
mod payload;
mod robot;
mod terrain;
#[cfg(test)]
mod tests;

pub use arm::hook_world;
pub use payload::{
    carriers, hook_eq_name, human_hand_start, rope_name, spoke_name, stride_ground, Carrier,
    FRAME_SPOKE_RADIUS_M, HUMAN_HAND, PAYLOAD,
};
pub use robot::{sensors_xml, START_CLEARANCE_M};

use crate::names::{Names, FLOOR};
use pacc_protocol::scenario::{Payload, Scenario};
use pacc_protocol::RobotId;
use payload::payload_xml;
use robot::robot_xml;
use std::fmt::Write;
use terrain::terrain_xml;
use thiserror::Error;

/// Why a world could not be composed.
#[derive(Debug, Error, PartialEq)]
pub enum WorldError {
    /// A scenario feature this build of the sim-server cannot build yet.
    #[error("{0} is not supported by this sim-server yet")]
    Unsupported(String),
}

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

/// Where the hooks hang once the arms carry their share of the payload: measured in a first
/// "settling" world (see [`settling_xml`]) and used to size and place the payload, so that the
/// run starts from the loaded equilibrium instead of a bar that is too long or too short.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Fit {
    /// Settled hook position in the world per robot id.
    pub hooks: std::collections::BTreeMap<u16, [f64; 3]>,
    /// Settled arm joint angles per robot id.
    pub arm_q: std::collections::BTreeMap<u16, [f64; 3]>,
}

/// The world of the scenario with the payload's share hung on each carrier robot's hook as a
/// point mass, and no payload: the first stage of building a payload world.
pub fn settling_xml(s: &Scenario) -> Result<String, WorldError> {
    let cs = carriers(s)?;
    let share = match &s.payload {
        Payload::None => 0.0,
        Payload::RigidBar { mass_kg, .. } | Payload::Rope { mass_kg, .. } => {
            mass_kg / cs.len().max(1) as f64
        }
    };
    compose(s, None, share)
}

/// The MJCF text of the scenario's world (`fit`: the settled hooks, when there is a payload).
pub fn world_xml(s: &Scenario, fit: Option<&Fit>) -> Result<String, WorldError> {
    compose(s, fit, 0.0)
}

fn compose(s: &Scenario, fit: Option<&Fit>, hook_mass: f64) -> Result<String, WorldError> {
    let carriers = if hook_mass > 0.0 {
        Vec::new()
    } else {
        carriers(s)?
    };
    let r = &s.robot;
    let mut x = String::new();
    let _ = writeln!(x, r#"<mujoco model="pacc-{}">"#, s.name.replace('"', "'"));
    let _ = writeln!(x, r#"<compiler angle="radian" autolimits="true"/>"#);
    let _ = writeln!(
        x,
        r#"<option timestep="{}" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic" impratio="100"/>"#,
        s.physics_dt_s
    );
    let _ = writeln!(
        x,
        r#"<visual><global offwidth="1280" offheight="720"/></visual>"#
    );
    let _ = writeln!(
        x,
        r#"<default>
<default class="leg"><joint armature="{}" frictionloss="{}" damping="{}"/></default>
<default class="arm"><joint armature="0.0005"/><geom contype="0" conaffinity="0" rgba="0.9 0.6 0.1 1"/></default>
<default class="link"><geom contype="1" conaffinity="0" rgba="0.25 0.25 0.28 1"/></default>
</default>"#,
        r.joint_armature_kg_m2, r.joint_frictionloss_nm, r.joint_damping_nm_s_per_rad
    );
    let _ = writeln!(
        x,
        r#"<asset>
<texture name="grid" type="2d" builtin="checker" rgb1="0.55 0.6 0.65" rgb2="0.45 0.5 0.55" width="512" height="512"/>
<material name="grid" texture="grid" texrepeat="8 8" reflectance="0.05"/>
</asset>"#
    );
    let _ = writeln!(x, "<worldbody>");
    let _ = writeln!(
        x,
        r#"<light directional="true" diffuse="0.7 0.7 0.7" pos="0 0 5" dir="0 0 -1"/>"#
    );
    let _ = writeln!(
        x,
        r#"<geom name="{FLOOR}" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1" friction="{} 0.005 0.0001"/>"#,
        r.foot_friction
    );
    terrain_xml(&mut x, s);
    for spec in &s.robots {
        robot_xml(&mut x, spec, r, &s.arm, hook_mass);
    }
    let payload = payload_xml(&mut x, s, &carriers, fit);
    let _ = writeln!(x, "</worldbody>");
    if let Some(p) = &payload {
        let _ = writeln!(x, "{p}");
    }
    let _ = writeln!(x, "<actuator>");
    for spec in &s.robots {
        let n = Names::new(RobotId(spec.id));
        for leg in 0..4 {
            for link in 0..3 {
                let lim = r.torque_limit_nm[link];
                let _ = writeln!(
                    x,
                    r#"<motor name="{}" joint="{}" ctrlrange="{} {}"/>"#,
                    n.motor(leg, link),
                    n.leg_joint(leg, link),
                    -lim,
                    lim
                );
            }
        }
    }
    let _ = writeln!(x, "</actuator>");
    let _ = writeln!(x, "<sensor>");
    for spec in &s.robots {
        sensors_xml(&mut x, Names::new(RobotId(spec.id)));
    }
    let _ = writeln!(x, "</sensor>");
    let _ = writeln!(x, "</mujoco>");
    Ok(x)
}
