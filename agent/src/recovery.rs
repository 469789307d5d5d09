//! Standing a robot up before it walks again, when its agent joins a running episode (a
//! restarted agent, or one whose sensor data was stale and whose robot the sim-server damped):
//! what the [`Supervisor`](crate::process::Supervisor) drives in its rise and stand-up modes.
//!
//! A robot whose legs are far from home is taken to be lying down and first **rises**: joint PD
//! along a smooth path from where the legs are to a crouch (feet under the hips, knees folded),
//! then to the home pose. Then the stand controller (home pose, gravity compensation) holds it
//! until the legs are at home, still, the trunk upright and all feet down (at least
//! [`RECOVER_MIN_S`], at most [`RECOVER_MAX_S`] of simulated time); a robot that collapses
//! meanwhile rises again. Pure: the caller sends what it returns.

use crate::node::AgentError;
use crate::Agent;
use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::scenario::{ControllerKind, Scenario};
use pacc_protocol::RobotId;

/// Shortest stand before walking again, s of simulated time.
pub const RECOVER_MIN_S: f64 = 1.0;
/// Longest stand before walking again anyway, s of simulated time.
pub const RECOVER_MAX_S: f64 = 4.0;
/// Legs count as at home within this many radians of the home pose.
const RECOVER_HOME_TOL_RAD: f64 = 0.15;
/// The robot counts as still below this leg-joint speed, rad/s.
const RECOVER_STILL_RAD_S: f64 = 0.5;
/// A robot whose legs are further than this from home (any joint, rad) when it starts standing
/// up is taken to be lying down and first rises through the crouch pose.
pub const RISE_IF_OFF_HOME_RAD: f64 = 0.4;
/// A robot whose legs get further than this from home while the stand controller holds it has
/// collapsed (e.g. damped by the sim for stale commands): it rises again.
pub const COLLAPSED_OFF_HOME_RAD: f64 = 0.8;
/// Durations of the two rise phases (legs to the crouch, crouch to home), s of simulated time.
const RISE_PHASE_S: f64 = 1.0;
/// The whole rise, s of simulated time.
pub const RISE_S: f64 = 2.0 * RISE_PHASE_S;

/// Where a rise starts: the leg joint angles and the simulated time.
#[derive(Debug, Clone, Copy)]
pub struct RiseStart {
    /// Leg joint angles at the start, rad.
    pub q0: [f64; 12],
    /// Simulated time at the start, s.
    pub t0: f64,
}

impl RiseStart {
    /// A rise from `frame`.
    pub fn at(frame: &SensorFrame) -> Self {
        Self {
            q0: frame.leg_q_rad,
            t0: frame.sim_time_s,
        }
    }
}

/// The stand-up controllers of one robot: the rise's joint PD and the stand controller.
pub struct StandUp {
    stand: Agent,
    home: [f64; 3],
    /// The robot's crouch pose (hip, thigh, calf), which the rise passes through.
    crouch: [f64; 3],
    kp: f64,
    kd: f64,
    limits: [f64; 3],
}

impl StandUp {
    /// The stand-up of robot `id`, or None when its controller only stands.
    pub fn for_join(scenario: &Scenario, id: RobotId) -> Result<Option<Self>, AgentError> {
        if scenario.controller.kind == ControllerKind::Stand {
            return Ok(None);
        }
        let mut stand = scenario.clone();
        stand.controller.kind = ControllerKind::Stand;
        Ok(Some(Self {
            stand: Agent::new(&stand, id)?,
            home: scenario.robot.home_q_rad,
            crouch: scenario.robot.crouch_q_rad,
            kp: scenario.controller.stand_kp_nm_per_rad,
            kd: scenario.controller.stand_kd_nm_s_per_rad,
            limits: scenario.robot.torque_limit_nm,
        }))
    }

    /// The home pose (hip, thigh, calf), rad.
    pub fn home(&self) -> &[f64; 3] {
        &self.home
    }

    /// The stand controller.
    pub fn stand(&self) -> &Agent {
        &self.stand
    }

    /// The stand controller, to step or to pass velocity windows on to.
    pub fn stand_mut(&mut self) -> &mut Agent {
        &mut self.stand
    }

    /// Joint torques of the rise from `start` at `frame` (before [`RISE_S`] has passed).
    pub fn rise_torques(&self, start: &RiseStart, frame: &SensorFrame) -> Vec<f64> {
        let RiseStart { q0, t0 } = start;
        let t = frame.sim_time_s - t0;
        let smooth = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            x * x * (3.0 - 2.0 * x)
        };
        (0..12)
            .map(|i| {
                let j = i % 3;
                let target = if t < RISE_PHASE_S {
                    let a = smooth(t / RISE_PHASE_S);
                    q0[i] + a * (self.crouch[j] - q0[i])
                } else {
                    let a = smooth(t / RISE_PHASE_S - 1.0);
                    self.crouch[j] + a * (self.home[j] - self.crouch[j])
                };
                let tau = self.kp * (target - frame.leg_q_rad[i]) - self.kd * frame.leg_dq_rad_s[i];
                tau.clamp(-self.limits[j], self.limits[j])
            })
            .collect()
    }
}

/// The largest distance of a leg joint from its home angle, rad.
pub fn off_home(frame: &SensorFrame, home: &[f64; 3]) -> f64 {
    (0..12)
        .map(|i| (frame.leg_q_rad[i] - home[i % 3]).abs())
        .fold(0.0, f64::max)
}

/// Whether a standing-up robot is ready to walk: legs at home, still, trunk upright, feet down.
pub fn stood_up(frame: &SensorFrame, home: &[f64; 3]) -> bool {
    let [_, x, y, _] = frame.imu.quat_wxyz;
    // z-z entry of the trunk rotation: cosine of the tilt.
    let upright = 1.0 - 2.0 * (x * x + y * y) > 0.15f64.cos();
    let at_home = (0..12).all(|i| (frame.leg_q_rad[i] - home[i % 3]).abs() < RECOVER_HOME_TOL_RAD);
    let still = frame
        .leg_dq_rad_s
        .iter()
        .all(|v| v.abs() < RECOVER_STILL_RAD_S);
    upright && at_home && still && frame.foot_contact.iter().all(|c| *c)
}
