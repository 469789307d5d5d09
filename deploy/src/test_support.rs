//! What the unit tests of several modules share: a fresh folder, `pacc` run as from the
//! command line, a shipped file's path, and a robot's summary line.

use crate::batch::SweepRobot;
use crate::cli::{execute, Cli, Ending};
use clap::Parser;
use pacc_protocol::scenario::Role;
use pacc_runtime::process::Shutdown;
use std::path::{Path, PathBuf};

/// A fresh, empty folder for one test (`name` unique across the crate's tests).
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pacc-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `pacc <args…>` as parsed and run from the command line, without Ctrl-C.
pub fn pacc(args: &[&str]) -> Ending {
    let cli = Cli::try_parse_from(std::iter::once("pacc").chain(args.iter().copied()))
        .expect("valid command line");
    execute(cli.command, &Shutdown::manual())
}

/// The path of shipped file `deploy/<folder>/<file>`.
pub fn shipped(folder: &str, file: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join(folder)
        .join(file)
        .display()
        .to_string()
}

/// Robot `id` (0 the leader, else a follower) with ZMP inside `zmp`, having fallen at
/// (time, place) or not.
pub fn robot(id: u16, fall: Option<(f64, [f64; 2])>, zmp: f64) -> SweepRobot {
    SweepRobot {
        id,
        role: if id == 0 {
            Role::Leader
        } else {
            Role::Follower
        },
        fell_at_s: fall.map(|f| f.0),
        fell_at_xy_m: fall.map(|f| f.1),
        zmp_inside_fraction: Some(zmp),
        distance_m: 1.0,
    }
}
