//! Per-robot statistics gathered from ground truth over a run (pure).

use crate::world::BasePose;
use nalgebra::{Quaternion, UnitQuaternion};
use pacc_protocol::messages::report::{FallPoint, RobotStats};
use pacc_protocol::scenario::Role;
use pacc_protocol::RobotId;

/// A trunk lower than this counts as a fall, unless the robot sat down in its safe mode and has
/// not stood up since.
pub const FALL_HEIGHT_M: f64 = 0.18;
/// A trunk rolled or pitched past this counts as a fall.
pub const FALL_TILT_RAD: f64 = 1.0;

/// Roll, pitch, yaw (ZYX) of a (w, x, y, z) quaternion.
pub fn rpy(quat_wxyz: [f64; 4]) -> [f64; 3] {
    let [w, x, y, z] = quat_wxyz;
    let (r, p, yaw) = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z)).euler_angles();
    [r, p, yaw]
}

/// Accumulates one robot's statistics tick by tick.
#[derive(Debug, Clone)]
pub struct StatsAccumulator {
    robot: RobotId,
    role: Role,
    start: Option<([f64; 3], f64)>,
    last: [f64; 3],
    prev_yaw: f64,
    yaw_unwrapped: f64,
    min_h: f64,
    sum_h: f64,
    n: u64,
    max_roll: f64,
    max_pitch: f64,
    fall: Option<FallPoint>,
    sum_vx: f64,
    /// Ticks without this robot's command for that tick.
    pub missed_ticks: u64,
    /// Refused command messages.
    pub bad_messages: u64,
    /// Ticks in the safe mode.
    pub damped_ticks: u64,
    /// Times the robot went into the safe mode (a run of safe ticks counts once).
    pub safe_stops: u64,
    in_safe_mode: bool,
    /// Sat down in the safe mode and not up above the fall height since.
    sitting: bool,
    /// Lockstep round trips (sensor frame out → command for that tick back), in µs.
    pub round_trip_us: Vec<f64>,
}

impl StatsAccumulator {
    /// A fresh accumulator.
    pub fn new(robot: RobotId, role: Role) -> Self {
        Self {
            robot,
            role,
            start: None,
            last: [0.0; 3],
            prev_yaw: 0.0,
            yaw_unwrapped: 0.0,
            min_h: f64::INFINITY,
            sum_h: 0.0,
            n: 0,
            max_roll: 0.0,
            max_pitch: 0.0,
            fall: None,
            sum_vx: 0.0,
            missed_ticks: 0,
            bad_messages: 0,
            damped_ticks: 0,
            safe_stops: 0,
            in_safe_mode: false,
            sitting: false,
            round_trip_us: Vec::new(),
        }
    }

    /// Counts a tick in the safe mode.
    pub fn safe_tick(&mut self) {
        self.damped_ticks += 1;
        self.sitting = true;
        if !self.in_safe_mode {
            self.safe_stops += 1;
            self.in_safe_mode = true;
        }
    }

    /// Counts a tick driven by the agent's torques.
    pub fn driven_tick(&mut self) {
        self.in_safe_mode = false;
    }

