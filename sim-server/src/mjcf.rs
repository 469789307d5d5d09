//! Composes the MJCF world of a scenario: N Aliengo-class robots with PACC arms on the ground.
//! Pure string building (no MuJoCo), so it is unit-tested on its own.

use crate::names::Names;
use pacc_protocol::robot::{leg_sign_x, leg_sign_y, ArmDescription, LinkInertia, RobotDescription};
use pacc_protocol::scenario::{ArmMount, Payload, RobotSpec, Scenario, Terrain};
use pacc_protocol::RobotId;
use std::fmt::Write;
use thiserror::Error;

/// Why a world could not be composed.
#[derive(Debug, Error, PartialEq)]
pub enum WorldError {
    /// A scenario feature this build of the sim-server cannot build yet.
    #[error("{0} is not supported by this sim-server yet")]
    Unsupported(String),
}

/// Clearance added to the home height when placing robots, so that the feet start just above ground.
pub const START_CLEARANCE_M: f64 = 0.005;

fn v3(v: [f64; 3]) -> String {
    format!("{} {} {}", v[0], v[1], v[2])
}

fn inertial(out: &mut String, l: &LinkInertia, mirror_x: f64, mirror_y: f64) {
    let c = [l.com_m[0] * mirror_x, l.com_m[1] * mirror_y, l.com_m[2]];
    let _ = writeln!(
        out,
        r#"<inertial pos="{}" mass="{}" diaginertia="{}"/>"#,
        v3(c),
        l.mass_kg,
        v3(l.inertia_kg_m2)
    );
}

