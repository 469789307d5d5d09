//! A team of three carrying one payload (issue 4/4), closed loop in MuJoCo with every agent a
//! separate process over Zenoh, lockstep: `deploy/scenarios/team3-flat.toml`.
//!
//! The leader walks 0.1 m/s for 17 s after a 3 s start (1.7 m commanded); the two followers,
//! side by side behind it, are guided only by their own arms through a 10.5 kg rigid frame
//! hooked to the three arm tips. Proves: the run completes, nobody falls, every robot walks at
//! least 1.5 m forward, each keeps its ZMP inside the support polygon on ≥ 99 % of ticks, the
//! frame never touches the ground (and stays ≥ 10 cm up), every arm carries a share of the frame
//! (simulator's true hook forces), the leader is pulled back and both followers forward, and no
//! follower subscribes to another robot's keys. Also: an impossible team layout is refused
//! before anything starts, naming the field.

use pacc_tests::{
    agent_subscriptions, assert_carried_cleanly, num as f, out_dir, pacc_run, robots, run_shipped,
    workspace,
};
use std::path::Path;

/// Commanded leader distance: 17 s at 0.1 m/s.
const COMMANDED_M: f64 = 1.7;
/// Each robot must cover at least this much of it (measured: 2.2 m leader, 1.8–1.9 m followers).
const MIN_DISTANCE_M: f64 = 1.5;
/// Frame mass in the scenario.
const FRAME_KG: f64 = 10.5;

/// Mean true hook force (x, y, z, world frame) of `robot` after `from_s`, from the ground truth.
fn mean_hook_force(out: &Path, robot: u16, from_s: f64) -> [f64; 3] {
    let name = format!("robot-{robot}-ground-truth.csv");
    let text = std::fs::read_to_string(out.join(&name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |k: &str| {
        header
            .iter()
            .position(|h| *h == k)
            .unwrap_or_else(|| panic!("{name} has no column {k}"))
    };
    let (t, fx, fy, fz) = (
        col("sim_time_s"),
        col("hook_fx_n"),
        col("hook_fy_n"),
        col("hook_fz_n"),
    );
    let mut sum = [0.0; 3];
    let mut n = 0usize;
    for l in lines {
        let v: Vec<&str> = l.split(',').collect();
        if v[t].parse::<f64>().unwrap() < from_s || v[fz].is_empty() {
            continue;
        }
        for (s, c) in sum.iter_mut().zip([fx, fy, fz]) {
            *s += v[c].parse::<f64>().unwrap();
        }
        n += 1;
    }
    assert!(n > 500, "{name}: only {n} samples with a hook force");
    sum.map(|s| s / n as f64)
}

/// Every key robot `id`'s agent subscribes to (logged by the agent at start-up) is either one of
/// its own robot's keys or not a robot key at all: it learns nothing about its team mates.
fn assert_reads_no_other_robot(out: &Path, id: u16, team: &[u16]) {
    let keys = agent_subscriptions(out, id);
    let line = keys.join(" ");
    assert!(
        keys.iter().any(|k| k.contains(&format!("/robot/{id}/"))),
        "{line}"
    );
    for k in &keys {
        for other in team.iter().filter(|o| **o != id) {
            assert!(
                !k.contains(&format!("/robot/{other}/")),
                "agent {id} subscribes to robot {other}'s key {k}"
            );
        }
    }
}

#[test]
fn three_robots_carry_one_frame_on_flat_ground() {
    let (m, out) = run_shipped("team3-flat.toml", "team3-flat", &[]);
    assert!(f(&m, "sim_time_s") <= 20.0 + 1e-6, "keep it short for CI");
    let rs = robots(&m).unwrap();
    assert_eq!(rs.len(), 3);
    let roles: Vec<&str> = rs.iter().map(|r| r["role"].as_str().unwrap()).collect();
    assert_eq!(roles, ["leader", "follower", "follower"]);
    for r in &rs {
        let id = &r["id"];
        assert_carried_cleanly(r);
        assert!(
            f(r, "distance_m") >= MIN_DISTANCE_M,
            "robot {id} walked {} m of the leader's {COMMANDED_M} m",
            f(r, "distance_m")
        );
        // Forward: along the start heading (+x for all three), not sideways.
        let final_x = r["final_qpos"][0].as_f64().unwrap();
        assert!(
            f(r, "mean_vx_m_s") > 0.0 && f(r, "lateral_drift_m").abs() < 0.5 * f(r, "distance_m"),
            "robot {id} did not walk forward (final x {final_x}): {r}"
        );
    }
    let p = &m["payload"];
    assert_eq!(p["kind"], "rigid_bar");
    assert_eq!(p["touched_ground"], false, "frame touched the ground: {p}");
    assert!(
        f(p, "min_height_m") >= 0.1,
        "frame down to {} m",
        f(p, "min_height_m")
    );

    // The leader is pulled back by the frame, both followers forward (estimated, Sec. IV-A).
    assert!(f(&rs[0], "fx_mean_n") < 0.0, "leader {}", rs[0]);
    for r in &rs[1..] {
        assert!(f(r, "fx_mean_n") > 0.0, "follower {r}");
    }
    // Ground truth: the three hooks together hold the frame's weight, each a real share of it
    // (equal shares are a third; measured 35 % leader, 32 % each follower).
    let weight = FRAME_KG * 9.81;
    let shares: Vec<f64> = [0u16, 1, 2]
        .iter()
        .map(|id| -mean_hook_force(&out, *id, 3.0)[2] / weight)
        .collect();
    let total: f64 = shares.iter().sum();
    assert!((total - 1.0).abs() < 0.05, "shares {shares:?}");
    for (id, s) in shares.iter().enumerate() {
        assert!(
            (0.25..=0.42).contains(s),
            "robot {id} carries {:.0} % of the frame: {shares:?}",
            s * 100.0
        );
    }
    for id in [1, 2] {
        assert_reads_no_other_robot(&out, id, &[0, 1, 2]);
    }
}

#[test]
fn an_arm_pointing_away_from_the_frame_is_refused_naming_the_field() {
    let out = out_dir("team3-bad-layout");
    let text = std::fs::read_to_string(workspace().join("deploy/scenarios/team3-flat.toml"))
        .expect("team3-flat.toml");
    // Robot 2 turned to face the side, away from the frame.
    let bad = text.replace(
        "start = { x_m = -2.04, y_m = -0.5 }",
        "start = { x_m = -2.04, y_m = -0.5, yaw_rad = -1.5708 }",
    );
    assert_ne!(bad, text, "the scenario's robot 2 line changed");
    let path = out.join("bad.toml");
    std::fs::write(&path, bad).unwrap();
    let r = pacc_run(&path, &out.join("run"), &[]).expect("pacc run");
    assert_eq!(r.code, Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("robots[2].arm_mount"),
        "stderr does not name the field: {}",
        r.stderr
    );
}