    /// Adds one tick's pose, at simulated time `time_s`.
    pub fn observe(&mut self, pose: &BasePose, time_s: f64) {
        let [roll, pitch, yaw] = rpy(pose.quat_wxyz);
        match self.start {
            None => {
                self.start = Some((pose.pos_m, yaw));
                self.prev_yaw = yaw;
            }
            Some(_) => {
                let mut d = yaw - self.prev_yaw;
                d = (d + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
                    - std::f64::consts::PI;
                self.yaw_unwrapped += d;
                self.prev_yaw = yaw;
            }
        }
        self.sum_vx += yaw.cos() * pose.lin_vel_m_s[0] + yaw.sin() * pose.lin_vel_m_s[1];
        let h = pose.pos_m[2];
        self.last = pose.pos_m;
        self.min_h = self.min_h.min(h);
        self.sum_h += h;
        self.n += 1;
        self.max_roll = self.max_roll.max(roll.abs());
        self.max_pitch = self.max_pitch.max(pitch.abs());
        if h >= FALL_HEIGHT_M && !self.in_safe_mode {
            self.sitting = false;
        }
        let low = h < FALL_HEIGHT_M && !self.sitting;
        let down = low || roll.abs() > FALL_TILT_RAD || pitch.abs() > FALL_TILT_RAD;
        if down && self.fall.is_none() {
            self.fall = Some(FallPoint {
                time_s,
                pos_m: pose.pos_m,
            });
        }
    }

    /// Whether the robot has fallen so far.
    pub fn fell(&self) -> bool {
        self.fall.is_some()
    }

    /// The statistics so far.
    pub fn finish(&self, final_qpos: Vec<f64>) -> RobotStats {
        let (p0, yaw0) = self.start.unwrap_or(([0.0; 3], 0.0));
        let (dx, dy) = (self.last[0] - p0[0], self.last[1] - p0[1]);
        RobotStats {
            robot: self.robot,
            role: self.role,
            fall: self.fall,
            distance_m: dx.hypot(dy),
            min_base_height_m: if self.n > 0 { self.min_h } else { 0.0 },
            mean_base_height_m: if self.n > 0 {
                self.sum_h / self.n as f64
            } else {
                0.0
            },
            max_abs_roll_rad: self.max_roll,
            max_abs_pitch_rad: self.max_pitch,
            yaw_change_rad: self.yaw_unwrapped,
            lateral_drift_m: -yaw0.sin() * dx + yaw0.cos() * dy,
            mean_vx_m_s: if self.n > 0 {
                self.sum_vx / self.n as f64
            } else {
                0.0
            },
            missed_ticks: self.missed_ticks,
            bad_messages: self.bad_messages,
            damped_ticks: self.damped_ticks,
            safe_stops: self.safe_stops,
            round_trip_us_median: percentile(&self.round_trip_us, 0.5),
            round_trip_us_p99: percentile(&self.round_trip_us, 0.99),
            final_qpos,
        }
    }
}

/// The `q` quantile (0–1) of `xs` by nearest rank on the sorted values; None when empty.
pub fn percentile(xs: &[f64], q: f64) -> Option<f64> {
    if xs.is_empty() {
        return None;
    }
    let mut v = xs.to_vec();
    v.sort_by(f64::total_cmp);
    let rank = (q * v.len() as f64).ceil() as usize;
    Some(v[rank.clamp(1, v.len()) - 1])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pose(x: f64, y: f64, z: f64, yaw: f64) -> BasePose {
        BasePose {
            pos_m: [x, y, z],
            quat_wxyz: [(yaw / 2.0).cos(), 0.0, 0.0, (yaw / 2.0).sin()],
            lin_vel_m_s: [0.0; 3],
        }
    }

    #[test]
    fn distance_drift_and_unwrapped_yaw() {
        let mut s = StatsAccumulator::new(RobotId(0), Role::Leader);
        // Start facing +y, walk 2 m along +y with a 0.1 m drift to the left (−x), while turning
        // through ±π several times.
        let n = 400;
        for i in 0..=n {
            let t = i as f64 / n as f64;
            let yaw = std::f64::consts::FRAC_PI_2 + 8.0 * t;
            s.observe(&pose(-0.1 * t, 2.0 * t, 0.33, yaw), t);
        }
        let r = s.finish(vec![]);
        assert!((r.distance_m - (2.0f64.hypot(0.1))).abs() < 1e-9);
        assert!(
            (r.lateral_drift_m - 0.1).abs() < 1e-9,
            "{}",
            r.lateral_drift_m
        );
        assert!(
            (r.yaw_change_rad - 8.0).abs() < 1e-9,
            "{}",
            r.yaw_change_rad
        );
        assert!(r.fall.is_none());
        assert!((r.min_base_height_m - 0.33).abs() < 1e-12);
    }

    #[test]
    fn low_trunk_is_a_fall() {
        let mut s = StatsAccumulator::new(RobotId(1), Role::Follower);
        s.observe(&pose(0.0, 0.0, 0.33, 0.0), 0.0);
        s.observe(&pose(0.5, 0.0, 0.1, 0.0), 0.002);
        s.observe(&pose(0.6, 0.0, 0.05, 0.0), 0.004);
        let r = s.finish(vec![]);
        // The first tick down is the fall point, not a later one.
        assert_eq!(
            r.fall,
            Some(FallPoint {
                time_s: 0.002,
                pos_m: [0.5, 0.0, 0.1]
            })
        );
    }

    #[test]
    fn sitting_down_in_the_safe_mode_is_not_a_fall_but_rolling_over_is() {
        let mut s = StatsAccumulator::new(RobotId(0), Role::Follower);
        s.observe(&pose(0.0, 0.0, 0.33, 0.0), 0.0);
        for i in 1..=3 {
            s.safe_tick();
            s.observe(&pose(0.0, 0.0, 0.1, 0.0), 0.002 * i as f64);
        }
        // Driven again, still low while it rises: sitting, not fallen.
        s.driven_tick();
        s.observe(&pose(0.0, 0.0, 0.12, 0.0), 0.008);
        assert!(!s.fell());
        // Stood up, then low again: a fall.
        s.observe(&pose(0.0, 0.0, 0.3, 0.0), 0.010);
        s.observe(&pose(0.0, 0.0, 0.1, 0.0), 0.012);
        assert_eq!(s.finish(vec![]).fall.map(|f| f.time_s), Some(0.012));
        // Rolled over while sitting: a fall.
        let mut s = StatsAccumulator::new(RobotId(0), Role::Follower);
        s.safe_tick();
        let mut rolled = pose(0.0, 0.0, 0.1, 0.0);
        rolled.quat_wxyz = [(0.6f64).cos(), (0.6f64).sin(), 0.0, 0.0];
        s.observe(&rolled, 0.002);
        assert!(s.fell());
        // Two stretches of the safe mode are two safe stops.
        s.safe_tick();
        s.driven_tick();
        s.safe_tick();
        let r = s.finish(vec![]);
        assert_eq!((r.safe_stops, r.damped_ticks), (2, 3));
    }

    #[test]
    fn round_trip_median_and_p99() {
        let mut s = StatsAccumulator::new(RobotId(0), Role::Leader);
        assert_eq!(s.finish(vec![]).round_trip_us_median, None);
        // 1..=200 µs, shuffled: nearest-rank median 100, p99 198.
        s.round_trip_us = (1..=200).map(|i| ((i * 77) % 200 + 1) as f64).collect();
        let r = s.finish(vec![]);
        assert_eq!(r.round_trip_us_median, Some(100.0));
        assert_eq!(r.round_trip_us_p99, Some(198.0));
        assert_eq!(percentile(&[5.0], 0.99), Some(5.0));
    }
}
