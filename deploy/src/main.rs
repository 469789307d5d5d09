//! `pacc`: the PACC launcher.
use clap::{Parser, Subcommand};
use pacc_deploy::inject::{self, InjectArgs};
use pacc_deploy::launcher::{run, RunArgs};
use pacc_runtime::process::{init_logging, Shutdown};
use pacc_deploy::router::{self, RouterArgs};
use pacc_deploy::sweep::{self, SweepArgs};
use std::process::ExitCode;

/// Launch PACC runs.
#[derive(Parser, Debug)]
#[command(name = "pacc", version)]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand, Debug)]
enum Cmd {
    /// Run a scenario: sim-server, one agent per robot and the leader as separate processes.
    Run(RunArgs),
    /// Send malformed messages on one robot's keys (bad-input testing).
    Inject(InjectArgs),
    /// Run a Zenoh router (multi-host deployments) until Ctrl-C.
    Router(RouterArgs),
    /// Run a scenario once per combination of overridden settings (`--set KEY=V1,V2`), with a
    /// table of the outcomes in `<out>/sweep.md` and `<out>/sweep.json`.
    Sweep(SweepArgs),
}

fn main() -> ExitCode {
    init_logging();
    let cli = Cli::parse();
    let shutdown = match Shutdown::install() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: {e:#}");
            return ExitCode::from(2);
        }
    };
    match cli.command {
        Cmd::Router(args) => match router::run(&args, &shutdown) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
        Cmd::Inject(args) => match inject::run(&args) {
            Ok(sent) => {
                println!("{}", serde_json::to_string(&sent).unwrap_or_default());
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
        Cmd::Sweep(args) => match sweep::run(&args, &shutdown) {
            Ok(runs) => {
                print!("{}", sweep::table(&runs));
                println!("sweep of {} runs in {}", runs.len(), args.out.display());
                if runs.iter().all(|r| r.completed) {
                    ExitCode::SUCCESS
                } else {
                    ExitCode::from(1)
                }
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
        Cmd::Run(args) => match run(&args, &shutdown) {
            Ok(m) if m.completed => {
                println!(
                    "{}: completed, metrics in {}",
                    m.scenario,
                    args.out.join("metrics.json").display()
                );
                ExitCode::SUCCESS
            }
            Ok(m) => {
                eprintln!(
                    "error: {} did not complete: {} (metrics in {})",
                    m.scenario,
                    m.stop_reason.unwrap_or_default(),
                    args.out.join("metrics.json").display()
                );
                ExitCode::from(1)
            }
            Err(e) => {
                eprintln!("error: {e:#}");
                ExitCode::from(2)
            }
        },
    }
}