/// The MJCF text of the scenario's world.
pub fn world_xml(s: &Scenario) -> Result<String, WorldError> {
    match s.terrain {
        Terrain::Flat => {}
        ref t => return Err(WorldError::Unsupported(format!("terrain {t:?}"))),
    }
    if s.payload != Payload::None {
        return Err(WorldError::Unsupported(format!("payload {:?}", s.payload)));
    }
    let r = &s.robot;
    let mut x = String::new();
    let _ = writeln!(x, r#"<mujoco model="pacc-{}">"#, s.name.replace('"', "'"));
    let _ = writeln!(x, r#"<compiler angle="radian" autolimits="true"/>"#);
    let _ = writeln!(
        x,
        r#"<option timestep="{}" integrator="implicitfast" gravity="0 0 -9.81"/>"#,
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
        r#"<geom name="floor" type="plane" size="0 0 0.05" material="grid" contype="1" conaffinity="1" friction="{} 0.005 0.0001"/>"#,
        r.foot_friction
    );
    for spec in &s.robots {
        robot_xml(&mut x, spec, r, &s.arm);
    }
    let _ = writeln!(x, "</worldbody>");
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

fn robot_xml(x: &mut String, spec: &RobotSpec, r: &RobotDescription, arm: &ArmDescription) {
    let n = Names::new(RobotId(spec.id));
    let z0 = r.home_base_height_m() + START_CLEARANCE_M;
    let (c, s) = (
        (spec.start.yaw_rad / 2.0).cos(),
        (spec.start.yaw_rad / 2.0).sin(),
    );
    let _ = writeln!(
        x,
        r#"<body name="{}" pos="{} {} {}" quat="{} 0 0 {}">"#,
        n.trunk(),
        spec.start.x_m,
        spec.start.y_m,
        z0,
        c,
        s
    );
    let _ = writeln!(x, r#"<freejoint name="{}"/>"#, n.root());
    inertial(x, &r.trunk, 1.0, 1.0);
    let _ = writeln!(
        x,
        r#"<geom class="link" type="box" size="{}" rgba="0.2 0.3 0.5 1"/>"#,
        v3(r.trunk_half_size_m)
    );
    let _ = writeln!(x, r#"<site name="{}" pos="0 0 0" size="0.01"/>"#, n.imu());
    for leg in 0..4 {
        let (sx, sy) = (leg_sign_x(leg), leg_sign_y(leg));
        let _ = writeln!(
            x,
            r#"<body name="{}" pos="{}">"#,
            n.leg_body(leg, 0),
            v3(r.hip_position(leg))
        );
        inertial(x, &r.hip, sx, sy);
        let [lo, hi] = r.joint_range_rad[0];
        let _ = writeln!(
            x,
            r#"<joint name="{}" class="leg" axis="1 0 0" range="{lo} {hi}"/>"#,
            n.leg_joint(leg, 0)
        );
        let _ = writeln!(
            x,
            r#"<geom class="link" type="cylinder" size="0.045 0.02" pos="0 {} 0" quat="0.7071068 0.7071068 0 0"/>"#,
            sy * r.thigh_offset_y_m * 0.5
        );
        let _ = writeln!(
            x,
            r#"<body name="{}" pos="0 {} 0">"#,
            n.leg_body(leg, 1),
            sy * r.thigh_offset_y_m
        );
        inertial(x, &r.thigh, 1.0, sy);
        let [lo, hi] = r.joint_range_rad[1];
        let _ = writeln!(
            x,
            r#"<joint name="{}" class="leg" axis="0 1 0" range="{lo} {hi}"/>"#,
            n.leg_joint(leg, 1)
        );
        let _ = writeln!(
            x,
            r#"<geom class="link" type="capsule" size="0.02" fromto="0 0 0 0 0 {}"/>"#,
            -r.thigh_length_m
        );
        let _ = writeln!(
            x,
            r#"<body name="{}" pos="0 0 {}">"#,
            n.leg_body(leg, 2),
            -r.thigh_length_m
        );
        inertial(x, &r.calf, 1.0, 1.0);
        let [lo, hi] = r.joint_range_rad[2];
        let _ = writeln!(
            x,
            r#"<joint name="{}" class="leg" axis="0 1 0" range="{lo} {hi}"/>"#,
            n.leg_joint(leg, 2)
        );
        let _ = writeln!(
            x,
            r#"<geom class="link" type="capsule" size="0.012" fromto="0 0 0 0 0 {}"/>"#,
            -(r.calf_length_m - r.foot_radius_m)
        );
        let _ = writeln!(
            x,
            r#"<geom name="{}" type="sphere" size="{}" pos="0 0 {}" contype="1" conaffinity="0" condim="3" friction="{} 0.005 0.0001" rgba="0.1 0.1 0.1 1"/>"#,
            n.foot(leg),
            r.foot_radius_m,
            -r.calf_length_m,
            r.foot_friction
        );
        let _ = writeln!(
            x,
            r#"<site name="{}" type="sphere" size="{}" pos="0 0 {}" rgba="0 0 0 0"/>"#,
            n.foot_site(leg),
            r.foot_radius_m * 1.25,
            -r.calf_length_m
        );
        let _ = writeln!(x, "</body></body></body>");
    }
    arm_xml(x, n, spec.arm_mount, arm);
    let _ = writeln!(x, "</body>");
}

fn arm_xml(x: &mut String, n: Names, mount: ArmMount, arm: &ArmDescription) {
    let [a, b, c, d, e] = arm.zero_pose_points();
    let (pos, quat) = match mount {
        ArmMount::Front => (arm.mount_m, "1 0 0 0"),
        ArmMount::Back => ([-arm.mount_m[0], arm.mount_m[1], arm.mount_m[2]], "0 0 0 1"),
    };
    let sub = |p: [f64; 3], q: [f64; 3]| [p[0] - q[0], p[1] - q[1], p[2] - q[2]];
    // Base link (fixed to the trunk): the post AB.
    let _ = writeln!(
        x,
        r#"<body name="{}" pos="{}" quat="{quat}">"#,
        n.arm_body(0),
        v3(pos)
    );
    let _ = writeln!(
        x,
        r#"<geom class="arm" type="capsule" size="0.012" fromto="{} {}" mass="{}"/>"#,
        v3(a),
        v3(b),
        arm.link_mass_kg[0]
    );
    let joint = |x: &mut String, j: usize, axis: &str| {
        let [lo, hi] = arm.joint_range_rad[j];
        let _ = writeln!(
            x,
            r#"<joint name="{}" class="arm" axis="{axis}" range="{lo} {hi}" stiffness="{}" springref="{}" damping="{}"/>"#,
            n.arm_joint(j),
            arm.stiffness_nm_per_rad[j],
            arm.spring_ref_rad[j],
            arm.damping_nm_s_per_rad[j]
        );
    };
    // First link: turns about AB (joint 1, yaw), spans B→C.
    let _ = writeln!(x, r#"<body name="{}" pos="{}">"#, n.arm_body(1), v3(b));
    joint(x, 0, "0 0 1");
    let _ = writeln!(
        x,
        r#"<geom class="arm" type="capsule" size="0.012" fromto="0 0 0 {}" mass="{}"/>"#,
        v3(sub(c, b)),
        arm.link_mass_kg[1]
    );
    // Second link: joint 2 (pitch) at C, spans C→D.
    let _ = writeln!(
        x,
        r#"<body name="{}" pos="{}">"#,
        n.arm_body(2),
        v3(sub(c, b))
    );
    joint(x, 1, "0 1 0");
    let _ = writeln!(
        x,
        r#"<geom class="arm" type="capsule" size="0.012" fromto="0 0 0 {}" mass="{}"/>"#,
        v3(sub(d, c)),
        arm.link_mass_kg[2]
    );
    // Third link (the pendulum): joint 3 (pitch) at D, spans D→E, hook at E.
    let _ = writeln!(
        x,
        r#"<body name="{}" pos="{}">"#,
        n.arm_body(3),
        v3(sub(d, c))
    );
    joint(x, 2, "0 1 0");
    let _ = writeln!(
        x,
        r#"<geom class="arm" type="capsule" size="0.01" fromto="0 0 0 {}" mass="{}"/>"#,
        v3(sub(e, d)),
        arm.link_mass_kg[3]
    );
    let _ = writeln!(
        x,
        r#"<site name="{}" pos="{}" size="0.015" rgba="1 0 0 1"/>"#,
        n.hook(),
        v3(sub(e, d))
    );
    let _ = writeln!(x, "</body></body></body></body>");
}

/// Sensor names in the order [`crate::world`] reads them.
pub fn sensors_xml(x: &mut String, n: Names) {
    for leg in 0..4 {
        for link in 0..3 {
            let j = n.leg_joint(leg, link);
            let _ = writeln!(
                x,
                r#"<jointpos name="{}" joint="{j}"/>"#,
                n.sensor(&format!("q_{leg}_{link}"))
            );
            let _ = writeln!(
                x,
                r#"<jointvel name="{}" joint="{j}"/>"#,
                n.sensor(&format!("dq_{leg}_{link}"))
            );
        }
    }
    for j in 0..3 {
        let joint = n.arm_joint(j);
        let _ = writeln!(
            x,
            r#"<jointpos name="{}" joint="{joint}"/>"#,
            n.sensor(&format!("arm_q_{j}"))
        );
        let _ = writeln!(
            x,
            r#"<jointvel name="{}" joint="{joint}"/>"#,
            n.sensor(&format!("arm_dq_{j}"))
        );
    }
    let imu = n.imu();
    let _ = writeln!(
        x,
        r#"<framequat name="{}" objtype="site" objname="{imu}"/>"#,
        n.sensor("quat")
    );
    let _ = writeln!(x, r#"<gyro name="{}" site="{imu}"/>"#, n.sensor("gyro"));
    let _ = writeln!(
        x,
        r#"<accelerometer name="{}" site="{imu}"/>"#,
        n.sensor("accel")
    );
    let _ = writeln!(
        x,
        r#"<framepos name="{}" objtype="site" objname="{imu}"/>"#,
        n.sensor("pos")
    );
    let _ = writeln!(
        x,
        r#"<framelinvel name="{}" objtype="site" objname="{imu}"/>"#,
        n.sensor("linvel")
    );
    for leg in 0..4 {
        let _ = writeln!(
            x,
            r#"<touch name="{}" site="{}"/>"#,
            n.sensor(&format!("touch_{leg}")),
            n.foot_site(leg)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(extra: &str) -> Scenario {
        Scenario::from_toml(&format!(
            "name = \"t\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\n[[robots]]\nid = 3\nrole = \"follower\"\narm_mount = \"back\"\nstart = {{ x_m = -1.2 }}\n{extra}"
        ))
        .unwrap()
    }

    #[test]
    fn world_has_every_robot_with_arm_motors_and_sensors() {
        let xml = world_xml(&scenario("")).unwrap();
        for id in ["r0_", "r3_"] {
            assert_eq!(xml.matches(&format!("<motor name=\"{id}")).count(), 12);
            assert_eq!(xml.matches(&format!("<touch name=\"{id}")).count(), 4);
            assert!(xml.contains(&format!("name=\"{id}arm_joint3\"")));
            assert!(xml.contains(&format!("name=\"{id}hook\"")));
        }
        assert!(
            xml.contains("stiffness=\"8.47\""),
            "Table II stiffness missing"
        );
        assert!(
            xml.contains("ctrlrange=\"-44.4 44.4\""),
            "calf torque limit missing"
        );
    }

    #[test]
    fn unsupported_features_are_refused_by_name() {
        let s = scenario("[terrain]\nkind = \"circuit\"\n");
        assert!(matches!(world_xml(&s), Err(WorldError::Unsupported(t)) if t.contains("Circuit")));
    }
}
