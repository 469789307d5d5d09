//! Multi-process integration test of the foundation (issue 1/4).
//!
//! Proves: `pacc run deploy/scenarios/stand.toml` starts the real `pacc-sim`, two `pacc-agent`
//! processes and `pacc-leader` as separate OS processes talking only over Zenoh; in lockstep, for
//! 5 s of simulated time, both robots hold a stand under their own agents (trunk at
//! 0.35 ± 0.03 m, upright, no missed tick); and a second run with the same seed ends in exactly
//! the same state. Also: an invalid scenario makes `pacc` exit non-zero naming the bad field.
//!
//! Run with `cargo build --release --workspace --bins && cargo test --release -p pacc-tests`.

use pacc_tests::{out_dir, pacc_run, robots, run_shipped, workspace};
use serde_json::Value;

fn stand_run(name: &str) -> Value {
    run_shipped("stand.toml", name, &["--duration-s", "5"]).0
}

#[test]
fn two_robots_stand_for_5_s_and_the_run_is_reproducible() {
    let first = stand_run("stand-a");
    assert_eq!(first["completed"], true);
    assert_eq!(first["step_mode"], "lockstep");
    assert!(
        (first["sim_time_s"].as_f64().unwrap() - 5.0).abs() < 1e-6,
        "{}",
        first["sim_time_s"]
    );
    let processes = first["processes"].as_array().unwrap();
    assert_eq!(processes.len(), 4, "sim + 2 agents + leader: {processes:?}");
    let rs = robots(&first).unwrap();
    assert_eq!(rs.len(), 2);
    for r in &rs {
        let id = &r["id"];
        let min_h = r["min_base_height_m"].as_f64().unwrap();
        let mean_h = r["mean_base_height_m"].as_f64().unwrap();
        assert!(
            (0.32..=0.38).contains(&min_h),
            "robot {id} min height {min_h}"
        );
        assert!(
            (0.32..=0.38).contains(&mean_h),
            "robot {id} mean height {mean_h}"
        );
        let final_h = r["final_qpos"][2].as_f64().unwrap();
        assert!(
            (0.32..=0.38).contains(&final_h),
            "robot {id} final height {final_h}"
        );
        assert!(
            r["max_abs_roll_rad"].as_f64().unwrap() < 0.1,
            "robot {id} rolled: {r}"
        );
        assert!(
            r["max_abs_pitch_rad"].as_f64().unwrap() < 0.1,
            "robot {id} pitched: {r}"
        );
        assert_eq!(r["fell"], false, "robot {id}");
        assert_eq!(r["missed_ticks"], 0, "robot {id}");
        assert_eq!(r["bad_messages"], 0, "robot {id}");
        assert_eq!(
            r["ticks_answered"], 2500,
            "robot {id}: every tick answered by its own agent"
        );
        assert!(
            r["distance_m"].as_f64().unwrap() < 0.05,
            "robot {id} wandered: {r}"
        );
    }

    let second = stand_run("stand-b");
    let (a, b) = (robots(&first).unwrap(), robots(&second).unwrap());
    for (ra, rb) in a.iter().zip(&b) {
        let qa: Vec<f64> = ra["final_qpos"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        let qb: Vec<f64> = rb["final_qpos"]
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        assert_eq!(qa.len(), 22);
        assert_eq!(
            qa, qb,
            "robot {}: lockstep runs with the same seed diverged",
            ra["id"]
        );
    }
}

#[test]
fn invalid_scenario_is_refused_naming_the_field() {
    let out = out_dir("invalid-scenario");
    let bad = out.join("bad.toml");
    let text = std::fs::read_to_string(workspace().join("deploy/scenarios/stand.toml"))
        .unwrap()
        .replace("control_dt_s = 0.002", "control_dt_s = 0.0025");
    std::fs::write(&bad, text).unwrap();
    let run = pacc_run(&bad, &out, &[]).expect("pacc run");
    assert_eq!(run.code, Some(2), "stderr: {}", run.stderr);
    assert!(
        run.stderr.contains("control_dt_s"),
        "stderr does not name the field: {}",
        run.stderr
    );
    assert!(run.metrics.is_none(), "no run should have happened");
}
