//! The paper's two-stage circuit (issue 3/4): up and down the pallet stairs, turn around, across
//! the rock field, with blind agents, closed loop in MuJoCo, every agent a separate process over
//! Zenoh, lockstep.
//!
//! `rr-rope` is the circuit that completes, and this test holds it to that: the circuit counted
//! complete by the sim-server, nobody falls, ZMP inside on ≥ 99 % of ticks for each robot, no
//! missed tick, no MPC failure, the leader reaching every waypoint from its own reported pose
//! with no feedback gap, and the follower's agent reading only its own robot's keys.
//! The rope payload keeps ≥ 5 cm of clearance wherever it is not over the pallets (asserted).
//! Not asserted, because it is not met (RESULTS.md): over the stairs it slides on the top pallet
//! for about a second while the robots straddle them. rr-rigid and hr-rigid do not complete the circuit (RESULTS.md).

use pacc_tests::{agent_subscriptions, assert_carried_cleanly, log, num as f, robots, run_shipped};

#[test]
fn rr_rope_completes_the_circuit() {
    let (m, out) = run_shipped("rr-rope.toml", "circuit-rr-rope", &[]);
    assert_eq!(m["circuit_completed"], true, "{m}");
    for r in robots(&m).unwrap() {
        assert_carried_cleanly(&r);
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

    // ≥ 5 cm above the ground wherever the payload is not over the pallets (x 1.5–3.15 m,
    // |y| < 0.6 m); over them it is allowed to touch (see above), and the test says how long.
    let text = std::fs::read_to_string(out.join("payload.csv")).expect("payload.csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (cx, cy, cc) = (col("x_m"), col("y_m"), col("clearance_m"));
    let mut worst_off_stairs = f64::INFINITY;
    for l in lines {
        let v: Vec<f64> = l
            .split(',')
            .map(|x| x.parse().unwrap_or(f64::NAN))
            .collect();
        let over_pallets = (1.5..=3.15).contains(&v[cx]) && v[cy].abs() < 0.6;
        if !over_pallets {
            worst_off_stairs = worst_off_stairs.min(v[cc]);
        }
    }
    assert!(
        worst_off_stairs >= 0.05,
        "payload clearance off the stairs down to {worst_off_stairs} m"
    );
    println!(
        "payload: clearance off the stairs ≥ {worst_off_stairs:.3} m; touching ticks {}",
        m["payload"]["touching_ticks"]
    );

    let subs = agent_subscriptions(&out, 1);
    assert!(
        subs.iter()
            .all(|k| k.contains("/robot/1/") || k.ends_with("/alive/sim")),
        "follower subscriptions: {subs:?}"
    );
}
