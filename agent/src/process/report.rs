//! The end-of-run report from the counters of the loop and the controllers' statistics.

use crate::node::AgentStats;
use pacc_protocol::messages::report::AgentReport;
use pacc_protocol::RobotId;

/// What the loop counted.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Counters {
    /// Sensor frames answered.
    pub answered: u64,
    /// Messages refused.
    pub bad: u64,
    /// Lockstep leader ticks answered without a velocity window (waited past the timeout).
    pub cmd_vel_timeouts: u64,
    /// Times the robot was made safe for stale sensor data.
    pub stale_events: u64,
    /// Re-initialisations (new episode, joining, data back after staleness).
    pub reinits: u64,
    /// Sensor frames skipped (duplicates, older than a newer one, or during the resync).
    pub skipped: u64,
}

/// The report of robot `id`.
pub fn build(id: RobotId, n: &Counters, st: &AgentStats) -> AgentReport {
    let mut margins = st.zmp_margins_m.clone();
    margins.sort_by(f64::total_cmp);
    let mut solve = st.solve_ms.clone();
    solve.sort_by(f64::total_cmp);
    let pct = |p: f64| {
        (!solve.is_empty()).then(|| solve[((solve.len() - 1) as f64 * p).round() as usize])
    };
    AgentReport {
        robot: id,
        ticks_answered: n.answered,
        bad_messages: n.bad,
        cmd_vel_timeouts: n.cmd_vel_timeouts,
        stale_sensor_events: n.stale_events,
        reinits: n.reinits,
        mpc_solve_ms_median: pct(0.5),
        mpc_solve_ms_p99: pct(0.99),
        mpc_failures: st.mpc_failures,
        mpc_solver_fallbacks: st.mpc_solver_fallbacks,
        mpc_solves: solve.len() as u64,
        stand_fallback_ticks: st.stand_fallback_ticks,
        clipped_joint_ticks: st.clipped_joint_ticks,
        zmp_margin_min_m: margins.first().copied(),
        zmp_margin_p5_m: (!margins.is_empty())
            .then(|| margins[((margins.len() - 1) as f64 * 0.05).round() as usize]),
        zmp_inside_fraction: (!margins.is_empty())
            .then(|| margins.iter().filter(|m| **m >= 0.0).count() as f64 / margins.len() as f64),
        plan_wait_ticks: st.plan_wait_ms.len() as u64,
        plan_wait_ms_total: st.plan_wait_ms.iter().sum(),
        plan_wait_ms_max: st.plan_wait_ms.iter().copied().reduce(f64::max),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_and_fractions_come_from_the_sorted_statistics() {
        let st = AgentStats {
            solve_ms: vec![3.0, 1.0, 2.0],
            zmp_margins_m: vec![0.02, -0.01, 0.03, 0.01],
            ..AgentStats::default()
        };
        let n = Counters {
            answered: 7,
            bad: 2,
            stale_events: 4,
            reinits: 5,
            ..Counters::default()
        };
        let r = build(RobotId(1), &n, &st);
        assert_eq!((r.ticks_answered, r.bad_messages, r.mpc_solves), (7, 2, 3));
        assert_eq!((r.stale_sensor_events, r.reinits), (4, 5));
        assert_eq!(r.mpc_solve_ms_median, Some(2.0));
        assert_eq!(r.mpc_solve_ms_p99, Some(3.0));
        assert_eq!(r.zmp_margin_min_m, Some(-0.01));
        assert_eq!(r.zmp_inside_fraction, Some(0.75));
        let empty = build(RobotId(1), &n, &AgentStats::default());
        assert_eq!(
            (empty.mpc_solve_ms_median, empty.zmp_margin_p5_m),
            (None, None)
        );
        assert_eq!((empty.plan_wait_ticks, empty.plan_wait_ms_max), (0, None));
    }

    #[test]
    fn the_waits_for_plans_are_counted_summed_and_their_longest_kept() {
        let st = AgentStats {
            plan_wait_ms: vec![0.5, 2.0, 1.0],
            ..AgentStats::default()
        };
        let r = build(RobotId(0), &Counters::default(), &st);
        assert_eq!(r.plan_wait_ticks, 3);
        assert_eq!(r.plan_wait_ms_total, 3.5);
        assert_eq!(r.plan_wait_ms_max, Some(2.0));
    }
}
