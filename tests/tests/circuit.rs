//! The paper's two-stage circuit (issue 3/4): up and down the pallet stairs, turn around, across
//! the rock field, with blind agents, closed loop in MuJoCo, every agent a separate process over
//! Zenoh, lockstep.
//!
//! `rr-rope` completes the circuit, and the first test holds it to that: the circuit counted
//! complete by the sim-server, nobody falls, ZMP inside on ≥ 99 % of ticks for each robot, no
//! missed tick, no MPC failure, the leader reaching every waypoint from its own reported pose
//! with no feedback gap, and the follower's agent reading only its own robot's keys.
//! With joint 3's pre-torqued spring (RESULTS.md item 24) and rr-rigid's blind stepping (item 25:
//! no touch-down search, the wide stance, the torque rows, the thigh guard) the rope payload
//! never touches the ground or a pallet and keeps the issue's ≥ 5 cm of clearance everywhere
//! (asserted; measured 6.9 cm at its lowest), at all nine leader start delays measured.
//!
//! `rr-rigid` walks without a touch-down search (each swing ends on its predicted foothold),
//! keeps its feet's planned forces within the joint torque limits (`torque_limits`) and guards
//! its swing thighs against folding over the top (`swing_thigh_guard_rad`). It then completes
//! cleanly at all nine leader start delays measured (RESULTS.md item 22); without the guard, at
//! the shipped 3.0 s the bar grazed the top pallet on 5 ticks, which the second test would
//! catch: the same checks, the payload never on the ground, and the paper's force signs on the
//! whole circuit. `hr-rigid` walks the same way and puts a floor under its plan's normal forces
//! (`total_normal_force_min_fraction`, RESULTS.md item 26); it completes cleanly at six start
//! delays of nine, the shipped 3.0 s among them; the third test runs it as shipped.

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

/// rr-rigid as shipped (the leader's start at 3.0 s): completes, with the bar never on the
/// ground (measured: 1.0 cm above the terrain at its closest), the leader's mean longitudinal
/// force negative and the follower's positive (measured −13.6 / +16.0 N), and no foot ever late
/// (there is no search to be late in). The force's dominant period (1.00 s) is not asserted:
/// every circuit run shows exactly 1.00 s, the rope pair's too, which is half the 2 s crawl
/// cycle, so it says nothing of the paper's pendulum (RESULTS.md).
#[test]
fn rr_rigid_completes_the_circuit() {
    let (m, out) = run_shipped("rr-rigid.toml", "circuit-rr-rigid", &[]);
    assert_completed(&m, &out);
    assert_eq!(m["payload"]["touched_ground"], false, "{}", m["payload"]);
    let rs = robots(&m).unwrap();
    let (leader, follower) = (&rs[0], &rs[1]);
    assert!(f(leader, "fx_mean_n") < 0.0, "{leader}");
    assert!(f(follower, "fx_mean_n") > 0.0, "{follower}");
    let held = gait_held_rows(&out, 0) + gait_held_rows(&out, 1);
    assert_eq!(held, 0, "the gait was held without a search");
}

/// How many of robot `id`'s telemetry rows show the gait held for a late foot.
fn gait_held_rows(out: &Path, id: u16) -> usize {
    read_csv(out, &format!("robot-{id}-telemetry.csv"))
        .iter()
        .filter(|r| r["gait_held"] == "1")
        .count()
}

/// hr-rigid as shipped (the leader's start at 3.0 s): the robot, guided only by its arm,
/// carries the bar behind the simulated human round the whole circuit with no fall, the bar
/// never on the ground, its mean longitudinal force positive (measured +13.9 N), and its agent
/// reading only its own keys.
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
    assert_eq!(
        gait_held_rows(&out, 0),
        0,
        "the gait was held without a search"
    );
    let subs = agent_subscriptions(&out, 0);
    assert!(
        subs.iter()
            .all(|k| k.contains("/robot/0/") || k.ends_with("/alive/sim")),
        "robot subscriptions: {subs:?}"
    );
}
