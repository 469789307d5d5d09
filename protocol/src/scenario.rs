//! The scenario file (TOML): what world to build, which robots with which roles, what the leader
//! does, and how to step. Every process of a run reads the same file.
//!
//! Parsing refuses unknown fields and wrong types (the message gives the line and the key);
//! [`Scenario::validate`] then checks the values and names the field that is wrong, e.g.
//! `robots[1].id: 0 (duplicate of robots[0].id)`.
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

use crate::controller::WalkSettings;
use crate::robot::{ArmDescription, RobotDescription};
use serde::{Deserialize, Serialize};
use std::path::Path;
use thiserror::Error;

/// Why a scenario was refused.
#[derive(Debug, Error)]
pub enum ScenarioError {
    /// The file could not be read.
    #[error("cannot read scenario {path}: {source}")]
    Io {
        /// The path given.
        path: String,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown field or a value of the wrong type.
    #[error("invalid scenario: {0}")]
    Parse(#[from] toml::de::Error),
    /// A value is out of range or inconsistent with another.
    #[error("invalid scenario field `{field}`: {value}")]
    Invalid {
        /// Path of the field, e.g. `robots[1].start.x_m`.
        field: String,
        /// The bad value and what was expected.
        value: String,
    },
}

fn invalid(field: impl Into<String>, value: impl Into<String>) -> ScenarioError {
    ScenarioError::Invalid {
        field: field.into(),
        value: value.into(),
    }
}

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

/// The ground.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Terrain {
    /// Flat ground.
    #[default]
    Flat,
    /// The pallet stair obstacle (paper Fig. 4).
    Stairs {
        /// Distance from the world origin to the first pallet along x.
        start_x_m: f64,
    },
    /// A seeded rock field.
    Rocks {
        /// Distance from the world origin to the field along x.
        start_x_m: f64,
        /// Length of the field along x.
        length_m: f64,
        /// Largest rock height.
        max_height_m: f64,
    },
    /// The paper's two-stage circuit: stairs, turn around, rocks.
    Circuit,
}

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
        }
    }
}

/// Which controller the agents run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ControllerKind {
    /// Joint PD to the home pose with gravity compensation; the arm passive.
    #[default]
    Stand,
    /// Walking: gait, footholds, MPC and low-level control (`[controller.walk]`).
    Walk,
}

/// Which MPC formulation the agents run (for the paper's ablation).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpcKind {
    /// The arm's forces are ignored by the MPC (issue 2/4's controller).
    Plain,
    /// The PACC MPC: disturbance model eq. (11)–(14), ZMP with the arm terms eq. (15), Δp_a eq. (2).
    #[default]
    Pacc,
}

/// The follower guidance of Sec. III-A / IV (Fig. 3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GuidanceSpec {
    /// θ₁, θ₂: forward-velocity zone limits of the third link's angle to gravity.
    pub theta_deg: [f64; 2],
    /// ψ₁, ψ₂: heading-rate zone limits of joint 1.
    pub psi_deg: [f64; 2],
    /// V₁, V₂.
    pub velocity_m_s: [f64; 2],
    /// ψ̇₁, ψ̇₂.
    pub yaw_rate_rad_s: [f64; 2],
    /// Shift of θ₁, θ₂ (the paper's rope mode: 10°); None: 10° with a rope payload, else 0.
    pub theta_shift_deg: Option<f64>,
    /// Natural frequency of the second-order low-pass filter on the zone output.
    pub filter_hz: f64,
}

impl Default for GuidanceSpec {
    fn default() -> Self {
        Self {
            theta_deg: [10.0, 25.0],
            psi_deg: [10.0, 20.0],
            velocity_m_s: [0.1, 0.2],
            yaw_rate_rad_s: [0.3, 0.4],
            theta_shift_deg: None,
            filter_hz: 0.5,
        }
    }
}

/// The agents' controller section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which controller.
    pub kind: ControllerKind,
    /// Stand PD stiffness.
    pub stand_kp_nm_per_rad: f64,
    /// Stand PD damping.
    pub stand_kd_nm_s_per_rad: f64,
    /// Telemetry every this many ticks.
    pub telemetry_every_ticks: u64,
    /// Walking controller settings.
    pub walk: WalkSettings,
    /// Plain or PACC MPC.
    pub mpc: MpcKind,
    /// Follower guidance.
    pub guidance: GuidanceSpec,
}

