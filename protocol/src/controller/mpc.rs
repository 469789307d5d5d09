//! `[controller.walk.mpc]`: the MPC's horizon, weights, limits and solver settings.

use crate::scenario::{invalid, non_negative, positive, ScenarioError};
use serde::{Deserialize, Serialize};

/// The QP solver of the MPC.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MpcSolver {
    /// Clarabel's sparse interior point, one cached solver per contact pattern.
    Clarabel,
    /// The stage-structured interior point (a Riccati recursion over the horizon); a solve
    /// that does not converge is solved again with clarabel.
    #[default]
    Riccati,
}

/// Weights and limits of the MPC (defaults from the lab's Quadruped-PyMPC collaborative variant).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MpcSettings {
    /// Horizon n_y.
    pub horizon: usize,
    /// Model discretization.
    pub dt_s: f64,
    /// Desired ZMP margin inside the support polygon.
    pub zmp_margin_m: f64,
    /// Constrain the ZMP (stages with at least three stance feet).
    pub zmp_enabled: bool,
    /// Weights on (roll, pitch, yaw).
    pub w_theta: [f64; 3],
    /// Weights on the CoM position.
    pub w_pos: [f64; 3],
    /// Weights on the angular velocity.
    pub w_omega: [f64; 3],
    /// Weights on the CoM velocity.
    pub w_vel: [f64; 3],
    /// Weight on each GRF component.
    pub w_force: f64,
    /// Weight on the foothold deviation from eq. (1)–(4).
    pub w_foothold: f64,
    /// Largest foothold deviation (x and y) from eq. (1)–(4) the MPC may choose (reachability).
    pub foothold_max_deviation_m: f64,
    /// Largest deviation inwards, towards the trunk's centreline (None: the same as
    /// `foothold_max_deviation_m`). The bound is on the world axis nearest to the trunk's
    /// lateral direction at the plan's heading of that touch-down. The crawl's ZMP constraint
    /// pulls the front feet inwards to the full bound, which narrows the stance; 0 keeps the
    /// rigid-bar pairs up on the stairs. The naive comparison formulation ignores it.
    pub foothold_max_inward_m: Option<f64>,
    /// Linear ZMP slack weight ρ.
    pub w_slack_linear: f64,
    /// Quadratic ZMP slack weight ρ.
    pub w_slack_quadratic: f64,
    /// Largest normal force per foot, as a fraction of m·g.
    pub f_max_fraction_of_weight: f64,
    /// Smallest sum of the normal forces of a stage with at least two stance feet, as a
    /// fraction of the load the feet carry (m·g minus the arm's vertical force, eq. (15)'s
    /// denominator). Stepping off a pallet on three feet, a plan may otherwise hold the ZMP in
    /// with horizontal forces and leave the weight to a later stage, so the trunk sinks.
    /// None: no bound.
    pub total_normal_force_min_fraction: Option<f64>,
    /// Keep the forces of the feet on the ground now within the joint torque limits
    /// (τ = −Jᵀ Rᵀ f at the current leg configuration, for the stages until each foot lifts).
    pub torque_limits: bool,
    /// Beyond the paper: add the payload's gravity stiffness W/DE (the weight the hook carries
    /// over the third link's length, which swings like a pendulum under it) to eq. (14)'s k̄_s
    /// on both horizontal axes. The paper's disturbance model has the springs alone.
    pub payload_gravity_stiffness: bool,
    /// Which QP solver runs the MPC.
    pub solver: MpcSolver,
    /// Solver tolerances (gap and feasibility).
    pub tolerance: f64,
    /// Solver iteration cap.
    pub max_iterations: u32,
}

impl Default for MpcSettings {
    fn default() -> Self {
        Self {
            horizon: 15,
            dt_s: 0.04,
            zmp_margin_m: 0.04,
            zmp_enabled: true,
            w_theta: [1000.0, 1200.0, 50.0],
            w_pos: [50.0, 50.0, 1500.0],
            w_omega: [20.0, 20.0, 600.0],
            w_vel: [200.0, 200.0, 200.0],
            w_force: 1e-3,
            w_foothold: 300.0,
            foothold_max_deviation_m: 0.03,
            foothold_max_inward_m: None,
            w_slack_linear: 100.0,
            w_slack_quadratic: 1.0,
            f_max_fraction_of_weight: 1.0,
            total_normal_force_min_fraction: None,
            torque_limits: false,
            payload_gravity_stiffness: false,
            solver: MpcSolver::Riccati,
            tolerance: 1e-4,
            max_iterations: 60,
        }
    }
}

impl MpcSettings {
    /// Checks every value; the error names the first bad field (`controller.walk.mpc.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        const P: &str = "controller.walk.mpc";
        if self.horizon < 2 || self.horizon > 100 {
            return Err(invalid(
                format!("{P}.horizon"),
                format!("{} (2..=100)", self.horizon),
            ));
        }
        positive(&format!("{P}.dt_s"), self.dt_s)?;
        non_negative(&format!("{P}.zmp_margin_m"), self.zmp_margin_m)?;
        for (name, w) in [
            ("w_theta", self.w_theta),
            ("w_pos", self.w_pos),
            ("w_omega", self.w_omega),
            ("w_vel", self.w_vel),
        ] {
            for (i, v) in w.into_iter().enumerate() {
                non_negative(&format!("{P}.{name}[{i}]"), v)?;
            }
        }
        for (name, v) in [
            ("w_force", self.w_force),
            ("w_foothold", self.w_foothold),
            ("foothold_max_deviation_m", self.foothold_max_deviation_m),
            ("w_slack_linear", self.w_slack_linear),
            ("w_slack_quadratic", self.w_slack_quadratic),
        ] {
            non_negative(&format!("{P}.{name}"), v)?;
        }
        if let Some(d) = self.foothold_max_inward_m {
            non_negative(&format!("{P}.foothold_max_inward_m"), d)?;
        }
        positive(
            &format!("{P}.f_max_fraction_of_weight"),
            self.f_max_fraction_of_weight,
        )?;
        if let Some(c) = self.total_normal_force_min_fraction {
            if !(c.is_finite() && c > 0.0 && c <= 1.0) {
                return Err(invalid(
                    format!("{P}.total_normal_force_min_fraction"),
                    format!("{c} (a fraction of the load, must be in (0, 1])"),
                ));
            }
        }
        positive(&format!("{P}.tolerance"), self.tolerance)?;
        if self.max_iterations == 0 {
            return Err(invalid(format!("{P}.max_iterations"), "0 (must be >= 1)"));
        }
        Ok(())
    }
}
