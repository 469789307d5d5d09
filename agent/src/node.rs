//! The agent's per-tick step, as plain data in and out: sensor frame → joint command (+
//! telemetry), and for walking the MPC requests and plans the binary carries to and from its
//! solver thread.
//!
//! MPC timing is on the sim-time tick, so lockstep runs are deterministic: every
//! `mpc_period_ticks` ticks the agent asks for a solve from the state of tick k, and the plan of
//! tick k is installed before the step of tick k + `mpc_period_ticks` (in lockstep the binary
//! waits for it there; in real time it installs whatever has arrived). The low-level step of
//! the ticks in between never waits.

use crate::cmd_vel::WindowStore;
use crate::estimator::{estimate, Estimate};
use crate::kinematics::LegKinematics;
use crate::locomotion::Locomotion;
use crate::model::BodyModel;
use crate::mpc::{MpcInput, MpcPlan, MpcStatus};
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

/// A solve to run: the plan is needed before the step of tick `due_tick`.
#[derive(Debug, Clone)]
pub struct MpcRequest {
    /// Tick of the state the problem was built from.
    pub tick: u64,
    /// Sim time of that state.
    pub t_s: f64,
    /// The tick before whose step the plan must be installed.
    pub due_tick: u64,
    /// The problem.
    pub input: MpcInput,
}

/// Running statistics the agent reports at the end.
#[derive(Debug, Clone, Default)]
pub struct AgentStats {
    /// MPC solve times.
    pub solve_ms: Vec<f64>,
    /// MPC solves that failed (fallback used).
    pub mpc_failures: u64,
    /// Smallest ZMP margin over ticks with ≥ 3 stance feet.
    pub zmp_margin_min_m: f64,
    /// Ticks with ≥ 3 stance feet.
    pub zmp_ticks: u64,
    /// Of those, ticks with the ZMP inside the support polygon.
    pub zmp_inside_ticks: u64,
    /// Ticks spent in the stand fallback (no usable MPC plan).
    pub stand_fallback_ticks: u64,
}

enum Controller {
    Stand(StandController),
    /// Walking, with the stand controller as the safe fallback when no MPC plan is usable.
    Walk(Box<Locomotion>, StandController),
}

/// One robot's brain.
pub struct Agent {
    id: RobotId,
    role: Role,
    step_mode: StepMode,
    controller: Controller,
    kin: LegKinematics,
    model: BodyModel,
    windows: WindowStore,
    telemetry_every: u64,
    cmd_vel: [f64; 3],
    pending_due: Option<u64>,
    last_zmp_margin: Option<f64>,
    last_zmp: Option<[f64; 2]>,
    last_stance: [bool; 4],
    stats: AgentStats,
}

