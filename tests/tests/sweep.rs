//! `pacc sweep`: one closed-loop run per value of an overridden setting.
//!
//! Proves, with the real processes: each run gets its own folder holding the scenario file it
//! ran and its own `metrics.json`; `sweep.json` and `sweep.md` record the settings and each
//! robot's first fall, with its time and place (a stand PD too weak to hold the robots makes
//! them fall, the shipped one does not); runs side by side (`--jobs`) give the numbers of runs
//! one after the other, in the same order; a key the scenario schema does not have fails before
//! any run starts, naming the field.
//!
//! Run with `cargo build --release --workspace --bins && cargo test --release -p pacc-tests`.

use pacc_tests::{bin, out_dir, workspace};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn sweep(out: &Path, set: &str) -> std::process::Output {
    sweep_with(out, set, &[])
}

fn sweep_with(out: &Path, set: &str, extra: &[&str]) -> std::process::Output {
    Command::new(bin("pacc"))
        .arg("sweep")
        .arg(workspace().join("deploy/scenarios/stand.toml"))
        .arg("--out")
        .arg(out)
        .args(["--duration-s", "2", "--set", set])
        .args(extra)
        .output()
        .expect("pacc sweep")
}

#[test]
fn a_sweep_runs_every_value_in_its_own_folder_and_records_where_robots_fell() {
    let out = out_dir("sweep");
    let o = sweep(&out, "controller.stand_kp_nm_per_rad=80.0,5.0");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let runs = read_json(&out.join("sweep.json"));
    let runs = runs.as_array().expect("runs");
    assert_eq!(runs.len(), 2, "{runs:?}");
    let mut metrics = Vec::new();
    for (run, kp) in runs.iter().zip(["80.0", "5.0"]) {
        assert_eq!(run["settings"][0][0], "controller.stand_kp_nm_per_rad");
        assert_eq!(run["settings"][0][1], kp);
        let dir = out.join(run["dir"].as_str().expect("dir"));
        let scenario = std::fs::read_to_string(dir.join("scenario.toml")).expect("scenario");
        assert!(
            scenario.contains(&format!("stand_kp_nm_per_rad = {kp}")),
            "{scenario}"
        );
        let m = read_json(&dir.join("metrics.json"));
        assert_eq!(m["completed"], true, "{m}");
        assert_eq!(run["completed"], true);
        assert_eq!(m["robots"].as_array().expect("robots").len(), 2);
        metrics.push(m);
    }
    // The shipped stand holds both robots; a tenth of its stiffness does not.
    for (i, r) in runs[0]["robots"].as_array().unwrap().iter().enumerate() {
        assert!(r["fell_at_s"].is_null(), "{r}");
        assert_eq!(metrics[0]["robots"][i]["fell"], false);
    }
    for (i, r) in runs[1]["robots"].as_array().unwrap().iter().enumerate() {
        let m = &metrics[1]["robots"][i];
        assert_eq!(m["fell"], true, "{m}");
        let t = r["fell_at_s"].as_f64().expect("a fall time");
        assert!(t > 0.0 && t < 2.0, "fell at {t} s in a 2 s run");
        assert_eq!(r["fell_at_s"], m["fell_at_s"]);
        // The fall point agrees with the run's own ground-truth record (every 10th tick): its
        // first row past the fall height or tilt is at most one row after it.
        let dir = out.join(runs[1]["dir"].as_str().unwrap());
        let csv = std::fs::read_to_string(dir.join(format!("robot-{i}-ground-truth.csv")))
            .expect("ground truth");
        let rows: Vec<Vec<f64>> = csv
            .lines()
            .skip(1)
            .map(|l| l.split(',').take(7).map(|v| v.parse().unwrap()).collect())
            .collect();
        let every = rows[1][1] - rows[0][1];
        let first_down = rows
            .iter()
            .find(|r| r[4] < 0.18 || r[5].abs() > 1.0 || r[6].abs() > 1.0)
            .expect("the record shows the fall");
        assert!(
            first_down[1] >= t - 1e-9 && first_down[1] <= t + every + 1e-9,
            "fell at {t} s, the record first shows it at {} s",
            first_down[1]
        );
        let xy = r["fell_at_xy_m"].as_array().expect("a fall point");
        let d = (xy[0].as_f64().unwrap() - first_down[2])
            .hypot(xy[1].as_f64().unwrap() - first_down[3]);
        assert!(
            d < 0.02,
            "fell at {xy:?}, recorded at {:?}",
            &first_down[2..4]
        );
        // The fall is the first tick below the fall height (0.18 m): the minimum comes later.
        assert!(m["min_base_height_m"].as_f64().unwrap() < 0.18, "{m}");
    }
    let table = std::fs::read_to_string(out.join("sweep.md")).expect("sweep.md");
    let lines: Vec<&str> = table.lines().collect();
    assert_eq!(lines.len(), 4, "{table}");
    assert!(lines[2].starts_with("| run-00 | 80.0 |") && lines[2].contains("no fall"));
    assert!(lines[3].starts_with("| run-01 | 5.0 |") && lines[3].contains("fell "));
    println!("{table}");
}

#[test]
fn a_sweep_with_a_key_the_scenario_does_not_have_fails_before_any_run() {
    let out = out_dir("sweep-bad-key");
    let o = sweep(&out, "controller.no_such_gain=1,2");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(stderr.contains("no_such_gain"), "{stderr}");
    assert!(!out.join("run-00").exists(), "a run started");
}

#[test]
fn runs_side_by_side_give_the_numbers_of_runs_one_after_the_other() {
    let set = "controller.stand_kp_nm_per_rad=80.0,5.0,20.0";
    let robots = |out: &Path| -> Vec<(Value, Value)> {
        read_json(&out.join("sweep.json"))
            .as_array()
            .expect("runs")
            .iter()
            .map(|r| (r["settings"].clone(), r["robots"].clone()))
            .collect()
    };
    let one = out_dir("sweep-jobs-1");
    let o = sweep(&one, set);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let three = out_dir("sweep-jobs-3");
    let o = sweep_with(&three, set, &["--jobs", "3"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (a, b) = (robots(&one), robots(&three));
    assert_eq!(a.len(), 3);
    // The weak stand falls: the comparison covers fall times and places, not only "no fall".
    assert!(a[1].1[0]["fell_at_s"].is_f64(), "{:?}", a[1]);
    assert_eq!(a, b);
    let o = sweep_with(&out_dir("sweep-jobs-0"), set, &["--jobs", "0"]);
    assert_eq!(o.status.code(), Some(2), "--jobs 0 accepted");
}
