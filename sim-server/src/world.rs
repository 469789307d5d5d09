//! The MuJoCo world of a scenario through FFI (mujoco-rs): build, read sensors, apply torques,
//! step. Everything here is synchronous and single-threaded; determinism follows.

use crate::mjcf::{
    carriers, hook_eq_name, human_hand_start, settling_xml, world_xml, Carrier, Fit, WorldError,
    HUMAN_HAND, PAYLOAD,
};
use crate::names::Names;
use mujoco_rs::prelude::*;
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::messages::sim_to_agent::{GroundTruthBase, Imu, SensorFrame};
use pacc_protocol::messages::{N_ARM_JOINTS, N_LEGS, N_LEG_JOINTS};
use pacc_protocol::scenario::Scenario;
use pacc_protocol::RobotId;
use std::sync::Arc;

/// Touch-sensor force above which a foot counts as in contact.
pub const CONTACT_THRESHOLD_N: f64 = 1.0;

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

#[derive(Debug, Clone)]
struct SensorAdr {
    q: [usize; N_LEG_JOINTS],
    dq: [usize; N_LEG_JOINTS],
    arm_q: [usize; N_ARM_JOINTS],
    arm_dq: [usize; N_ARM_JOINTS],
    quat: usize,
    gyro: usize,
    accel: usize,
    pos: usize,
    linvel: usize,
    touch: [usize; N_LEGS],
}

