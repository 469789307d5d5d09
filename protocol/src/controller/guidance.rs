//! `[controller.guidance]`: the follower guidance of Sec. III-A / IV (Fig. 3).

use crate::scenario::{invalid, non_negative, positive, ScenarioError};
use serde::{Deserialize, Serialize};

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

impl GuidanceSpec {
    /// Checks every value; the error names the first bad field (`controller.guidance.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        const P: &str = "controller.guidance";
        for (name, limits) in [("theta_deg", self.theta_deg), ("psi_deg", self.psi_deg)] {
            non_negative(&format!("{P}.{name}[0]"), limits[0])?;
            if !(limits[1].is_finite() && limits[1] >= limits[0]) {
                return Err(invalid(
                    format!("{P}.{name}[1]"),
                    format!(
                        "{} (the second zone limit must be >= the first, {})",
                        limits[1], limits[0]
                    ),
                ));
            }
        }
        for (name, levels) in [
            ("velocity_m_s", self.velocity_m_s),
            ("yaw_rate_rad_s", self.yaw_rate_rad_s),
        ] {
            for (i, v) in levels.into_iter().enumerate() {
                non_negative(&format!("{P}.{name}[{i}]"), v)?;
            }
        }
        if let Some(s) = self.theta_shift_deg {
            if !s.is_finite() {
                return Err(invalid(
                    format!("{P}.theta_shift_deg"),
                    format!("{s} (must be finite)"),
                ));
            }
        }
        positive(&format!("{P}.filter_hz"), self.filter_hz)
    }
}
