//! The MPC problem of one solve: the reference trajectory from the shaped command, the contact
//! plan from the gait clock, and the reference feet from eq. (1)–(4).

use super::Locomotion;
use crate::arm::ArmWrench;
use crate::estimator::Estimate;
use crate::footholds;
use crate::gait::LegPhase;
use crate::geometry::rot_z;
use crate::mpc::{BaseState, MpcInput};
use nalgebra::Vector3;
use pacc_protocol::controller::GroundModel;

impl Locomotion {
    /// The MPC problem for the state `est` at time `t` tracking `cmd` (vx, vy, ψ̇).
    pub fn mpc_input(
        &mut self,
        est: &Estimate,
        t: f64,
        cmd: [f64; 3],
        arm: Option<&ArmWrench>,
    ) -> MpcInput {
        let (cmd, tg) = self.advance(est, t, cmd);
        let (pose, _) = self.command.reference_pose(&self.settings, est, t, cmd);
        let s = &self.settings.mpc;
        let (n, dt) = (s.horizon, s.dt_s);
        // A late foot carries nothing until it finds the ground (at the latest when its search
        // ends).
        let contacts = self.clock.contact_plan(t, dt, n);
        let late = self.clock.late(t);
        let stance_now: [bool; 4] =
            std::array::from_fn(|l| self.gait().in_stance(l, tg) && late[l].is_none());
        let yaw0 = pose.z;
        let plane = self.ground(est, &stance_now);
        let ground = plane.height_at(est.com.xy());
        let dpa = self.delta_pa(est, arm, ground);
        let (roll_ref, pitch_ref) = match self.settings.ground {
            GroundModel::FollowPlane { attitude_gain: g } => {
                let (r, p) = plane.trunk_roll_pitch(yaw0);
                (g * r, g * p)
            }
            GroundModel::Flat => (0.0, 0.0),
        };
        let vel_z = self.vertical_velocity(est, cmd);
        let com_z_ref = ground + self.settings.body_height_m + self.model.com_offset_b.z;
        let x0 = BaseState {
            theta: est.rpy,
            r: est.com,
            omega_b: est.omega_b,
            v: est.com_vel,
        };
        let v_h = Vector3::new(cmd[0], cmd[1], 0.0);
        let mut x_ref = Vec::with_capacity(n);
        let mut lin_r = Vec::with_capacity(n);
        let mut lin_yaw = Vec::with_capacity(n);
        let mut r = Vector3::new(pose.x, pose.y, com_z_ref);
        for k in 0..n {
            let yaw_k = yaw0 + k as f64 * dt * cmd[2];
            lin_yaw.push(if k == 0 { est.rpy.z } else { yaw_k });
            lin_r.push(if k == 0 {
                est.com
            } else {
                Vector3::new(r.x, r.y, com_z_ref)
            });
            let v_w = rot_z(yaw_k) * v_h;
            r += dt * v_w;
            let yaw_next = yaw0 + (k + 1) as f64 * dt * cmd[2];
            x_ref.push(BaseState {
                theta: Vector3::new(roll_ref, pitch_ref, yaw_next),
                r: Vector3::new(r.x, r.y, com_z_ref),
                omega_b: Vector3::new(0.0, 0.0, cmd[2]),
                v: rot_z(yaw_next) * v_h,
            });
        }
        // Reference feet: where they are until lift-off, then eq. (1)-(4) at touch-down.
        let mut foot_ref = vec![[Vector3::zeros(); 4]; n];
        for leg in 0..4 {
            let td_in = self.clock.touch_down_in(leg);
            let lo_z = match self.clock.phase(leg) {
                LegPhase::Stance { .. } => est.feet_w[leg].z,
                LegPhase::Swing { .. } => self.lift_off[leg].z,
            };
            let target = match late[leg] {
                // A late foot lands below where it is now searching.
                Some(_) => Vector3::new(
                    self.touch.swing_target[leg].x,
                    self.touch.swing_target[leg].y,
                    est.feet_w[leg].z,
                ),
                None => footholds::world(
                    &self.foothold_input(leg, cmd, lo_z, dpa, vel_z),
                    est.com,
                    est.rpy.z,
                    td_in,
                ),
            };
            let mut landed = false;
            let mut prev = stance_now[leg];
            for k in 0..n {
                let now = contacts[k][leg];
                if now && !prev {
                    landed = true;
                }
                prev = now;
                foot_ref[k][leg] = if landed { target } else { est.feet_w[leg] };
            }
        }
        MpcInput {
            x0,
            contacts,
            stance_now,
            feet_now: est.feet_w,
            foot_ref,
            x_ref,
            lin_r,
            lin_yaw,
            zmp_height_m: (est.com.z - ground).max(0.1),
            disturbance: self.disturbance(est, arm, ground),
            torque_map: std::array::from_fn(|leg| {
                stance_now[leg].then(|| est.jac[leg].transpose() * est.rot.transpose())
            }),
        }
    }
}