/// Indices of one robot in the compiled model.
#[derive(Debug, Clone)]
struct RobotHandles {
    id: RobotId,
    feet: [usize; N_LEGS],
    hook_site: usize,
    trunk_body: usize,
    qpos_adr: usize,
    dof_adr: usize,
    leg_qpos: [usize; N_LEG_JOINTS],
    leg_dof: [usize; N_LEG_JOINTS],
    arm_qpos: [usize; N_ARM_JOINTS],
    actuators: [usize; N_LEG_JOINTS],
    torque_limit: [f64; N_LEG_JOINTS],
    sensors: SensorAdr,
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

/// The payload and the human's hand, when the scenario has them.
#[derive(Debug, Clone)]
struct PayloadHandles {
    body: usize,
    /// Every geom of the payload body (a bar, a box, or a frame's spokes).
    geoms: Vec<usize>,
    /// (carrier, equality id) of each hook.
    hooks: Vec<(Carrier, usize)>,
    /// Mocap index of the human's hand.
    hand_mocap: Option<usize>,
    /// Human hand pose: x, y, z, heading.
    hand: [f64; 4],
}

/// The simulated world.
pub struct World {
    xml: String,
    data: MjData<Arc<MjModel>>,
    robots: Vec<RobotHandles>,
    payload: Option<PayloadHandles>,
    floor_geoms: Vec<usize>,
    steps_per_tick: u64,
    physics_steps: u64,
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
            if name == "floor" || name.starts_with("pallet") || name.starts_with("rock") {
                floor_geoms.push(g);
            }
        }
        Ok(Self {
            xml: xml.to_string(),
            data,
            robots,
            payload,
            floor_geoms,
            steps_per_tick: scenario.physics_steps_per_tick(),
            physics_steps: 0,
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

    /// The sensor frame of robot number `idx` (scenario order) for `tick`.
    pub fn sensor_frame(&self, idx: usize, tick: u64) -> SensorFrame {
        let r = &self.robots[idx];
        let sd = self.data.sensordata();
        let s = &r.sensors;
        let pick = |adr: usize| sd[adr];
        let pick3 = |adr: usize| [sd[adr], sd[adr + 1], sd[adr + 2]];
        let mut quat = [sd[s.quat], sd[s.quat + 1], sd[s.quat + 2], sd[s.quat + 3]];
        let n = quat.iter().map(|v| v * v).sum::<f64>().sqrt();
        quat.iter_mut().for_each(|v| *v /= n);
        let touch = s.touch.map(pick);
        SensorFrame {
            robot: r.id,
            tick,
            sim_time_s: self.time_s(),
            leg_q_rad: s.q.map(pick),
            leg_dq_rad_s: s.dq.map(pick),
            arm_q_rad: s.arm_q.map(pick),
            arm_dq_rad_s: s.arm_dq.map(pick),
            imu: Imu {
                quat_wxyz: quat,
                gyro_rad_s: pick3(s.gyro),
                accel_m_s2: pick3(s.accel),
            },
            foot_contact: touch.map(|f| f > CONTACT_THRESHOLD_N),
            foot_force_n: touch,
            foot_force_b_n: self.foot_forces_b(idx),
            ground_truth: GroundTruthBase {
                pos_m: pick3(s.pos),
                lin_vel_m_s: pick3(s.linvel),
            },
        }
    }

    /// Applies leg torques to robot `idx`, clipped to the actuator limits.
    pub fn set_torques(&mut self, idx: usize, tau_nm: &[f64]) {
        let r = &self.robots[idx];
        let ctrl = self.data.ctrl_mut();
        for (i, (adr, tau)) in r.actuators.iter().zip(tau_nm).enumerate() {
            ctrl[*adr] = tau.clamp(-r.torque_limit[i], r.torque_limit[i]);
        }
    }

    /// Damping mode for robot `idx`: τ = −kd·q̇ on every leg joint.
    pub fn set_damping(&mut self, idx: usize, kd_nm_s_per_rad: f64) {
        let r = self.robots[idx].clone();
        let tau: Vec<f64> = {
            let qvel = self.data.qvel();
            r.leg_dof
                .iter()
                .map(|d| -kd_nm_s_per_rad * qvel[*d])
                .collect()
        };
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
}

impl World {
    /// Puts robot `idx` at a pose with the given leg joint angles and recomputes kinematics
    /// (for tests that compare the agent's models with MuJoCo's).
    pub fn set_configuration(
        &mut self,
        idx: usize,
        pos: [f64; 3],
        quat_wxyz: [f64; 4],
        leg_q: &[f64; N_LEG_JOINTS],
    ) {
        let r = self.robots[idx].clone();
        let qpos = self.data.qpos_mut();
        qpos[r.qpos_adr..r.qpos_adr + 3].copy_from_slice(&pos);
        qpos[r.qpos_adr + 3..r.qpos_adr + 7].copy_from_slice(&quat_wxyz);
        for (adr, q) in r.leg_qpos.iter().zip(leg_q) {
            qpos[*adr] = *q;
        }
        self.data.forward();
    }

    /// Ground-truth centre of mass of robot `idx` (trunk, legs and arm; world frame).
    pub fn robot_com(&self, idx: usize) -> [f64; 3] {
        self.data.subtree_com()[self.robots[idx].trunk_body]
    }

    /// Mass of robot `idx` (trunk, legs and arm).
    pub fn robot_mass(&self, idx: usize) -> f64 {
        self.data.model().body_subtreemass()[self.robots[idx].trunk_body]
    }

    /// World position of robot `idx`'s foot sphere centre.
    pub fn foot_position(&self, idx: usize, leg: usize) -> [f64; 3] {
        self.data.geom_xpos()[self.robots[idx].feet[leg]]
    }

    /// The ground's force on each of robot `idx`'s feet (world frame), summed over the foot's
    /// contacts; zero for a foot in the air.
    pub fn foot_forces_world(&self, idx: usize) -> [[f64; 3]; N_LEGS] {
        let feet = self.robots[idx].feet;
        let mut out = [[0.0; 3]; N_LEGS];
        for (i, c) in self.contacts().iter().enumerate() {
            let (a, b) = (c.geom[0] as usize, c.geom[1] as usize);
            let Some(leg) = feet.iter().position(|f| *f == a || *f == b) else {
                continue;
            };
            // The force in the contact frame (normal, tangent, tangent), acting on the second
            // geom; the frame's rows are its axes in the world.
            let f = self.data.contact_force(i);
            let sign = if feet[leg] == b { 1.0 } else { -1.0 };
            for (k, o) in out[leg].iter_mut().enumerate() {
                *o += sign * (0..3).map(|j| f[j] * c.frame[3 * j + k]).sum::<f64>();
            }
        }
        out
    }

    /// [`Self::foot_forces_world`] in robot `idx`'s trunk frame (what a foot force sensor or
    /// a joint-torque estimate gives).
    fn foot_forces_b(&self, idx: usize) -> [[f64; 3]; N_LEGS] {
        // xmat is the trunk-to-world rotation, row-major.
        let r = Matrix3::from_row_slice(&self.data.xmat()[self.robots[idx].trunk_body]);
        self.foot_forces_world(idx)
            .map(|f| (r.transpose() * Vector3::from(f)).into())
    }

    /// The contacts of the last step.
    fn contacts(&self) -> &[mujoco_rs::mujoco_c::mjContact] {
        let d = self.data.ffi();
        // SAFETY: `contact` holds `ncon` initialized entries after mj_step / mj_forward, and
        // they live as long as `self.data`.
        unsafe { std::slice::from_raw_parts(d.contact, d.ncon.max(0) as usize) }
    }

    /// World-frame translational Jacobian of the foot centre w.r.t. the leg's three joints
    /// (3×3, row-major).
    pub fn foot_jacobian(&self, idx: usize, leg: usize) -> [[f64; 3]; 3] {
        let r = &self.robots[idx];
        let (jacp, _) = self.data.jac_geom(true, false, r.feet[leg]);
        let nv = self.data.qvel().len();
        let mut j = [[0.0; 3]; 3];
        for (row, jr) in j.iter_mut().enumerate() {
            for (col, v) in jr.iter_mut().enumerate() {
                *v = jacp[row * nv + r.leg_dof[3 * leg + col]];
            }
        }
        j
    }
}

fn payload_handles(
    model: &MjModel,
    scenario: &Scenario,
    fit: Option<&Fit>,
) -> Result<Option<PayloadHandles>, BuildError> {
    let cs = carriers(scenario)?;
    if cs.is_empty() {
        return Ok(None);
    }
    let find = |ty: MjtObjBase, name: &str| {
        model
            .name_to_id(ty, name)
            .ok_or(BuildError::Missing(name.to_string()))
    };
    let body = find(MjtObjBase::mjOBJ_BODY, PAYLOAD)?;
    let geoms: Vec<usize> = (0..model.ffi().ngeom as usize)
        .filter(|g| model.geom_bodyid()[*g] as usize == body)
        .collect();
    if geoms.is_empty() {
        return Err(BuildError::Missing(format!("a geom of body {PAYLOAD:?}")));
    }
    let mut hooks = Vec::new();
    for (i, c) in cs.iter().enumerate() {
        if let Some(eq) = model.name_to_id(MjtObjBase::mjOBJ_EQUALITY, &hook_eq_name(i)) {
            hooks.push((*c, eq));
        }
    }
    let (hand_mocap, hand) = if cs.contains(&Carrier::Human) {
        let b = find(MjtObjBase::mjOBJ_BODY, HUMAN_HAND)?;
        let len = match scenario.payload {
            pacc_protocol::scenario::Payload::RigidBar {
                length_m: Some(l), ..
            } => l,
            _ => 1.0,
        };
        let (p, yaw) = human_hand_start(scenario, len, fit);
        (
            Some(model.body_mocapid()[b] as usize),
            [p[0], p[1], p[2], yaw],
        )
    } else {
        (None, [0.0; 4])
    };
    Ok(Some(PayloadHandles {
        body,
        geoms,
        hooks,
        hand_mocap,
        hand,
    }))
}

/// One rendered instant of a run (see the `pacc-snapshots` binary).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// Simulated time.
    pub time_s: f64,
    /// Generalized positions.
    pub qpos: Vec<f64>,
    /// Mocap body positions.
    pub mocap_pos: Vec<[f64; 3]>,
    /// Mocap body orientations.
    pub mocap_quat: Vec<[f64; 4]>,
}

/// Snapshots of a run with the world they belong to.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct SnapshotFile {
    /// The MJCF of the world.
    pub xml: String,
    /// The instants, in time order.
    pub snapshots: Vec<Snapshot>,
}

/// The payload's state at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PayloadState {
    /// Payload body position.
    pub pos_m: [f64; 3],
    /// Lowest point of the payload geometry (approximate: its bounding sphere's bottom).
    pub bottom_z_m: f64,
    /// Height of the payload's lowest point above the terrain beneath it (the floor, a pallet
    /// or a rock): its clearance.
    pub clearance_m: f64,
    /// Whether the payload touches the ground or the terrain.
    pub touching_ground: bool,
}

