//! The payload hung on its carriers' hooks: a rigid bar or a rope between two carriers, a
//! frame (or one rope each) for three or more robots, and the simulated human's hand.

use super::arm::hook_world;
use super::{v3, Fit, WorldError};
use crate::names::Names;
use pacc_protocol::circuit::{self, pallet_height_at, Pallet};
use pacc_protocol::scenario::{ArmMount, Payload, Scenario};
use pacc_protocol::RobotId;
use std::fmt::Write;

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

/// The human's stride: over a step its hand rises with the mean pallet height within half a
/// stride of it along its heading, a ramp rather than a jump.
const HALF_STRIDE_M: f64 = 0.25;

/// The ground under a human at (`x`, `y`) heading `yaw`: the pallets' height averaged over
/// its stride.
pub fn stride_ground(pallets: &[Pallet], x: f64, y: f64, yaw: f64) -> f64 {
    const N: usize = 13;
    let (s, c) = yaw.sin_cos();
    (0..N)
        .map(|i| {
            let d = HALF_STRIDE_M * (2.0 * i as f64 / (N - 1) as f64 - 1.0);
            pallet_height_at(pallets, x + d * c, y + d * s)
        })
        .sum::<f64>()
        / N as f64
}

/// Where the human's hand starts, `length` beyond the robot's hook along its arm direction, and
/// the human's heading.
pub fn human_hand_start(s: &Scenario, length: f64, fit: Option<&Fit>) -> ([f64; 3], f64) {
    let spec = &s.robots[0];
    let h = fit
        .and_then(|f| f.hooks.get(&spec.id).copied())
        .unwrap_or_else(|| hook_world(s, spec));
    let dir = spec.start.yaw_rad
        + if spec.arm_mount == ArmMount::Back {
            std::f64::consts::PI
        } else {
            0.0
        };
    // The human faces away from the robot: it leads, walking where the arm points.
    let x = h[0] + length * dir.cos();
    let y = h[1] + length * dir.sin();
    let z = s.leader.hand_height_m.map_or(h[2], |z| {
        z + stride_ground(&circuit::layout(s).pallets, x, y, dir)
    });
    ([x, y, z], dir)
}

fn carrier_point(s: &Scenario, c: Carrier, length: f64, fit: Option<&Fit>) -> [f64; 3] {
    match c {
        Carrier::Robot(id) => fit
            .and_then(|f| f.hooks.get(&id).copied())
            .unwrap_or_else(|| {
                let spec = s.robot_spec(id).expect("carrier robot in scenario");
                hook_world(s, spec)
            }),
        Carrier::Human => human_hand_start(s, length, fit).0,
    }
}

pub(super) fn payload_xml(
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
