//! `[payload]`: what the robots carry, and whether its carriers can share it.

use super::{invalid, positive, ArmMount, RobotSpec, Scenario, ScenarioError};
use serde::{Deserialize, Serialize};

/// What the robots carry.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Payload {
    /// Nothing.
    #[default]
    None,
    /// A rigid bar hooked to the arm tips (ball joints at the hooks). With three or more robot
    /// carriers it is a rigid frame instead: a hub at the centroid of the (settled) hooks with
    /// one straight spoke to each hook, the mass split equally over the spokes, so the frame's
    /// centre of mass is the hub and each arm carries `mass_kg / N`.
    RigidBar {
        /// Bar (or frame) mass.
        mass_kg: f64,
        /// Bar length between hooks; the distance between the tips at start when absent. Two
        /// carriers only (a frame is always fitted to the hooks).
        #[serde(default)]
        length_m: Option<f64>,
    },
    /// A mass hanging from the tips on ropes, one rope per carrier.
    Rope {
        /// Payload mass.
        mass_kg: f64,
        /// Rope length from the payload to each tip.
        rope_length_m: f64,
    },
}

impl Scenario {
    /// The payload against its carriers (the robots and the human).
    pub(crate) fn validate_payload(&self) -> Result<(), ScenarioError> {
        let human = self.human_leads();
        let carriers = self.robots.len() + usize::from(human);
        match &self.payload {
            Payload::None => {}
            Payload::RigidBar { mass_kg, length_m } => {
                positive("payload.mass_kg", *mass_kg)?;
                if let Some(l) = length_m {
                    positive("payload.length_m", *l)?;
                }
                if carriers < 2 {
                    return Err(invalid(
                        "payload.kind",
                        "\"rigid_bar\" needs two carriers (robots or the human)",
                    ));
                }
                if carriers > 2 && length_m.is_some() {
                    return Err(invalid(
                        "payload.length_m",
                        format!(
                            "{} with {carriers} carriers (only a two-carrier bar has a length; \
                             a frame for three or more is fitted to the hooks: leave it out)",
                            length_m.unwrap_or_default()
                        ),
                    ));
                }
            }
            Payload::Rope {
                mass_kg,
                rope_length_m,
            } => {
                positive("payload.mass_kg", *mass_kg)?;
                positive("payload.rope_length_m", *rope_length_m)?;
                if carriers < 2 {
                    return Err(invalid(
                        "payload.kind",
                        "\"rope\" needs two carriers (robots or the human)",
                    ));
                }
            }
        }
        if human && self.payload != Payload::None && self.robots.len() != 1 {
            return Err(invalid(
                "robots",
                format!(
                    "{} robots with leader.kind = \"human\" (the human holds one end of the \
                     payload, exactly one robot the other)",
                    self.robots.len()
                ),
            ));
        }
        if human && self.payload == Payload::None {
            return Err(invalid(
                "payload.kind",
                "\"none\" but the human leads: the human leads through the payload",
            ));
        }
        Ok(())
    }

    /// Where robot `spec`'s hook is at the start (arm in its zero position, trunk at the home
    /// height): the approximate hook the payload is fitted to.
    pub fn start_hook_world(&self, spec: &RobotSpec) -> [f64; 3] {
        let t = self.arm.tip_zero_in_trunk(spec.arm_mount == ArmMount::Back);
        let (s, c) = spec.start.yaw_rad.sin_cos();
        [
            spec.start.x_m + c * t[0] - s * t[1],
            spec.start.y_m + s * t[0] + c * t[1],
            self.robot.home_base_height_m() + t[2],
        ]
    }

    /// A payload of three or more robots is a frame (or a rope knot) centred on the hooks'
    /// centroid, with one spoke to each hook. The layout must let every arm reach it: hooks
    /// apart, each arm pointing towards the centre (else the frame would run through the
    /// trunk and the arm would be pulled backwards), and not further than
    /// [`MAX_SPOKE_M`] from it.
    pub(crate) fn validate_team_layout(&self) -> Result<(), ScenarioError> {
        let hooks: Vec<[f64; 3]> = self
            .robots
            .iter()
            .map(|r| self.start_hook_world(r))
            .collect();
        let n = hooks.len() as f64;
        let hub = [0, 1, 2].map(|k| hooks.iter().map(|h| h[k]).sum::<f64>() / n);
        for (i, (r, h)) in self.robots.iter().zip(&hooks).enumerate() {
            for (j, o) in hooks[..i].iter().enumerate() {
                let d = (h[0] - o[0]).hypot(h[1] - o[1]);
                if d < MIN_HOOK_SPACING_M {
                    return Err(invalid(
                        format!("robots[{i}].start"),
                        format!(
                            "its hook starts {d:.2} m from robots[{j}]'s (the hooks of a shared \
                             payload must be at least {MIN_HOOK_SPACING_M} m apart)"
                        ),
                    ));
                }
            }
            let to_hub = [hub[0] - h[0], hub[1] - h[1]];
            let dist = to_hub[0].hypot(to_hub[1]);
            let heading = r.start.yaw_rad
                + if r.arm_mount == ArmMount::Back {
                    std::f64::consts::PI
                } else {
                    0.0
                };
            let along = to_hub[0] * heading.cos() + to_hub[1] * heading.sin();
            if along <= 0.05 * dist {
                let mount = match r.arm_mount {
                    ArmMount::Front => "front",
                    ArmMount::Back => "back",
                };
                return Err(invalid(
                    format!("robots[{i}].arm_mount"),
                    format!(
                        "\"{mount}\": the hook points away from the payload's centre at \
                         ({:.2}, {:.2}) m (each arm must point towards the shared payload)",
                        hub[0], hub[1]
                    ),
                ));
            }
            if dist > MAX_SPOKE_M {
                return Err(invalid(
                    format!("robots[{i}].start"),
                    format!(
                        "its hook starts {dist:.2} m from the payload's centre (at most \
                         {MAX_SPOKE_M} m for a shared frame)"
                    ),
                ));
            }
        }
        Ok(())
    }
}

/// Smallest horizontal distance between two hooks of a payload shared by three or more robots.
pub const MIN_HOOK_SPACING_M: f64 = 0.3;
/// Largest horizontal distance from a hook to the centre of a payload shared by three or more
/// robots (the length of the frame's spoke).
pub const MAX_SPOKE_M: f64 = 3.0;
