//! The agent's per-tick step, as plain data in and out: sensor frame → joint command, telemetry,
//! and (every few ticks) the MPC request the process loop carries to its solver thread. The tick
//! is split in two ([`Agent::prepare`], [`Agent::act`]) so the supervisor decides between walking
//! and the stand fallback.
//!
//! MPC timing is on the sim-time tick, so lockstep runs are deterministic: every
//! `mpc_period_ticks` ticks the agent asks for a solve from the state of tick k, and the plan of
//! tick k is installed before the step of tick k + `mpc_period_ticks` (in lockstep the loop
//! waits for it there; in real time it installs whatever has arrived). The low-level step of
//! the ticks in between never waits.
//!
//! What the robot is told to do: a leader follows the operator's velocity windows on its own
//! key; a follower follows its own arm (Sec. III-A), reading no other key.

use crate::arm::{ArmModel, ArmWrench};
use crate::cmd_vel::WindowStore;
use crate::estimator::{Estimate, StateEstimator};
use crate::guidance::Guidance;
use crate::locomotion::{Locomotion, WalkDiag};
use crate::model::BodyModel;
use crate::mpc::{MpcInput, MpcPlan, MpcStatus};
use crate::stand::StandController;
use nalgebra::Vector3;
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::scenario::{ControllerKind, Payload, Role, Scenario, StepMode};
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
    /// Structured MPC solves that did not converge and were solved by clarabel.
    pub mpc_solver_fallbacks: u64,
    /// ZMP margins of the ticks with ≥ 3 stance feet.
    pub zmp_margins_m: Vec<f64>,
    /// Ticks spent in the stand fallback (no usable MPC plan).
    pub stand_fallback_ticks: u64,
    /// Joint-ticks with the commanded torque clipped at the limit (summed over the 12 joints).
    pub clipped_joint_ticks: u64,
    /// Lockstep: wall time waited for each plan that had not arrived at its due tick.
    pub plan_wait_ms: Vec<f64>,
}

impl AgentStats {
    /// Adds `other`'s statistics (of a controller that is replaced or finished) to these.
    pub fn absorb(&mut self, other: &AgentStats) {
        self.solve_ms.extend_from_slice(&other.solve_ms);
        self.mpc_failures += other.mpc_failures;
        self.mpc_solver_fallbacks += other.mpc_solver_fallbacks;
        self.zmp_margins_m.extend_from_slice(&other.zmp_margins_m);
        self.stand_fallback_ticks += other.stand_fallback_ticks;
        self.clipped_joint_ticks += other.clipped_joint_ticks;
        self.plan_wait_ms.extend_from_slice(&other.plan_wait_ms);
    }
}

enum Controller {
    Stand(StandController),
    /// Walking, with the stand controller as the safe fallback when no MPC plan is usable.
    Walk(Box<Locomotion>, StandController),
}

/// Which controller answers a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Drive {
    /// The stand controller of a standing scenario.
    Stand,
    /// The walking controller on its MPC plan.
    Walk,
    /// A walking scenario's stand controller, while no MPC plan is usable.
    StandFallback,
}

/// The first half of a tick, between [`Agent::prepare`] and [`Agent::act`].
pub struct Prepared {
    est: Estimate,
    wrench: Option<ArmWrench>,
    theta_psi: (f64, f64),
    cmd: [f64; 3],
    mpc_request: Option<MpcRequest>,
    /// Whether the walking controller has a usable plan (None: the stand controller).
    pub plan_usable: Option<bool>,
}

/// One tick's output.
pub struct StepOutput {
    /// The joint command answering the frame.
    pub command: JointCommand,
    /// Telemetry, every few ticks.
    pub telemetry: Option<Telemetry>,
    /// An MPC problem to solve, every `mpc_period_ticks` ticks.
    pub mpc_request: Option<MpcRequest>,
}

/// One robot's brain.
pub struct Agent {
    id: RobotId,
    role: Role,
    step_mode: StepMode,
    controller: Controller,
    estimator: StateEstimator,
    model: BodyModel,
    arm: ArmModel,
    guidance: Option<Guidance>,
    windows: WindowStore,
    telemetry_every: u64,
    pending_due: Option<u64>,
    last_status: &'static str,
    stats: AgentStats,
}

