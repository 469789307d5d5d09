//! Poses, centres of mass and Jacobians of the robots (for the tests that compare the
//! agent's models with MuJoCo's).

use super::World;
use pacc_protocol::messages::N_LEG_JOINTS;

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
