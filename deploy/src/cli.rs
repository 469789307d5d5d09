//! The `pacc` command line: its subcommands, and how each one ends (exit code and what it
//! prints). An error is printed once, as its chain of causes on one line.

use crate::acl_probe::{self, AclProbeArgs};
use crate::campaign::merge::{self, MergeArgs};
use crate::campaign::{self, doc::CampaignDoc, CampaignArgs};
use crate::inject::{self, InjectArgs};
use crate::launcher::{self, RunArgs};
use crate::metrics::Metrics;
use crate::router::{self, RouterArgs};
use crate::sweep::{self, SweepArgs};
use anyhow::Result;
use clap::{Parser, Subcommand};
use pacc_runtime::process::Shutdown;

/// Launch PACC runs.
#[derive(Parser, Debug)]
#[command(name = "pacc", version)]
pub struct Cli {
    /// What to do.
    #[command(subcommand)]
    pub command: Cmd,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Cmd {
    /// Run a scenario: sim-server, one agent per robot and the leader as separate processes.
    Run(RunArgs),
    /// Send malformed messages on one robot's keys (bad-input testing).
    Inject(InjectArgs),
    /// Run a Zenoh router (multi-host deployments) until Ctrl-C.
    Router(RouterArgs),
    /// Check a deployment's access control: with one identity's Zenoh config, try to forge
    /// another robot's liveliness, read its sensors and command it. Exit code 0: none of its
    /// frames arrived; 1: some did; 2: the probe's own robot's frames never came.
    AclProbe(AclProbeArgs),
    /// Run a scenario once per combination of overridden settings (`--set KEY=V1,V2`), with a
    /// table of the outcomes in `<out>/sweep.md` and `<out>/sweep.json`.
    Sweep(SweepArgs),
    /// Run a scenario many times with settings drawn from a seed (a campaign file), or one
    /// shard of it; writes each run, `<out>/campaign.json`, `campaign.md` (with the success
    /// rate and its 95 % interval) and `falls.png`. Exit code 0: every run ran (clean or not);
    /// 1: a run did not complete; 2: a bad campaign file.
    Campaign(CampaignArgs),
    /// Render a run's video, `<RUN_DIR>/run.mp4` (H.264, real speed, the camera following the
    /// team), from the states it recorded.
    Render(RenderArgs),
    /// Make the `run.mcap` of a run whose launcher was killed outright readable by every MCAP
    /// reader (the messages before its open last chunk, with an index and a summary; the
    /// original kept as `run.mcap.partial`).
    Recover(RecoverArgs),
    /// Merge the output folders of a campaign's shards into one campaign.json / campaign.md /
    /// falls.png, referring to the shards' runs. Exit code 1 when runs are missing.
    CampaignMerge(MergeArgs),
}

/// How a command ended: its exit code (0 done, 1 a run that did not complete, 2 an error) and
/// what it prints.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Ending {
    /// The exit code.
    pub code: u8,
    /// Printed on stdout.
    pub stdout: String,
    /// Printed on stderr.
    pub stderr: String,
}

impl Ending {
    /// Exit 0 printing `stdout`.
    fn ok(stdout: String) -> Self {
        Self {
            stdout,
            ..Self::default()
        }
    }

    /// Exit 2 with the error printed once: `error: ` and its causes.
    pub fn error(e: &anyhow::Error) -> Self {
        Self {
            code: 2,
            stdout: String::new(),
            stderr: format!("error: {e:#}\n"),
        }
    }

    /// Prints the output.
    pub fn print(&self) {
        print!("{}", self.stdout);
        eprint!("{}", self.stderr);
    }
}

