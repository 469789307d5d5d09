//! The MuJoCo world of a scenario through FFI (mujoco-rs): build, read sensors, apply torques,
//! step. Everything here is synchronous and single-threaded; determinism follows.
//!
//! - `handles`: where each robot's joints, actuators and sensors sit in the compiled model.
//! - `sensors`: the sensor frame an agent receives, and the feet's contact forces.
//! - `noise`: the sensors' errors of the scenario's `[sensors]`.
//! - `payload`: the payload's state, the terrain beneath it, the hook forces, the human.
//! - `kinematics`: poses, centres of mass and Jacobians for the tests against the agent's
//!   models.
//! - `scene`: what the bodies look like and where they are, for viewers.
//! - `snapshot`: instants of a run worth rendering.

mod handles;
mod kinematics;
mod noise;
mod payload;
mod scene;
mod sensors;
mod snapshot;

pub use payload::PayloadState;
pub use sensors::CONTACT_THRESHOLD_N;
pub use snapshot::{Snapshot, SnapshotFile};

use crate::mjcf::{carriers, settling_xml, world_xml, Fit, WorldError};
use handles::{handles, RobotHandles};
use mujoco_rs::prelude::*;
use pacc_protocol::scenario::Scenario;
use pacc_protocol::RobotId;
use payload::{payload_handles, PayloadHandles};
use std::sync::Arc;

/// Why the world could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BuildError {
    /// The scenario asks for something not built yet.
    #[error(transparent)]
    World(#[from] WorldError),
    /// MuJoCo refused the generated model.
    #[error("MuJoCo could not compile the world: {0}")]
    Compile(String),
    /// A named element is missing from the compiled model (a bug of the MJCF writer).
    #[error("element {0:?} missing from the compiled model")]
    Missing(String),
}

/// Planar-free ground-truth base pose of one robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BasePose {
    /// Trunk position.
    pub pos_m: [f64; 3],
    /// Trunk orientation (w, x, y, z).
    pub quat_wxyz: [f64; 4],
    /// Trunk linear velocity in the world.
    pub lin_vel_m_s: [f64; 3],
}

/// Stiffness of the safe mode's pull to the crouch pose: soft, so that the robot sits down
/// rather than springs into the pose.
pub const SIT_KP_NM_PER_RAD: f64 = 20.0;
/// Damping of the safe mode.
pub const SIT_KD_NM_S_PER_RAD: f64 = 5.0;

/// The simulated world.
pub struct World {
    xml: String,
    data: MjData<Arc<MjModel>>,
    /// Scratch state for the viewers' body poses: the kinematics of the current positions,
    /// computed apart so that the simulation's own state is never touched.
    view_data: MjData<Arc<MjModel>>,
    robots: Vec<RobotHandles>,
    payload: Option<PayloadHandles>,
    floor_geoms: Vec<usize>,
    steps_per_tick: u64,
    physics_steps: u64,
    sensor_errors: noise::SensorErrors,
}

impl World {
    /// Builds the world of `scenario` and puts every robot in its home pose.
    pub fn new(scenario: &Scenario) -> Result<Self, BuildError> {
        let fit = if carriers(scenario)?.is_empty() {
            None
        } else {
            Some(Self::settle_hooks(scenario)?)
        };
        let mut w = Self::build(&world_xml(scenario, fit.as_ref())?, scenario, fit.as_ref())?;
        if fit.is_some() {
            w.settle_payload(1.0);
        }
        Ok(w)
    }

    /// Stage one of a payload world: hang each carrier's share on its hook, hold the robots,
    /// let the arms settle, and measure where the hooks end up.
    fn settle_hooks(scenario: &Scenario) -> Result<Fit, BuildError> {
        let mut w = Self::build(&settling_xml(scenario)?, scenario, None)?;
        w.hold_and_settle(4.0);
        let mut fit = Fit::default();
        for (i, r) in w.robots.iter().enumerate() {
            let q = w.data.qpos();
            fit.arm_q.insert(
                r.id.0,
                [q[r.arm_qpos[0]], q[r.arm_qpos[1]], q[r.arm_qpos[2]]],
            );
            fit.hooks.insert(r.id.0, w.hook_position(i));
        }
        Ok(fit)
    }

    fn build(xml: &str, scenario: &Scenario, fit: Option<&Fit>) -> Result<Self, BuildError> {
        let model = Arc::new(
            MjModel::from_xml_string(xml).map_err(|e| BuildError::Compile(e.to_string()))?,
        );
        let mut robots = Vec::new();
        for spec in &scenario.robots {
            robots.push(handles(&model, RobotId(spec.id), scenario)?);
        }
        let mut data = MjData::new(model.clone());
        let home = scenario.robot.home_q_rad;
        for r in &robots {
            let qpos = data.qpos_mut();
            for (i, adr) in r.leg_qpos.iter().enumerate() {
                qpos[*adr] = home[i % 3];
            }
            if let Some(q) = fit.and_then(|f| f.arm_q.get(&r.id.0)) {
                for (adr, v) in r.arm_qpos.iter().zip(q) {
                    qpos[*adr] = *v;
                }
            }
        }
        data.forward();
        let payload = if fit.is_some() {
            payload_handles(&model, scenario, fit)?
        } else {
            None
        };
        // Every geom that is neither a robot's nor the payload's is ground or terrain.
        let mut floor_geoms = Vec::new();
        for g in 0..model.ffi().ngeom as usize {
            let name = model.id_to_name(MjtObjBase::mjOBJ_GEOM, g).unwrap_or("");
            if crate::names::is_ground(name) {
                floor_geoms.push(g);
            }
        }
        Ok(Self {
            xml: xml.to_string(),
            view_data: MjData::new(model.clone()),
            data,
            robots,
            payload,
            floor_geoms,
            steps_per_tick: scenario.physics_steps_per_tick(),
            physics_steps: 0,
            sensor_errors: noise::SensorErrors::new(scenario.sensors, scenario.seed),
        })
    }