impl Agent {
    /// The agent of robot `id` in `scenario`.
    pub fn new(scenario: &Scenario, id: RobotId) -> Result<Self, AgentError> {
        let spec = scenario
            .robot_spec(id.0)
            .ok_or(AgentError::UnknownRobot(id))?;
        let c = &scenario.controller;
        let model = BodyModel::new(&scenario.robot, &scenario.arm, spec.arm_mount);
        let stand = StandController::new(&scenario.robot, &scenario.arm, c.stand_kp_nm_per_rad, c.stand_kd_nm_s_per_rad);
        let controller = match c.kind {
            ControllerKind::Stand => Controller::Stand(stand),
            ControllerKind::Walk => Controller::Walk(Box::new(Locomotion::new(model.clone(), c.walk.clone())), stand),
        };
        Ok(Self {
            id,
            role: spec.role,
            step_mode: scenario.step_mode,
            controller,
            kin: LegKinematics::new(&scenario.robot),
            model,
            windows: WindowStore::default(),
            telemetry_every: c.telemetry_every_ticks,
            cmd_vel: [0.0; 3],
            pending_due: None,
            last_zmp_margin: None,
            last_zmp: None,
            last_stance: [true; 4],
            stats: AgentStats {
                zmp_margin_min_m: f64::INFINITY,
                ..Default::default()
            },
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

    /// Statistics so far.
    pub fn stats(&self) -> &AgentStats {
        &self.stats
    }

    /// The MPC's rigid-body model and settings, for the solver thread (None when standing).
    pub fn mpc_setup(&self) -> Option<(crate::mpc::MpcModel, crate::mpc::MpcSettings)> {
        match &self.controller {
            Controller::Walk(l, _) => Some((l.mpc_model(), l.settings().mpc.clone())),
            Controller::Stand(_) => None,
        }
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

    /// The tick of the outstanding MPC request whose plan must be installed before stepping
    /// `tick`, if any.
    pub fn plan_due(&self, tick: u64) -> Option<u64> {
        self.pending_due.filter(|due| *due <= tick)
    }

    /// Installs the plan of a request (solved from the state at `t_s`).
    pub fn install_plan(&mut self, t_s: f64, plan: MpcPlan) {
        self.pending_due = None;
        self.stats.solve_ms.push(plan.solve_time_s * 1e3);
        if plan.status == MpcStatus::Failed {
            self.stats.mpc_failures += 1;
        }
        if let Controller::Walk(l, _) = &mut self.controller {
            l.set_plan(t_s, plan);
        }
    }

    fn command_for(&mut self, tick: u64) -> [f64; 3] {
        if self.role == Role::Leader {
            // No covering window (lockstep timeout, or real time with no leader): stop.
            self.cmd_vel = self.windows.lookup(tick).unwrap_or([0.0; 3]);
            self.windows.prune(tick);
        }
        self.cmd_vel
    }

    /// The MPC problem to solve at this tick, if one is due (walking only, every
    /// `mpc_period_ticks` ticks).
    pub fn mpc_request(&mut self, frame: &SensorFrame) -> Option<MpcRequest> {
        let cmd = self.command_for(frame.tick);
        let Controller::Walk(l, _) = &mut self.controller else {
            return None;
        };
        let period = l.settings().mpc_period_ticks;
        if !frame.tick.is_multiple_of(period) {
            return None;
        }
        let est = estimate(frame, &self.kin, &self.model);
        let input = l.mpc_input(&est, frame.sim_time_s, cmd);
        self.pending_due = Some(frame.tick + period);
        Some(MpcRequest {
            tick: frame.tick,
            t_s: frame.sim_time_s,
            due_tick: frame.tick + period,
            input,
        })
    }

    /// One control tick: the command answering `frame` and, every few ticks, telemetry.
    pub fn step(&mut self, frame: &SensorFrame) -> (JointCommand, Option<Telemetry>) {
        let cmd = self.command_for(frame.tick);
        let est: Estimate = estimate(frame, &self.kin, &self.model);
        let (tau, name) = match &mut self.controller {
            Controller::Stand(s) => (s.torques(frame), "stand"),
            Controller::Walk(l, stand) if !l.has_valid_plan(frame.sim_time_s) => {
                self.stats.stand_fallback_ticks += 1;
                (stand.torques(frame), "stand-fallback")
            }
            Controller::Walk(l, _) => {
                let (tau, diag) = l.torques(&est, frame.sim_time_s, cmd);
                self.last_zmp_margin = diag.zmp_margin_m;
                self.last_zmp = Some([diag.zmp.x, diag.zmp.y]);
                self.last_stance = diag.stance;
                if let Some(m) = diag.zmp_margin_m {
                    self.stats.zmp_ticks += 1;
                    if m >= 0.0 {
                        self.stats.zmp_inside_ticks += 1;
                    }
                    self.stats.zmp_margin_min_m = self.stats.zmp_margin_min_m.min(m);
                }
                (tau, "walk")
            }
        };
        let command = JointCommand {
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
                controller: name.into(),
                cmd_vel: cmd,
                base_height_m: est.base_pos.z,
                zmp_margin_m: self.last_zmp_margin,
                zmp_xy_m: self.last_zmp,
                stance: self.last_stance,
                feet_xy_m: est.feet_w.map(|f| [f.x, f.y]),
                com_xy_m: [est.com.x, est.com.y],
            });
        (command, telemetry)
    }
}
