//! `pacc campaign` end to end without running anything: the shipped campaigns' every variant
//! validates, a dry run writes the draws, bad files and bad draws exit 2 naming the field, and
//! the map draws.

use super::doc::CampaignDoc;
use super::*;
use crate::cli::Cli;
use crate::test_support::{pacc, temp_dir};
use clap::Parser;
use std::path::Path;

fn shipped(file: &str) -> String {
    crate::test_support::shipped("campaigns", file)
}

#[test]
fn every_shipped_campaign_draws_valid_scenarios_for_every_run() {
    for (file, runs, draws) in [
        ("rr-rigid.toml", 20, 11),
        ("rr-rope.toml", 20, 11),
        ("hr-rigid.toml", 20, 9),
        ("team3.toml", 20, 14),
        ("flat-smoke.toml", 4, 7),
    ] {
        let out = temp_dir(&format!("dry-{file}"));
        let e = pacc(&[
            "campaign",
            &shipped(file),
            "--out",
            out.to_str().unwrap(),
            "--dry-run",
        ]);
        assert_eq!(e.code, 0, "{file}: {e:?}");
        let doc = CampaignDoc::read(&out).unwrap();
        assert_eq!(doc.runs.len(), runs, "{file}");
        for r in &doc.runs {
            assert_eq!(r.draws.len(), draws, "{file}");
            assert!(r.outcome.is_none() && r.success.is_none());
        }
        assert!(!out.join("run-000").exists(), "{file}: a dry run ran");
        assert!(!out.join("falls.png").exists());
        let md = std::fs::read_to_string(out.join("campaign.md")).unwrap();
        assert!(md.contains("0 of 0 clean"), "{md}");
        // The circuits draw the MPC's friction never: a robot does not know the ground's.
        assert!(!doc.runs[0]
            .draws
            .iter()
            .any(|d| d.key.contains("controller_friction")));
    }
}

#[test]
fn runs_and_seed_override_the_file_and_a_shard_takes_every_nth_run() {
    let out = temp_dir("override");
    let args = |extra: &[&str]| {
        let mut a = vec!["campaign", "--dry-run", "--out", out.to_str().unwrap()];
        a.extend_from_slice(extra);
        let f = shipped("flat-smoke.toml");
        a.push(Box::leak(f.into_boxed_str()));
        assert_eq!(pacc(&a).code, 0);
        CampaignDoc::read(&out).unwrap()
    };
    let all = args(&["--runs", "7"]);
    assert_eq!((all.spec.runs, all.spec.seed), (7, 2027));
    let shard = args(&["--runs", "7", "--shard", "2/3"]);
    assert_eq!(shard.runs.iter().map(|r| r.k).collect::<Vec<_>>(), [1, 4]);
    assert_eq!(shard.runs[1], all.runs[4]);
    assert_eq!(shard.runs[1].dir, "run-004");
    let other = args(&["--runs", "7", "--seed", "9"]);
    assert_eq!(other.spec.seed, 9);
    assert_ne!(other.runs[4].draws, all.runs[4].draws);
}

#[test]
fn a_bad_campaign_file_or_draw_exits_2_naming_the_field() {
    let dir = temp_dir("bad");
    let scenario = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenarios/rr-rigid-flat.toml");
    let write = |body: &str| {
        let f = dir.join("c.toml");
        std::fs::write(
            &f,
            format!(
                "scenario = {:?}\nruns = 3\nseed = 1\n{body}",
                scenario.display().to_string()
            ),
        )
        .unwrap();
        let out = dir.join("out");
        pacc(&[
            "campaign",
            f.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--dry-run",
        ])
    };
    let e = write("[[draw]]\nkey = \"a\"\nuniform = [1, 2]\ninteger = [1, 2]\n");
    assert_eq!(e.code, 2, "{e:?}");
    assert!(
        e.stderr.contains("`draw[0]`") && e.stderr.contains("exactly one"),
        "{}",
        e.stderr
    );
    // scale needs the scenario's own value: rr-rigid-flat sets no foot friction.
    let e = write("[[draw]]\nkey = \"robot.foot_friction\"\nscale = [0.8, 1.2]\n");
    assert_eq!(e.code, 2, "{e:?}");
    assert!(
        e.stderr.contains("run 0: draw[0]: robot.foot_friction"),
        "{}",
        e.stderr
    );
    // A drawn value the scenario refuses names the run and the draw.
    let e = write(
        "[[draw]]\nkey = \"leader.start_delay_s\"\nuniform = [1, 2]\n\
         [[draw]]\nkey = \"payload.mass_kg\"\nuniform = [-2, -1]\n",
    );
    assert_eq!(e.code, 2, "{e:?}");
    assert!(
        e.stderr.contains("run 0, draw[1] (payload.mass_kg = -1."),
        "{}",
        e.stderr
    );
    assert!(e.stderr.contains("mass_kg"), "{}", e.stderr);
    let e = write("[[draw]]\nkey = \"controller.no_such_gain\"\nuniform = [1, 2]\n");
    assert!(e.code == 2 && e.stderr.contains("no_such_gain"), "{e:?}");
    let e = pacc(&["campaign", "missing.toml", "--out", dir.to_str().unwrap()]);
    assert!(
        e.code == 2 && e.stderr.contains("cannot read campaign missing.toml"),
        "{e:?}"
    );
    assert!(
        Cli::try_parse_from(["pacc", "campaign", "c.toml", "--out", "o", "--shard", "3/2"])
            .is_err()
    );
}

