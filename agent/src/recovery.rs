//! Standing a robot up before it walks again, when its agent joins a running episode (a
//! restarted agent, or one whose sensor data was stale and whose robot the sim-server damped).
//!
//! A robot whose legs are far from home is taken to be lying down and first **rises**: joint PD
//! along a smooth path from where the legs are to a crouch (feet under the hips, knees folded),
//! then to the home pose. Then the stand controller (home pose, gravity compensation) holds it
//! until the legs are at home, still, the trunk upright and all feet down (at least
//! [`RECOVER_MIN_S`], at most [`RECOVER_MAX_S`] of simulated time); a robot that collapses
//! meanwhile rises again. Pure: the caller sends what [`Recovery::step`] returns.

use crate::node::{AgentError, StepOutput};
use crate::Agent;
use pacc_protocol::messages::leader::VelocityWindow;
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
const RISE_IF_OFF_HOME_RAD: f64 = 0.4;
/// A robot whose legs get further than this from home while the stand controller holds it has
/// collapsed (e.g. damped by the sim for stale commands): it rises again.
const COLLAPSED_OFF_HOME_RAD: f64 = 0.8;
/// Crouch pose of the rise (hip, thigh, calf), rad: feet under the hips, knees folded.
const CROUCH_Q_RAD: [f64; 3] = [0.0, 1.3, -2.6];
/// Durations of the two rise phases (legs to the crouch, crouch to home), s of simulated time.
const RISE_PHASE_S: f64 = 1.0;

/// What to send for one frame while recovering.
// The stand output is moved once per tick; boxing it would only add an allocation.
#[allow(clippy::large_enum_variant)]
pub enum RecoveryStep {
    /// Joint torques of the rise.
    Rise(Vec<f64>),
    /// The stand controller's output. `rising_again`: the robot was found collapsed (its largest
    /// leg-joint distance from home, rad) and rises from the next frame on.
    Stand {
        /// The stand controller's command and telemetry.
        output: StepOutput,
        /// Set when the robot collapsed and rises again from the next frame.
        rising_again: Option<f64>,
    },
    /// Recovered (or waited [`RECOVER_MAX_S`]): walk from this frame on.
    Done {
        /// How long the stand controller held the robot, s.
        stood_s: f64,
        /// Whether it was standing by [`stood_up`]'s test.
        standing: bool,
    },
}

/// The stand-up state machine.
pub struct Recovery {
    stand: Agent,
    home: [f64; 3],
    kp: f64,
    kd: f64,
    limits: [f64; 3],
    /// Simulated time the stand controller took over.
    since: f64,
    /// Rising: joint positions and time at the start of the rise.
    rise: Option<([f64; 12], f64)>,
}

impl Recovery {
    /// The recovery of robot `id` joining at `frame`, or None when its controller only stands.
    pub fn for_join(
        scenario: &Scenario,
        id: RobotId,
        frame: &SensorFrame,
    ) -> Result<Option<Self>, AgentError> {
        if scenario.controller.kind == ControllerKind::Stand {
            return Ok(None);
        }
        let mut stand = scenario.clone();
        stand.controller.kind = ControllerKind::Stand;
        let home = scenario.robot.home_q_rad;
        let lying = off_home(frame, &home) > RISE_IF_OFF_HOME_RAD;
        Ok(Some(Self {
            stand: Agent::new(&stand, id)?,
            home,
            kp: scenario.controller.stand_kp_nm_per_rad,
            kd: scenario.controller.stand_kd_nm_s_per_rad,
            limits: scenario.robot.torque_limit_nm,
            since: frame.sim_time_s,
            rise: lying.then_some((frame.leg_q_rad, frame.sim_time_s)),
        }))
    }

    /// Whether the robot is rising (was lying down).
    pub fn rising(&self) -> bool {
        self.rise.is_some()
    }

    /// The stand controller (for its statistics).
    pub fn stand(&self) -> &Agent {
        &self.stand
    }

    /// Passes a velocity window on to the stand controller.
    pub fn on_window(&mut self, w: VelocityWindow) {
        self.stand.on_window(w);
    }

    /// One frame of the recovery.
    pub fn step(&mut self, frame: &SensorFrame) -> RecoveryStep {
        let rise = self.rise_torques(frame);
        let mut rising_again = None;
        if self.rise.is_none() {
            let t = frame.sim_time_s - self.since;
            let off = off_home(frame, &self.home);
            if off > COLLAPSED_OFF_HOME_RAD || (t >= RECOVER_MAX_S && off > RISE_IF_OFF_HOME_RAD) {
                // Collapsed while standing, or still far from standing: rise again from here.
                self.rise = Some((frame.leg_q_rad, frame.sim_time_s));
                rising_again = Some(off);
            } else if t >= RECOVER_MAX_S || (t >= RECOVER_MIN_S && stood_up(frame, &self.home)) {
                return RecoveryStep::Done {
                    stood_s: t,
                    standing: stood_up(frame, &self.home),
                };
            }
        }
        match rise {
            Some(tau) => RecoveryStep::Rise(tau),
            None => RecoveryStep::Stand {
                output: self.stand.step(frame),
                rising_again,
            },
        }
    }

