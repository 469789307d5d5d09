//! Command shaping: the operator's or the guidance's velocity command, rate-limited, and the
//! reference pose the MPC tracks, integrated from it and kept near the robot.

use crate::estimator::Estimate;
use crate::geometry::rot_z;
use nalgebra::{Vector2, Vector3};
use pacc_protocol::controller::WalkSettings;

/// The shaped command and the reference pose, with the times they were last advanced.
#[derive(Debug, Clone, Default)]
pub(super) struct CommandShaper {
    /// Rate-limited command and the time it was last updated.
    cmd: ([f64; 3], Option<f64>),
    /// Reference pose (x, y, yaw) integrated from the command, and its time.
    ref_pose: Option<(Vector3<f64>, f64)>,
}

impl CommandShaper {
    /// Rate-limits the operator's or the guidance's command (acceleration limits).
    pub(super) fn smooth(&mut self, s: &WalkSettings, t: f64, target: [f64; 3]) -> [f64; 3] {
        let (mut c, last) = self.cmd;
        let dt = last.map_or(0.0, |l| (t - l).max(0.0));
        let lim = [s.max_accel_m_s2, s.max_accel_m_s2, s.max_yaw_accel_rad_s2];
        for i in 0..3 {
            let step = lim[i] * dt;
            c[i] += (target[i] - c[i]).clamp(-step, step);
        }
        self.cmd = (c, Some(t));
        c
    }

    /// Advances the reference pose to `t` with the command, clamped near the robot.
    pub(super) fn reference_pose(
        &mut self,
        s: &WalkSettings,
        est: &Estimate,
        t: f64,
        cmd: [f64; 3],
    ) -> (Vector3<f64>, f64) {
        let (mut p, last) = self
            .ref_pose
            .unwrap_or((Vector3::new(est.com.x, est.com.y, est.rpy.z), t));
        let dt = (t - last).max(0.0);
        let v = rot_z(p.z) * Vector3::new(cmd[0], cmd[1], 0.0);
        p.x += dt * v.x;
        p.y += dt * v.y;
        p.z += dt * cmd[2];
        let mut e = Vector2::new(p.x - est.com.x, p.y - est.com.y);
        if e.norm() > s.max_pose_error_m {
            e *= s.max_pose_error_m / e.norm();
        }
        let yaw_err = (p.z - est.rpy.z).clamp(-s.max_yaw_error_rad, s.max_yaw_error_rad);
        let p = Vector3::new(est.com.x + e.x, est.com.y + e.y, est.rpy.z + yaw_err);
        self.ref_pose = Some((p, t));
        (p, t)
    }
}
