//! `[leader]`: who leads (a robot or the simulated human) and the script it follows.

use super::{invalid, positive, RobotSpec, Role, Scenario, ScenarioError};
use serde::{Deserialize, Serialize};

/// Who leads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeaderKind {
    /// A leader robot driven by the operator.
    #[default]
    Robot,
    /// A simulated human holding the payload's other end.
    Human,
}

/// Where the leader's commands come from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LeaderInput {
    /// The scenario's segments or waypoints.
    #[default]
    Script,
    /// The terminal (keys for forward/back/turn/stop).
    Teleop,
}

/// A constant velocity command held for a while.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VelocitySegment {
    /// How long it holds.
    pub duration_s: f64,
    /// Forward velocity.
    #[serde(default)]
    pub vx_m_s: f64,
    /// Lateral velocity.
    #[serde(default)]
    pub vy_m_s: f64,
    /// Heading rate.
    #[serde(default)]
    pub yaw_rate_rad_s: f64,
}

/// A point to reach (the leader turns towards it, then walks to it).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Waypoint {
    /// x in the world.
    pub x_m: f64,
    /// y in the world.
    pub y_m: f64,
}

/// Where the simulated human may hold its hand (m above the ground under it).
const HAND_HEIGHT_RANGE_M: (f64, f64) = (0.1, 1.5);

/// The leader section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LeaderSpec {
    /// Robot or human.
    pub kind: LeaderKind,
    /// The leader robot's id (kind = "robot").
    pub robot: Option<u16>,
    /// Script or teleop.
    pub input: LeaderInput,
    /// Velocity segments, played in order from t = 0 (zero velocity after the last).
    pub segments: Vec<VelocitySegment>,
    /// Waypoints (instead of segments). A robot leader follows them closed loop on its own
    /// agent's telemetry (pose), the simulated human open loop (its motion is exact).
    pub waypoints: Vec<Waypoint>,
    /// Walking speed towards waypoints.
    pub waypoint_speed_m_s: f64,
    /// Turning rate towards waypoints (the largest commanded).
    pub waypoint_yaw_rate_rad_s: f64,
    /// A waypoint counts as reached within this distance (or once passed along its leg).
    pub waypoint_tolerance_m: f64,
    /// Closed loop: the robot steers to the point this far ahead along the current leg.
    pub waypoint_lookahead_m: f64,
    /// Start of the script (time to settle first).
    pub start_delay_s: f64,
    /// The simulated human's hand height above the ground it stands on (default: the robot's
    /// hook at the start, a level payload). Walking up the stairs the hand rises with the
    /// pallets under the human.
    pub hand_height_m: Option<f64>,
}

impl Default for LeaderSpec {
    fn default() -> Self {
        Self {
            kind: LeaderKind::Robot,
            robot: None,
            input: LeaderInput::Script,
            segments: Vec::new(),
            waypoints: Vec::new(),
            waypoint_speed_m_s: 0.2,
            waypoint_yaw_rate_rad_s: 0.3,
            waypoint_tolerance_m: 0.2,
            waypoint_lookahead_m: 1.0,
            start_delay_s: 0.0,
            hand_height_m: None,
        }
    }
}

impl Scenario {
    /// Whether the simulated human leads (it is then one of the payload's carriers).
    pub(crate) fn human_leads(&self) -> bool {
        self.leader.kind == LeaderKind::Human
    }

    /// The leader section against the robots' roles, then its script.
    pub(crate) fn validate_leader(&self) -> Result<(), ScenarioError> {
        let leaders: Vec<&RobotSpec> = self
            .robots
            .iter()
            .filter(|r| r.role == Role::Leader)
            .collect();
        match self.leader.kind {
            LeaderKind::Robot => {
                if leaders.is_empty() {
                    return Err(invalid(
                        "robots[].role",
                        "no robot with role \"leader\" (at least one when leader.kind = \"robot\")",
                    ));
                }
                if let Some(id) = self.leader.robot {
                    if !leaders.iter().any(|l| l.id == id) {
                        return Err(invalid(
                            "leader.robot",
                            format!("{id} (not a robot with role \"leader\")"),
                        ));
                    }
                }
            }
            LeaderKind::Human => {
                if !leaders.is_empty() {
                    return Err(invalid(
                        "robots[].role",
                        "a robot has role \"leader\" but leader.kind = \"human\" (the human leads)",
                    ));
                }
                if let Some(id) = self.leader.robot {
                    return Err(invalid(
                        "leader.robot",
                        format!("{id} (must be absent when the human leads)"),
                    ));
                }
                if let Some(h) = self.leader.hand_height_m {
                    if !(HAND_HEIGHT_RANGE_M.0..=HAND_HEIGHT_RANGE_M.1).contains(&h) {
                        return Err(invalid(
                            "leader.hand_height_m",
                            format!(
                                "{h} (a hand between {} and {} m above the ground)",
                                HAND_HEIGHT_RANGE_M.0, HAND_HEIGHT_RANGE_M.1
                            ),
                        ));
                    }
                }
            }
        }
        if self.leader.kind == LeaderKind::Robot && self.leader.hand_height_m.is_some() {
            return Err(invalid(
                "leader.hand_height_m",
                "given with leader.kind = \"robot\" (only the simulated human has a hand)",
            ));
        }
        for (i, s) in self.leader.segments.iter().enumerate() {
            positive(&format!("leader.segments[{i}].duration_s"), s.duration_s)?;
            for (name, v, lim) in [
                ("vx_m_s", s.vx_m_s, 1.0),
                ("vy_m_s", s.vy_m_s, 0.5),
                ("yaw_rate_rad_s", s.yaw_rate_rad_s, 1.5),
            ] {
                if !(v.is_finite() && v.abs() <= lim) {
                    return Err(invalid(
                        format!("leader.segments[{i}].{name}"),
                        format!("{v} (|value| <= {lim})"),
                    ));
                }
            }
        }
        if !self.leader.segments.is_empty() && !self.leader.waypoints.is_empty() {
            return Err(invalid(
                "leader.waypoints",
                "given together with leader.segments (use one)",
            ));
        }
        for (i, w) in self.leader.waypoints.iter().enumerate() {
            if !(w.x_m.is_finite() && w.y_m.is_finite()) {
                return Err(invalid(
                    format!("leader.waypoints[{i}]"),
                    "non-finite coordinate",
                ));
            }
        }
        positive("leader.waypoint_speed_m_s", self.leader.waypoint_speed_m_s)?;
        positive(
            "leader.waypoint_yaw_rate_rad_s",
            self.leader.waypoint_yaw_rate_rad_s,
        )?;
        positive(
            "leader.waypoint_tolerance_m",
            self.leader.waypoint_tolerance_m,
        )?;
        positive(
            "leader.waypoint_lookahead_m",
            self.leader.waypoint_lookahead_m,
        )?;
        if !(self.leader.start_delay_s.is_finite() && self.leader.start_delay_s >= 0.0) {
            return Err(invalid(
                "leader.start_delay_s",
                format!("{} (must be >= 0)", self.leader.start_delay_s),
            ));
        }
        Ok(())
    }
}
