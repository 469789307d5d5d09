//! Stop means stop: the paper's rigid-bar carrying on flat ground, with the operator's stop
//! mid-run (the leader's 0.1 m/s segment ends at 18 s of a 60 s run). After the stop each robot
//! is at rest (below 0.05 m/s) within 3 s and stays so, drifts at most 5 cm over the next 30 s,
//! and stands on four feet; the bar is carried cleanly throughout.

use pacc_tests::{assert_carried_cleanly, num, out_dir, read_csv, robots, run_scenario, workspace};

#[test]
fn the_team_comes_to_rest_after_the_operators_stop_and_stays() {
    let shipped = std::fs::read_to_string(workspace().join("deploy/scenarios/rr-rigid-flat.toml"))
        .expect("rr-rigid-flat.toml");
    // The walk cut to 15 s (from 3 s), the run lengthened to 60 s.
    let scenario = shipped
        .replace("duration_s = 30.0", "duration_s = 60.0")
        .replace("duration_s = 25.0", "duration_s = 15.0")
        .replace("name = \"rr-rigid-flat\"", "name = \"rr-rigid-flat-stop\"");
    assert_ne!(scenario, shipped);
    let dir = out_dir("stop-scenario");
    let file = dir.join("rr-rigid-flat-stop.toml");
    std::fs::write(&file, scenario).unwrap();

    let (m, out) = run_scenario(&file, "stop", &[]);
    for r in robots(&m).unwrap() {
        assert_carried_cleanly(&r);
    }
    assert_eq!(m["payload"]["touched_ground"], false, "{}", m["payload"]);
    let a = &m["after_stop"];
    assert!((num(a, "stop_at_s") - 18.0).abs() < 0.05, "{a}");
    assert!((num(a, "drift_window_s") - 30.0).abs() < 1e-6, "{a}");
    for id in ["0", "1"] {
        let r = &a["robots"][id];
        let rest = r["rest_after_s"].as_f64();
        assert!(
            rest.is_some_and(|s| s <= 3.0),
            "robot {id} at rest after {rest:?}: {r}"
        );
        assert!(
            num(r, "max_speed_after_settle_m_s") < 0.05,
            "robot {id} moved again: {r}"
        );
        assert!(num(r, "drift_m") <= 0.05, "robot {id} drifted: {r}");
    }
    // From 5 s after the stop both robots stand on four feet: their gaits are paused.
    for id in [0, 1] {
        let rows = read_csv(&out, &format!("robot-{id}-telemetry.csv"));
        let late: Vec<_> = rows
            .iter()
            .filter(|row| row["sim_time_s"].parse::<f64>().unwrap() > 23.0)
            .collect();
        assert!(
            late.len() > 1000,
            "{} telemetry rows after 23 s",
            late.len()
        );
        let stepping = late
            .iter()
            .filter(|row| {
                ["stance_fl", "stance_fr", "stance_rl", "stance_rr"]
                    .iter()
                    .any(|k| row[*k] != "1")
            })
            .count();
        assert_eq!(
            stepping, 0,
            "robot {id} lifted a foot on {stepping} rows after 23 s"
        );
    }
}