impl Agent {
    /// The agent of robot `id` in `scenario`.
    pub fn new(scenario: &Scenario, id: RobotId) -> Result<Self, AgentError> {
        let spec = scenario
            .robot_spec(id.0)
            .ok_or(AgentError::UnknownRobot(id))?;
        let c = &scenario.controller;
        let model = BodyModel::with_support(
            &scenario.robot,
            &scenario.arm,
            spec.arm_mount,
            c.walk.support,
        );
        let stand = StandController::new(
            &scenario.robot,
            &scenario.arm,
            c.stand_kp_nm_per_rad,
            c.stand_kd_nm_s_per_rad,
        );
        let controller = match c.kind {
            ControllerKind::Stand => Controller::Stand(stand),
            ControllerKind::Walk => Controller::Walk(
                Box::new(Locomotion::new(model.clone(), c.walk.clone(), c.mpc)),
                stand,
            ),
        };
        let rope = matches!(scenario.payload, Payload::Rope { .. });
        Ok(Self {
            id,
            role: spec.role,
            step_mode: scenario.step_mode,
            controller,
            estimator: StateEstimator::new(
                &scenario.robot,
                model.clone(),
                [spec.start.x_m, spec.start.y_m],
            ),
            model,
            arm: ArmModel::new(&scenario.arm, spec.arm_mount),
            guidance: (spec.role == Role::Follower)
                .then(|| Guidance::new(c.guidance.clone(), rope)),
            windows: WindowStore::default(),
            telemetry_every: c.telemetry_every_ticks,
            pending_due: None,
            last_status: "",
            stats: AgentStats::default(),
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
        self.last_status = match plan.status {
            MpcStatus::Solved => "solved",
            MpcStatus::AlmostSolved => "almost",
            MpcStatus::Failed => "failed",
        };
        if plan.status == MpcStatus::Failed {
            self.stats.mpc_failures += 1;
        }
        self.stats.mpc_solver_fallbacks += u64::from(plan.fallback);
        if let Controller::Walk(l, _) = &mut self.controller {
            l.set_plan(t_s, plan);
        }
    }

    /// The arm's tip-force estimate for this frame (eq. 6–8).
    pub fn arm_wrench(&self, frame: &SensorFrame, est: &Estimate) -> Option<ArmWrench> {
        self.arm.wrench(
            frame.arm_q_rad,
            frame.arm_dq_rad_s,
            &est.rot,
            &est.base_pos,
            &self.model.com_offset_b,
        )
    }

    /// The first half of a control tick: the state estimate, the arm's force, the velocity
    /// command and (every `mpc_period_ticks` ticks) the MPC request; then whether a plan is usable
    /// (None for the stand controller). The supervisor picks the [`Drive`] from that.
    pub fn prepare(&mut self, frame: &SensorFrame) -> Prepared {
        let scheduled = match &self.controller {
            Controller::Walk(l, _) => l.stance_left_s(frame.sim_time_s),
            Controller::Stand(_) => [Some(f64::INFINITY); 4],
        };
        let est: Estimate = self.estimator.update(frame, scheduled);
        let wrench = self.arm_wrench(frame, &est);
        let (theta, psi) = self.arm.guidance_angles(frame.arm_q_rad, &est.rot);
        let cmd = match (&mut self.guidance, self.role) {
            (Some(g), Role::Follower) => g.command(frame.sim_time_s, theta, psi),
            _ => {
                // No covering window (lockstep timeout, or real time with no leader): stop.
                let c = self.windows.lookup(frame.tick).unwrap_or([0.0; 3]);
                self.windows.prune(frame.tick);
                c
            }
        };
        let mut mpc_request = None;
        let plan_usable = match &mut self.controller {
            Controller::Stand(_) => None,
            Controller::Walk(l, _) => {
                let period = l.settings().mpc_period_ticks;
                if frame.tick.is_multiple_of(period) {
                    let input = l.mpc_input(&est, frame.sim_time_s, cmd, wrench.as_ref());
                    self.pending_due = Some(frame.tick + period);
                    mpc_request = Some(MpcRequest {
                        tick: frame.tick,
                        t_s: frame.sim_time_s,
                        due_tick: frame.tick + period,
                        input,
                    });
                }
                Some(l.has_valid_plan(frame.sim_time_s))
            }
        };
        Prepared {
            est,
            wrench,
            theta_psi: (theta, psi),
            cmd,
            mpc_request,
            plan_usable,
        }
    }

    /// The second half of a control tick: the torques of `drive` (a walking controller told
    /// anything but [`Drive::Walk`] falls back to standing), the command and the telemetry.
    pub fn act(&mut self, frame: &SensorFrame, prepared: Prepared, drive: Drive) -> StepOutput {
        let Prepared {
            est,
            wrench,
            theta_psi: (theta, psi),
            cmd,
            mpc_request,
            ..
        } = prepared;
        let mut walk_diag: Option<WalkDiag> = None;
        let (tau, name) = match &mut self.controller {
            Controller::Stand(s) => (s.torques(frame), "stand"),
            Controller::Walk(l, stand) => {
                if drive != Drive::Walk {
                    self.stats.stand_fallback_ticks += 1;
                    (stand.torques(frame), "stand-fallback")
                } else {
                    let (tau, diag) = l.torques(&est, frame.sim_time_s, cmd, wrench.as_ref());
                    if let Some(m) = diag.zmp_margin_m {
                        self.stats.zmp_margins_m.push(m);
                    }
                    self.stats.clipped_joint_ticks += u64::from(diag.clipped_joints);
                    walk_diag = Some(diag);
                    (tau, "walk")
                }
            }
        };
        let command = JointCommand {
            robot: self.id,
            tick: frame.tick,
            mode: CommandMode::Torque,
            tau_nm: tau.to_vec(),
        };
        let telemetry = frame.tick.is_multiple_of(self.telemetry_every).then(|| {
            let f = wrench.map_or(Vector3::zeros(), |w| w.f_world);
            let m = wrench.map_or(Vector3::zeros(), |w| w.tau_world);
            let (s, c) = est.rpy.z.sin_cos();
            Telemetry {
                robot: self.id,
                tick: frame.tick,
                sim_time_s: frame.sim_time_s,
                controller: name.into(),
                cmd_vel: cmd,
                base_pos_m: est.base_pos.into(),
                base_vel_m_s: est.base_vel.into(),
                zmp_margin_m: walk_diag.as_ref().and_then(|d| d.zmp_margin_m),
                zmp_xy_m: walk_diag.as_ref().map(|d| [d.zmp.x, d.zmp.y]),
                arm_force_world_n: f.into(),
                arm_moment_world_nm: m.into(),
                arm_force_longitudinal_n: c * f.x + s * f.y,
                arm_moment_sagittal_nm: -s * m.x + c * m.y,
                guidance_theta_psi_rad: [theta, psi],
                mpc_status: self.last_status.to_string(),
                stance: walk_diag.as_ref().map_or([true; 4], |d| d.stance),
                foot_contact: est.contact,
                late_feet: walk_diag.as_ref().map_or([false; 4], |d| d.late),
                normal_force_n: walk_diag.as_ref().map(|d| d.normal_force_n),
                mpc_zmp_slack_m: walk_diag.as_ref().and_then(|d| d.plan_zmp_slack_m),
                clipped_joints: walk_diag.as_ref().map_or(0, |d| d.clipped_joints),
                feet_m: est.feet_w.map(|p| [p.x, p.y, p.z]),
                com_xy_m: [est.com.x, est.com.y],
                yaw_rad: est.rpy.z,
                foot_force_w_n: est.foot_force_w.map(|f| f.into()),
                swing_target_m: walk_diag.as_ref().map(|d| d.swing_target.map(|p| p.into())),
                joint_q_rad: est.q,
                joint_dq_rad_s: est.dq,
                joint_tau_nm: std::array::from_fn(|leg| {
                    [tau[3 * leg], tau[3 * leg + 1], tau[3 * leg + 2]]
                }),
            }
        });
        StepOutput {
            command,
            telemetry,
            mpc_request,
        }
    }
}
