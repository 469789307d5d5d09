//! The paper's two-stage circuit (issue 3/4): up and down the pallet stairs, turn around, across
//! the rock field, with blind agents, closed loop in MuJoCo, every agent a separate process over
//! Zenoh, lockstep.
//!
//! `rr-rope` is the circuit that completes, and this test holds it to that: the circuit counted
//! complete by the sim-server, nobody falls, ZMP inside on ≥ 99 % of ticks for each robot, no
//! missed tick, no MPC failure, the leader reaching every waypoint from its own reported pose
//! with no feedback gap, and the follower's agent reading only its own robot's keys.
//! Not asserted, because it is not met (RESULTS.md): the rope payload keeps ≥ 5 cm of clearance
//! over the floor, but slides over the top pallet for about a second while the robots straddle
//! the stairs. rr-rigid and hr-rigid do not complete the circuit (RESULTS.md).

use pacc_tests::{agent_subscriptions, log, num as f, robots, run_shipped};

#[test]
fn rr_rope_completes_the_circuit() {
    let (m, out) = run_shipped("rr-rope.toml", "circuit-rr-rope", &[]);
    assert_eq!(m["circuit_completed"], true, "{m}");
    for r in robots(&m).unwrap() {
        assert_eq!(r["fell"], false, "robot {} fell: {r}", r["id"]);
        assert!(
            f(&r, "zmp_inside_fraction") >= 0.99,
            "robot {} ZMP inside {}",
            r["id"],
            f(&r, "zmp_inside_fraction")
        );
        assert_eq!(r["missed_ticks"], 0, "{r}");
        assert_eq!(r["mpc_failures"], 0, "{r}");
        assert_eq!(r["cmd_vel_timeouts"], 0, "{r}");
    }
    // The pair went round: the leader's heading turned by about π.
    let leader = &robots(&m).unwrap()[0];
    assert!(f(leader, "yaw_change_rad").abs() > 2.5, "{leader}");

    // Every waypoint reached, each block from the pose it was scheduled on.
    let leader_log = log(&out, "leader");
    let reached = leader_log.matches("waypoint reached").count();
    assert_eq!(reached, 4, "waypoints reached: {reached}\n{leader_log}");
    assert!(
        leader_log.contains("feedback_gaps=0"),
        "the leader computed blocks from unscheduled poses:\n{leader_log}"
    );

    let p = &m["payload"];
    assert!(f(p, "min_height_m") >= 0.05, "payload down to {p}");

    let subs = agent_subscriptions(&out, 1);
    assert!(
        subs.iter()
            .all(|k| k.contains("/robot/1/") || k.ends_with("/alive/sim")),
        "follower subscriptions: {subs:?}"
    );
}
