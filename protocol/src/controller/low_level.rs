//! `[controller.walk.low_level]`: swing-leg gains, the thigh guard and the torque clip.

use crate::scenario::{invalid, non_negative, ScenarioError};
use serde::{Deserialize, Serialize};

/// Swing-leg gains (Quadruped-PyMPC defaults) and the torque clip.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LowLevelGains {
    /// Cartesian stiffness of the swing foot.
    pub kp_swing_n_per_m: f64,
    /// Cartesian damping of the swing foot.
    pub kd_swing_n_s_per_m: f64,
    /// Torques are clipped to this fraction of the actuator limits.
    pub torque_fraction: f64,
    /// A swing leg's thigh turned back beyond this angle (rad; the foot folded up towards the
    /// hip) meets a spring and a damper that turn it back, before its momentum carries it over
    /// the top, with the knee above the hip. None: no guard.
    pub swing_thigh_guard_rad: Option<f64>,
}

impl Default for LowLevelGains {
    fn default() -> Self {
        Self {
            kp_swing_n_per_m: 500.0,
            kd_swing_n_s_per_m: 10.0,
            torque_fraction: 0.9,
            swing_thigh_guard_rad: None,
        }
    }
}

impl LowLevelGains {
    /// Checks every value; the error names the first bad field (`controller.walk.low_level.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        const P: &str = "controller.walk.low_level";
        non_negative(&format!("{P}.kp_swing_n_per_m"), self.kp_swing_n_per_m)?;
        non_negative(&format!("{P}.kd_swing_n_s_per_m"), self.kd_swing_n_s_per_m)?;
        let f = self.torque_fraction;
        if !(f.is_finite() && f > 0.0 && f <= 1.0) {
            return Err(invalid(
                format!("{P}.torque_fraction"),
                format!("{f} (a fraction of the actuator limits, in (0, 1])"),
            ));
        }
        if let Some(g) = self.swing_thigh_guard_rad {
            if !(g.is_finite() && g > 0.0 && g < std::f64::consts::TAU) {
                return Err(invalid(
                    format!("{P}.swing_thigh_guard_rad"),
                    format!("{g} (a thigh angle in (0, 2π) rad)"),
                ));
            }
        }
        Ok(())
    }
}
