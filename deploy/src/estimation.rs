//! How well the agents' state estimators tracked the truth: the telemetry (estimate) and the
//! simulator's ground truth of the same tick, paired, and the errors over a run. Pure
//! functions of the recorded series; `metrics.json` and `estimate.png` use them.

use pacc_protocol::messages::report::{GroundTruth, Telemetry};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};

/// Walks shorter than this give no drift per metre (the ratio would mean nothing).
pub const MIN_DISTANCE_FOR_DRIFT_M: f64 = 0.1;

/// One instant seen twice: the agent's estimate and the simulator's truth of the same tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pair {
    /// The tick both describe.
    pub tick: u64,
    /// Simulated time.
    pub t_s: f64,
    /// Estimated trunk origin (world).
    pub est_pos_m: [f64; 3],
    /// Estimated trunk velocity (world).
    pub est_vel_m_s: [f64; 3],
    /// Estimated heading.
    pub est_yaw_rad: f64,
    /// True trunk origin (world).
    pub true_pos_m: [f64; 3],
    /// True trunk velocity (world).
    pub true_vel_m_s: [f64; 3],
    /// True heading.
    pub true_yaw_rad: f64,
}

/// One robot's estimator errors over a run, in `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimatorMetrics {
    /// Estimate/truth pairs (same tick) the figures are computed from.
    pub samples: u64,
    /// RMS over the pairs of |v_est − v_true| (3-D).
    pub velocity_rmse_m_s: f64,
    /// RMS over the pairs of the horizontal velocity error.
    pub velocity_rmse_xy_m_s: f64,
    /// RMS of the height error z_est − z_true.
    pub height_error_rms_m: f64,
    /// Largest |z_est − z_true|.
    pub height_error_max_m: f64,
    /// Length of the true horizontal path through the pairs.
    pub distance_walked_m: f64,
    /// Horizontal distance between estimate and truth at the last pair (the agent starts from
    /// the true start pose, so this is the drift of the whole run).
    pub xy_drift_m: f64,
    /// `xy_drift_m` per metre walked (None for walks under 0.1 m).
    pub xy_drift_per_m: Option<f64>,
    /// Change of the heading error (yaw_est − yaw_true) from the first pair to the last,
    /// wrapped to (−π, π].
    pub yaw_drift_rad: f64,
}

/// Wraps an angle to (−π, π].
pub fn wrap_angle(a: f64) -> f64 {
    a - TAU * ((a - PI) / TAU).ceil()
}

/// The angles made continuous (no ±π jumps between neighbours), for plotting a heading.
pub fn unwrap_angles(angles: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(angles.len());
    for &a in angles {
        let next = match out.last() {
            Some(&prev) => prev + wrap_angle(a - prev),
            None => a,
        };
        out.push(next);
    }
    out
}

/// Pairs one robot's telemetry with the truth of the same tick, in tick order; telemetry
/// without a truth of its tick is left out.
pub fn pairs(rows: &[Telemetry], truth: &[GroundTruth]) -> Vec<Pair> {
    let by_tick: BTreeMap<u64, &GroundTruth> = truth.iter().map(|g| (g.tick, g)).collect();
    let mut out: Vec<Pair> = rows
        .iter()
        .filter_map(|t| {
            let g = by_tick.get(&t.tick)?;
            Some(Pair {
                tick: t.tick,
                t_s: g.sim_time_s,
                est_pos_m: t.base_pos_m,
                est_vel_m_s: t.base_vel_m_s,
                est_yaw_rad: t.yaw_rad,
                true_pos_m: g.base_pos_m,
                true_vel_m_s: g.base_lin_vel_m_s,
                true_yaw_rad: g.base_rpy_rad[2],
            })
        })
        .collect();
    out.sort_by_key(|p| p.tick);
    out
}

/// [`pairs`] for every robot with at least one pair.
pub fn pairs_by_robot(
    rows: &BTreeMap<u16, Vec<Telemetry>>,
    truth: &BTreeMap<u16, Vec<GroundTruth>>,
) -> BTreeMap<u16, Vec<Pair>> {
    rows.iter()
        .filter_map(|(id, r)| {
            let p = pairs(r, truth.get(id)?);
            (!p.is_empty()).then_some((*id, p))
        })
        .collect()
}

fn rms(sq_sum: f64, n: usize) -> f64 {
    (sq_sum / n as f64).sqrt()
}