impl Default for ControllerSpec {
    fn default() -> Self {
        Self {
            kind: ControllerKind::Stand,
            stand_kp_nm_per_rad: 80.0,
            stand_kd_nm_s_per_rad: 3.0,
            telemetry_every_ticks: 10,
            walk: WalkSettings::default(),
            mpc: MpcKind::Pacc,
            guidance: GuidanceSpec::default(),
        }
    }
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
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml(&text)
    }

    /// Parses and validates scenario text.
    pub fn from_toml(text: &str) -> Result<Self, ScenarioError> {
        let s: Scenario = toml::from_str(text)?;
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

    /// Checks every value; the error names the first bad field.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        if self.name.trim().is_empty() {
            return Err(invalid("name", "\"\" (must not be empty)"));
        }
        positive("duration_s", self.duration_s)?;
        positive("physics_dt_s", self.physics_dt_s)?;
        if self.physics_dt_s > 0.01 {
            return Err(invalid(
                "physics_dt_s",
                format!("{} (at most 0.01 s)", self.physics_dt_s),
            ));
        }
        positive("control_dt_s", self.control_dt_s)?;
        let ratio = self.control_dt_s / self.physics_dt_s;
        if ratio < 0.999 || (ratio - ratio.round()).abs() > 1e-6 {
            return Err(invalid(
                "control_dt_s",
                format!(
                    "{} (must be a whole multiple of physics_dt_s = {})",
                    self.control_dt_s, self.physics_dt_s
                ),
            ));
        }
        positive("lockstep_timeout_s", self.lockstep_timeout_s)?;
        positive("startup_timeout_s", self.startup_timeout_s)?;
        positive("stale_command_s", self.stale_command_s)?;

        if self.robots.is_empty() {
            return Err(invalid("robots", "[] (at least one robot)"));
        }
        for (i, r) in self.robots.iter().enumerate() {
            if let Some(j) = self.robots[..i].iter().position(|o| o.id == r.id) {
                return Err(invalid(
                    format!("robots[{i}].id"),
                    format!("{} (duplicate of robots[{j}].id)", r.id),
                ));
            }
            for (name, v) in [
                ("x_m", r.start.x_m),
                ("y_m", r.start.y_m),
                ("yaw_rad", r.start.yaw_rad),
            ] {
                if !v.is_finite() {
                    return Err(invalid(
                        format!("robots[{i}].start.{name}"),
                        format!("{v} (must be finite)"),
                    ));
                }
            }
            for (j, o) in self.robots[..i].iter().enumerate() {
                let d = (r.start.x_m - o.start.x_m).hypot(r.start.y_m - o.start.y_m);
                if d < 0.8 {
                    return Err(invalid(
                        format!("robots[{i}].start"),
                        format!(
                            "{d:.2} m from robots[{j}] (robots must start at least 0.8 m apart)"
                        ),
                    ));
                }
            }
        }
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
            }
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

        let human = self.leader.kind == LeaderKind::Human;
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
        if self.leader.kind == LeaderKind::Human && self.payload == Payload::None {
            return Err(invalid(
                "payload.kind",
                "\"none\" but the human leads: the human leads through the payload",
            ));
        }
        match &self.terrain {
            Terrain::Flat | Terrain::Circuit => {}
            Terrain::Stairs { start_x_m } => finite("terrain.start_x_m", *start_x_m)?,
            Terrain::Rocks {
                start_x_m,
                length_m,
                max_height_m,
            } => {
                finite("terrain.start_x_m", *start_x_m)?;
                positive("terrain.length_m", *length_m)?;
                positive("terrain.max_height_m", *max_height_m)?;
                if *max_height_m > 0.15 {
                    return Err(invalid(
                        "terrain.max_height_m",
                        format!("{max_height_m} (at most 0.15 m)"),
                    ));
                }
            }
        }
        positive(
            "controller.stand_kp_nm_per_rad",
            self.controller.stand_kp_nm_per_rad,
        )?;
        if !(self.controller.stand_kd_nm_s_per_rad.is_finite()
            && self.controller.stand_kd_nm_s_per_rad >= 0.0)
        {
            return Err(invalid(
                "controller.stand_kd_nm_s_per_rad",
                format!("{} (must be >= 0)", self.controller.stand_kd_nm_s_per_rad),
            ));
        }
        let w = &self.controller.walk;
        if w.mpc.horizon < 2 || w.mpc.horizon > 100 {
            return Err(invalid(
                "controller.walk.mpc.horizon",
                format!("{} (2..=100)", w.mpc.horizon),
            ));
        }
        positive("controller.walk.mpc.dt_s", w.mpc.dt_s)?;
        positive("controller.walk.mpc.tolerance", w.mpc.tolerance)?;
        positive(
            "controller.walk.mpc.f_max_fraction_of_weight",
            w.mpc.f_max_fraction_of_weight,
        )?;
        if !(w.mpc.zmp_margin_m.is_finite() && w.mpc.zmp_margin_m >= 0.0) {
            return Err(invalid(
                "controller.walk.mpc.zmp_margin_m",
                format!("{} (must be >= 0)", w.mpc.zmp_margin_m),
            ));
        }
        positive("controller.walk.swing_height_m", w.swing_height_m)?;
        positive("controller.walk.body_height_m", w.body_height_m)?;
        if !(w.stance_widening_m.is_finite() && (0.0..=0.2).contains(&w.stance_widening_m)) {
            return Err(invalid(
                "controller.walk.stance_widening_m",
                format!("{} (0..=0.2 m)", w.stance_widening_m),
            ));
        }
        let g = w.terrain_attitude_gain;
        if !(g.is_finite() && (0.0..=1.0).contains(&g)) {
            return Err(invalid(
                "controller.walk.terrain_attitude_gain",
                format!("{g} (a fraction, 0..=1)"),
            ));
        }
        if let Some(d) = w.mpc.foothold_max_inward_m {
            if !(d.is_finite() && d >= 0.0) {
                return Err(invalid(
                    "controller.walk.mpc.foothold_max_inward_m",
                    format!("{d} (must be >= 0)"),
                ));
            }
        }
        if let Some(c) = w.mpc.total_normal_force_min_fraction {
            if !(c.is_finite() && c > 0.0 && c <= 1.0) {
                return Err(invalid(
                    "controller.walk.mpc.total_normal_force_min_fraction",
                    format!("{c} (a fraction of the load, must be in (0, 1])"),
                ));
            }
        }
        if let Some(c) = w.mpc.total_normal_force_max_fraction {
            if !(c.is_finite() && c >= 1.0) {
                return Err(invalid(
                    "controller.walk.mpc.total_normal_force_max_fraction",
                    format!("{c} (a fraction of the load, must be >= 1)"),
                ));
            }
        }
        positive("controller.walk.max_accel_m_s2", w.max_accel_m_s2)?;
        positive(
            "controller.walk.max_yaw_accel_rad_s2",
            w.max_yaw_accel_rad_s2,
        )?;
        positive("controller.walk.max_pose_error_m", w.max_pose_error_m)?;
        positive("controller.walk.max_yaw_error_rad", w.max_yaw_error_rad)?;
        if w.mpc_period_ticks == 0 {
            return Err(invalid(
                "controller.walk.mpc_period_ticks",
                "0 (must be >= 1)",
            ));
        }
        if self.controller.telemetry_every_ticks == 0 {
            return Err(invalid(
                "controller.telemetry_every_ticks",
                "0 (must be >= 1)",
            ));
        }
        self.robot
            .validate("robot")
            .map_err(|(f, v)| invalid(f, v))?;
        self.arm.validate("arm").map_err(|(f, v)| invalid(f, v))?;
        // The layout only matters when the robots share a payload (robots without one may stand
        // anywhere).
        if carriers >= 3 && self.payload != Payload::None {
            self.validate_team_layout()?;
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
    fn validate_team_layout(&self) -> Result<(), ScenarioError> {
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

fn positive(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} (must be a finite number > 0)")))
    }
}

