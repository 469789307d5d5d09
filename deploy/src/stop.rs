//! After the operator's stop: how soon each robot comes to rest and how far it drifts after.
//!
//! The stop is the moment the team's leader stops for good: the last time a robot leader's
//! command (its telemetry's `cmd_vel`) was not zero, or the simulated human's hand last moved.
//! A robot is at rest once its speed stays below [`REST_SPEED_M_S`] to the end of the run; its
//! speed at t is its displacement from t − 1 s to t + 1 s over those 2 s (one crawl cycle, so
//! the crawl's sway does not blur it; centred, so that it does not lag).
//! Its drift is how far it moves over [`DRIFT_WINDOW_S`] from [`SETTLE_S`] after the stop (or
//! to the end of the run, if that comes first; the window is reported), between its mean
//! positions over the same 2 s windows, so that a step's sway at the start is not drift.

use pacc_protocol::messages::report::{GroundTruth, Telemetry};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// At rest below this speed, m/s…
pub const REST_SPEED_M_S: f64 = 0.05;
/// …taken over this window centred on each instant, s: the crawl's gait cycle.
pub const SPEED_WINDOW_S: f64 = 2.0;
/// The drift is measured from this long after the stop, s.
pub const SETTLE_S: f64 = 3.0;
/// ... over this long, s.
pub const DRIFT_WINDOW_S: f64 = 30.0;
/// A command below this (each component) counts as zero.
const ZERO_CMD: f64 = 1e-6;
/// The hand has stopped once it moves less than this between samples, m.
const HAND_STILL_M: f64 = 1e-6;

/// One robot after the stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotAfterStop {
    /// Seconds from the stop until the robot is at rest for good (None: it never was).
    pub rest_after_s: Option<f64>,
    /// Largest speed (over `SPEED_WINDOW_S`) from `SETTLE_S` after the stop to the end, m/s.
    pub max_speed_after_settle_m_s: f64,
    /// Horizontal displacement over the drift window (of the 2 s mean positions at its ends), m.
    pub drift_m: f64,
}

/// The team after the operator's stop.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AfterStop {
    /// When the leader stopped for good, s of simulated time.
    pub stop_at_s: f64,
    /// The drift window actually covered (shorter than `DRIFT_WINDOW_S` when the run ends
    /// first), s.
    pub drift_window_s: f64,
    /// Per robot id.
    pub robots: BTreeMap<u16, RobotAfterStop>,
}

/// The last time the leader's command was not zero, if it was ever and the run went on after.
pub fn stop_time_from_commands(rows: &[Telemetry]) -> Option<f64> {
    let moving = |t: &Telemetry| t.cmd_vel.iter().any(|c| c.abs() > ZERO_CMD);
    let last = rows.iter().rposition(moving)?;
    rows.get(last + 1).map(|t| t.sim_time_s)
}

/// The last time the human's hand moved, if it did and the run went on after.
pub fn stop_time_from_hand(hand: &[(f64, [f64; 4])]) -> Option<f64> {
    let last = hand.windows(2).rposition(|w| {
        let (a, b) = (w[0].1, w[1].1);
        (a[0] - b[0]).hypot(a[1] - b[1]) > HAND_STILL_M
    })?;
    // The hand is still from sample `last + 1` on; the run must go on after it.
    (hand.len() > last + 2).then(|| hand[last + 1].0)
}

/// Position at time `t` (the first sample at or after it).
fn at(truth: &[GroundTruth], t: f64) -> Option<[f64; 2]> {
    let i = truth.partition_point(|g| g.sim_time_s < t - 1e-9);
    truth.get(i).map(|g| [g.base_pos_m[0], g.base_pos_m[1]])
}

