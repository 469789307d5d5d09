//! `pacc`: the PACC application (`run`, `sweep`, `campaign`, `campaign-merge`, `inject`,
//! `router`).
use clap::Parser;
use pacc_deploy::cli::{execute, Cli, Ending};
use pacc_runtime::process::{init_logging, Shutdown};
use std::process::ExitCode;

fn main() -> ExitCode {
    init_logging();
    let cli = Cli::parse();
    let ending = match Shutdown::install() {
        Ok(shutdown) => execute(cli.command, &shutdown),
        Err(e) => Ending::error(&e),
    };
    ending.print();
    ExitCode::from(ending.code)
}
