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

fn robot_xml(
    x: &mut String,
    spec: &RobotSpec,
    r: &RobotDescription,
    arm: &ArmDescription,
    hook_mass: f64,
) {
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
    arm_xml(x, n, spec.arm_mount, arm, hook_mass);
    let _ = writeln!(x, "</body>");
}

fn arm_xml(x: &mut String, n: Names, mount: ArmMount, arm: &ArmDescription, hook_mass: f64) {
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
    if hook_mass > 0.0 {
        let _ = writeln!(
            x,
            r#"<geom class="arm" type="sphere" size="0.01" pos="{}" mass="{hook_mass}"/>"#,
            v3(sub(e, d))
        );
    }
    let _ = writeln!(x, "</body></body></body></body>");
}

/// One end of the payload: a robot's hook or the simulated human's hand.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Carrier {
    /// Robot (scenario id).
    Robot(u16),
    /// The simulated human.
    Human,
}

/// Name of the human's hand (a mocap body) and of the payload body.
pub const HUMAN_HAND: &str = "human_hand";
/// Payload body.
pub const PAYLOAD: &str = "payload";
/// Equality constraint (hook) of carrier `i`.
pub fn hook_eq_name(i: usize) -> String {
    format!("hook{i}")
}
/// Rope tendon of carrier `i`.
pub fn rope_name(i: usize) -> String {
    format!("rope{i}")
}

/// Stair geometry (paper Fig. 4): pallets 55 cm deep, 16 cm bottom, 13 cm top.
pub const PALLET_DEPTH_M: f64 = 0.55;
/// Bottom pallet height.
pub const PALLET_LOW_M: f64 = 0.16;
/// Top pallet height (stacked on a bottom pallet).
pub const PALLET_TOP_M: f64 = 0.13;
/// Stair width.
pub const PALLET_WIDTH_M: f64 = 1.2;
/// The circuit: stairs on lane y = 0 from x = 1.5, the turn at x ≈ 5, rocks on lane y = −2.
pub const CIRCUIT_STAIRS_X_M: f64 = 1.5;
/// The return lane.
pub const CIRCUIT_LANE_B_Y_M: f64 = -2.0;
/// Rock field on the return lane: x range.
pub const CIRCUIT_ROCKS_X_M: [f64; 2] = [0.5, 3.5];
/// Rock height on the circuit.
pub const CIRCUIT_ROCK_HEIGHT_M: f64 = 0.05;

/// The carriers of the payload: every robot in scenario order, the human first when it leads
/// (validation allows the human with exactly one robot). Two carriers share a bar (or two
/// ropes); three or more robots share a frame (or one rope each).
pub fn carriers(s: &Scenario) -> Result<Vec<Carrier>, WorldError> {
    if s.payload == Payload::None {
        return Ok(Vec::new());
    }
    let mut c: Vec<Carrier> = s.robots.iter().map(|r| Carrier::Robot(r.id)).collect();
    let human = s.leader.kind == pacc_protocol::scenario::LeaderKind::Human;
    if human {
        c.insert(0, Carrier::Human);
    }
    if c.len() < 2 || (human && c.len() != 2) {
        return Err(WorldError::Unsupported(format!(
            "a payload carried by {} carriers{}",
            c.len(),
            if human { " with the human" } else { "" }
        )));
    }
    Ok(c)
}

/// World position of robot `spec`'s hook in the model's reference configuration.
pub fn hook_world(spec: &RobotSpec, r: &RobotDescription, arm: &ArmDescription) -> [f64; 3] {
    let t = arm.tip_zero_in_trunk(spec.arm_mount == ArmMount::Back);
    let (s, c) = spec.start.yaw_rad.sin_cos();
    let z0 = r.home_base_height_m() + START_CLEARANCE_M;
    [
        spec.start.x_m + c * t[0] - s * t[1],
        spec.start.y_m + s * t[0] + c * t[1],
        z0 + t[2],
    ]
}