fn hypot_xy(a: [f64; 3], b: [f64; 3]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The estimator's errors over `pairs` (in tick order); None without pairs.
pub fn estimator_metrics(pairs: &[Pair]) -> Option<EstimatorMetrics> {
    let (first, last) = (pairs.first()?, pairs.last()?);
    let n = pairs.len();
    let (mut v_sq, mut v_xy_sq, mut z_sq, mut z_max) = (0.0, 0.0, 0.0, 0.0_f64);
    for p in pairs {
        let dv: [f64; 3] = std::array::from_fn(|i| p.est_vel_m_s[i] - p.true_vel_m_s[i]);
        v_xy_sq += dv[0] * dv[0] + dv[1] * dv[1];
        v_sq += dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2];
        let dz = p.est_pos_m[2] - p.true_pos_m[2];
        z_sq += dz * dz;
        z_max = z_max.max(dz.abs());
    }
    let distance_walked_m: f64 = pairs
        .windows(2)
        .map(|w| hypot_xy(w[1].true_pos_m, w[0].true_pos_m))
        .sum();
    let xy_drift_m = hypot_xy(last.est_pos_m, last.true_pos_m);
    let yaw_error = |p: &Pair| p.est_yaw_rad - p.true_yaw_rad;
    Some(EstimatorMetrics {
        samples: n as u64,
        velocity_rmse_m_s: rms(v_sq, n),
        velocity_rmse_xy_m_s: rms(v_xy_sq, n),
        height_error_rms_m: rms(z_sq, n),
        height_error_max_m: z_max,
        distance_walked_m,
        xy_drift_m,
        xy_drift_per_m: (distance_walked_m >= MIN_DISTANCE_FOR_DRIFT_M)
            .then(|| xy_drift_m / distance_walked_m),
        yaw_drift_rad: wrap_angle(yaw_error(last) - yaw_error(first)),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(tick: u64, est: ([f64; 3], [f64; 3], f64), truth: ([f64; 3], [f64; 3], f64)) -> Pair {
        Pair {
            tick,
            t_s: tick as f64 * 0.002,
            est_pos_m: est.0,
            est_vel_m_s: est.1,
            est_yaw_rad: est.2,
            true_pos_m: truth.0,
            true_vel_m_s: truth.1,
            true_yaw_rad: truth.2,
        }
    }

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn wraps_angles_into_minus_pi_exclusive_to_pi_inclusive() {
        close(wrap_angle(PI), PI);
        close(wrap_angle(-PI), PI);
        close(wrap_angle(3.0 * PI / 2.0), -PI / 2.0);
        close(wrap_angle(-0.25), -0.25);
        close(wrap_angle(TAU + 0.5), 0.5);
        let u = unwrap_angles(&[3.0, -3.0, -2.5]);
        close(u[1], TAU - 3.0);
        close(u[2], TAU - 2.5);
    }

    #[test]
    fn errors_of_three_hand_computed_pairs() {
        // Truth walks 3 m along x, then 4 m along y. The estimate's velocity is off by
        // (3, 4, 0), (0, 0, 0) and (0, 0, 12); its height by +0.1, −0.2, 0; it ends at
        // (7, 4) against the truth's (3, 4), its heading error going from 0.1 to −0.2.
        let pairs = [
            pair(
                0,
                ([0.0, 0.0, 0.4], [3.0, 4.0, 0.0], 0.1),
                ([0.0, 0.0, 0.3], [0.0; 3], 0.0),
            ),
            pair(
                10,
                ([3.0, 0.0, 0.1], [1.0, 1.0, 1.0], 1.0),
                ([3.0, 0.0, 0.3], [1.0, 1.0, 1.0], 1.0),
            ),
            pair(
                20,
                ([7.0, 4.0, 0.3], [0.0, 0.0, 12.0], 2.8),
                ([3.0, 4.0, 0.3], [0.0; 3], 3.0),
            ),
        ];
        let m = estimator_metrics(&pairs).unwrap();
        assert_eq!(m.samples, 3);
        // sqrt((25 + 0 + 144) / 3) and sqrt((25 + 0 + 0) / 3).
        close(m.velocity_rmse_m_s, (169.0_f64 / 3.0).sqrt());
        close(m.velocity_rmse_xy_m_s, (25.0_f64 / 3.0).sqrt());
        // sqrt((0.01 + 0.04 + 0) / 3).
        close(m.height_error_rms_m, (0.05_f64 / 3.0).sqrt());
        close(m.height_error_max_m, 0.2);
        close(m.distance_walked_m, 7.0);
        close(m.xy_drift_m, 4.0);
        close(m.xy_drift_per_m.unwrap(), 4.0 / 7.0);
        close(m.yaw_drift_rad, -0.3);
    }

    #[test]
    fn yaw_drift_wraps_and_a_short_walk_has_no_drift_per_metre() {
        let still = |tick, est_yaw, true_yaw| {
            pair(
                tick,
                ([0.02, 0.0, 0.3], [0.0; 3], est_yaw),
                ([0.0, 0.0, 0.3], [0.0; 3], true_yaw),
            )
        };
        // The heading error goes from −0.1 to −6.1 (−3.1 against 3.0): a drift of 2π − 6,
        // not −6.
        let m = estimator_metrics(&[still(0, -0.1, 0.0), still(10, -3.1, 3.0)]).unwrap();
        close(m.yaw_drift_rad, TAU - 6.0);
        close(m.distance_walked_m, 0.0);
        close(m.xy_drift_m, 0.02);
        assert_eq!(m.xy_drift_per_m, None);
        assert_eq!(estimator_metrics(&[]), None);
    }

    #[test]
    fn pairs_join_by_tick_and_skip_telemetry_without_truth() {
        let mut t10 = crate::recorder::tests::telemetry(10);
        t10.base_vel_m_s = [0.5, 0.0, 0.0];
        let t15 = crate::recorder::tests::telemetry(15);
        let truth = |tick| GroundTruth {
            robot: pacc_protocol::RobotId(2),
            tick,
            sim_time_s: tick as f64 * 0.002,
            base_pos_m: [1.0, 2.0, 0.3],
            base_rpy_rad: [0.0, 0.0, 0.7],
            base_lin_vel_m_s: [0.4, 0.0, 0.0],
            hook_force_world_n: None,
        };
        let p = pairs(&[t15.clone(), t10.clone()], &[truth(20), truth(10)]);
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].tick, 10);
        assert_eq!(p[0].est_vel_m_s, [0.5, 0.0, 0.0]);
        assert_eq!(p[0].true_vel_m_s, [0.4, 0.0, 0.0]);
        close(p[0].true_yaw_rad, 0.7);
        let rows = BTreeMap::from([(2, vec![t10]), (3, vec![t15])]);
        let truths = BTreeMap::from([(2, vec![truth(10)]), (3, vec![truth(10)])]);
        let by_robot = pairs_by_robot(&rows, &truths);
        assert_eq!(by_robot.keys().copied().collect::<Vec<_>>(), [2]);
    }
}
