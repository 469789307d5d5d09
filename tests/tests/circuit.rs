//! The paper's two-stage circuit: up and down the pallet stairs, turn around, across the rock
//! field, with blind agents, closed loop in MuJoCo, every agent a separate process over Zenoh,
//! lockstep. The three circuit scenarios walk with the `blind_stepping` preset of
//! `[controller.walk]` (no touch-down search, a wide stance, the MPC's joint torque rows, a thigh
//! guard); hr-rigid adds a floor under the plan's normal forces.
//!
//! Each test runs a scenario as shipped and holds it to: the circuit counted complete by the
//! sim-server, nobody falls, ZMP inside on >= 99 % of ticks, no missed tick, no MPC failure, the
//! leader reaching every waypoint from its own reported pose, every agent reading only its own
//! robot's keys, and the payload never on the ground. The rope payload must also keep >= 5 cm of
//! clearance everywhere; the rigid pairs must show the paper's force signs.

use pacc_tests::{
    agent_subscriptions, assert_carried_cleanly, log, num as f, read_csv, robots, run_shipped,
};
use serde_json::Value;
use std::path::Path;

/// What every completed circuit shows: counted complete, nobody fell (ZMP, ticks, MPC as in
/// `assert_carried_cleanly`), the pair turned round, every waypoint reached from scheduled
/// poses, and the follower's agent reading only its own robot's keys.
fn assert_completed(m: &Value, out: &Path) {
    assert_eq!(m["circuit_completed"], true, "{m}");
    for r in robots(m).unwrap() {
        assert_carried_cleanly(&r);
        assert_eq!(r["cmd_vel_timeouts"], 0, "{r}");
    }
    // The pair went round: the leader's heading turned by about π.
    let leader = &robots(m).unwrap()[0];
    assert!(f(leader, "yaw_change_rad").abs() > 2.5, "{leader}");

    // Every waypoint reached, each block from the pose it was scheduled on.
    let leader_log = log(out, "leader");
    let reached = leader_log.matches("waypoint reached").count();
    assert_eq!(reached, 4, "waypoints reached: {reached}\n{leader_log}");
    assert!(
        leader_log.contains("feedback_gaps=0"),
        "the leader computed blocks from unscheduled poses:\n{leader_log}"
    );
    let subs = agent_subscriptions(out, 1);
    assert!(
        subs.iter()
            .all(|k| k.contains("/robot/1/") || k.ends_with("/alive/sim")),
        "follower subscriptions: {subs:?}"
    );
}

#[test]
fn rr_rope_completes_the_circuit() {
    let (m, out) = run_shipped("rr-rope.toml", "circuit-rr-rope", &[]);
    assert_completed(&m, &out);

    // Never on the ground or a pallet, and at least 5 cm above whatever is beneath it (every
    // tick, from the metrics; where, from the 50 Hz payload series).
    assert_eq!(m["payload"]["touched_ground"], false, "{}", m["payload"]);
    let lowest = f(&m["payload"], "min_clearance_m");
    let at = read_csv(&out, "payload.csv")
        .into_iter()
        .map(|row| {
            let v = |name: &str| row[name].parse::<f64>().unwrap_or(f64::NAN);
            (v("clearance_m"), v("x_m"))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .unwrap();
    assert!(
        lowest >= 0.05,
        "payload clearance down to {lowest} m (near x {} m)",
        at.1
    );
    println!(
        "payload: clearance ≥ {lowest:.3} m (lowest near x {:.2} m)",
        at.1
    );
}

/// rr-rigid as shipped: completes with the bar never on the ground, the leader's mean
/// longitudinal force negative and the follower's positive. The force's dominant period is not
/// asserted: on the circuit it locks to the crawl's half cycle (RESULTS.md, the pendulum check).
#[test]
fn rr_rigid_completes_the_circuit() {
    let (m, out) = run_shipped("rr-rigid.toml", "circuit-rr-rigid", &[]);
    assert_completed(&m, &out);
    assert_eq!(m["payload"]["touched_ground"], false, "{}", m["payload"]);
    let rs = robots(&m).unwrap();
    let (leader, follower) = (&rs[0], &rs[1]);
    assert!(f(leader, "fx_mean_n") < 0.0, "{leader}");
    assert!(f(follower, "fx_mean_n") > 0.0, "{follower}");
}

/// hr-rigid as shipped: the robot, guided only by its arm, carries the bar behind the simulated
/// human round the whole circuit with no fall, the bar never on the ground, its mean
/// longitudinal force positive, and its agent reading only its own keys.
#[test]
fn hr_rigid_completes_the_circuit() {
    let (m, out) = run_shipped("hr-rigid.toml", "circuit-hr-rigid", &[]);
    assert_eq!(m["circuit_completed"], true, "{m}");
    let rs = robots(&m).unwrap();
    let robot = &rs[0];
    assert_eq!(robot["role"], "follower");
    assert_carried_cleanly(robot);
    assert_eq!(robot["cmd_vel_timeouts"], 0, "{robot}");
    assert!(f(robot, "yaw_change_rad").abs() > 2.5, "{robot}");
    assert!(f(robot, "fx_mean_n") > 0.0, "{robot}");
    assert_eq!(m["payload"]["touched_ground"], false, "{}", m["payload"]);
    let subs = agent_subscriptions(&out, 0);
    assert!(
        subs.iter()
            .all(|k| k.contains("/robot/0/") || k.ends_with("/alive/sim")),
        "robot subscriptions: {subs:?}"
    );
}
