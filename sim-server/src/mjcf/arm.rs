//! The PACC arm on a robot's trunk (paper Fig. 2, Table II), and where its hook starts.

use super::robot::start_base_height_m;
use super::v3;
use crate::names::Names;
use pacc_protocol::robot::ArmDescription;
use pacc_protocol::scenario::{ArmMount, RobotSpec, Scenario};
use std::fmt::Write;

pub(super) fn arm_xml(
    x: &mut String,
    n: Names,
    mount: ArmMount,
    arm: &ArmDescription,
    hook_mass: f64,
) {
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
    // Each link: (its start in its parent link, its joint's axis, capsule radius, its span).
    let links = [
        // First link: turns about AB (joint 1, yaw), spans B→C.
        (b, "0 0 1", 0.012, sub(c, b)),
        // Second link: joint 2 (pitch) at C, spans C→D.
        (sub(c, b), "0 1 0", 0.012, sub(d, c)),
        // Third link (the pendulum): joint 3 (pitch) at D, spans D→E, hook at E.
        (sub(d, c), "0 1 0", 0.01, sub(e, d)),
    ];
    for (j, (start, axis, radius, span)) in links.into_iter().enumerate() {
        let _ = writeln!(
            x,
            r#"<body name="{}" pos="{}">"#,
            n.arm_body(j + 1),
            v3(start)
        );
        joint(x, j, axis);
        let _ = writeln!(
            x,
            r#"<geom class="arm" type="capsule" size="{radius}" fromto="0 0 0 {}" mass="{}"/>"#,
            v3(span),
            arm.link_mass_kg[j + 1]
        );
    }
    let _ = writeln!(
        x,
        r#"<site name="{}" pos="{}" size="0.015" rgba="1 0 0 1"/>"#,
        n.hook(),
        v3(sub(e, d))
    );
    if hook_mass > 0.0 {
        let _ = writeln!(
            x,
            r#"<geom class="arm" type="sphere" size="0.01" pos="{}" mass="{hook_mass}"/>"#,
            v3(sub(e, d))
        );
    }
    let _ = writeln!(x, "</body></body></body></body>");
}

/// World position of robot `spec`'s hook in the model's reference configuration: the
/// protocol's start hook, with the trunk raised by the start clearance.
pub fn hook_world(s: &Scenario, spec: &RobotSpec) -> [f64; 3] {
    let [x, y, _] = s.start_hook_world(spec);
    let t = s.arm.tip_zero_in_trunk(spec.arm_mount == ArmMount::Back);
    [x, y, start_base_height_m(&s.robot) + t[2]]
}
