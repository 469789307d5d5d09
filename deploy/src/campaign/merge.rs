//! `pacc campaign-merge`: joins the `campaign.json` of a campaign's shards into one, refusing
//! shards of another campaign and runs found twice, and listing the runs that are missing. The
//! merge refers to the shards' run folders by relative path; it copies nothing.

use super::doc::CampaignDoc;
use anyhow::{bail, Context, Result};
use std::path::{Component, Path, PathBuf};

/// What `pacc campaign-merge` was asked to do.
#[derive(Debug, Clone, clap::Args)]
pub struct MergeArgs {
    /// Output folder: the merged `campaign.json`, `campaign.md` and `falls.png`.
    #[arg(long)]
    pub out: PathBuf,
    /// The shards' output folders (each with its `campaign.json`).
    #[arg(required = true)]
    pub shards: Vec<PathBuf>,
}

/// Joins shard documents (each with its folder as the merge should refer to it): the same
/// campaign, every run at most once, run folders prefixed with their shard's folder.
pub fn merge(shards: Vec<(String, CampaignDoc)>) -> Result<CampaignDoc> {
    let mut shards = shards.into_iter();
    let Some((first_dir, first)) = shards.next() else {
        bail!("no shards to merge");
    };
    let mut merged = CampaignDoc {
        spec: first.spec.clone(),
        success: first.success,
        shard: None,
        merged_from: Vec::new(),
        runs: Vec::new(),
    };
    let mut origin: Vec<(u32, String)> = Vec::new();
    for (dir, doc) in std::iter::once((first_dir, first)).chain(shards) {
        merged.spec.check_same(&doc.spec, &format!("shard {dir}"))?;
        for mut r in doc.runs {
            if r.k >= merged.spec.runs {
                bail!(
                    "shard {dir}: run {} beyond the campaign's {} runs",
                    r.k,
                    merged.spec.runs
                );
            }
            if let Some((_, other)) = origin.iter().find(|(k, _)| *k == r.k) {
                bail!("run {} is in two shards: {other} and {dir}", r.k);
            }
            origin.push((r.k, dir.clone()));
            r.dir = join(&dir, &r.dir);
            merged.runs.push(r);
        }
        merged.merged_from.push(dir);
    }
    merged.runs.sort_by_key(|r| r.k);
    Ok(merged)
}

/// `dir/rel` with forward slashes (`.` for the merge's own folder).
fn join(dir: &str, rel: &str) -> String {
    if dir == "." {
        rel.to_string()
    } else {
        format!("{}/{rel}", dir.trim_end_matches('/'))
    }
}

/// `to` relative to `from` (both absolute and canonical).
fn relative(from: &Path, to: &Path) -> PathBuf {
    let (f, t): (Vec<Component<'_>>, Vec<Component<'_>>) =
        (from.components().collect(), to.components().collect());
    let common = f.iter().zip(&t).take_while(|(a, b)| a == b).count();
    let mut p: PathBuf = std::iter::repeat_n(Component::ParentDir, f.len() - common).collect();
    p.extend(&t[common..]);
    if p.as_os_str().is_empty() {
        p.push(".");
    }
    p
}

/// Reads every shard, merges them and writes the merge into `args.out`.
pub fn run(args: &MergeArgs) -> Result<CampaignDoc> {
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    let out = std::fs::canonicalize(&args.out)?;
    let mut shards = Vec::new();
    for s in &args.shards {
        let dir = std::fs::canonicalize(s).with_context(|| format!("shard {}", s.display()))?;
        if dir == out {
            bail!(
                "shard {}: the merge would overwrite it (give another --out)",
                s.display()
            );
        }
        let doc = CampaignDoc::read(&dir)?;
        shards.push((relative(&out, &dir).display().to_string(), doc));
    }
    let merged = merge(shards)?;
    merged.write(&args.out)?;
    Ok(merged)
}

#[cfg(test)]
mod tests {
    use super::super::doc::{Drawn, RunRecord, Spec};
    use super::super::draw::Shard;
    use super::super::outcome::tests::outcome;
    use super::super::spec::Success;
    use super::*;