/// Where the human's hand starts, `length` beyond the robot's hook along its arm direction, and
/// the human's heading.
pub fn human_hand_start(s: &Scenario, length: f64, fit: Option<&Fit>) -> ([f64; 3], f64) {
    let spec = &s.robots[0];
    let h = fit
        .and_then(|f| f.hooks.get(&spec.id).copied())
        .unwrap_or_else(|| hook_world(spec, &s.robot, &s.arm));
    let dir = spec.start.yaw_rad
        + if spec.arm_mount == ArmMount::Back {
            std::f64::consts::PI
        } else {
            0.0
        };
    // The human faces away from the robot: it leads, walking where the arm points.
    (
        [h[0] + length * dir.cos(), h[1] + length * dir.sin(), h[2]],
        dir,
    )
}

fn carrier_point(s: &Scenario, c: Carrier, length: f64, fit: Option<&Fit>) -> [f64; 3] {
    match c {
        Carrier::Robot(id) => fit
            .and_then(|f| f.hooks.get(&id).copied())
            .unwrap_or_else(|| {
                let spec = s.robot_spec(id).expect("carrier robot in scenario");
                hook_world(spec, &s.robot, &s.arm)
            }),
        Carrier::Human => human_hand_start(s, length, fit).0,
    }
}

fn payload_xml(
    x: &mut String,
    s: &Scenario,
    carriers: &[Carrier],
    fit: Option<&Fit>,
) -> Option<String> {
    if carriers.is_empty() {
        return None;
    }
    let default_len = match s.payload {
        Payload::RigidBar {
            length_m: Some(l), ..
        } => l,
        _ => 1.0,
    };
    if carriers.contains(&Carrier::Human) {
        let (p, yaw) = human_hand_start(s, default_len, fit);
        let _ = writeln!(
            x,
            r#"<body name="{HUMAN_HAND}" mocap="true" pos="{}" quat="{} 0 0 {}"><geom type="sphere" size="0.04" contype="0" conaffinity="0" rgba="0.9 0.7 0.6 1"/><site name="{HUMAN_HAND}_site" size="0.01"/></body>"#,
            v3(p),
            (yaw / 2.0).cos(),
            (yaw / 2.0).sin()
        );
    }
    if carriers.len() > 2 {
        return team_payload_xml(x, s, carriers, fit);
    }
    let a = carrier_point(s, carriers[0], default_len, fit);
    let b = carrier_point(s, carriers[1], default_len, fit);
    let mut eq = String::from(
        "<equality>
",
    );
    let mut tendons = String::new();
    match &s.payload {
        Payload::None => return None,
        Payload::RigidBar { mass_kg, .. } => {
            let mid = [
                (a[0] + b[0]) / 2.0,
                (a[1] + b[1]) / 2.0,
                (a[2] + b[2]) / 2.0,
            ];
            let ra = [a[0] - mid[0], a[1] - mid[1], a[2] - mid[2]];
            let rb = [b[0] - mid[0], b[1] - mid[1], b[2] - mid[2]];
            let _ = writeln!(
                x,
                r#"<body name="{PAYLOAD}" pos="{}"><freejoint name="payload_root"/><geom name="payload_geom" type="capsule" size="0.02" fromto="{} {}" mass="{mass_kg}" contype="1" conaffinity="0" rgba="0.55 0.35 0.2 1"/><site name="payload_end0" pos="{}" size="0.01"/><site name="payload_end1" pos="{}" size="0.01"/></body>"#,
                v3(mid),
                v3(ra),
                v3(rb),
                v3(ra),
                v3(rb)
            );
            for (i, c) in carriers.iter().enumerate() {
                match c {
                    Carrier::Robot(id) => {
                        let n = Names::new(RobotId(*id));
                        let _ = writeln!(
                            eq,
                            r#"<connect name="{}" site1="{}" site2="payload_end{i}"/>"#,
                            hook_eq_name(i),
                            n.hook()
                        );
                    }
                    Carrier::Human => {
                        // Compliant grip: a soft, critically damped ball joint at the hand.
                        let _ = writeln!(
                            eq,
                            r#"<connect name="{}" site1="{HUMAN_HAND}_site" site2="payload_end{i}" solref="0.05 1"/>"#,
                            hook_eq_name(i)
                        );
                    }
                }
            }
        }
        Payload::Rope {
            mass_kg,
            rope_length_m,
        } => {
            let half = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2))
                .sqrt()
                / 2.0;
            let sag = (rope_length_m.powi(2) - half.powi(2)).max(0.0).sqrt() * 0.95;
            let mid = [
                (a[0] + b[0]) / 2.0,
                (a[1] + b[1]) / 2.0,
                (a[2] + b[2]) / 2.0 - sag,
            ];
            let _ = writeln!(
                x,
                r#"<body name="{PAYLOAD}" pos="{}"><freejoint name="payload_root"/><geom name="payload_geom" type="box" size="0.06 0.06 0.04" mass="{mass_kg}" contype="1" conaffinity="0" rgba="0.55 0.35 0.2 1"/><site name="payload_top" pos="0 0 0.04" size="0.01"/></body>"#,
                v3(mid)
            );
            tendons.push_str(
                "<tendon>
",
            );
            for (i, c) in carriers.iter().enumerate() {
                let site = match c {
                    Carrier::Robot(id) => Names::new(RobotId(*id)).hook(),
                    Carrier::Human => format!("{HUMAN_HAND}_site"),
                };
                let _ = writeln!(
                    tendons,
                    r#"<spatial name="{}" limited="true" range="0 {rope_length_m}" width="0.004" rgba="0.8 0.8 0.7 1"><site site="{site}"/><site site="payload_top"/></spatial>"#,
                    rope_name(i)
                );
            }
            tendons.push_str(
                "</tendon>
",
            );
        }
    }
    eq.push_str(
        "</equality>
",
    );
    if eq
        == "<equality>
