//! One robot's supervisor: which mode the agent is in, and every transition between modes, in
//! one place. The loop hands it each sensor frame it answers; it returns what to send.
//!
//! ```text
//! restart, joining lying ──▶ Rise ──2 s──▶ StandUp ──stood up (≥ 1 s) or 4 s──▶ Control
//! restart, joining standing ──────────────▶ StandUp ──collapsed (or far from home at 4 s)──▶ Rise
//! restart, not joining ──▶ Control: Walk ⇄ StandFallback (no usable plan), or Stand
//! any mode ──real time, stale data──▶ Safe ──frames back for 100 ms──▶ restart
//! ```

use super::worker::MpcWorker;
use super::RunError;
use crate::node::{AgentStats, Drive, StepOutput};
use crate::recovery::{
    off_home, stood_up, RiseStart, StandUp, COLLAPSED_OFF_HOME_RAD, RECOVER_MAX_S, RECOVER_MIN_S,
    RISE_IF_OFF_HOME_RAD, RISE_S,
};
use crate::Agent;
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::scenario::{Role, Scenario, StepMode};
use pacc_protocol::RobotId;

/// What the agent is doing, as [`Supervisor::mode`] tells it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Joined a running episode lying down: rising through the crouch (joint PD on a path).
    Rise,
    /// Joined a running episode: the stand controller holds the robot until it stands.
    StandUp,
    /// The scenario's controller, by what answered the last tick.
    Control(Drive),
    /// Real time, stale sensor data: the robot was damped; the next frame restarts the agent.
    Safe,
}

/// A mode with its own state.
enum State {
    Rise {
        up: Box<StandUp>,
        start: RiseStart,
    },
    StandUp {
        up: Box<StandUp>,
        since: f64,
    },
    Control {
        drive: Drive,
    },
    /// Keeps the stand-up controller of the mode it left, for its statistics.
    Safe {
        up: Option<Box<StandUp>>,
    },
}

/// One tick's answer.
pub struct Tick {
    /// The joint command answering the frame.
    pub command: JointCommand,
    /// Telemetry, every few ticks (never while rising).
    pub telemetry: Option<Telemetry>,
}

/// The robot's controllers, the MPC thread, and the mode they are in.
pub struct Supervisor {
    scenario: Scenario,
    id: RobotId,
    agent: Agent,
    worker: Option<MpcWorker>,
    state: State,
    /// Statistics of the controllers retired so far, and the waits for plans.
    retired: AgentStats,
}

impl Supervisor {
    /// The supervisor of robot `id` in `scenario`, starting with the scenario's controller.
    pub fn new(scenario: &Scenario, id: RobotId) -> Result<Self, RunError> {
        let agent = Agent::new(scenario, id)?;
        let worker = match agent.mpc_setup() {
            Some((model, settings)) => Some(MpcWorker::spawn(model, settings)?),
            None => None,
        };
        let state = State::Control {
            drive: if worker.is_some() {
                Drive::Walk
            } else {
                Drive::Stand
            },
        };
        Ok(Self {
            scenario: scenario.clone(),
            id,
            agent,
            worker,
            state,
            retired: AgentStats::default(),
        })
    }

    /// The robot.
    pub fn id(&self) -> RobotId {
        self.id
    }

    /// The robot's role.
    pub fn role(&self) -> Role {
        self.agent.role()
    }

    /// The scenario it runs.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// Whether the scenario steps in lockstep.
    pub fn lockstep(&self) -> bool {
        self.scenario.step_mode == StepMode::Lockstep
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        match &self.state {
            State::Rise { .. } => Mode::Rise,
            State::StandUp { .. } => Mode::StandUp,
            State::Control { drive } => Mode::Control(*drive),
            State::Safe { .. } => Mode::Safe,
        }
    }

    /// Whether the robot was made safe for stale sensor data.
    pub fn is_safe(&self) -> bool {
        matches!(self.state, State::Safe { .. })
    }

    /// Stale sensor data: the robot is made safe (the caller sends the `Damp` command).
    pub fn make_safe(&mut self) {
        let up = match std::mem::replace(&mut self.state, State::Safe { up: None }) {
            State::Rise { up, .. } | State::StandUp { up, .. } => Some(up),
            State::Safe { up } => up,
            State::Control { .. } => None,
        };
        self.state = State::Safe { up };
    }

    /// Starts afresh (new controller, new MPC thread). `join`: the frame of a running episode
    /// it joins, when the robot must stand up first. Returns whether it lies (rises first).
    pub fn restart(&mut self, join: Option<&SensorFrame>) -> Result<bool, RunError> {
        self.retired.absorb(self.agent.stats());
        let mut fresh = Self::new(&self.scenario, self.id)?;
        fresh.retired = std::mem::take(&mut self.retired);
        if let Some(frame) = join {
            if let Some(up) = StandUp::for_join(&self.scenario, self.id)? {
                let up = Box::new(up);
                fresh.state = if off_home(frame, up.home()) > RISE_IF_OFF_HOME_RAD {
                    State::Rise {
                        up,
                        start: RiseStart::at(frame),
                    }
                } else {
                    State::StandUp {
                        up,
                        since: frame.sim_time_s,
                    }
                };
            }
        }
        *self = fresh;
        Ok(matches!(self.state, State::Rise { .. }))
    }

