//! `[controller.walk]`: the walking controller's gait, swing, terrain and command settings.

use super::{GaitKind, GroundModel, LowLevelGains, MpcSettings, SupportModel, Touchdown};
use crate::scenario::{invalid, non_negative, positive, ScenarioError};
use serde::{Deserialize, Serialize};

/// Settings of the walking controller.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WalkSettings {
    /// Gait.
    pub gait: GaitKind,
    /// The body and support model.
    pub support: SupportModel,
    /// Swing apex above the lift-off/touch-down points.
    pub swing_height_m: f64,
    /// The swing foot's forward motion is delayed by this fraction of the swing at both ends
    /// (0: the plain cubic; 0.15: it rises first and lands nearly vertically, for steps).
    pub swing_xy_delay: f64,
    /// Where a swing foot lands: at the predicted foothold, or searching below it.
    pub touchdown: Touchdown,
    /// Flat ground, or the plane estimated from the feet (terrain following).
    pub ground: GroundModel,
    /// Trunk height above the ground to hold.
    pub body_height_m: f64,
    /// Eq. (1)'s home footholds p_c moved outwards (away from the trunk's centreline) by this
    /// much on each side: with blind stepping the feet land inwards of their targets and the
    /// stance narrows, so the rigid-bar circuits widen it by 5 cm.
    pub stance_widening_m: f64,
    /// The gait starts this long after the first frame (all feet down before).
    pub gait_start_s: f64,
    /// MPC every this many control ticks (5 × 2 ms = 100 Hz).
    pub mpc_period_ticks: u64,
    /// Acceleration limit applied to the velocity command (vx, vy).
    pub max_accel_m_s2: f64,
    /// Angular acceleration limit applied to the heading-rate command.
    pub max_yaw_accel_rad_s2: f64,
    /// The MPC tracks a reference pose integrated from the command, kept within this distance
    /// of the robot (so that drift is corrected but a push is not fought forever).
    pub max_pose_error_m: f64,
    /// Same for the heading.
    pub max_yaw_error_rad: f64,
    /// MPC weights and limits.
    pub mpc: MpcSettings,
    /// Low-level gains.
    pub low_level: LowLevelGains,
}

impl Default for WalkSettings {
    fn default() -> Self {
        Self {
            gait: GaitKind::Crawl,
            support: SupportModel::Legacy,
            swing_height_m: 0.07,
            swing_xy_delay: 0.0,
            touchdown: Touchdown::AtFoothold,
            ground: GroundModel::default(),
            body_height_m: 0.33,
            stance_widening_m: 0.0,
            gait_start_s: 0.5,
            mpc_period_ticks: 5,
            max_accel_m_s2: 0.2,
            max_yaw_accel_rad_s2: 0.5,
            max_pose_error_m: 0.1,
            max_yaw_error_rad: 0.2,
            mpc: MpcSettings::default(),
            low_level: LowLevelGains::default(),
        }
    }
}

/// Largest `swing_xy_delay`: the swing spline clamps the delay here (the forward motion needs
/// a tenth of the swing).
pub const MAX_SWING_XY_DELAY: f64 = 0.45;

impl WalkSettings {
    /// Checks every value; the error names the first bad field (`controller.walk.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        const P: &str = "controller.walk";
        positive(&format!("{P}.swing_height_m"), self.swing_height_m)?;
        let d = self.swing_xy_delay;
        if !(d.is_finite() && (0.0..=MAX_SWING_XY_DELAY).contains(&d)) {
            return Err(invalid(
                format!("{P}.swing_xy_delay"),
                format!("{d} (a fraction of the swing, 0..={MAX_SWING_XY_DELAY})"),
            ));
        }
        if let Touchdown::Search(depth) = self.touchdown {
            if !(depth.is_finite() && depth > 0.0 && depth <= 0.3) {
                return Err(invalid(
                    format!("{P}.touchdown.search_depth_m"),
                    format!("{depth} (must be in (0, 0.3] m; \"at_foothold\" for no search)"),
                ));
            }
        }
        if let GroundModel::FollowPlane { attitude_gain: g } = self.ground {
            if !(g.is_finite() && (0.0..=1.0).contains(&g)) {
                return Err(invalid(
                    format!("{P}.ground.follow_plane.attitude_gain"),
                    format!("{g} (a fraction, 0..=1)"),
                ));
            }
        }
        positive(&format!("{P}.body_height_m"), self.body_height_m)?;
        let w = self.stance_widening_m;
        if !(w.is_finite() && (0.0..=0.2).contains(&w)) {
            return Err(invalid(
                format!("{P}.stance_widening_m"),
                format!("{w} (0..=0.2 m)"),
            ));
        }
        non_negative(&format!("{P}.gait_start_s"), self.gait_start_s)?;
        if self.mpc_period_ticks == 0 {
            return Err(invalid(format!("{P}.mpc_period_ticks"), "0 (must be >= 1)"));
        }
        positive(&format!("{P}.max_accel_m_s2"), self.max_accel_m_s2)?;
        positive(
            &format!("{P}.max_yaw_accel_rad_s2"),
            self.max_yaw_accel_rad_s2,
        )?;
        positive(&format!("{P}.max_pose_error_m"), self.max_pose_error_m)?;
        positive(&format!("{P}.max_yaw_error_rad"), self.max_yaw_error_rad)?;
        self.mpc.validate()?;
        self.low_level.validate()
    }
}
