//! The scenario file (TOML): what world to build, which robots with which roles, what the leader
//! does, and how to step. Every process of a run reads the same file.
//!
//! Parsing refuses unknown fields and wrong types (the message gives the line and the key);
//! [`Scenario::validate`] then checks the values and names the field that is wrong, e.g.
//! `robots[1].id: 0 (duplicate of robots[0].id)`. `[controller.walk] preset = "…"` applies a
//! named bundle of walk settings ([`WalkPreset`](crate::controller::WalkPreset)) under the
//! file's own values.
//!
//! One module per section: [`leader`](LeaderSpec), [`payload`](Payload),
//! [`terrain`](Terrain), [`sensors`](SensorSpec), the checks of the whole in `validate.rs`, the error in `error.rs`;
//! the `[controller]` section is [`crate::controller`].
//!
//! ```toml
//! name = "stand"
//! duration_s = 10.0
//! step_mode = "lockstep"        # or "real_time"
//! physics_dt_s = 0.001
//! control_dt_s = 0.002
//! seed = 1
//!
//! [[robots]]
//! id = 0
//! role = "leader"
//! start = { x_m = 0.0, y_m = 0.0, yaw_rad = 0.0 }
//!
//! [payload]
//! kind = "none"                 # "rigid_bar" | "rope" (two or more carriers)
//!
//! [terrain]
//! kind = "flat"                 # "stairs" | "rocks" | "circuit"
//!
//! [leader]
//! kind = "robot"                # or "human"
//! robot = 0
//! [[leader.segments]]
//! duration_s = 5.0
//! vx_m_s = 0.2
//! ```

mod error;
mod leader;
mod payload;
mod sensors;
mod terrain;
#[cfg(test)]
mod tests;
mod validate;

pub use crate::controller::{ControllerKind, ControllerSpec, GuidanceSpec, MpcKind};
pub use error::ScenarioError;
pub(crate) use error::{finite, invalid, non_negative, positive};
pub use leader::{LeaderInput, LeaderKind, LeaderSpec, VelocitySegment, Waypoint};
pub use payload::{Payload, MAX_SPOKE_M, MIN_HOOK_SPACING_M};
pub use sensors::{EncoderNoise, FootNoise, ImuNoise, SensorModel, SensorSpec};
pub use terrain::Terrain;

use crate::controller::apply_walk_preset;
use crate::robot::{ArmDescription, RobotDescription};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// How the sim-server advances time.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepMode {
    /// Wait for every live agent's command for tick k before stepping (deterministic).
    #[default]
    Lockstep,
    /// Step on the wall clock with the latest command of each robot.
    RealTime,
}

/// A robot's role in the carrying task.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Role {
    /// Follows the operator's velocity commands.
    Leader,
    /// Guided by its own arm only.
    Follower,
}

/// Where the arm is mounted on the trunk.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ArmMount {
    /// Front of the trunk, hook forward.
    #[default]
    Front,
    /// Back of the trunk, hook backward.
    Back,
}

/// A planar start pose; the trunk height is set from the home pose.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose2 {
    /// x in the world.
    #[serde(default)]
    pub x_m: f64,
    /// y in the world.
    #[serde(default)]
    pub y_m: f64,
    /// Heading.
    #[serde(default)]
    pub yaw_rad: f64,
}

/// One robot of the scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// Its id (unique).
    pub id: u16,
    /// Leader or follower.
    pub role: Role,
    /// Start pose.
    #[serde(default)]
    pub start: Pose2,
    /// Arm mounting.
    #[serde(default)]
    pub arm_mount: ArmMount,
}

