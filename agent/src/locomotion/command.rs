//! Command shaping: the operator's or the guidance's velocity command, rate-limited, and the
//! reference pose the MPC tracks, integrated from it and kept near the robot; and how long the
//! command has been zero (a robot told to stop stands still once it has been for a while).

use crate::estimator::Estimate;
use crate::geometry::rot_z;
use nalgebra::{Vector2, Vector3};
use pacc_protocol::controller::WalkSettings;
use std::collections::VecDeque;

/// The shaped command and the reference pose, with the times they were last advanced.
#[derive(Debug, Clone, Default)]
pub(super) struct CommandShaper {
    /// Rate-limited command and the time it was last updated.
    cmd: ([f64; 3], Option<f64>),
    /// Reference pose (x, y, yaw) integrated from the command, and its time.
    ref_pose: Option<(Vector3<f64>, f64)>,
    /// The asked commands of the last [`STILL_WINDOW_S`] and their sum.
    recent: (VecDeque<(f64, [f64; 3])>, [f64; 3]),
    /// Whether the robot has been asked to walk yet: until then it steps in place.
    asked: bool,
}

/// A robot stands still while its asked command, averaged over this window (s), is zero: the
/// average rides out the follower guidance's flicker at its dead zone's edges as the payload
/// swings.
const STILL_WINDOW_S: f64 = 1.0;
/// A walking robot's command below these (m/s, rad/s) is zero: slower than any walk asks for.
const ZERO_SPEED_M_S: f64 = 0.02;
const ZERO_YAW_RATE_RAD_S: f64 = 0.05;
/// A robot standing still walks on once its averaged command is this many times the zero
/// thresholds: the payload's swing after a stop does not start it stepping again.
const WALK_ON_FACTOR: f64 = 2.0;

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

    /// A robot standing still: the shaped command is zero (walking on starts from rest).
    pub(super) fn hold_still(&mut self, t: f64) -> [f64; 3] {
        self.cmd = ([0.0; 3], Some(t));
        [0.0; 3]
    }

    /// Records the asked command of time `t` (once per `t`); returns whether the robot is to
    /// stand still: it has been asked to walk before, and the command's average over the last
    /// [`STILL_WINDOW_S`] is zero, by [`ZERO_SPEED_M_S`] and [`ZERO_YAW_RATE_RAD_S`] (times
    /// [`WALK_ON_FACTOR`] for a robot `standing` still).
    pub(super) fn record(&mut self, t: f64, target: [f64; 3], standing: bool) -> bool {
        let (q, sum) = &mut self.recent;
        if q.back().is_none_or(|(tl, _)| *tl < t) {
            q.push_back((t, target));
            (0..3).for_each(|i| sum[i] += target[i]);
        }
        while q.front().is_some_and(|(t0, _)| *t0 <= t - STILL_WINDOW_S) {
            let (_, old) = q.pop_front().expect("front exists");
            (0..3).for_each(|i| sum[i] -= old[i]);
        }
        let n = q.len().max(1) as f64 / if standing { WALK_ON_FACTOR } else { 1.0 };
        let zero = sum[0].abs() / n < ZERO_SPEED_M_S
            && sum[1].abs() / n < ZERO_SPEED_M_S
            && sum[2].abs() / n < ZERO_YAW_RATE_RAD_S;
        self.asked |= !zero;
        self.asked && zero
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