</equality>
"
    {
        eq.clear();
    }
    Some(format!("{eq}{tendons}"))
}

/// Radius of the payload frame's spokes.
pub const FRAME_SPOKE_RADIUS_M: f64 = 0.02;

/// Name of spoke `i` (hub → carrier `i`'s hook) of a frame shared by three or more robots.
pub fn spoke_name(i: usize) -> String {
    format!("payload_spoke{i}")
}

/// The payload of three or more robot carriers. Rigid: one body, a hub at the centroid of the
/// (settled) hooks with a capsule spoke of `mass / N` to each hook, so that its centre of mass
/// is the hub and, the hooks being at about one height, each arm carries an equal share; a ball
/// joint (`connect` equality) at every hook. Rope: the box hangs below the hooks' centroid on
/// one rope per hook.
fn team_payload_xml(
    x: &mut String,
    s: &Scenario,
    carriers: &[Carrier],
    fit: Option<&Fit>,
) -> Option<String> {
    let points: Vec<[f64; 3]> = carriers
        .iter()
        .map(|c| carrier_point(s, *c, 1.0, fit))
        .collect();
    let n = points.len() as f64;
    let hub = [0, 1, 2].map(|k| points.iter().map(|p| p[k]).sum::<f64>() / n);
    let site_of = |c: &Carrier| match c {
        Carrier::Robot(id) => Names::new(RobotId(*id)).hook(),
        Carrier::Human => format!("{HUMAN_HAND}_site"),
    };
    let mut out = String::new();
    match &s.payload {
        Payload::None => return None,
        Payload::RigidBar { mass_kg, .. } => {
            let share = mass_kg / n;
            let _ = write!(
                x,
                r#"<body name="{PAYLOAD}" pos="{}"><freejoint name="payload_root"/>"#,
                v3(hub)
            );
            for (i, p) in points.iter().enumerate() {
                let r = [p[0] - hub[0], p[1] - hub[1], p[2] - hub[2]];
                let _ = write!(
                    x,
                    r#"<geom name="{}" type="capsule" size="{FRAME_SPOKE_RADIUS_M}" fromto="0 0 0 {}" mass="{share}" contype="1" conaffinity="0" rgba="0.55 0.35 0.2 1"/><site name="payload_end{i}" pos="{}" size="0.01"/>"#,
                    spoke_name(i),
                    v3(r),
                    v3(r)
                );
            }
            let _ = writeln!(x, "</body>");
            out.push_str("<equality>\n");
            for (i, c) in carriers.iter().enumerate() {
                let _ = writeln!(
                    out,
                    r#"<connect name="{}" site1="{}" site2="payload_end{i}"/>"#,
                    hook_eq_name(i),
                    site_of(c)
                );
            }
            out.push_str("</equality>\n");
        }
        Payload::Rope {
            mass_kg,
            rope_length_m,
        } => {
            // Hang the box where every rope is just short of taut; ropes shorter than a hook's
            // reach start taut and pull the arms inwards (as the two-carrier rope does).
            let reach = points
                .iter()
                .map(|p| (p[0] - hub[0]).hypot(p[1] - hub[1]))
                .fold(0.0, f64::max);
            let sag = (rope_length_m.powi(2) - reach.powi(2)).max(0.0).sqrt() * 0.95;
            let low = points.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
            let mid = [hub[0], hub[1], low.min(hub[2]) - sag];
            let _ = writeln!(
                x,
                r#"<body name="{PAYLOAD}" pos="{}"><freejoint name="payload_root"/><geom name="payload_geom" type="box" size="0.06 0.06 0.04" mass="{mass_kg}" contype="1" conaffinity="0" rgba="0.55 0.35 0.2 1"/><site name="payload_top" pos="0 0 0.04" size="0.01"/></body>"#,
                v3(mid)
            );
            out.push_str("<tendon>\n");
            for (i, c) in carriers.iter().enumerate() {
                let _ = writeln!(
                    out,
                    r#"<spatial name="{}" limited="true" range="0 {rope_length_m}" width="0.004" rgba="0.8 0.8 0.7 1"><site site="{}"/><site site="payload_top"/></spatial>"#,
                    rope_name(i),
                    site_of(c)
                );
            }
            out.push_str("</tendon>\n");
        }
    }
    Some(out)
}