#[test]
fn the_map_shows_the_circuit_the_starts_and_every_fall() {
    let out = temp_dir("map");
    let e = pacc(&[
        "campaign",
        &shipped("rr-rigid.toml"),
        "--out",
        out.to_str().unwrap(),
        "--dry-run",
        "--runs",
        "6",
    ]);
    assert_eq!(e.code, 0);
    let mut doc = CampaignDoc::read(&out).unwrap();
    for (i, r) in doc.runs.iter_mut().enumerate() {
        let fall =
            (i % 2 == 1).then_some((30.0 + i as f64, [2.0 + 0.5 * i as f64, -0.1 * i as f64]));
        let mut o = outcome::tests::outcome(fall, 0.995, 0.05);
        if i == 4 {
            o.robots[0].fell_at_s = Some(80.0);
            o.robots[0].fell_at_xy_m = Some([2.5, -2.1]);
        }
        r.reasons = outcome::verdict(&o, &doc.success);
        r.success = Some(r.reasons.is_empty());
        r.outcome = Some(o);
    }
    doc.write(&out).unwrap();
    assert_eq!(map::falls_of(&doc).len(), 4);
    let png = std::fs::read(out.join("falls.png")).unwrap();
    assert!(png.starts_with(b"\x89PNG"), "not a PNG");
    if let Ok(keep) = std::env::var("PACC_KEEP_MAP") {
        std::fs::copy(out.join("falls.png"), keep).unwrap();
    }
    let flat = temp_dir("map-flat");
    assert_eq!(
        pacc(&[
            "campaign",
            &shipped("flat-smoke.toml"),
            "--out",
            flat.to_str().unwrap(),
            "--dry-run"
        ])
        .code,
        0
    );
    let mut doc = CampaignDoc::read(&flat).unwrap();
    doc.runs[2].outcome = Some(outcome::tests::outcome(
        Some((4.0, [0.3, 0.05])),
        0.995,
        0.05,
    ));
    doc.write(&flat).unwrap();
    if let Ok(keep) = std::env::var("PACC_KEEP_MAP_FLAT") {
        std::fs::copy(flat.join("falls.png"), keep).unwrap();
    }
    assert!(std::fs::read(flat.join("falls.png"))
        .unwrap()
        .starts_with(b"\x89PNG"));
}

/// The `pacc` command lines of the shipped job files, with their shell variables filled in.
fn job_file_commands(file: &str) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(shipped(file)).unwrap();
    let joined = text.replace("\\\n", " ");
    // A YAML folded scalar (`- >-`) continues on the lines indented below it.
    let mut lines: Vec<String> = Vec::new();
    let mut folding = false;
    for l in joined.lines() {
        let t = l.trim();
        if folding && t.starts_with("--") {
            lines.last_mut().unwrap().push_str(&format!(" {t}"));
            continue;
        }
        folding = false;
        if t.starts_with('#') {
            continue;
        }
        let t = t.trim_start_matches("- ").trim_start_matches(">-").trim();
        if t.contains("campaign") && (t.contains("pacc campaign") || t.contains("\"$PACC\"")) {
            folding = true;
            lines.push(t.to_string());
        }
    }
    lines
        .iter()
        .map(|l| {
            let l = l
                .replace("\"$PACC\"", "pacc")
                .replace("target/release/pacc", "pacc")
                .replace("\"$CAMPAIGN\"", "deploy/campaigns/rr-rigid.toml")
                .replace("$((SLURM_ARRAY_TASK_ID+1))/$SLURM_ARRAY_TASK_COUNT", "3/10")
                .replace("$((JOB_COMPLETION_INDEX+1))/$SHARDS", "3/10")
                .replace("$SLURM_ARRAY_TASK_ID", "2")
                .replace("$JOB_COMPLETION_INDEX", "2")
                .replace("\"$OUT", "\"shared/dir")
                .replace('"', "");
            l.split_whitespace().map(str::to_string).collect()
        })
        .collect()
}

#[test]
fn the_job_files_run_a_shard_and_merge_with_valid_command_lines() {
    for file in ["slurm-array.sbatch", "k8s-indexed-job.yaml"] {
        let cmds = job_file_commands(file);
        let mut subcommands: Vec<&str> = cmds.iter().map(|c| c[1].as_str()).collect();
        subcommands.sort_unstable();
        assert_eq!(
            subcommands,
            ["campaign", "campaign-merge"],
            "{file}: {cmds:?}"
        );
        for c in &cmds {
            let cli = Cli::try_parse_from(c).unwrap_or_else(|e| panic!("{file}: {c:?}: {e}"));
            if let crate::cli::Cmd::Campaign(a) = cli.command {
                assert_eq!(
                    a.shard,
                    Some(Shard {
                        index: 3,
                        count: 10
                    }),
                    "{file}"
                );
                assert!(a.out.ends_with("shard-2"), "{file}: {}", a.out.display());
            }
        }
    }
}