impl World {
    /// The force each hook's constraint applies on its carrier (world frame), in carrier order:
    /// what the payload does to the arm tip (the ground truth of eq. (6)).
    pub fn hook_forces(&self) -> Vec<(Carrier, [f64; 3])> {
        let Some(p) = &self.payload else {
            return Vec::new();
        };
        let types = self.data.efc_type();
        let ids = self.data.efc_id();
        // SAFETY: efc_force is computed by mj_step / mj_forward, which ran before any read.
        let force = unsafe { self.data.efc_force() };
        p.hooks
            .iter()
            .map(|(c, eq)| {
                let mut f = [0.0; 3];
                let mut k = 0;
                for i in 0..types.len() {
                    if types[i] == MjtConstraint::mjCNSTR_EQUALITY
                        && ids[i] as usize == *eq
                        && k < 3
                    {
                        // efc_force is the force on body1 (the carrier's side).
                        f[k] = force[i];
                        k += 1;
                    }
                }
                (*c, f)
            })
            .collect()
    }

    /// The payload's state, if there is one: the lowest point over every geom of the payload
    /// body, and whether any of them touches the ground or the terrain.
    pub fn payload_state(&self) -> Option<PayloadState> {
        let p = self.payload.as_ref()?;
        let pos = self.data.xpos()[p.body];
        let touching = self.contacts().iter().any(|c| {
            let (a, b) = (c.geom[0] as usize, c.geom[1] as usize);
            (p.geoms.contains(&a) && self.floor_geoms.contains(&b))
                || (p.geoms.contains(&b) && self.floor_geoms.contains(&a))
        });
        let bottom = p
            .geoms
            .iter()
            .map(|g| self.geom_bottom_z(*g))
            .fold(f64::INFINITY, f64::min);
        let clearance = p
            .geoms
            .iter()
            .map(|g| self.geom_clearance(*g))
            .fold(f64::INFINITY, f64::min);
        Some(PayloadState {
            pos_m: pos,
            bottom_z_m: bottom,
            clearance_m: clearance,
            touching_ground: touching,
        })
    }