/// Deterministic pseudo-random numbers for the rock field (xorshift64*).
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn stairs_xml(x: &mut String, x0: f64, y: f64) {
    let w = PALLET_WIDTH_M / 2.0;
    let d = PALLET_DEPTH_M / 2.0;
    let steps = [
        (x0 + d, PALLET_LOW_M),
        (x0 + 3.0 * d, PALLET_LOW_M + PALLET_TOP_M),
        (x0 + 5.0 * d, PALLET_LOW_M),
    ];
    for (i, (cx, h)) in steps.iter().enumerate() {
        let _ = writeln!(
            x,
            r#"<geom name="pallet{i}" type="box" pos="{cx} {y} {}" size="{d} {w} {}" contype="1" conaffinity="1" rgba="0.7 0.55 0.35 1"/>"#,
            h / 2.0,
            h / 2.0
        );
    }
}

fn rocks_xml(x: &mut String, seed: u64, x_range: [f64; 2], y: f64, max_h: f64) {
    let mut rng = Rng(seed.wrapping_mul(0x9e37_79b9_7f4a_7c15) | 1);
    let n = ((x_range[1] - x_range[0]) * 12.0) as usize;
    for i in 0..n {
        let cx = x_range[0] + rng.next() * (x_range[1] - x_range[0]);
        let cy = y + (rng.next() - 0.5) * 1.0;
        let h = max_h * (0.3 + 0.7 * rng.next());
        let (sx, sy) = (0.04 + 0.08 * rng.next(), 0.04 + 0.08 * rng.next());
        let yaw = rng.next() * std::f64::consts::PI;
        let _ = writeln!(
            x,
            r#"<geom name="rock{i}" type="box" pos="{cx} {cy} {}" size="{sx} {sy} {}" euler="0 0 {yaw}" contype="1" conaffinity="1" rgba="0.5 0.5 0.48 1"/>"#,
            h / 2.0,
            h / 2.0
        );
    }
}