    /// Joint torques of the rise at `frame`, None when not rising or once the rise is over
    /// (the stand controller's hold then starts).
    fn rise_torques(&mut self, frame: &SensorFrame) -> Option<Vec<f64>> {
        let (q0, t0) = self.rise?;
        let t = frame.sim_time_s - t0;
        if t >= 2.0 * RISE_PHASE_S {
            self.rise = None;
            self.since = frame.sim_time_s;
            return None;
        }
        let smooth = |x: f64| {
            let x = x.clamp(0.0, 1.0);
            x * x * (3.0 - 2.0 * x)
        };
        Some(
            (0..12)
                .map(|i| {
                    let j = i % 3;
                    let target = if t < RISE_PHASE_S {
                        let a = smooth(t / RISE_PHASE_S);
                        q0[i] + a * (CROUCH_Q_RAD[j] - q0[i])
                    } else {
                        let a = smooth(t / RISE_PHASE_S - 1.0);
                        CROUCH_Q_RAD[j] + a * (self.home[j] - CROUCH_Q_RAD[j])
                    };
                    let tau =
                        self.kp * (target - frame.leg_q_rad[i]) - self.kd * frame.leg_dq_rad_s[i];
                    tau.clamp(-self.limits[j], self.limits[j])
                })
                .collect(),
        )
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::upright_frame as frame;

    fn scenario(kind: &str) -> Scenario {
        Scenario::from_toml(&format!(
            "name = \"r\"\nduration_s = 10.0\n[[robots]]\nid = 0\nrole = \"leader\"\n[controller]\nkind = \"{kind}\"\n"
        ))
        .unwrap()
    }

    #[test]
    fn a_lying_robot_rises_through_the_crouch_then_stands_then_walks() {
        let s = scenario("walk");
        let home = s.robot.home_q_rad;
        let splayed = [0.0, 0.2, -0.6];
        let mut r = Recovery::for_join(&s, RobotId(0), &frame(5.0, splayed))
            .unwrap()
            .expect("a walking robot recovers");
        assert!(r.rising());
        // Half-way through the first phase the knees are driven towards the crouch (more folded).
        match r.step(&frame(5.5, splayed)) {
            RecoveryStep::Rise(tau) => {
                assert_eq!(tau.len(), 12);
                assert!(tau[1] > 0.0 && tau[2] < 0.0, "{tau:?}");
            }
            _ => panic!("not rising"),
        }
        // The rise is over after two phases; the stand controller then holds the robot.
        assert!(matches!(
            r.step(&frame(7.0, home)),
            RecoveryStep::Stand {
                rising_again: None,
                ..
            }
        ));
        assert!(!r.rising());
        // Standing still at home for less than the minimum: still held.
        assert!(matches!(
            r.step(&frame(7.5, home)),
            RecoveryStep::Stand { .. }
        ));
        match r.step(&frame(8.1, home)) {
            RecoveryStep::Done { stood_s, standing } => {
                assert!(standing && (stood_s - 1.1).abs() < 1e-9, "{stood_s}");
            }
            _ => panic!("not done after standing 1.1 s at home"),
        }
    }

    #[test]
    fn a_robot_that_collapses_while_held_rises_again() {
        let s = scenario("walk");
        let home = s.robot.home_q_rad;
        let mut r = Recovery::for_join(&s, RobotId(0), &frame(3.0, home))
            .unwrap()
            .unwrap();
        assert!(!r.rising(), "a robot at home does not rise first");
        let collapsed = [0.0, home[1] + 1.0, home[2]];
        match r.step(&frame(3.2, collapsed)) {
            RecoveryStep::Stand { rising_again, .. } => {
                assert!((rising_again.expect("collapse seen") - 1.0).abs() < 1e-9)
            }
            _ => panic!("expected the stand controller on the collapse tick"),
        }
        assert!(r.rising());
        assert!(matches!(
            r.step(&frame(3.3, collapsed)),
            RecoveryStep::Rise(_)
        ));
    }

    #[test]
    fn a_standing_controller_needs_no_recovery() {
        let s = scenario("stand");
        let f = frame(3.0, [0.0, 0.2, -0.6]);
        assert!(Recovery::for_join(&s, RobotId(0), &f).unwrap().is_none());
    }
}
