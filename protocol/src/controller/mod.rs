//! Controller settings of the agents (`[controller]` of the scenario): plain data with the
//! defaults of the paper and of the lab's Quadruped-PyMPC; the maths using them is in `agent`.
//! Every default, with a line on what it does, is in `deploy/scenarios/controller-defaults.toml`
//! (a test keeps the two equal).
//!
//! Each settings struct has its `validate`, next to it, naming the full path of a bad field.

mod guidance;
mod low_level;
mod mpc;
mod preset;
#[cfg(test)]
mod tests;
mod walk;

pub use guidance::GuidanceSpec;
pub use low_level::LowLevelGains;
pub use mpc::{MpcSettings, MpcSolver};
pub(crate) use preset::apply_walk_preset;
pub use preset::WalkPreset;
pub use walk::WalkSettings;

use crate::scenario::{invalid, positive, ScenarioError};
use serde::{Deserialize, Serialize};

/// Which gait.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum GaitKind {
    /// The paper's crawl (0.5 Hz, duty 0.8).
    #[default]
    Crawl,
    /// A trot (1.4 Hz, duty 0.65).
    Trot,
}

/// Where the walking controller takes the robot's weight to sit, for balance and footholds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SupportModel {
    /// Leg link masses at mid-segment (the CoM 7 mm behind and 4 mm below MuJoCo's), eq. (1)'s
    /// home footholds around the trunk origin, eq. (2)'s hook lever measured from the CoM. The
    /// shipped circuit results were measured with it; a robot with its arm at the back walks
    /// up to 30 % faster than commanded.
    #[default]
    Legacy,
    /// Each leg link's own CoM (MuJoCo's whole-body CoM to 1e-9 m), eq. (1)'s home footholds
    /// centred on that CoM, eq. (2)'s hook lever measured from the ground (the frame of
    /// eq. 15). Carrying leaders walk their commanded speed; on the circuit it does not yet
    /// keep the rope pair up on the stairs.
    Centred,
}

/// Where a swing foot lands: at its predicted foothold, or searching for the ground below it
/// (blind stepping onto a step lower than predicted).
///
/// TOML: `touchdown = "at_foothold"` or `touchdown = { search_depth_m = 0.1 }`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Touchdown {
    /// The swing ends at rest on the predicted foothold; a foot that finds no ground there
    /// takes its stance forces and is pushed down onto it.
    #[default]
    AtFoothold,
    /// The swing aims this far (m) below the predicted foothold and stops where the foot
    /// touches the ground (early touch-down); a foot still in the air at its scheduled
    /// touch-down keeps searching downwards (late touch-down).
    #[serde(rename = "search_depth_m")]
    Search(f64),
}

impl Touchdown {
    /// How far below the predicted foothold the swing aims (0 at the foothold).
    pub fn depth_m(&self) -> f64 {
        match self {
            Touchdown::AtFoothold => 0.0,
            Touchdown::Search(d) => *d,
        }
    }

    /// Whether the feet search for the ground (early and late touch-down, the stumble reflex).
    pub fn searches(&self) -> bool {
        matches!(self, Touchdown::Search(_))
    }
}

/// The ground the walking controller assumes under the robot.
///
/// TOML: `ground = "flat"` or `ground = { follow_plane = { attitude_gain = 0.5 } }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", deny_unknown_fields)]
pub enum GroundModel {
    /// Flat, at the stance feet's mean height: no trunk roll or pitch, eq. (3)'s V_z zero.
    Flat,
    /// The plane estimated from the feet: trunk height above the plane, trunk roll and pitch
    /// following it, and eq. (3)'s V_z along its inclination.
    FollowPlane {
        /// The fraction of the plane's roll and pitch the trunk follows (1: parallel to it;
        /// 0.5 climbs and descends the pallet stairs without a fall, 1.0 pitches the nose so
        /// far down a step that the robot tumbles).
        attitude_gain: f64,
    },
}

impl Default for GroundModel {
    fn default() -> Self {
        GroundModel::FollowPlane { attitude_gain: 0.5 }
    }
}

impl GroundModel {
    /// Whether the controller follows the plane estimated from the feet.
    pub fn follows_plane(&self) -> bool {
        matches!(self, GroundModel::FollowPlane { .. })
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

impl ControllerSpec {
    /// Checks every value; the error names the first bad field (`controller.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        positive("controller.stand_kp_nm_per_rad", self.stand_kp_nm_per_rad)?;
        if !(self.stand_kd_nm_s_per_rad.is_finite() && self.stand_kd_nm_s_per_rad >= 0.0) {
            return Err(invalid(
                "controller.stand_kd_nm_s_per_rad",
                format!("{} (must be >= 0)", self.stand_kd_nm_s_per_rad),
            ));
        }
        self.walk.validate()?;
        if self.telemetry_every_ticks == 0 {
            return Err(invalid(
                "controller.telemetry_every_ticks",
                "0 (must be >= 1)",
            ));
        }
        self.guidance.validate()
    }
}
