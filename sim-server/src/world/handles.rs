//! Where each robot's joints, actuators and sensors sit in the compiled model.

use super::BuildError;
use crate::names::Names;
use mujoco_rs::prelude::*;
use pacc_protocol::messages::{N_ARM_JOINTS, N_LEGS, N_LEG_JOINTS};
use pacc_protocol::scenario::Scenario;
use pacc_protocol::RobotId;

#[derive(Debug, Clone)]
pub(super) struct SensorAdr {
    pub(super) q: [usize; N_LEG_JOINTS],
    pub(super) dq: [usize; N_LEG_JOINTS],
    pub(super) tau: [usize; N_LEG_JOINTS],
    pub(super) arm_q: [usize; N_ARM_JOINTS],
    pub(super) arm_dq: [usize; N_ARM_JOINTS],
    pub(super) quat: usize,
    pub(super) gyro: usize,
    pub(super) accel: usize,
    pub(super) touch: [usize; N_LEGS],
}

/// Indices of one robot in the compiled model.
#[derive(Debug, Clone)]
pub(super) struct RobotHandles {
    pub(super) id: RobotId,
    pub(super) feet: [usize; N_LEGS],
    pub(super) hook_site: usize,
    pub(super) trunk_body: usize,
    pub(super) qpos_adr: usize,
    pub(super) dof_adr: usize,
    pub(super) leg_qpos: [usize; N_LEG_JOINTS],
    pub(super) leg_dof: [usize; N_LEG_JOINTS],
    pub(super) arm_qpos: [usize; N_ARM_JOINTS],
    pub(super) actuators: [usize; N_LEG_JOINTS],
    pub(super) torque_limit: [f64; N_LEG_JOINTS],
    /// The crouch pose per leg joint, where the safe mode sits the robot down.
    pub(super) crouch_q: [f64; N_LEG_JOINTS],
    pub(super) sensors: SensorAdr,
}

pub(super) fn handles(
    model: &MjModel,
    id: RobotId,
    scenario: &Scenario,
) -> Result<RobotHandles, BuildError> {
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
    let mut crouch_q = [0.0; N_LEG_JOINTS];
    let mut q = [0; N_LEG_JOINTS];
    let mut dq = [0; N_LEG_JOINTS];
    let mut tau = [0; N_LEG_JOINTS];
    for leg in 0..N_LEGS {
        for link in 0..3 {
            let i = leg * 3 + link;
            let j = joint(n.leg_joint(leg, link))?;
            leg_qpos[i] = model.jnt_qposadr()[j] as usize;
            leg_dof[i] = model.jnt_dofadr()[j] as usize;
            actuators[i] = find(MjtObjBase::mjOBJ_ACTUATOR, n.motor(leg, link))?;
            torque_limit[i] = scenario.robot.torque_limit_nm[link];
            crouch_q[i] = scenario.robot.crouch_q_rad[link];
            q[i] = sensor(format!("q_{leg}_{link}"))?;
            dq[i] = sensor(format!("dq_{leg}_{link}"))?;
            tau[i] = sensor(format!("tau_{leg}_{link}"))?;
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
        crouch_q,
        sensors: SensorAdr {
            q,
            dq,
            tau,
            arm_q,
            arm_dq,
            quat: sensor("quat".into())?,
            gyro: sensor("gyro".into())?,
            accel: sensor("accel".into())?,
            touch,
        },
    })
}
