//! [`Scenario::validate`]: the run's top-level values and the robots; each section's own checks
//! are beside it (leader, payload, terrain, controller, robot and arm descriptions).

use super::{invalid, positive, Payload, Scenario, ScenarioError};

impl Scenario {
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
        self.sensors.validate()?;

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
        self.validate_leader()?;
        self.validate_payload()?;
        self.terrain.validate()?;
        self.controller.validate()?;
        self.robot
            .validate("robot")
            .map_err(|(f, v)| invalid(f, v))?;
        self.arm.validate("arm").map_err(|(f, v)| invalid(f, v))?;
        // The layout only matters when the robots share a payload (robots without one may stand
        // anywhere).
        let carriers = self.robots.len() + usize::from(self.human_leads());
        if carriers >= 3 && self.payload != Payload::None {
            self.validate_team_layout()?;
        }
        Ok(())
    }
}
