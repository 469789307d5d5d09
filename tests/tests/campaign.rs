//! `pacc campaign` in shards and `pacc campaign-merge`, with the real processes.
//!
//! Proves: `deploy/campaigns/flat-smoke.toml` (4 runs of rr-rigid-flat, shortened to 6 s) run as
//! two shards into two folders and merged gives all 4 runs; each run's `scenario.toml` holds
//! its drawn values, inside the ranges the campaign file states; the merged draws equal a
//! `--dry-run` of the whole campaign (the draws are reproducible and do not depend on the
//! shard); every run has its `metrics.json` and a verdict that follows from it; `campaign.md`
//! has the success rate and `falls.png` is a PNG.
//!
//! Timing: the runs go to their end (lockstep); the wall clock is only printed, never waited on.
//!
//! Run with `cargo build --release --workspace --bins && cargo test --release -p pacc-tests
//! --test campaign`.

use pacc_tests::{bin, out_dir, workspace};
use serde_json::Value;
use std::path::Path;
use std::process::Command;

fn read_json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn read_toml(path: &Path) -> toml::Table {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    text.parse()
        .unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// The number at dotted `key` (a number indexes an array) in `doc`.
fn number_at(doc: &toml::Table, key: &str) -> Option<f64> {
    let mut parts = key.split('.');
    let mut v = doc.get(parts.next()?)?;
    for p in parts {
        v = match v {
            toml::Value::Table(t) => t.get(p)?,
            toml::Value::Array(a) => a.get(p.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    v.as_float().or_else(|| v.as_integer().map(|i| i as f64))
}

fn pacc(args: &[&str]) -> std::process::Output {
    Command::new(bin("pacc")).args(args).output().expect("pacc")
}

fn ok(o: &std::process::Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: {:?}\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn two_shards_merge_into_the_whole_campaign_with_the_draws_of_a_dry_run() {
    let t0 = std::time::Instant::now();
    let file = workspace().join("deploy/campaigns/flat-smoke.toml");
    let file = file.to_str().expect("path");
    let (dry, s1, s2, merged) = (
        out_dir("campaign-dry"),
        out_dir("campaign-shard-1"),
        out_dir("campaign-shard-2"),
        out_dir("campaign-merged"),
    );
    let short = ["--duration-s", "6", "--jobs", "2"];
    let o = pacc(
        &[
            &[
                "campaign",
                file,
                "--dry-run",
                "--out",
                dry.to_str().unwrap(),
            ][..],
            &short,
        ]
        .concat(),
    );
    ok(&o, "dry run");
    assert!(!dry.join("run-000").exists(), "a dry run ran");
    for (shard, out) in [("1/2", &s1), ("2/2", &s2)] {
        let o = pacc(
            &[
                &[
                    "campaign",
                    file,
                    "--shard",
                    shard,
                    "--out",
                    out.to_str().unwrap(),
                ][..],
                &short,
            ]
            .concat(),
        );
        ok(&o, shard);
    }
    // Shard 1 ran runs 0 and 2, shard 2 runs 1 and 3, each in its own run-KKK folder.
    assert!(s1.join("run-000").is_dir() && s1.join("run-002").is_dir());
    assert!(s2.join("run-001").is_dir() && s2.join("run-003").is_dir());
    assert!(!s1.join("run-001").exists());
    let o = pacc(&[
        "campaign-merge",
        "--out",
        merged.to_str().unwrap(),
        s1.to_str().unwrap(),
        s2.to_str().unwrap(),
    ]);
    ok(&o, "merge");
    let doc = read_json(&merged.join("campaign.json"));
    let runs = doc["runs"].as_array().expect("runs");
    assert_eq!(runs.len(), 4, "{doc}");
    assert_eq!(doc["spec"]["runs"], 4);
    let dry_doc = read_json(&dry.join("campaign.json"));
    let campaign = read_toml(Path::new(file));
    let base = read_toml(&workspace().join("deploy/scenarios/rr-rigid-flat.toml"));
    let specs = campaign["draw"].as_array().expect("draws");
    for (k, run) in runs.iter().enumerate() {
        assert_eq!(run["k"], k as u64);
        // Reproducible and shard-independent: the draws of a dry run of the whole campaign.
        assert_eq!(run["draws"], dry_doc["runs"][k]["draws"], "run {k}");
        assert!(dry_doc["runs"][k]["outcome"].is_null());
        let dir = merged.join(run["dir"].as_str().expect("dir"));
        let scenario = read_toml(&dir.join("scenario.toml"));
        for (draw, spec) in run["draws"].as_array().unwrap().iter().zip(specs) {
            let key = draw["key"].as_str().unwrap();
            assert_eq!(spec["key"].as_str(), Some(key));
            let v = draw["value"].as_f64().expect("a number");
            assert_eq!(number_at(&scenario, key), Some(v), "run {k}: {key}");
            let range = |name: &str| -> Option<[f64; 2]> {
                let r = spec.get(name)?.as_array()?;
                let f = |x: &toml::Value| x.as_float().or_else(|| x.as_integer().map(|i| i as f64));
                Some([f(&r[0])?, f(&r[1])?])
            };
            let [lo, hi] = if let Some(r) = range("uniform").or_else(|| range("integer")) {
                r
            } else if let Some([a, b]) = range("scale") {
                let own = number_at(&base, key).expect("the scenario's value");
                [own * a, own * b]
            } else {
                let [a, b] = range("offset").expect("a distribution");
                let own = number_at(&base, key).expect("the scenario's value");
                [own + a, own + b]
            };
            assert!(
                v >= lo - 1e-4 && v <= hi + 1e-4,
                "run {k}: {key} = {v} not in [{lo}, {hi}]"
            );
        }
        // Its metrics, and a verdict that follows from them.
        let m = read_json(&dir.join("metrics.json"));
        assert_eq!(m["completed"], true, "run {k}: {m}");
        let clean = m["completed"] == true
            && m["robots"].as_array().unwrap().iter().all(|r| {
                r["fell"] == false && r["zmp_inside_fraction"].as_f64().is_none_or(|f| f >= 0.99)
            })
            && m["payload"]["touched_ground"] == false
            && m["payload"]["min_clearance_m"].as_f64().unwrap() >= 0.0
            && m["circuit_completed"] != false;
        assert_eq!(run["success"], clean, "run {k}: {run}");
        assert_eq!(
            run["reasons"].as_array().unwrap().is_empty(),
            clean,
            "{run}"
        );
        let o = &run["outcome"];
        for (r, mr) in o["robots"]
            .as_array()
            .unwrap()
            .iter()
            .zip(m["robots"].as_array().unwrap())
        {
            assert_eq!(r["fell_at_s"], mr["fell_at_s"]);
            assert_eq!(r["zmp_inside_fraction"], mr["zmp_inside_fraction"]);
        }
        assert_eq!(
            o["payload_min_clearance_m"],
            m["payload"]["min_clearance_m"]
        );
    }
    let whole = std::fs::read_to_string(merged.join("campaign.md")).expect("campaign.md");
    let clean = runs.iter().filter(|r| r["success"] == true).count();
    assert!(
        whole.contains(&format!("{clean} of 4 clean (")) && whole.contains("(Wilson)"),
        "{whole}"
    );
    assert!(whole.contains("4 of 4 runs present"), "{whole}");
    assert_eq!(
        whole.lines().filter(|l| l.starts_with("| [00")).count(),
        4,
        "{whole}"
    );
    let png = std::fs::read(merged.join("falls.png")).expect("falls.png");
    assert!(
        png.starts_with(b"\x89PNG\r\n\x1a\n"),
        "falls.png is not a PNG"
    );
    // A merge of one shard is refused as incomplete, but written, naming the missing runs.
    let half = out_dir("campaign-merged-half");
    let o = pacc(&[
        "campaign-merge",
        "--out",
        half.to_str().unwrap(),
        s1.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    let md = std::fs::read_to_string(half.join("campaign.md")).expect("campaign.md");
    assert!(md.contains("2 of 4 runs present, missing: 1, 3"), "{md}");
    println!("{whole}\nwall time {:.0} s", t0.elapsed().as_secs_f64());
}
