//! The `metrics.json` document of a run, assembled by the launcher's recorder from the
//! sim-server's report (ground truth) and each agent's report.

use crate::estimation::{EstimatorMetrics, Pair};
use crate::pendulum::PendulumCheck;
use pacc_protocol::messages::report::{
    AgentReport, GroundTruth, PayloadStats, SimReport, Telemetry,
};
use pacc_protocol::scenario::{Role, Scenario, StepMode};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// One robot's line of `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotMetrics {
    /// Robot id.
    pub id: u16,
    /// Role.
    pub role: Role,
    /// Fell (trunk below 0.18 m or tilted past 1 rad at any tick).
    pub fell: bool,
    /// When it first fell (simulated time; None: it did not).
    pub fell_at_s: Option<f64>,
    /// Where its trunk was then (world x, y).
    pub fell_at_xy_m: Option<[f64; 2]>,
    /// Horizontal distance from start to end.
    pub distance_m: f64,
    /// Minimum trunk height.
    pub min_base_height_m: f64,
    /// Mean trunk height.
    pub mean_base_height_m: f64,
    /// Largest |roll|.
    pub max_abs_roll_rad: f64,
    /// Largest |pitch|.
    pub max_abs_pitch_rad: f64,
    /// Yaw change over the run.
    pub yaw_change_rad: f64,
    /// Sideways displacement relative to the start heading.
    pub lateral_drift_m: f64,
    /// Mean forward velocity along the trunk heading (ground truth).
    pub mean_vx_m_s: f64,
    /// Ticks stepped without this robot's command for the tick.
    pub missed_ticks: u64,
    /// Refused messages: the sim-server's count on this robot's command key plus the agent's own.
    pub bad_messages: u64,
    /// Ticks in the safe mode (sitting down under damping).
    pub damped_ticks: u64,
    /// Times the robot went into the safe mode: its agent lost, its commands stale, or the
    /// agent asking for it (the sim-server's count).
    pub safe_stops: u64,
    /// Real time: times the agent found its sensor data stale and made the robot safe.
    pub stale_sensor_events: Option<u64>,
    /// Times the agent started over from the robot's state (new episode, joining, data back).
    pub reinits: Option<u64>,
    /// Lockstep: median wall time from the sim publishing this robot's sensor frame for a tick
    /// to receiving its command for that tick, in µs (the sim-server's measurement).
    pub round_trip_us_median: Option<f64>,
    /// 99th percentile of that round trip, in µs.
    pub round_trip_us_p99: Option<f64>,
    /// Sensor frames the agent answered (absent if its report never arrived).
    pub ticks_answered: Option<u64>,
    /// Ticks the agent waited past its timeout for a velocity command.
    pub cmd_vel_timeouts: Option<u64>,
    /// Median MPC solve time (walking only).
    pub mpc_solve_ms_median: Option<f64>,
    /// 99th percentile MPC solve time.
    pub mpc_solve_ms_p99: Option<f64>,
    /// MPC solves that failed.
    pub mpc_failures: Option<u64>,
    /// MPC solves.
    pub mpc_solves: Option<u64>,
    /// Ticks the agent stood because no MPC plan was usable.
    pub stand_fallback_ticks: Option<u64>,
    /// Joint-ticks with the commanded torque clipped at its limit (summed over the 12 joints).
    pub clipped_joint_ticks: Option<u64>,
    /// Smallest ZMP margin (eq. 15 from the applied GRFs) over ticks with ≥ 3 stance feet.
    pub zmp_margin_min_m: Option<f64>,
    /// 5th percentile of that margin.
    pub zmp_margin_p5_m: Option<f64>,
    /// Mean estimated longitudinal arm force (after the start-up).
    pub fx_mean_n: Option<f64>,
    /// Dominant period of the estimated longitudinal arm force, 0.4–4 s.
    pub fx_period_s: Option<f64>,
    /// Fraction of those ticks with the ZMP inside the support polygon.
    pub zmp_inside_fraction: Option<f64>,
    /// Structured MPC solves that did not converge and were solved by clarabel.
    pub mpc_solver_fallbacks: Option<u64>,
    /// Lockstep: ticks at which the agent (and so the whole world) waited for a due MPC plan.
    pub plan_wait_ticks: Option<u64>,
    /// Wall time of those waits, summed (ms).
    pub plan_wait_ms_total: Option<f64>,
    /// The longest of those waits (ms).
    pub plan_wait_ms_max: Option<f64>,
    /// Carrying a rigid bar: the pendulum check (predicted, paper's and measured periods, the
    /// gait's half cycle; [`crate::pendulum`]).
    pub pendulum: Option<PendulumCheck>,
    /// How well the agent's state estimate tracked the truth, from the telemetry and
    /// ground-truth pairs of the same tick ([`crate::estimation`]; None: no pairs).
    pub estimator: Option<EstimatorMetrics>,
    /// Final generalized position: base xyz, quaternion wxyz, 12 leg joints, 3 arm joints.
    pub final_qpos: Vec<f64>,
}