    fn shard(index: u32, count: u32, runs: u32, seed: u64) -> CampaignDoc {
        let s = Shard { index, count };
        CampaignDoc {
            spec: Spec {
                file: "c.toml".into(),
                text: "runs = 5".into(),
                scenario: "s.toml".into(),
                scenario_text: "name = \"s\"".into(),
                seed,
                runs,
                duration_s: Some(6.0),
            },
            success: Success::default(),
            shard: Some(s),
            merged_from: Vec::new(),
            runs: super::super::draw::shard_runs(runs, Some(s))
                .into_iter()
                .map(|k| RunRecord {
                    k,
                    dir: format!("run-{k:03}"),
                    draws: vec![Drawn {
                        key: "leader.start_delay_s".into(),
                        value: toml::Value::Float(3.0 + f64::from(k) / 10.0),
                    }],
                    outcome: Some(outcome(None, 0.995, 0.08)),
                    success: Some(true),
                    reasons: Vec::new(),
                })
                .collect(),
        }
    }

    #[test]
    fn shards_of_one_campaign_merge_in_run_order_with_their_folders() {
        let m = merge(vec![
            ("../s2".into(), shard(2, 2, 5, 7)),
            ("../s1".into(), shard(1, 2, 5, 7)),
        ])
        .unwrap();
        let ks: Vec<u32> = m.runs.iter().map(|r| r.k).collect();
        assert_eq!(ks, [0, 1, 2, 3, 4]);
        assert_eq!(m.runs[1].dir, "../s2/run-001");
        assert_eq!(m.runs[2].dir, "../s1/run-002");
        assert_eq!((m.shard, m.merged_from.len()), (None, 2));
        assert!(m.missing().is_empty());
        assert_eq!(m.presence_line(), "5 of 5 runs present");
        let md = m.markdown();
        assert!(
            md.contains("5 of 5 clean (100 %), 95 % interval [0.566, 1.000] (Wilson)"),
            "{md}"
        );
        assert!(md.contains("| [001](../s2/run-001) | 3.1 |"), "{md}");
        assert!(md.contains("merged from 2 shards"), "{md}");
        // The document reads back as written.
        let json = serde_json::to_string(&m).unwrap();
        assert_eq!(serde_json::from_str::<CampaignDoc>(&json).unwrap(), m);
    }

    #[test]
    fn missing_runs_are_listed_and_the_merge_still_made() {
        let mut s2 = shard(2, 3, 7, 7);
        s2.runs[1].outcome = None; // run 4 was interrupted
        s2.runs[1].success = None;
        let m = merge(vec![("a".into(), shard(1, 3, 7, 7)), ("b".into(), s2)]).unwrap();
        assert_eq!(m.missing(), [2, 4, 5]);
        assert_eq!(m.presence_line(), "4 of 7 runs present, missing: 2, 4, 5");
        assert!(m.markdown().contains("4 of 4 clean"), "{}", m.markdown());
        assert!(m
            .markdown()
            .contains("| [004](b/run-004) | 3.4 | – | – | – | not run |"));
    }

    #[test]
    fn another_campaign_or_a_run_twice_is_refused() {
        let e = merge(vec![
            ("a".into(), shard(1, 2, 5, 7)),
            ("b".into(), shard(2, 2, 5, 8)),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("shard b") && e.contains("seed differs"), "{e}");
        let e = merge(vec![
            ("a".into(), shard(1, 2, 5, 7)),
            ("b".into(), shard(2, 2, 6, 7)),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("number of runs differs"), "{e}");
        let mut other = shard(2, 2, 5, 7);
        other.spec.text.push_str("\n# edited");
        let e = merge(vec![("a".into(), shard(1, 2, 5, 7)), ("b".into(), other)])
            .unwrap_err()
            .to_string();
        assert!(e.contains("campaign file differs"), "{e}");
        let mut other = shard(2, 2, 5, 7);
        other.spec.duration_s = None;
        assert!(merge(vec![("a".into(), shard(1, 2, 5, 7)), ("b".into(), other)]).is_err());
        let e = merge(vec![
            ("a".into(), shard(1, 2, 5, 7)),
            ("b".into(), shard(1, 2, 5, 7)),
        ])
        .unwrap_err()
        .to_string();
        assert!(e.contains("run 0 is in two shards: a and b"), "{e}");
        assert!(merge(Vec::new()).is_err());
    }

    #[test]
    fn a_relative_path_climbs_to_the_common_folder() {
        let r = |a: &str, b: &str| relative(Path::new(a), Path::new(b)).display().to_string();
        assert_eq!(r("/x/merged", "/x/shard-0"), "../shard-0");
        assert_eq!(r("/x/merged", "/x/merged/s"), "s");
        assert_eq!(r("/x/a/b", "/y"), "../../../y");
        assert_eq!(r("/x", "/x"), ".");
        assert_eq!(join(".", "run-001"), "run-001");
    }
}
