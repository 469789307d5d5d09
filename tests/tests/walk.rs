//! Multi-process closed-loop walking tests (issue 2/4), all in MuJoCo with each agent a separate
//! process over Zenoh, lockstep.
//!
//! Proves: one robot crawling at 0.2 m/s for 20 s under its own MPC covers ≥ 3.4 m, drifts
//! sideways ≤ 0.3 m, never falls (trunk > 0.25 m, |roll|, |pitch| < 0.3 rad) and keeps the ZMP
//! inside the support polygon on ≥ 99 % of ticks; it turns in place at 0.3 rad/s for 10 s to
//! within 20 % of 3 rad; it trots at 0.4 m/s for 10 s without falling; two robots side by side
//! each walk under their own agent; a walking lockstep run is reproducible.
//!
//! The agents see only their robots' sensors, with the default noise: the 20 s crawl also
//! checks the state estimate against the simulator's truth (velocity RMSE ≤ 0.03 m/s, xy drift
//! ≤ 5 % of the distance walked, RMS height error ≤ 1 cm).
//!
//! The runs are serialized (one lock) so that they do not compete for the two cores.

use pacc_tests::{num as f, robots, run_shipped};
use serde_json::Value;

fn run(scenario: &str, name: &str, extra: &[&str]) -> Value {
    run_shipped(scenario, name, extra).0
}

fn assert_upright(r: &Value) {
    assert_eq!(r["fell"], false, "{r}");
    assert!(f(r, "min_base_height_m") > 0.25, "{r}");
    assert!(f(r, "max_abs_roll_rad") < 0.3, "{r}");
    assert!(f(r, "max_abs_pitch_rad") < 0.3, "{r}");
    assert_eq!(r["missed_ticks"], 0, "{r}");
    assert_eq!(r["mpc_failures"], 0, "{r}");
    assert!(r["mpc_solves"].as_u64().unwrap() > 100, "{r}");
}

#[test]
fn crawl_at_0_2_m_s_for_20_s() {
    let m = run("walk.toml", "walk-crawl", &[]);
    let r = &robots(&m).unwrap()[0];
    assert_upright(r);
    assert!(f(r, "distance_m") >= 3.4, "distance {}", f(r, "distance_m"));
    assert!(
        f(r, "lateral_drift_m").abs() <= 0.3,
        "drift {}",
        f(r, "lateral_drift_m")
    );
    assert!(
        f(r, "zmp_inside_fraction") >= 0.99,
        "ZMP inside on {}",
        f(r, "zmp_inside_fraction")
    );
    let e = &r["estimator"];
    assert!(f(e, "samples") > 1000.0, "{e}");
    assert!(f(e, "velocity_rmse_m_s") <= 0.03, "{e}");
    assert!(f(e, "distance_walked_m") >= 3.4, "{e}");
    assert!(f(e, "xy_drift_per_m") <= 0.05, "{e}");
    assert!(f(e, "height_error_rms_m") <= 0.01, "{e}");
}

#[test]
fn turn_in_place_at_0_3_rad_s_for_10_s() {
    let m = run("turn.toml", "walk-turn", &[]);
    let r = &robots(&m).unwrap()[0];
    assert_upright(r);
    let yaw = f(r, "yaw_change_rad");
    assert!(
        (yaw - 3.0).abs() <= 0.6,
        "yaw change {yaw} rad, expected 3 ± 20 %"
    );
    assert!(f(r, "distance_m") < 0.5, "wandered {}", f(r, "distance_m"));
}

#[test]
fn trot_at_0_4_m_s_for_10_s() {
    let m = run("trot.toml", "walk-trot", &[]);
    let r = &robots(&m).unwrap()[0];
    assert_upright(r);
    assert!(
        f(r, "distance_m") > 2.8,
        "trot covered only {} m",
        f(r, "distance_m")
    );
}

#[test]
fn two_robots_side_by_side_each_walk_under_their_own_agent() {
    let m = run("walk-pair.toml", "walk-pair", &[]);
    let rs = robots(&m).unwrap();
    assert_eq!(rs.len(), 2);
    for r in &rs {
        assert_upright(r);
        assert!(
            f(r, "distance_m") > 1.6,
            "robot {} covered {}",
            r["id"],
            f(r, "distance_m")
        );
        assert_eq!(r["ticks_answered"], 6000, "robot {}", r["id"]);
    }
    let processes = m["processes"].as_array().unwrap();
    assert!(
        processes.iter().any(|p| p["name"] == "agent-0")
            && processes.iter().any(|p| p["name"] == "agent-1")
    );
}

#[test]
fn walking_lockstep_runs_are_reproducible() {
    let a = run("walk.toml", "walk-repro-a", &["--duration-s", "4"]);
    let b = run("walk.toml", "walk-repro-b", &["--duration-s", "4"]);
    let qa = &robots(&a).unwrap()[0]["final_qpos"];
    let qb = &robots(&b).unwrap()[0]["final_qpos"];
    assert!(
        f(&robots(&a).unwrap()[0], "distance_m") > 0.3,
        "did not walk"
    );
    assert_eq!(qa, qb, "two lockstep walking runs diverged");
}

/// Blind over the pallet stairs (issue 3/4's terrain): up 16 cm and 13 cm, down 13 cm and 16 cm,
/// with no terrain map: the ground plane comes from the feet, steps are found by early and late
/// touch-down. Measured: 4.43 m, no fall, ZMP inside 99.7 %, max pitch 0.22 rad.
#[test]
fn crawl_blind_over_the_pallet_stairs() {
    let m = run("stairs.toml", "walk-stairs", &[]);
    let r = &robots(&m).unwrap()[0];
    assert_eq!(r["fell"], false, "{r}");
    // The stairs end at x = 2.65 m; the trunk must be past them and back on the ground.
    assert!(f(r, "distance_m") >= 3.0, "distance {}", f(r, "distance_m"));
    assert!(f(r, "max_abs_roll_rad") < 0.5, "{r}");
    assert!(f(r, "max_abs_pitch_rad") < 0.5, "{r}");
    assert!(
        f(r, "zmp_inside_fraction") >= 0.99,
        "ZMP inside {}",
        f(r, "zmp_inside_fraction")
    );
    assert_eq!(r["mpc_failures"], 0, "{r}");
}