    /// Takes a velocity window from the leader.
    pub fn on_window(&mut self, w: VelocityWindow) {
        match &mut self.state {
            State::Rise { up, .. } | State::StandUp { up, .. } | State::Safe { up: Some(up) } => {
                up.stand_mut().on_window(w)
            }
            State::Control { .. } | State::Safe { up: None } => {}
        }
        self.agent.on_window(w);
    }

    /// Whether to wait for a velocity window before answering `tick` (a lockstep leader).
    pub fn needs_cmd_vel(&self, tick: u64) -> bool {
        self.agent.needs_cmd_vel(tick)
    }

    /// Answers one sensor frame, moving between modes as the frame says.
    pub fn step(&mut self, frame: &SensorFrame) -> Result<Tick, RunError> {
        match std::mem::replace(&mut self.state, State::Safe { up: None }) {
            State::Rise { up, start } if frame.sim_time_s - start.t0 < RISE_S => {
                let tau_nm = up.rise_torques(&start, frame);
                self.state = State::Rise { up, start };
                Ok(Tick {
                    command: JointCommand {
                        robot: self.id,
                        tick: frame.tick,
                        mode: CommandMode::Torque,
                        tau_nm,
                    },
                    telemetry: None,
                })
            }
            // The rise is over: the stand controller holds the robot from this frame on.
            State::Rise { up, .. } => self.stand_up(up, frame.sim_time_s, frame),
            State::StandUp { up, since } => self.stand_up(up, since, frame),
            // Safe is left by a restart before any frame is answered.
            State::Control { .. } | State::Safe { .. } => self.control(frame),
        }
    }

    /// The stand controller holds the robot (standing up since `since`) until it stands.
    fn stand_up(
        &mut self,
        mut up: Box<StandUp>,
        since: f64,
        frame: &SensorFrame,
    ) -> Result<Tick, RunError> {
        let home = *up.home();
        let t = frame.sim_time_s - since;
        let off = off_home(frame, &home);
        if off > COLLAPSED_OFF_HOME_RAD || (t >= RECOVER_MAX_S && off > RISE_IF_OFF_HOME_RAD) {
            // Collapsed while standing, or still far from standing: rise again from here.
            let (out, _) = drive(up.stand_mut(), frame);
            tracing::warn!(
                tick = frame.tick,
                off_home_rad = off,
                "not standing: rising again"
            );
            self.state = State::Rise {
                up,
                start: RiseStart::at(frame),
            };
            return self.send(out);
        }
        if t >= RECOVER_MAX_S || (t >= RECOVER_MIN_S && stood_up(frame, &home)) {
            tracing::warn!(
                tick = frame.tick,
                stood_s = t,
                standing = stood_up(frame, &home),
                "stood up: walking again"
            );
            self.retired.absorb(up.stand().stats());
            return self.control(frame);
        }
        let (out, _) = drive(up.stand_mut(), frame);
        self.state = State::StandUp { up, since };
        self.send(out)
    }

    /// The scenario's controller: installs the plans due (lockstep: exactly the one due at this
    /// tick; real time: whatever has arrived), then walks, falls back to standing, or stands.
    fn control(&mut self, frame: &SensorFrame) -> Result<Tick, RunError> {
        if self.lockstep() {
            if self.agent.plan_due(frame.tick).is_some() {
                let worker = self.worker.as_ref().ok_or(RunError::MpcTimeout)?;
                let ((t, plan), waited) = worker.wait()?;
                if let Some(d) = waited {
                    self.retired.plan_wait_ms.push(d.as_secs_f64() * 1e3);
                }
                self.agent.install_plan(t, plan);
            }
        } else if let Some(worker) = &self.worker {
            while let Some((t, plan)) = worker.try_take() {
                self.agent.install_plan(t, plan);
            }
        }
        let (out, drive) = drive(&mut self.agent, frame);
        self.state = State::Control { drive };
        self.send(out)
    }

    /// Carries a step's MPC request to the solver thread; the rest is the answer.
    fn send(&self, out: StepOutput) -> Result<Tick, RunError> {
        if let Some(req) = out.mpc_request {
            if let Some(worker) = &self.worker {
                worker.send(req)?;
            }
        }
        Ok(Tick {
            command: out.command,
            telemetry: out.telemetry,
        })
    }

    /// The statistics of every controller this supervisor ran.
    pub fn finish(mut self) -> AgentStats {
        self.retired.absorb(self.agent.stats());
        match &self.state {
            State::Rise { up, .. } | State::StandUp { up, .. } | State::Safe { up: Some(up) } => {
                self.retired.absorb(up.stand().stats())
            }
            State::Control { .. } | State::Safe { up: None } => {}
        }
        self.retired
    }
}

/// One tick of `agent`: walking on a usable plan, else its stand fallback (or its stand
/// controller).
fn drive(agent: &mut Agent, frame: &SensorFrame) -> (StepOutput, Drive) {
    let prepared = agent.prepare(frame);
    let drive = match prepared.plan_usable {
        None => Drive::Stand,
        Some(true) => Drive::Walk,
        Some(false) => Drive::StandFallback,
    };
    (agent.act(frame, prepared, drive), drive)
}

#[cfg(test)]
#[path = "supervisor_tests.rs"]
mod tests;