    /// Adds `dv` (world frame) to the payload's linear velocity: a push, to ring the payload's
    /// pendulum mode down in tests (nothing in a run calls it).
    pub fn push_payload(&mut self, dv: [f64; 3]) {
        let Some(p) = &self.payload else { return };
        let adr = self.data.model().body_dofadr()[p.body];
        if adr < 0 {
            return;
        }
        let qvel = self.data.qvel_mut();
        for (k, v) in dv.iter().enumerate() {
            qvel[adr as usize + k] += v;
        }
    }

    /// Height of the terrain at (x, y): the highest top of a terrain box whose bounding
    /// footprint (axis-aligned, so a little generous for yawed rocks) holds the point; 0 on the
    /// floor plane. What the payload's clearance is measured from.
    pub fn terrain_height(&self, x: f64, y: f64) -> f64 {
        let m = self.data.model();
        let mut h: f64 = 0.0;
        for &g in &self.floor_geoms {
            if m.geom_type()[g] != MjtGeomBase::mjGEOM_BOX {
                continue;
            }
            let gp = self.data.geom_xpos()[g];
            if (x - gp[0]).abs() <= self.box_half_extent(g, 0)
                && (y - gp[1]).abs() <= self.box_half_extent(g, 1)
            {
                h = h.max(gp[2] + self.box_half_extent(g, 2));
            }
        }
        h
    }

    /// Clearance of geom `g` above the terrain: a capsule sampled along its axis (a bar spans
    /// a step), any other geom at its centre.
    fn geom_clearance(&self, g: usize) -> f64 {
        let gp = self.data.geom_xpos()[g];
        let gm = self.data.geom_xmat()[g];
        let size = self.data.model().geom_size()[g];
        match self.data.model().geom_type()[g] {
            MjtGeomBase::mjGEOM_CAPSULE => (0..=10)
                .map(|i| {
                    let s = size[1] * (i as f64 / 5.0 - 1.0);
                    let p = [0, 1, 2].map(|k| gp[k] + s * gm[3 * k + 2]);
                    p[2] - size[0] - self.terrain_height(p[0], p[1])
                })
                .fold(f64::INFINITY, f64::min),
            _ => self.geom_bottom_z(g) - self.terrain_height(gp[0], gp[1]),
        }
    }

    /// Lowest point of geom `g`: a capsule's lower end minus its radius; a box's lowest corner.
    fn geom_bottom_z(&self, g: usize) -> f64 {
        let gp = self.data.geom_xpos()[g];
        let gm = self.data.geom_xmat()[g];
        let size = self.data.model().geom_size()[g];
        match self.data.model().geom_type()[g] {
            MjtGeomBase::mjGEOM_CAPSULE => gp[2] - (gm[8] * size[1]).abs() - size[0],
            _ => gp[2] - self.box_half_extent(g, 2),
        }
    }

    /// Half the extent of box geom `g` along world axis `axis` (of its axis-aligned bounding box).
    fn box_half_extent(&self, g: usize, axis: usize) -> f64 {
        let gm = self.data.geom_xmat()[g];
        let size = self.data.model().geom_size()[g];
        (0..3).map(|i| (gm[3 * axis + i] * size[i]).abs()).sum()
    }