/// A child process's outcome.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessOutcome {
    /// Process name (sim, agent-0, leader…).
    pub name: String,
    /// Exit code (None if killed by a signal).
    pub exit_code: Option<i32>,
    /// Its log file, relative to the output folder.
    pub log: String,
}

/// The whole document.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Scenario name.
    pub scenario: String,
    /// World name used on Zenoh.
    pub world: String,
    /// Whether the run reached its duration with every process healthy.
    pub completed: bool,
    /// Why not, if not.
    pub stop_reason: Option<String>,
    /// Simulated time reached.
    pub sim_time_s: f64,
    /// Wall time of the sim-server's stepping loop.
    pub wall_time_s: f64,
    /// Lockstep or real time.
    pub step_mode: StepMode,
    /// Physics steps taken.
    pub physics_steps: u64,
    /// Closed-loop physics steps per wall second.
    pub steps_per_s: f64,
    /// Simulated seconds per wall second.
    pub real_time_factor: f64,
    /// Refused messages the sim-server could not attribute to a robot.
    pub bad_messages_unattributed: u64,
    /// Per robot.
    pub robots: Vec<RobotMetrics>,
    /// The payload (None without one).
    pub payload: Option<PayloadStats>,
    /// On the circuit: whether it was completed.
    pub circuit_completed: Option<bool>,
    /// After the operator's stop: each robot's time to rest and drift (None: the leader never
    /// stopped before the end, or too late to tell).
    pub after_stop: Option<crate::stop::AfterStop>,
    /// The child processes.
    pub processes: Vec<ProcessOutcome>,
}

