//! `pacc`: the PACC application (`run`, `sweep`, `campaign`, `campaign-merge`, `inject`,
//! `acl-probe`, `router`, `render`, `recover`).
use clap::Parser;
use pacc_deploy::cli::{execute, Cli, Cmd, Ending};
use pacc_runtime::process::{init_logging_with, ExtraLayer, Shutdown};
use std::process::ExitCode;

fn main() -> ExitCode {
    let cli = Cli::parse();
    // The router counts what its access control refuses (Zenoh logs it at trace level only).
    let acl: Option<ExtraLayer> = matches!(cli.command, Cmd::Router(_))
        .then(|| Box::new(pacc_deploy::acl_log::layer()) as ExtraLayer);
    init_logging_with(acl);
    let ending = match Shutdown::install() {
        Ok(shutdown) => execute(cli.command, &shutdown),
        Err(e) => Ending::error(&e),
    };
    ending.print();
    ExitCode::from(ending.code)
}
