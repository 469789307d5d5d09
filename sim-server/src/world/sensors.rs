//! The sensor frame an agent receives (the robot's own sensors: no position, no linear
//! velocity), and the ground's forces on the feet.

use super::World;
use nalgebra::{Matrix3, Vector3};
use pacc_protocol::messages::sim_to_agent::{Imu, SensorFrame};
use pacc_protocol::messages::N_LEGS;

/// Touch-sensor force above which a foot counts as in contact.
pub const CONTACT_THRESHOLD_N: f64 = 1.0;

impl World {
    /// The sensor frame of robot number `idx` (scenario order) for `tick`, with the errors of
    /// the scenario's `[sensors]`.
    pub fn sensor_frame(&self, idx: usize, tick: u64) -> SensorFrame {
        let mut frame = self.exact_sensor_frame(idx, tick);
        self.sensor_errors.apply(&mut frame);
        frame
    }

    /// The simulator's exact readings of robot `idx` for `tick`.
    fn exact_sensor_frame(&self, idx: usize, tick: u64) -> SensorFrame {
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
            leg_tau_nm: s.tau.map(pick),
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
        }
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
    pub(super) fn contacts(&self) -> &[mujoco_rs::mujoco_c::mjContact] {
        let d = self.data.ffi();
        // SAFETY: `contact` holds `ncon` initialized entries after mj_step / mj_forward, and
        // they live as long as `self.data`.
        unsafe { std::slice::from_raw_parts(d.contact, d.ncon.max(0) as usize) }
    }
}