/// Runs a subcommand.
pub fn execute(cmd: Cmd, shutdown: &Shutdown) -> Ending {
    match cmd {
        Cmd::Router(args) => match router::run(&args, shutdown) {
            Ok(()) => Ending::default(),
            Err(e) => Ending::error(&e),
        },
        Cmd::AclProbe(args) => match acl_probe::run(&args) {
            Ok((code, result)) => Ending {
                code: code as u8,
                stdout: format!("{}\n", serde_json::to_string(&result).unwrap_or_default()),
                stderr: String::new(),
            },
            Err(e) => Ending::error(&e),
        },
        Cmd::Inject(args) => match inject::run(&args) {
            Ok(sent) => Ending::ok(format!(
                "{}\n",
                serde_json::to_string(&sent).unwrap_or_default()
            )),
            Err(e) => Ending::error(&e),
        },
        Cmd::Sweep(args) => match sweep::run(&args, shutdown) {
            Ok(runs) => Ending {
                code: if runs.iter().all(|r| r.completed) {
                    0
                } else {
                    1
                },
                stdout: format!(
                    "{}sweep of {} runs in {}\n",
                    sweep::table(&runs),
                    runs.len(),
                    args.out.display()
                ),
                stderr: String::new(),
            },
            Err(e) => Ending::error(&e),
        },
        Cmd::Campaign(args) => match campaign::run(&args, shutdown) {
            Ok(doc) => campaign_ending(&doc, &args.out, args.dry_run),
            Err(e) => Ending::error(&e),
        },
        Cmd::CampaignMerge(args) => match merge::run(&args) {
            Ok(doc) => campaign_ending(&doc, &args.out, false),
            Err(e) => Ending::error(&e),
        },
        Cmd::Run(args) => run_ending(&args, launcher::run(&args, shutdown)),
        Cmd::Recover(args) => match crate::recover::recover(&args.run_dir) {
            Ok(r) if r.was_complete => Ending::ok(format!(
                "{}: complete, {} messages, nothing to recover\n",
                args.run_dir.join("run.mcap").display(),
                r.messages
            )),
            Ok(r) => Ending::ok(format!(
                "{}: {} messages recovered, to {:.2} s\n",
                args.run_dir.join("run.mcap").display(),
                r.messages,
                r.last_s
            )),
            Err(e) => Ending::error(&e),
        },
        Cmd::Render(args) => match render(&args) {
            Ok(mp4) => Ending::ok(format!("{}\n", mp4.display())),
            Err(e) => Ending::error(&e),
        },
    }
}

/// How a campaign, a shard or a merge ends: 0 when every run it should hold ran to its end
/// (clean or not) or it was a dry run, else 1; its table on stdout.
pub fn campaign_ending(doc: &CampaignDoc, out: &std::path::Path, dry_run: bool) -> Ending {
    let all_ran = doc.missing().is_empty()
        && doc
            .runs
            .iter()
            .all(|r| r.outcome.as_ref().is_none_or(|o| o.completed));
    Ending {
        code: if dry_run || all_ran { 0 } else { 1 },
        stdout: format!("{}in {}\n", doc.markdown(), out.display()),
        stderr: String::new(),
    }
}

/// `pacc recover`'s arguments.
#[derive(clap::Args, Debug)]
pub struct RecoverArgs {
    /// A run's output folder.
    pub run_dir: std::path::PathBuf,
}

/// `pacc render`'s arguments.
#[derive(clap::Args, Debug)]
pub struct RenderArgs {
    /// A run's output folder.
    pub run_dir: std::path::PathBuf,
    /// Folder holding pacc-video (default: this binary's folder).
    #[arg(long)]
    pub bin_dir: Option<std::path::PathBuf>,
}

/// Renders a run's video; returns its path.
fn render(args: &RenderArgs) -> Result<std::path::PathBuf> {
    let bin_dir = launcher::bin_dir(args.bin_dir.as_deref())?;
    launcher::outputs::render_video(&bin_dir, &args.run_dir)?;
    Ok(args.run_dir.join(launcher::outputs::VIDEO_FILE))
}

/// How `pacc run` ends with `result`.
pub fn run_ending(args: &RunArgs, result: Result<Metrics>) -> Ending {
    let metrics_path = args.out.join("metrics.json");
    match result {
        Ok(m) if m.completed => Ending::ok(format!(
            "{}: completed, metrics in {}\n",
            m.scenario,
            metrics_path.display()
        )),
        Ok(m) => Ending {
            code: 1,
            stdout: String::new(),
            stderr: format!(
                "error: {} did not complete: {} (metrics in {})\n",
                m.scenario,
                m.stop_reason.unwrap_or_default(),
                metrics_path.display()
            ),
        },
        Err(e) => Ending::error(&e),
    }
}

#[cfg(test)]
#[path = "cli_tests.rs"]
mod tests;