fn terrain_xml(x: &mut String, s: &Scenario) {
    match &s.terrain {
        Terrain::Flat => {}
        Terrain::Stairs { start_x_m } => stairs_xml(x, *start_x_m, 0.0),
        Terrain::Rocks {
            start_x_m,
            length_m,
            max_height_m,
        } => rocks_xml(
            x,
            s.seed,
            [*start_x_m, start_x_m + length_m],
            0.0,
            *max_height_m,
        ),
        Terrain::Circuit => {
            stairs_xml(x, CIRCUIT_STAIRS_X_M, 0.0);
            rocks_xml(
                x,
                s.seed,
                CIRCUIT_ROCKS_X_M,
                CIRCUIT_LANE_B_Y_M,
                CIRCUIT_ROCK_HEIGHT_M,
            );
        }
    }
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
        let xml = world_xml(&scenario(""), None).unwrap();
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
    fn payloads_hook_to_the_carriers() {
        let bar = world_xml(
            &scenario("[payload]\nkind = \"rigid_bar\"\nmass_kg = 7.0\n"),
            None,
        )
        .unwrap();
        assert!(
            bar.contains(r#"<connect name="hook0" site1="r0_hook" site2="payload_end0"/>"#),
            "{bar}"
        );
        assert!(bar.contains(r#"site1="r3_hook" site2="payload_end1""#));
        assert!(bar.contains(r#"mass="7""#));
        let rope = world_xml(
            &scenario("[payload]\nkind = \"rope\"\nmass_kg = 2.0\nrope_length_m = 0.3\n"),
            None,
        )
        .unwrap();
        assert_eq!(rope.matches("<spatial").count(), 2);
        assert!(rope.contains(r#"range="0 0.3""#));
    }

    fn team(payload: &str) -> Scenario {
        Scenario::from_toml(&format!(
            "name = \"t\"\nduration_s = 1.0\n[[robots]]\nid = 0\nrole = \"leader\"\narm_mount = \"back\"\n[[robots]]\nid = 1\nrole = \"follower\"\nstart = {{ x_m = -2.0, y_m = 0.5 }}\n[[robots]]\nid = 2\nrole = \"follower\"\nstart = {{ x_m = -2.0, y_m = -0.5 }}\n[payload]\n{payload}\n"
        ))
        .unwrap()
    }

    #[test]
    fn three_robots_share_one_frame_centred_on_the_hooks() {
        let s = team("kind = \"rigid_bar\"\nmass_kg = 10.5");
        assert_eq!(carriers(&s).unwrap().len(), 3);
        let xml = world_xml(&s, None).unwrap();
        for (i, id) in [0, 1, 2].iter().enumerate() {
            assert!(
                xml.contains(&format!(
                    r#"<connect name="hook{i}" site1="r{id}_hook" site2="payload_end{i}"/>"#
                )),
                "{xml}"
            );
            assert!(xml.contains(&format!(r#"name="payload_spoke{i}""#)));
        }
        assert_eq!(xml.matches(r#"mass="3.5""#).count(), 3, "equal shares");
        assert_eq!(
            xml.matches("<body name=\"payload\"").count(),
            1,
            "one payload"
        );
        // The hub is the centroid of the three hooks: the spoke vectors sum to zero.
        let hooks: Vec<[f64; 3]> = s
            .robots
            .iter()
            .map(|r| hook_world(r, &s.robot, &s.arm))
            .collect();
        let hub = [0, 1, 2].map(|k| hooks.iter().map(|h| h[k]).sum::<f64>() / 3.0);
        assert!(xml.contains(&format!(r#"<body name="payload" pos="{}">"#, v3(hub))));
        // The settling world hangs the same share on each hook and has no payload body.
        let settle = settling_xml(&s).unwrap();
        assert_eq!(settle.matches(r#"mass="3.5""#).count(), 3);
        assert!(!settle.contains("payload_root"));
        // Ropes: one per robot.
        let rope = world_xml(
            &team("kind = \"rope\"\nmass_kg = 3.0\nrope_length_m = 1.0"),
            None,
        )
        .unwrap();
        assert_eq!(rope.matches("<spatial").count(), 3);
    }

    #[test]
    fn terrain_is_built_and_rocks_are_seeded() {
        let a = world_xml(&scenario("[terrain]\nkind = \"circuit\"\n"), None);
        let a = a.unwrap();
        assert_eq!(a.matches("pallet").count(), 3);
        assert!(a.matches("<geom name=\"rock").count() > 20);
        let b = world_xml(&scenario("[terrain]\nkind = \"circuit\"\n"), None).unwrap();
        assert_eq!(a, b, "same seed, same rocks");
    }
}
