//! One robot: trunk, legs with their actuators' limits, and the sensors the agent reads.

use super::arm::arm_xml;
use super::v3;
use crate::names::Names;
use pacc_protocol::robot::{leg_sign_x, leg_sign_y, ArmDescription, LinkInertia, RobotDescription};
use pacc_protocol::scenario::RobotSpec;
use pacc_protocol::RobotId;
use std::fmt::Write;

/// Clearance added to the home height when placing robots, so that the feet start just above ground.
pub const START_CLEARANCE_M: f64 = 0.005;

/// Height of a robot's trunk at the start: the home height plus [`START_CLEARANCE_M`].
pub(super) fn start_base_height_m(r: &RobotDescription) -> f64 {
    r.home_base_height_m() + START_CLEARANCE_M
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

pub(super) fn robot_xml(
    x: &mut String,
    spec: &RobotSpec,
    r: &RobotDescription,
    arm: &ArmDescription,
    hook_mass: f64,
) {
    let n = Names::new(RobotId(spec.id));
    let z0 = start_base_height_m(r);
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
        let thigh = Link {
            body: n.leg_body(leg, 1),
            pos: format!("0 {} 0", sy * r.thigh_offset_y_m),
            inertia: &r.thigh,
            mirror_y: sy,
            joint: n.leg_joint(leg, 1),
            range: r.joint_range_rad[1],
            radius: 0.02,
            length: r.thigh_length_m,
        };
        pitch_link(x, thigh);
        let calf = Link {
            body: n.leg_body(leg, 2),
            pos: format!("0 0 {}", -r.thigh_length_m),
            inertia: &r.calf,
            mirror_y: 1.0,
            joint: n.leg_joint(leg, 2),
            range: r.joint_range_rad[2],
            radius: 0.012,
            length: r.calf_length_m - r.foot_radius_m,
        };
        pitch_link(x, calf);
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
    arm_xml(x, n, spec.arm_mount, arm, hook_mass);
    let _ = writeln!(x, "</body>");
}

/// A leg link below the hip: a body at `pos` in its parent, a pitch joint, and a capsule
/// hanging `length` down.
struct Link<'a> {
    body: String,
    pos: String,
    inertia: &'a LinkInertia,
    mirror_y: f64,
    joint: String,
    range: [f64; 2],
    radius: f64,
    length: f64,
}

/// Opens the body of `l` (closed by the caller with its foot).
fn pitch_link(x: &mut String, l: Link) {
    let _ = writeln!(x, r#"<body name="{}" pos="{}">"#, l.body, l.pos);
    inertial(x, l.inertia, 1.0, l.mirror_y);
    let [lo, hi] = l.range;
    let _ = writeln!(
        x,
        r#"<joint name="{}" class="leg" axis="0 1 0" range="{lo} {hi}"/>"#,
        l.joint
    );
    let _ = writeln!(
        x,
        r#"<geom class="link" type="capsule" size="{}" fromto="0 0 0 0 0 {}"/>"#,
        l.radius, -l.length
    );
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
            let _ = writeln!(
                x,
                r#"<actuatorfrc name="{}" actuator="{}"/>"#,
                n.sensor(&format!("tau_{leg}_{link}")),
                n.motor(leg, link)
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
    for leg in 0..4 {
        let _ = writeln!(
            x,
            r#"<touch name="{}" site="{}"/>"#,
            n.sensor(&format!("touch_{leg}")),
            n.foot_site(leg)
        );
    }
}