impl Metrics {
    /// Assembles the document.
    pub fn assemble(
        world: &str,
        sim: &SimReport,
        agents: &[AgentReport],
        processes: Vec<ProcessOutcome>,
        launcher_problem: Option<String>,
    ) -> Self {
        let robots = sim
            .robots
            .iter()
            .map(|r| {
                let a = agents.iter().find(|a| a.robot == r.robot);
                RobotMetrics {
                    id: r.robot.0,
                    role: r.role,
                    fell: r.fall.is_some(),
                    fell_at_s: r.fall.map(|f| f.time_s),
                    fell_at_xy_m: r.fall.map(|f| [f.pos_m[0], f.pos_m[1]]),
                    distance_m: r.distance_m,
                    min_base_height_m: r.min_base_height_m,
                    mean_base_height_m: r.mean_base_height_m,
                    max_abs_roll_rad: r.max_abs_roll_rad,
                    max_abs_pitch_rad: r.max_abs_pitch_rad,
                    yaw_change_rad: r.yaw_change_rad,
                    lateral_drift_m: r.lateral_drift_m,
                    mean_vx_m_s: r.mean_vx_m_s,
                    missed_ticks: r.missed_ticks,
                    bad_messages: r.bad_messages + a.map_or(0, |a| a.bad_messages),
                    damped_ticks: r.damped_ticks,
                    safe_stops: r.safe_stops,
                    stale_sensor_events: a.map(|a| a.stale_sensor_events),
                    reinits: a.map(|a| a.reinits),
                    round_trip_us_median: r.round_trip_us_median,
                    round_trip_us_p99: r.round_trip_us_p99,
                    ticks_answered: a.map(|a| a.ticks_answered),
                    cmd_vel_timeouts: a.map(|a| a.cmd_vel_timeouts),
                    mpc_solve_ms_median: a.and_then(|a| a.mpc_solve_ms_median),
                    mpc_solve_ms_p99: a.and_then(|a| a.mpc_solve_ms_p99),
                    mpc_failures: a.map(|a| a.mpc_failures),
                    mpc_solves: a.map(|a| a.mpc_solves),
                    stand_fallback_ticks: a.map(|a| a.stand_fallback_ticks),
                    clipped_joint_ticks: a.map(|a| a.clipped_joint_ticks),
                    zmp_margin_min_m: a.and_then(|a| a.zmp_margin_min_m),
                    zmp_margin_p5_m: a.and_then(|a| a.zmp_margin_p5_m),
                    fx_mean_n: None,
                    fx_period_s: None,
                    zmp_inside_fraction: a.and_then(|a| a.zmp_inside_fraction),
                    mpc_solver_fallbacks: a.map(|a| a.mpc_solver_fallbacks),
                    plan_wait_ticks: a.map(|a| a.plan_wait_ticks),
                    plan_wait_ms_total: a.map(|a| a.plan_wait_ms_total),
                    plan_wait_ms_max: a.and_then(|a| a.plan_wait_ms_max),
                    pendulum: None,
                    estimator: None,
                    final_qpos: r.final_qpos.clone(),
                }
            })
            .collect();
        let stop_reason = launcher_problem.or_else(|| sim.stop_reason.clone());
        let wall = sim.wall_time_s.max(1e-9);
        Self {
            scenario: sim.scenario.clone(),
            world: world.to_string(),
            completed: sim.completed && stop_reason.is_none(),
            stop_reason,
            sim_time_s: sim.sim_time_s,
            wall_time_s: sim.wall_time_s,
            step_mode: sim.step_mode,
            physics_steps: sim.physics_steps,
            steps_per_s: sim.physics_steps as f64 / wall,
            real_time_factor: sim.sim_time_s / wall,
            bad_messages_unattributed: sim.bad_messages_unattributed,
            robots,
            payload: sim.payload.clone(),
            circuit_completed: sim.circuit_completed,
            after_stop: None,
            processes,
        }
    }

    /// Adds each robot's mean and dominant period of the estimated longitudinal arm force from
    /// the recorded telemetry after `from_s`.
    pub fn add_force_analysis(&mut self, series: &BTreeMap<u16, Vec<(f64, f64)>>, from_s: f64) {
        for r in &mut self.robots {
            let Some(s) = series.get(&r.id) else { continue };
            let s: Vec<(f64, f64)> = s.iter().copied().filter(|(t, _)| *t >= from_s).collect();
            r.fx_mean_n = crate::analysis::mean(&s.iter().map(|x| x.1).collect::<Vec<_>>());
            r.fx_period_s = crate::analysis::dominant_period(&s, 0.4, 4.0);
        }
    }

    /// Adds the pendulum check of every robot carrying a rigid bar, from its telemetry rows
    /// after `from_s` (the force analysis' window).
    pub fn add_pendulum_check(
        &mut self,
        scenario: &Scenario,
        rows: &BTreeMap<u16, Vec<Telemetry>>,
        from_s: f64,
    ) {
        for (id, c) in crate::pendulum::check(scenario, rows, from_s) {
            if let Some(r) = self.robots.iter_mut().find(|r| r.id == id) {
                r.pendulum = Some(c);
            }
        }
    }

