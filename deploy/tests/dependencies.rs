//! The dependency trees of the process binaries and of the agent library: the processes link no
//! plotting, recording or progress-bar crate (those belong to the `pacc` application), and the
//! agent library, pure control, links neither Zenoh nor clap. Read from `cargo tree`, so a new
//! dependency that pulls one in fails here, naming the crate and the path it came through.

use std::collections::BTreeSet;
use std::path::Path;
use std::process::Command;

/// The crates `package` depends on at run time (normal edges, every depth), by name.
fn normal_dependencies(package: &str) -> BTreeSet<String> {
    let text = cargo_tree(&["-p", package, "--prefix", "none"]);
    text.lines()
        .skip(1) // the package itself
        .filter_map(|l| l.split_whitespace().next())
        .map(str::to_string)
        .collect()
}

/// `cargo tree --locked -e normal <args>` in the workspace; panics with its stderr.
fn cargo_tree(args: &[&str]) -> String {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the workspace root");
    let out = Command::new(env!("CARGO"))
        .current_dir(workspace)
        .args(["tree", "--locked", "-e", "normal"])
        .args(args)
        .output()
        .expect("running cargo tree");
    assert!(
        out.status.success(),
        "cargo tree {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The crates of `forbidden` that `package` depends on, each with the path that pulls it in.
fn offending(package: &str, forbidden: &[&str]) -> Vec<String> {
    let deps = normal_dependencies(package);
    forbidden
        .iter()
        .filter(|f| deps.contains(**f))
        .map(|f| {
            let path = cargo_tree(&["-p", package, "-i", f]);
            format!("{package} depends on `{f}`; through:\n{path}")
        })
        .collect()
}

fn assert_none(packages: &[&str], forbidden: &[&str]) {
    let found: Vec<String> = packages
        .iter()
        .flat_map(|p| offending(p, forbidden))
        .collect();
    assert!(found.is_empty(), "{}", found.join("\n"));
}

#[test]
fn the_process_binaries_link_no_plotting_recording_or_progress_bar() {
    assert_none(
        &["pacc-sim", "pacc-agent-node", "pacc-leader", "pacc-runtime"],
        &["plotters", "mcap", "indicatif"],
    );
}

#[test]
fn the_agent_library_links_neither_zenoh_nor_clap() {
    assert_none(&["pacc-agent"], &["zenoh", "clap"]);
}

#[test]
fn the_check_sees_a_dependency_that_is_there() {
    // The application does link what the processes must not: the check reads real trees.
    let deps = normal_dependencies("pacc-deploy");
    for d in ["plotters", "mcap", "indicatif", "zenoh", "clap"] {
        assert!(deps.contains(d), "pacc-deploy's tree misses {d}: {deps:?}");
    }
}