fn default_physics_dt() -> f64 {
    0.001
}
fn default_control_dt() -> f64 {
    0.002
}
fn default_lockstep_timeout() -> f64 {
    2.0
}
fn default_startup_timeout() -> f64 {
    60.0
}
fn default_stale_command() -> f64 {
    0.05
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Name (also the default world name).
    pub name: String,
    /// Free text.
    #[serde(default)]
    pub description: String,
    /// Simulated duration.
    pub duration_s: f64,
    /// Lockstep or real-time.
    #[serde(default)]
    pub step_mode: StepMode,
    /// Physics step.
    #[serde(default = "default_physics_dt")]
    pub physics_dt_s: f64,
    /// Control tick (a multiple of the physics step).
    #[serde(default = "default_control_dt")]
    pub control_dt_s: f64,
    /// Seed of everything random in the world.
    #[serde(default)]
    pub seed: u64,
    /// Lockstep: wall time to wait for a tick's commands before counting a missed tick.
    #[serde(default = "default_lockstep_timeout")]
    pub lockstep_timeout_s: f64,
    /// Wall time to wait for every agent (and the leader) to come up.
    #[serde(default = "default_startup_timeout")]
    pub startup_timeout_s: f64,
    /// Real-time: a command older than this (wall time) makes the robot damp.
    #[serde(default = "default_stale_command")]
    pub stale_command_s: f64,
    /// The robots.
    pub robots: Vec<RobotSpec>,
    /// What they carry.
    #[serde(default)]
    pub payload: Payload,
    /// The ground.
    #[serde(default)]
    pub terrain: Terrain,
    /// The robots' sensor errors.
    #[serde(default)]
    pub sensors: SensorSpec,
    /// Who leads and how.
    #[serde(default)]
    pub leader: LeaderSpec,
    /// The agents' controller.
    #[serde(default)]
    pub controller: ControllerSpec,
    /// The robot model (defaults: Aliengo-class).
    #[serde(default)]
    pub robot: RobotDescription,
    /// The arm model (defaults: PACC, Tables I and II).
    #[serde(default)]
    pub arm: ArmDescription,
}

impl Scenario {
    /// Reads, parses and validates a scenario file.
    pub fn from_path(path: impl AsRef<Path>) -> Result<Self, ScenarioError> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|error| ScenarioError::Io {
            path: path.display().to_string(),
            error,
        })?;
        Self::from_toml(&text)
    }

    /// Parses and validates scenario text. Without a walk preset the text is parsed as it is
    /// (errors give the line); with one, the document with the preset's settings merged under
    /// the file's `[controller.walk]`.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let mut doc: toml::Table = toml::from_str(text)?;
        let s: Scenario = if apply_walk_preset(&mut doc)? {
            Scenario::deserialize(doc)?
        } else {
            toml::from_str(text)?
        };
        s.validate()?;
        Ok(s)
    }

    /// The world name of a run: `name_override` if given, else the scenario's name.
    pub fn world_name(
        &self,
        name_override: Option<&str>,
    ) -> Result<crate::ids::WorldName, crate::ids::IdError> {
        crate::ids::WorldName::new(name_override.unwrap_or(&self.name))
    }

    /// Physics steps per control tick.
    pub fn physics_steps_per_tick(&self) -> u64 {
        (self.control_dt_s / self.physics_dt_s).round() as u64
    }

    /// Control ticks in the run.
    pub fn total_ticks(&self) -> u64 {
        (self.duration_s / self.control_dt_s).round() as u64
    }

    /// The robot spec of `id`.
    pub fn robot_spec(&self, id: u16) -> Option<&RobotSpec> {
        self.robots.iter().find(|r| r.id == id)
    }

    /// The robots that follow the operator's velocity commands.
    pub fn leader_robots(&self) -> Vec<u16> {
        match self.leader.kind {
            LeaderKind::Robot => self
                .robots
                .iter()
                .filter(|r| r.role == Role::Leader)
                .map(|r| r.id)
                .collect(),
            LeaderKind::Human => Vec::new(),
        }
    }

    /// The id of the (first) leader robot, if a robot leads.
    pub fn leader_robot(&self) -> Option<u16> {
        match self.leader.kind {
            LeaderKind::Robot => self.leader.robot.or_else(|| {
                self.robots
                    .iter()
                    .find(|r| r.role == Role::Leader)
                    .map(|r| r.id)
            }),
            LeaderKind::Human => None,
        }
    }
}