    /// Adds the team's rest and drift after the operator's stop: the leader robot's last
    /// non-zero command, else the human's hand's last move.
    pub fn add_after_stop(
        &mut self,
        scenario: &Scenario,
        rows: &BTreeMap<u16, Vec<Telemetry>>,
        truth: &BTreeMap<u16, Vec<GroundTruth>>,
        hand: &[(f64, [f64; 4])],
    ) {
        let leader = scenario.robots.iter().find(|r| r.role == Role::Leader);
        let stop = match leader {
            Some(l) => rows
                .get(&l.id)
                .and_then(|r| crate::stop::stop_time_from_commands(r)),
            None => crate::stop::stop_time_from_hand(hand),
        };
        self.after_stop = stop.and_then(|t| crate::stop::after_stop(truth, t));
    }

    /// Adds each robot's estimator errors from its estimate/truth pairs
    /// ([`crate::estimation::pairs_by_robot`]).
    pub fn add_estimator_analysis(&mut self, pairs: &BTreeMap<u16, Vec<Pair>>) {
        for r in &mut self.robots {
            r.estimator = pairs
                .get(&r.id)
                .and_then(|p| crate::estimation::estimator_metrics(p));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimation::pairs_by_robot;
    use pacc_protocol::messages::report::{GroundTruth, RobotStats};
    use pacc_protocol::RobotId;

    fn robot(id: u16) -> RobotStats {
        RobotStats {
            robot: RobotId(id),
            role: Role::Follower,
            fall: None,
            distance_m: 1.0,
            min_base_height_m: 0.3,
            mean_base_height_m: 0.31,
            max_abs_roll_rad: 0.0,
            max_abs_pitch_rad: 0.0,
            yaw_change_rad: 0.0,
            lateral_drift_m: 0.0,
            mean_vx_m_s: 0.1,
            missed_ticks: 0,
            bad_messages: 0,
            damped_ticks: 0,
            safe_stops: 0,
            round_trip_us_median: None,
            round_trip_us_p99: None,
            final_qpos: Vec::new(),
        }
    }

    #[test]
    fn estimator_metrics_go_to_the_robots_with_pairs_and_into_the_json() {
        let sim = SimReport {
            scenario: "t".into(),
            completed: true,
            stop_reason: None,
            sim_time_s: 1.0,
            wall_time_s: 1.0,
            step_mode: StepMode::Lockstep,
            ticks: 500,
            physics_steps: 1000,
            bad_messages_unattributed: 0,
            robots: vec![robot(0), robot(2)],
            payload: None,
            circuit_completed: None,
        };
        let mut m = Metrics::assemble("w", &sim, &[], Vec::new(), None);
        // Robot 2's estimate is 0.05 m high and 0.1 m/s fast at both ticks; it walked 1 m.
        let mut rows = BTreeMap::new();
        let mut truth = BTreeMap::new();
        for (tick, x) in [(10, 0.0), (20, 1.0)] {
            let mut t = crate::recorder::tests::telemetry(tick);
            t.base_pos_m = [x, 0.0, 0.35];
            t.base_vel_m_s = [0.6, 0.0, 0.0];
            t.yaw_rad = 0.0;
            rows.entry(2).or_insert_with(Vec::new).push(t);
            truth.entry(2).or_insert_with(Vec::new).push(GroundTruth {
                robot: RobotId(2),
                tick,
                sim_time_s: tick as f64 * 0.002,
                base_pos_m: [x, 0.0, 0.3],
                base_rpy_rad: [0.0; 3],
                base_lin_vel_m_s: [0.5, 0.0, 0.0],
                hook_force_world_n: None,
            });
        }
        m.add_estimator_analysis(&pairs_by_robot(&rows, &truth));
        assert_eq!(m.robots[0].estimator, None);
        let e = m.robots[1].estimator.as_ref().unwrap();
        assert_eq!(e.samples, 2);
        assert!((e.velocity_rmse_m_s - 0.1).abs() < 1e-12);
        assert!((e.height_error_max_m - 0.05).abs() < 1e-12);
        assert!((e.distance_walked_m - 1.0).abs() < 1e-12);
        assert_eq!(e.xy_drift_m, 0.0);
        assert_eq!(e.xy_drift_per_m, Some(0.0));
        let json = serde_json::to_value(&m).unwrap();
        assert!(json["robots"][0]["estimator"].is_null());
        assert_eq!(json["robots"][1]["estimator"]["samples"], 2);
    }
}