    /// Moves the human's hand by one control tick with velocity (vx, vy, yaw rate) in its own
    /// heading frame.
    pub fn move_human(&mut self, cmd: [f64; 3], dt: f64) {
        let Some(p) = self.payload.as_mut() else {
            return;
        };
        let Some(m) = p.hand_mocap else { return };
        let [x, y, z, yaw] = p.hand;
        let (s, c) = yaw.sin_cos();
        let h = [
            x + dt * (c * cmd[0] - s * cmd[1]),
            y + dt * (s * cmd[0] + c * cmd[1]),
            z,
            yaw + dt * cmd[2],
        ];
        p.hand = h;
        self.data.mocap_pos_mut()[m] = [h[0], h[1], h[2]];
        self.data.mocap_quat_mut()[m] = [(h[3] / 2.0).cos(), 0.0, 0.0, (h[3] / 2.0).sin()];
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

    /// The full simulation state worth rendering: qpos, mocap positions and orientations.
    pub fn snapshot(&self) -> Snapshot {
        Snapshot {
            time_s: self.time_s(),
            qpos: self.data.qpos().to_vec(),
            mocap_pos: self.data.mocap_pos().to_vec(),
            mocap_quat: self.data.mocap_quat().to_vec(),
        }
    }

    /// Whether the world has a simulated human.
    pub fn has_human(&self) -> bool {
        self.payload
            .as_ref()
            .is_some_and(|p| p.hand_mocap.is_some())
    }

    /// The human's hand pose (x, y, z, heading).
    pub fn human_pose(&self) -> Option<[f64; 4]> {
        self.payload
            .as_ref()
            .filter(|p| p.hand_mocap.is_some())
            .map(|p| p.hand)
    }
}

fn handles(model: &MjModel, id: RobotId, scenario: &Scenario) -> Result<RobotHandles, BuildError> {
    let n = Names::new(id);
    let find =
        |ty: MjtObjBase, name: String| model.name_to_id(ty, &name).ok_or(BuildError::Missing(name));
    let joint = |name: String| find(MjtObjBase::mjOBJ_JOINT, name);
    let sensor = |what: String| -> Result<usize, BuildError> {
        let id = find(MjtObjBase::mjOBJ_SENSOR, n.sensor(&what))?;
        Ok(model.sensor_adr()[id] as usize)
    };
    let root = joint(n.root())?;
    let mut leg_qpos = [0; N_LEG_JOINTS];
    let mut leg_dof = [0; N_LEG_JOINTS];
    let mut actuators = [0; N_LEG_JOINTS];
    let mut torque_limit = [0.0; N_LEG_JOINTS];
    let mut q = [0; N_LEG_JOINTS];
    let mut dq = [0; N_LEG_JOINTS];
    for leg in 0..N_LEGS {
        for link in 0..3 {
            let i = leg * 3 + link;
            let j = joint(n.leg_joint(leg, link))?;
            leg_qpos[i] = model.jnt_qposadr()[j] as usize;
            leg_dof[i] = model.jnt_dofadr()[j] as usize;
            actuators[i] = find(MjtObjBase::mjOBJ_ACTUATOR, n.motor(leg, link))?;
            torque_limit[i] = scenario.robot.torque_limit_nm[link];
            q[i] = sensor(format!("q_{leg}_{link}"))?;
            dq[i] = sensor(format!("dq_{leg}_{link}"))?;
        }
    }
    let mut arm_qpos = [0; N_ARM_JOINTS];
    let mut arm_q = [0; N_ARM_JOINTS];
    let mut arm_dq = [0; N_ARM_JOINTS];
    for j in 0..N_ARM_JOINTS {
        arm_qpos[j] = model.jnt_qposadr()[joint(n.arm_joint(j))?] as usize;
        arm_q[j] = sensor(format!("arm_q_{j}"))?;
        arm_dq[j] = sensor(format!("arm_dq_{j}"))?;
    }
    let mut feet = [0; N_LEGS];
    for (leg, f) in feet.iter_mut().enumerate() {
        *f = find(MjtObjBase::mjOBJ_GEOM, n.foot(leg))?;
    }
    let mut touch = [0; N_LEGS];
    for (leg, t) in touch.iter_mut().enumerate() {
        *t = sensor(format!("touch_{leg}"))?;
    }
    Ok(RobotHandles {
        id,
        feet,
        hook_site: find(MjtObjBase::mjOBJ_SITE, n.hook())?,
        trunk_body: model.jnt_bodyid()[root] as usize,
        qpos_adr: model.jnt_qposadr()[root] as usize,
        dof_adr: model.jnt_dofadr()[root] as usize,
        leg_qpos,
        leg_dof,
        arm_qpos,
        actuators,
        torque_limit,
        sensors: SensorAdr {
            q,
            dq,
            arm_q,
            arm_dq,
            quat: sensor("quat".into())?,
            gyro: sensor("gyro".into())?,
            accel: sensor("accel".into())?,
            pos: sensor("pos".into())?,
            linvel: sensor("linvel".into())?,
            touch,
        },
    })
}
