//! `pacc campaign`: a scenario run many times with settings drawn from a seed, and its success
//! rate. A closed-loop run is one sample; a controller is judged by its share of clean runs
//! over randomized start conditions, with a confidence interval.
//!
//! Run k's draws are a pure function of (campaign seed, k, draw), so a campaign can be split
//! into shards (`--shard I/N`, one per machine or array task) whose `campaign.json` files
//! `pacc campaign-merge` joins. Every run is in `<out>/run-KKK/` (k the global index) with its
//! `scenario.toml` and everything `pacc run` writes; every variant is checked against the
//! scenario schema before the first run.
//!
//! ## Layout
//! - [`spec`]: the campaign file (scenario, runs, seed, success criteria, draws).
//! - [`draw`]: the counter-based draws, the variants, the shards.
//! - [`outcome`]: a run's outcome and verdict, the table, the Wilson interval.
//! - [`doc`]: `campaign.json` / `campaign.md` / `falls.png` of a campaign, shard or merge.
//! - [`merge`]: `pacc campaign-merge`.
//! - [`map`]: `falls.png`, the top view of the terrain with every fall.

pub mod doc;
pub mod draw;
pub mod map;
pub mod merge;
pub mod outcome;
pub mod spec;

use crate::batch::{self, Job};
use crate::launcher::LaunchOptions;
use anyhow::{Context, Result};
use doc::{CampaignDoc, Drawn, RunRecord, Spec};
use draw::Shard;
use outcome::Outcome;
use pacc_protocol::scenario::Scenario;
use pacc_runtime::process::Shutdown;
use spec::Campaign;
use std::path::PathBuf;

/// What `pacc campaign` was asked to do.
#[derive(Debug, Clone, clap::Args)]
pub struct CampaignArgs {
    /// Campaign file (TOML; examples in deploy/campaigns/): the scenario, how many runs from
    /// which seed, what a clean run is, and the settings drawn for every run.
    pub file: PathBuf,
    /// Output folder: one `run-KKK/` per run (k the global run index), `campaign.json`,
    /// `campaign.md` and `falls.png`.
    #[arg(long)]
    pub out: PathBuf,
    /// How many runs at once, each its own set of processes on its own loopback network (a
    /// lockstep run's numbers do not depend on it).
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: u16,
    /// Run only shard I of N (1-based): the runs k with k % N == I − 1. A run draws the same
    /// in every shard; `pacc campaign-merge` joins the shards' folders.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<Shard>,
    /// Override the file's number of runs.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub runs: Option<u32>,
    /// Override the file's campaign seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Write the draws (`campaign.json` without outcomes, `campaign.md`) and run nothing.
    #[arg(long)]
    pub dry_run: bool,
    /// Duration, binaries and network of every run.
    #[command(flatten)]
    pub launch: LaunchOptions,
}

/// Everything a campaign will run: its document (no outcomes yet) and each run's scenario.
pub fn plan(args: &CampaignArgs) -> Result<(CampaignDoc, Vec<Job>)> {
    let file = &args.file;
    let text = std::fs::read_to_string(file)
        .with_context(|| format!("cannot read campaign {}", file.display()))?;
    let c = Campaign::from_toml(&text).with_context(|| file.display().to_string())?;
    let scenario = file.parent().unwrap_or(".".as_ref()).join(&c.scenario);
    let scenario_text = std::fs::read_to_string(&scenario).with_context(|| {
        format!(
            "{}: cannot read scenario {}",
            file.display(),
            scenario.display()
        )
    })?;
    Scenario::from_toml(&scenario_text).with_context(|| scenario.display().to_string())?;
    let base: toml::Table = scenario_text
        .parse()
        .with_context(|| scenario.display().to_string())?;
    let (seed, runs) = (args.seed.unwrap_or(c.seed), args.runs.unwrap_or(c.runs));
    let mut records = Vec::new();
    let mut jobs = Vec::new();
    for k in draw::shard_runs(runs, args.shard) {
        let draws = draw::run_draws(&c, seed, &base, k).with_context(|| format!("run {k}"))?;
        let variant = draw::variant(&base, k, &draws)
            .with_context(|| format!("{}: the scenario of", file.display()))?;
        let dir = format!("run-{k:03}");
        let what: Vec<String> = draws.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        jobs.push(Job {
            label: format!("campaign run {dir}"),
            dir: dir.clone(),
            what: what.join(", "),
            scenario: variant,
        });
        records.push(RunRecord {
            k,
            dir,
            draws: draws
                .into_iter()
                .map(|(key, value)| Drawn { key, value })
                .collect(),
            outcome: None,
            success: None,
            reasons: Vec::new(),
        });
    }
    let doc = CampaignDoc {
        spec: Spec {
            file: file.display().to_string(),
            text,
            scenario: scenario.display().to_string(),
            scenario_text,
            seed,
            runs,
            duration_s: args.launch.duration_s,
        },
        success: c.success,
        shard: args.shard,
        merged_from: Vec::new(),
        runs: records,
    };
    Ok((doc, jobs))
}

/// Runs the campaign (or its shard, or only writes its draws with `--dry-run`); returns its
/// document, also written to `<out>/campaign.json` after every run.
pub fn run(args: &CampaignArgs, shutdown: &Shutdown) -> Result<CampaignDoc> {
    let (mut doc, jobs) = plan(args)?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    doc.write(&args.out)?;
    if args.dry_run {
        return Ok(doc);
    }
    batch::run_all(
        &args.out,
        &jobs,
        &args.launch,
        args.jobs,
        shutdown,
        |i, m| {
            let o = Outcome::new(&m);
            let reasons = outcome::verdict(&o, &doc.success);
            let r = &mut doc.runs[i];
            r.success = Some(reasons.is_empty());
            r.reasons = reasons;
            r.outcome = Some(o);
            // Rewritten after every run: an interrupted campaign keeps what it measured.
            doc.write(&args.out)
        },
    )?;
    Ok(doc)
}

#[cfg(test)]
mod tests;