/// Mean position over the samples from `t − half` to `t + half`.
fn mean_at(truth: &[GroundTruth], t: f64, half: f64) -> Option<[f64; 2]> {
    let i = truth.partition_point(|g| g.sim_time_s < t - half - 1e-9);
    let j = truth.partition_point(|g| g.sim_time_s <= t + half + 1e-9);
    let w = truth.get(i..j).filter(|w| !w.is_empty())?;
    let n = w.len() as f64;
    let sum = w.iter().fold([0.0; 2], |s, g| {
        [s[0] + g.base_pos_m[0], s[1] + g.base_pos_m[1]]
    });
    Some([sum[0] / n, sum[1] / n])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// One robot after a stop at `stop`, from its ground truth (in time order).
pub fn robot_after(truth: &[GroundTruth], stop: f64) -> Option<(RobotAfterStop, f64)> {
    let end = truth.last()?.sim_time_s;
    if end < stop + SETTLE_S {
        return None;
    }
    // Speed over the window centred on each sample after the stop (as long as the run covers
    // the window).
    let half = SPEED_WINDOW_S / 2.0;
    let speeds: Vec<(f64, f64)> = truth
        .iter()
        .filter(|g| g.sim_time_s >= stop + half && g.sim_time_s <= end - half)
        .filter_map(|g| {
            let p0 = at(truth, g.sim_time_s - half)?;
            let p1 = at(truth, g.sim_time_s + half)?;
            Some((g.sim_time_s, dist(p1, p0) / SPEED_WINDOW_S))
        })
        .collect();
    let rest_after_s = match speeds.iter().rposition(|(_, v)| *v >= REST_SPEED_M_S) {
        None => speeds.first().map(|_| half),
        Some(i) => speeds.get(i + 1).map(|(t, _)| t - stop),
    };
    let max_speed_after_settle_m_s = speeds
        .iter()
        .filter(|(t, _)| *t >= stop + SETTLE_S)
        .map(|(_, v)| *v)
        .fold(0.0, f64::max);
    let from = stop + SETTLE_S;
    let to = (from + DRIFT_WINDOW_S).min(end);
    let drift_m = dist(mean_at(truth, to, half)?, mean_at(truth, from, half)?);
    Some((
        RobotAfterStop {
            rest_after_s,
            max_speed_after_settle_m_s,
            drift_m,
        },
        to - from,
    ))
}

/// The team after the stop at `stop`, from every robot's ground truth.
pub fn after_stop(truth: &BTreeMap<u16, Vec<GroundTruth>>, stop: f64) -> Option<AfterStop> {
    let mut robots = BTreeMap::new();
    let mut window = DRIFT_WINDOW_S;
    for (id, rows) in truth {
        let (r, w) = robot_after(rows, stop)?;
        window = window.min(w);
        robots.insert(*id, r);
    }
    (!robots.is_empty()).then_some(AfterStop {
        stop_at_s: stop,
        drift_window_s: window,
        robots,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::RobotId;

    fn truth(samples: &[(f64, f64)]) -> Vec<GroundTruth> {
        samples
            .iter()
            .map(|(t, x)| GroundTruth {
                robot: RobotId(0),
                tick: (t * 500.0).round() as u64,
                sim_time_s: *t,
                base_pos_m: [*x, 0.0, 0.3],
                base_rpy_rad: [0.0; 3],
                base_lin_vel_m_s: [0.0; 3],
                hook_force_world_n: None,
            })
            .collect()
    }

    /// x(t): 0.1 m/s until the stop at 10 s, slowing to rest by 12 s, then creeping at `creep`.
    fn run(creep: f64) -> Vec<GroundTruth> {
        let samples: Vec<(f64, f64)> = (0..=4500)
            .map(|i| {
                let t = i as f64 * 0.01;
                let x = if t < 10.0 {
                    0.1 * t
                } else if t < 12.0 {
                    1.0 + 0.1 * (t - 10.0) - 0.025 * (t - 10.0).powi(2)
                } else {
                    1.1 + creep * (t - 12.0)
                };
                (t, x)
            })
            .collect();
        truth(&samples)
    }

    #[test]
    fn a_robot_that_stops_is_at_rest_soon_and_one_that_creeps_drifts() {
        let (still, window) = robot_after(&run(0.0), 10.0).unwrap();
        assert!((window - 30.0).abs() < 1e-9);
        // At rest once the 2 s around it move it less than 10 cm: as it slows, 1 s after the stop.
        let rest = still.rest_after_s.unwrap();
        assert!((0.95..1.2).contains(&rest), "{rest}");
        // From 3 s after the stop, the window centred there reaches back into the last 0.6 cm.
        assert!(still.drift_m < 1e-9 && still.max_speed_after_settle_m_s < 0.01);
        let (creeping, _) = robot_after(&run(0.04), 10.0).unwrap();
        assert!(
            (creeping.drift_m - 1.2).abs() < 1e-6,
            "{}",
            creeping.drift_m
        );
        assert!(
            creeping.rest_after_s.is_some(),
            "0.04 m/s is below the rest speed"
        );
        let (fast, _) = robot_after(&run(0.06), 10.0).unwrap();
        assert_eq!(fast.rest_after_s, None);
        assert!((fast.max_speed_after_settle_m_s - 0.06).abs() < 1e-6);
    }

    #[test]
    fn a_sway_at_the_start_of_the_drift_window_is_not_drift() {
        // At rest from the stop but swaying ±3 cm at 0.5 Hz until 14 s: the sway's instant
        // value at 13 s is 3 cm off the mean, the mean does not move.
        let samples: Vec<(f64, f64)> = (0..=5000)
            .map(|i| {
                let t = i as f64 * 0.01;
                let sway = if t < 14.0 {
                    0.03 * (std::f64::consts::PI * (t - 12.5)).sin()
                } else {
                    0.0
                };
                (t, 1.0 + sway)
            })
            .collect();
        let (r, _) = robot_after(&truth(&samples), 10.0).unwrap();
        assert!(r.drift_m < 0.005, "{}", r.drift_m);
        assert!((at(&truth(&samples), 13.0).unwrap()[0] - 1.03).abs() < 1e-6);
    }

    #[test]
    fn the_stop_is_the_last_command_or_the_last_move_of_the_hand() {
        let tel = |t: f64, vx: f64| Telemetry {
            sim_time_s: t,
            cmd_vel: [vx, 0.0, 0.0],
            ..crate::recorder::tests::telemetry(0)
        };
        let rows = [tel(0.0, 0.0), tel(1.0, 0.1), tel(2.0, 0.0), tel(3.0, 0.0)];
        assert_eq!(stop_time_from_commands(&rows), Some(2.0));
        assert_eq!(stop_time_from_commands(&rows[..2]), None);
        assert_eq!(stop_time_from_commands(&[tel(0.0, 0.0)]), None);
        let hand = [
            (0.0, [0.0, 0.0, 0.9, 0.0]),
            (1.0, [0.1, 0.0, 0.9, 0.0]),
            (2.0, [0.1, 0.0, 0.9, 0.0]),
            (3.0, [0.1, 0.0, 0.9, 0.0]),
        ];
        assert_eq!(stop_time_from_hand(&hand), Some(1.0));
        assert_eq!(stop_time_from_hand(&hand[..2]), None);
    }

    #[test]
    fn a_run_that_ends_before_the_settling_time_has_no_after_stop() {
        assert!(robot_after(&run(0.0), 44.0).is_none());
        let mut team = BTreeMap::new();
        team.insert(0, run(0.0));
        team.insert(1, run(0.04));
        let a = after_stop(&team, 10.0).unwrap();
        assert_eq!(a.robots.len(), 2);
        assert!((a.drift_window_s - 30.0).abs() < 1e-9);
    }
}