    /// The robots, in scenario order.
    pub fn robot_ids(&self) -> Vec<RobotId> {
        self.robots.iter().map(|r| r.id).collect()
    }

    /// Simulated time.
    pub fn time_s(&self) -> f64 {
        self.data.ffi().time
    }

    /// Physics steps taken so far.
    pub fn physics_steps(&self) -> u64 {
        self.physics_steps
    }

    /// Applies leg torques to robot `idx`, clipped to the actuator limits.
    pub fn set_torques(&mut self, idx: usize, tau_nm: &[f64]) {
        let r = &self.robots[idx];
        let ctrl = self.data.ctrl_mut();
        for (i, (adr, tau)) in r.actuators.iter().zip(tau_nm).enumerate() {
            ctrl[*adr] = tau.clamp(-r.torque_limit[i], r.torque_limit[i]);
        }
    }

    /// The safe mode of robot `idx`, as a quadruped's own low-level controller does when its
    /// commands stop: it sits down under damping, τ = kp·(q_crouch − q) − kd·q̇ on every leg
    /// joint. The soft pull folds the legs under the hips so that the trunk comes down level on
    /// its feet; pure damping lets the legs splay and can roll a moving robot over.
    pub fn sit_down(&mut self, idx: usize) {
        let r = &self.robots[idx];
        let (qpos, qvel) = (self.data.qpos(), self.data.qvel());
        let tau: [f64; pacc_protocol::messages::N_LEG_JOINTS] = std::array::from_fn(|i| {
            SIT_KP_NM_PER_RAD * (r.crouch_q[i] - qpos[r.leg_qpos[i]])
                - SIT_KD_NM_S_PER_RAD * qvel[r.leg_dof[i]]
        });
        self.set_torques(idx, &tau);
    }

    /// Steps one control tick (control_dt / physics_dt physics steps).
    pub fn step_tick(&mut self) {
        for _ in 0..self.steps_per_tick {
            self.data.step();
        }
        self.physics_steps += self.steps_per_tick;
    }

    /// Ground-truth base pose of robot `idx`.
    pub fn base_pose(&self, idx: usize) -> BasePose {
        let r = &self.robots[idx];
        let q = &self.data.qpos()[r.qpos_adr..r.qpos_adr + 7];
        let v = &self.data.qvel()[r.dof_adr..r.dof_adr + 3];
        BasePose {
            pos_m: [q[0], q[1], q[2]],
            quat_wxyz: [q[3], q[4], q[5], q[6]],
            lin_vel_m_s: [v[0], v[1], v[2]],
        }
    }

    /// Generalized position of robot `idx`: base xyz, quaternion, 12 leg joints, 3 arm joints.
    pub fn robot_qpos(&self, idx: usize) -> Vec<f64> {
        let r = &self.robots[idx];
        let q = self.data.qpos();
        let mut out: Vec<f64> = q[r.qpos_adr..r.qpos_adr + 7].to_vec();
        out.extend(r.leg_qpos.iter().map(|a| q[*a]));
        out.extend(r.arm_qpos.iter().map(|a| q[*a]));
        out
    }

    /// Brings the arms and the payload to rest in their loaded equilibrium before the run: the
    /// robots are held in their start pose (trunks and legs reset after every step) while the
    /// passive arm joints and the payload settle with extra numerical damping; then every
    /// velocity is zeroed. Deterministic, and the run starts from a static state instead of
    /// dropping the payload onto the springs at t = 0.
    pub fn settle_payload(&mut self, seconds: f64) {
        if self.payload.is_some() {
            self.hold_and_settle(seconds);
        }
    }

    fn hook_position(&self, idx: usize) -> [f64; 3] {
        self.data.site_xpos()[self.robots[idx].hook_site]
    }

    /// Holds every trunk and leg in place and damps everything else to rest.
    fn hold_and_settle(&mut self, seconds: f64) {
        let held: Vec<(Vec<usize>, Vec<f64>)> = self
            .robots
            .iter()
            .map(|r| {
                let mut adrs: Vec<usize> = (r.qpos_adr..r.qpos_adr + 7).collect();
                adrs.extend_from_slice(&r.leg_qpos);
                let q = self.data.qpos();
                let values = adrs.iter().map(|a| q[*a]).collect();
                (adrs, values)
            })
            .collect();
        let frozen_dofs: Vec<usize> = self
            .robots
            .iter()
            .flat_map(|r| (r.dof_adr..r.dof_adr + 6).chain(r.leg_dof.iter().copied()))
            .collect();
        let dt = self.data.model().opt().timestep;
        let steps = (seconds / dt).round() as usize;
        self.data.ctrl_mut().iter_mut().for_each(|c| *c = 0.0);
        for _ in 0..steps {
            self.data.step();
            let q = self.data.qpos_mut();
            for (adrs, values) in &held {
                for (a, v) in adrs.iter().zip(values) {
                    q[*a] = *v;
                }
            }
            let qvel = self.data.qvel_mut();
            qvel.iter_mut().for_each(|v| *v *= 0.98);
            for d in &frozen_dofs {
                qvel[*d] = 0.0;
            }
        }
        self.data.qvel_mut().iter_mut().for_each(|v| *v = 0.0);
        // SAFETY: plain field write on the data we own; no pointer is involved.
        unsafe {
            self.data.ffi_mut().time = 0.0;
        }
        self.data.forward();
    }

    /// The MJCF text this world was compiled from.
    pub fn xml(&self) -> &str {
        &self.xml
    }
}