fn finite(field: &str, v: f64) -> Result<(), ScenarioError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(invalid(field, format!("{v} (must be finite)")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "t"
duration_s = 2.0
[[robots]]
id = 0
role = "leader"
[[robots]]
id = 1
role = "follower"
start = { x_m = -1.2 }
"#;

    fn field_of(text: &str) -> String {
        match Scenario::from_toml(text) {
            Err(ScenarioError::Invalid { field, .. }) => field,
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn minimal_scenario_gets_defaults() {
        let s = Scenario::from_toml(BASE).unwrap();
        assert_eq!(s.step_mode, StepMode::Lockstep);
        assert_eq!(s.physics_steps_per_tick(), 2);
        assert_eq!(s.total_ticks(), 1000);
        assert_eq!(s.leader_robot(), Some(0));
        assert_eq!(s.robot, RobotDescription::aliengo());
        assert_eq!(s.payload, Payload::None);
    }

    #[test]
    fn bad_values_name_their_field() {
        assert_eq!(
            field_of(&BASE.replace("duration_s = 2.0", "duration_s = -1.0")),
            "duration_s"
        );
        assert_eq!(
            field_of(&BASE.replace(
                "duration_s = 2.0",
                "duration_s = 2.0\ncontrol_dt_s = 0.0025"
            )),
            "control_dt_s"
        );
        assert_eq!(field_of(&BASE.replace("id = 1", "id = 0")), "robots[1].id");
        assert_eq!(
            field_of(&BASE.replace("x_m = -1.2", "x_m = -0.3")),
            "robots[1].start"
        );
        assert_eq!(
            field_of(&BASE.replace("role = \"leader\"", "role = \"follower\"")),
            "robots[].role"
        );
        assert_eq!(
            field_of(&format!(
                "{BASE}[payload]\nkind = \"rigid_bar\"\nmass_kg = 0.0\n"
            )),
            "payload.mass_kg"
        );
        assert_eq!(
            field_of(&format!("{BASE}[leader]\nrobot = 1\n")),
            "leader.robot"
        );
        assert_eq!(
            field_of(&format!(
                "{BASE}[[leader.segments]]\nduration_s = 1.0\nvx_m_s = 5.0\n"
            )),
            "leader.segments[0].vx_m_s"
        );
        assert_eq!(
            field_of(&format!("{BASE}[robot]\nthigh_length_m = 0.0\n")),
            "robot.thigh_length_m"
        );
        assert_eq!(
            field_of(&format!("{BASE}[arm]\nsegment_m = [0.1, 0.1, -0.2, 0.2]\n")),
            "arm.segment_m[2]"
        );
        assert_eq!(
            field_of(&format!("{BASE}[arm]\nspring_ref_rad = [0.0, -0.5, nan]\n")),
            "arm.spring_ref_rad[2]"
        );
        assert_eq!(
            field_of(&format!("{BASE}[terrain]\nkind = \"rocks\"\nstart_x_m = 1.0\nlength_m = 2.0\nmax_height_m = 0.5\n")),
            "terrain.max_height_m"
        );
        assert_eq!(
            field_of(&format!(
                "{BASE}[controller.walk]\nstance_widening_m = -0.05\n"
            )),
            "controller.walk.stance_widening_m"
        );
        assert_eq!(
            field_of(&format!(
                "{BASE}[controller.walk.mpc]\nfoothold_max_inward_m = -0.01\n"
            )),
            "controller.walk.mpc.foothold_max_inward_m"
        );
        assert_eq!(
            field_of(&format!(
                "{BASE}[controller.walk.mpc]\ntotal_normal_force_max_fraction = 0.9\n"
            )),
            "controller.walk.mpc.total_normal_force_max_fraction"
        );
        for bad in ["0.0", "1.2"] {
            assert_eq!(
                field_of(&format!(
                    "{BASE}[controller.walk.mpc]\ntotal_normal_force_min_fraction = {bad}\n"
                )),
                "controller.walk.mpc.total_normal_force_min_fraction"
            );
        }
        assert_eq!(
            field_of(&format!(
                "{BASE}[controller.walk]\nterrain_attitude_gain = 1.5\n"
            )),
            "controller.walk.terrain_attitude_gain"
        );
    }

    #[test]
    fn unknown_fields_and_variants_are_parse_errors_naming_the_key() {
        for (text, needle) in [
            (
                BASE.replace("duration_s = 2.0", "duration_s = 2.0\ncolour = 3"),
                "colour",
            ),
            (
                BASE.replace(
                    "duration_s = 2.0",
                    "duration_s = 2.0\nstep_mode = \"sometimes\"",
                ),
                "sometimes",
            ),
            (format!("{BASE}[payload]\nkind = \"piano\"\n"), "piano"),
            (
                BASE.replace("duration_s = 2.0", "duration_s = \"long\""),
                "duration_s",
            ),
        ] {
            let err = Scenario::from_toml(&text).unwrap_err();
            assert!(matches!(err, ScenarioError::Parse(_)), "{err}");
            assert!(
                err.to_string().contains(needle),
                "{err} does not mention {needle}"
            );
        }
    }

    /// Leader in front (arm back), two followers side by side behind it (arms front).
    const TEAM: &str = r#"
name = "team"
duration_s = 2.0
[[robots]]
id = 0
role = "leader"
arm_mount = "back"
[[robots]]
id = 1
role = "follower"
start = { x_m = -2.0, y_m = 0.5 }
[[robots]]
id = 2
role = "follower"
start = { x_m = -2.0, y_m = -0.5 }
[payload]
kind = "rigid_bar"
mass_kg = 10.5
"#;

    fn error_of(text: &str) -> (String, String) {
        match Scenario::from_toml(text) {
            Err(ScenarioError::Invalid { field, value }) => (field, value),
            other => panic!("expected a field error, got {other:?}"),
        }
    }

    #[test]
    fn a_team_of_three_shares_one_frame() {
        let s = Scenario::from_toml(TEAM).unwrap();
        assert_eq!(s.robots.len(), 3);
        let rope = TEAM.replace(
            "kind = \"rigid_bar\"\nmass_kg = 10.5",
            "kind = \"rope\"\nmass_kg = 3.0\nrope_length_m = 1.0",
        );
        assert!(Scenario::from_toml(&rope).is_ok());
        // Four robots: a fourth follower on the leader's left front, arm pointing back.
        let four = TEAM.replace(
            "[payload]",
            "[[robots]]\nid = 3\nrole = \"follower\"\narm_mount = \"back\"\nstart = { x_m = 0.0, y_m = 1.0 }\n[payload]",
        );
        assert!(Scenario::from_toml(&four).is_ok());
    }

    #[test]
    fn impossible_team_layouts_name_their_field() {
        // Robot 2 faces sideways, away from the frame: its hook would pull backwards.
        let away = TEAM.replace(
            "x_m = -2.0, y_m = -0.5",
            "x_m = -2.0, y_m = -0.5, yaw_rad = -1.5708",
        );
        let (field, value) = error_of(&away);
        assert_eq!(field, "robots[2].arm_mount", "{value}");
        assert!(value.contains("points away"), "{value}");
        // A frame has no length.
        assert_eq!(
            error_of(&TEAM.replace("mass_kg = 10.5", "mass_kg = 10.5\nlength_m = 1.0")).0,
            "payload.length_m"
        );
        // Hooks on top of each other: two followers facing each other across the frame.
        let close = TEAM
            .replace(
                "x_m = -2.0, y_m = 0.5",
                "x_m = -1.5, y_m = 0.56, yaw_rad = -1.5708",
            )
            .replace(
                "x_m = -2.0, y_m = -0.5",
                "x_m = -1.5, y_m = -0.56, yaw_rad = 1.5708",
            );
        let (field, value) = error_of(&close);
        assert_eq!(field, "robots[2].start", "{value}");
        // A hook far from the others.
        let far = TEAM.replace(
            "x_m = -2.0, y_m = -0.5",
            "x_m = -2.0, y_m = -7.0, yaw_rad = 1.5708",
        );
        assert_eq!(error_of(&far).0, "robots[2].start");
        // The human holds one end: one robot only.
        let human = TEAM
            .replace("role = \"leader\"", "role = \"follower\"")
            .replace("[payload]", "[leader]\nkind = \"human\"\n[payload]");
        assert_eq!(error_of(&human).0, "robots");
    }

    #[test]
    fn robot_overrides_keep_other_defaults() {
        let s = Scenario::from_toml(&format!("{BASE}[robot]\nfoot_friction = 1.1\n")).unwrap();
        assert_eq!(s.robot.foot_friction, 1.1);
        assert_eq!(s.robot.thigh_length_m, 0.25);
    }
}
