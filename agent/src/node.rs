//! The agent's per-tick step, as plain data in and out: sensor frame → joint command (+ telemetry).

use crate::cmd_vel::WindowStore;
use crate::stand::StandController;
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::scenario::{ControllerKind, Role, Scenario, StepMode};
use pacc_protocol::RobotId;
use thiserror::Error;

/// Why an agent could not be configured.
#[derive(Debug, Error, PartialEq)]
pub enum AgentError {
    /// The robot id is not in the scenario.
    #[error("robot {0} is not in the scenario")]
    UnknownRobot(RobotId),
}

/// One robot's brain.
#[derive(Debug, Clone)]
pub struct Agent {
    id: RobotId,
    role: Role,
    step_mode: StepMode,
    stand: StandController,
    windows: WindowStore,
    telemetry_every: u64,
    cmd_vel: [f64; 3],
}

impl Agent {
    /// The agent of robot `id` in `scenario`.
    pub fn new(scenario: &Scenario, id: RobotId) -> Result<Self, AgentError> {
        let spec = scenario
            .robot_spec(id.0)
            .ok_or(AgentError::UnknownRobot(id))?;
        let c = &scenario.controller;
        let stand = match c.kind {
            ControllerKind::Stand => StandController::new(
                &scenario.robot,
                &scenario.arm,
                c.stand_kp_nm_per_rad,
                c.stand_kd_nm_s_per_rad,
            ),
        };
        Ok(Self {
            id,
            role: spec.role,
            step_mode: scenario.step_mode,
            stand,
            windows: WindowStore::default(),
            telemetry_every: c.telemetry_every_ticks,
            cmd_vel: [0.0; 3],
        })
    }

    /// The robot this agent drives.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// Its role.
    pub fn role(&self) -> Role {
        self.role
    }

    /// Takes a velocity window from the leader (validated by the caller).
    pub fn on_window(&mut self, w: VelocityWindow) {
        self.windows.insert(w);
    }

    /// Whether the agent should wait for a velocity window before answering `tick`: only a
    /// leader robot in lockstep, and only while no window covers the tick.
    pub fn needs_cmd_vel(&self, tick: u64) -> bool {
        self.role == Role::Leader
            && self.step_mode == StepMode::Lockstep
            && self.windows.lookup(tick).is_none()
    }

    /// One control tick: the command answering `frame` and, every few ticks, telemetry.
    pub fn step(&mut self, frame: &SensorFrame) -> (JointCommand, Option<Telemetry>) {
        if self.role == Role::Leader {
            // No covering window (lockstep timeout, or real time with no leader): stop.
            self.cmd_vel = self.windows.lookup(frame.tick).unwrap_or([0.0; 3]);
            self.windows.prune(frame.tick);
        }
        let tau = self.stand.torques(frame);
        let cmd = JointCommand {
            robot: self.id,
            tick: frame.tick,
            mode: CommandMode::Torque,
            tau_nm: tau.to_vec(),
        };
        let telemetry = frame
            .tick
            .is_multiple_of(self.telemetry_every)
            .then(|| Telemetry {
                robot: self.id,
                tick: frame.tick,
                sim_time_s: frame.sim_time_s,
                controller: "stand".into(),
                cmd_vel: self.cmd_vel,
                base_height_m: frame.ground_truth.pos_m[2],
            });
        (cmd, telemetry)
    }
}
