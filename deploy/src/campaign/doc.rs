//! `campaign.json`, `campaign.md` and `falls.png`: what a campaign (or a shard of it, or the
//! merge of its shards) was asked to do, each run's draws, outcome and verdict, and the
//! success rate.

use super::draw::Shard;
use super::outcome::{rate_line, table, Outcome, Row};
use super::spec::Success;
use anyhow::{bail, Context, Result};
use pacc_protocol::scenario::Scenario;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// What a campaign is: two shards with the same spec are parts of one campaign.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Spec {
    /// The campaign file, as given.
    pub file: String,
    /// Its contents.
    pub text: String,
    /// The scenario file it names, resolved against the campaign file's folder.
    pub scenario: String,
    /// The scenario's contents (the base every run's draws are applied to).
    pub scenario_text: String,
    /// The campaign seed (the file's, or `--seed`).
    pub seed: u64,
    /// How many runs (the file's, or `--runs`).
    pub runs: u32,
    /// Every run's duration, when overridden (`--duration-s`).
    pub duration_s: Option<f64>,
}

impl Spec {
    /// Refuses `other` unless it is the same campaign (file contents, scenario, seed, runs,
    /// duration); `what` names it.
    pub fn check_same(&self, other: &Spec, what: &str) -> Result<()> {
        let differs = if self.text != other.text {
            "its campaign file differs"
        } else if self.scenario_text != other.scenario_text {
            "its scenario file differs"
        } else if self.seed != other.seed {
            "its seed differs"
        } else if self.runs != other.runs {
            "its number of runs differs"
        } else if self.duration_s != other.duration_s {
            "its duration (--duration-s) differs"
        } else {
            return Ok(());
        };
        bail!(
            "{what} is not the same campaign as the first ({differs}: seed {} / {} runs / \
             {} against seed {} / {} runs / {})",
            other.seed,
            other.runs,
            other.file,
            self.seed,
            self.runs,
            self.file
        )
    }
}

/// A drawn setting of one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Drawn {
    /// The dotted key.
    pub key: String,
    /// The value written into the run's scenario file.
    pub value: toml::Value,
}

/// One run of `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunRecord {
    /// Global run index (the same in every shard).
    pub k: u32,
    /// Its folder, relative to `campaign.json`'s.
    pub dir: String,
    /// Its draws, in the campaign's order.
    pub draws: Vec<Drawn>,
    /// What it measured (None: not run yet, or a dry run).
    pub outcome: Option<Outcome>,
    /// Whether it was clean (None: not run).
    pub success: Option<bool>,
    /// Why not, if not.
    pub reasons: Vec<String>,
}

/// The whole `campaign.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CampaignDoc {
    /// The campaign.
    pub spec: Spec,
    /// What a clean run is.
    pub success: Success,
    /// The shard this document covers (None: every run).
    pub shard: Option<Shard>,
    /// A merge: the shard folders merged, relative to this document's folder.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub merged_from: Vec<String>,
    /// The runs, by index.
    pub runs: Vec<RunRecord>,
}

impl CampaignDoc {
    /// Reads `dir/campaign.json`.
    pub fn read(dir: &Path) -> Result<Self> {
        let path = dir.join("campaign.json");
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("reading {}", path.display()))?;
        serde_json::from_str(&text).with_context(|| format!("parsing {}", path.display()))
    }

    /// The runs this document should hold: its shard's, or all.
    pub fn expected(&self) -> Vec<u32> {
        super::draw::shard_runs(self.spec.runs, self.shard)
    }

    /// The expected runs that have no outcome.
    pub fn missing(&self) -> Vec<u32> {
        self.expected()
            .into_iter()
            .filter(|k| !self.runs.iter().any(|r| r.k == *k && r.outcome.is_some()))
            .collect()
    }

    /// "k of N runs present[, missing: …]".
    pub fn presence_line(&self) -> String {
        let (expected, missing) = (self.expected().len(), self.missing());
        let mut s = format!("{} of {expected} runs present", expected - missing.len());
        if !missing.is_empty() {
            let list: Vec<String> = missing.iter().map(u32::to_string).collect();
            s.push_str(&format!(", missing: {}", list.join(", ")));
        }
        s
    }

    /// (clean runs, runs with an outcome).
    pub fn rate(&self) -> (u32, u32) {
        let ran = self.runs.iter().filter(|r| r.outcome.is_some()).count() as u32;
        let clean = self.runs.iter().filter(|r| r.success == Some(true)).count() as u32;
        (clean, ran)
    }

    /// The text of `campaign.md`: a heading, the table, the success rate and which runs are
    /// present.
    pub fn markdown(&self) -> String {
        let draws: Vec<Vec<(String, toml::Value)>> = self
            .runs
            .iter()
            .map(|r| {
                r.draws
                    .iter()
                    .map(|d| (d.key.clone(), d.value.clone()))
                    .collect()
            })
            .collect();
        let rows: Vec<Row<'_>> = self
            .runs
            .iter()
            .zip(&draws)
            .map(|(r, d)| Row {
                k: r.k,
                dir: &r.dir,
                draws: d,
                outcome: r.outcome.as_ref(),
                reasons: &r.reasons,
            })
            .collect();
        let part = match (self.shard, self.merged_from.len()) {
            (Some(s), _) => format!(", shard {s}"),
            (None, 0) => String::new(),
            (None, 1) => ", merged from 1 shard".to_string(),
            (None, n) => format!(", merged from {n} shards"),
        };
        let (clean, ran) = self.rate();
        format!(
            "# Campaign {} (seed {}, {} runs{part})\n\n{}\n{}\n\n{}\n",
            self.spec.file,
            self.spec.seed,
            self.spec.runs,
            table(&rows),
            rate_line(clean, ran),
            self.presence_line()
        )
    }

    /// Writes `campaign.json` and `campaign.md` into `dir`, and `falls.png` once a run has an
    /// outcome.
    pub fn write(&self, dir: &Path) -> Result<()> {
        std::fs::write(
            dir.join("campaign.json"),
            serde_json::to_string_pretty(self)?,
        )
        .with_context(|| format!("writing {}", dir.join("campaign.json").display()))?;
        std::fs::write(dir.join("campaign.md"), self.markdown())?;
        if self.runs.iter().any(|r| r.outcome.is_some()) {
            let scenario =
                Scenario::from_toml(&self.spec.scenario_text).context("the campaign's scenario")?;
            super::map::falls(&dir.join("falls.png"), &scenario, self)?;
        }
        Ok(())
    }
}
