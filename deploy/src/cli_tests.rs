//! How `pacc` ends: exit codes and errors printed once.

use super::*;
use crate::launcher::supervisor::Verdict;
use crate::test_support::{pacc, temp_dir};
use pacc_protocol::scenario::Scenario;

fn shipped(file: &str) -> String {
    crate::test_support::shipped("scenarios", file)
}

#[test]
fn a_missing_scenario_is_one_error_line_naming_it() {
    let out = temp_dir("missing");
    let e = pacc(&["run", "missing.toml", "--out", out.to_str().unwrap()]);
    assert_eq!(e.code, 2, "{e:?}");
    assert!(e.stdout.is_empty());
    assert!(
        e.stderr
            .starts_with("error: cannot read scenario missing.toml: "),
        "{}",
        e.stderr
    );
    assert_eq!(e.stderr.lines().count(), 1, "{}", e.stderr);
    let io = std::fs::read("missing.toml")
        .map_err(|e| e.to_string())
        .unwrap_err();
    assert!(!io.is_empty());
    assert_eq!(
        e.stderr.matches(&io).count(),
        1,
        "printed twice: {}",
        e.stderr
    );
}

#[test]
fn a_toml_error_shows_its_snippet_once() {
    let dir = temp_dir("toml");
    let file = dir.join("bad.toml");
    std::fs::write(&file, "name = \"x\"\nduration_s = \"long\"\n").unwrap();
    let e = pacc(&[
        "run",
        file.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(e.code, 2, "{e:?}");
    assert!(e.stderr.starts_with("error: "), "{}", e.stderr);
    assert_eq!(
        e.stderr.matches("duration_s = \"long\"").count(),
        1,
        "snippet printed more than once:\n{}",
        e.stderr
    );
}

#[test]
fn an_invalid_field_is_named_once() {
    let dir = temp_dir("invalid");
    let e = pacc(&[
        "run",
        &shipped("stand.toml"),
        "--out",
        dir.to_str().unwrap(),
        "--duration-s=-1",
    ]);
    assert_eq!(e.code, 2, "{e:?}");
    assert_eq!(e.stderr.matches("duration_s").count(), 1, "{}", e.stderr);
}

#[test]
fn a_missing_binary_exits_2_naming_it() {
    let dir = temp_dir("bins");
    let bins = dir.join("bin");
    std::fs::create_dir_all(&bins).unwrap();
    std::fs::write(bins.join("pacc-sim"), "").unwrap();
    let e = pacc(&[
        "run",
        &shipped("stand.toml"),
        "--out",
        dir.join("out").to_str().unwrap(),
        "--bin-dir",
        bins.to_str().unwrap(),
    ]);
    assert_eq!(e.code, 2, "{e:?}");
    assert!(
        e.stderr.starts_with("error: pacc-agent not found in"),
        "{}",
        e.stderr
    );
    assert_eq!(e.stderr.lines().count(), 1, "{}", e.stderr);
}

fn metrics(completed: bool, problem: Option<&str>) -> Metrics {
    let scenario = Scenario::from_path(shipped("stand.toml")).unwrap();
    let mut v = Verdict {
        problem: None,
        sim: None,
        agents: Vec::new(),
        processes: Vec::new(),
        last_tick: 10,
    };
    let mut sim = v.sim_report(&scenario);
    sim.completed = completed;
    Metrics::assemble("w", &sim, &[], Vec::new(), problem.map(str::to_string))
}

#[test]
fn a_run_ends_0_when_completed_1_when_not_2_on_an_error() {
    let args = Cli::try_parse_from(["pacc", "run", "s.toml", "--out", "/o"]).unwrap();
    let Cmd::Run(args) = args.command else {
        panic!("not a run")
    };
    let done = run_ending(&args, Ok(metrics(true, None)));
    assert_eq!(done.code, 0);
    assert_eq!(
        done.stdout,
        "stand: completed, metrics in /o/metrics.json\n"
    );
    let failed = run_ending(&args, Ok(metrics(true, Some("agent-1 exited early"))));
    assert_eq!(failed.code, 1);
    assert_eq!(
        failed.stderr,
        "error: stand did not complete: agent-1 exited early (metrics in /o/metrics.json)\n"
    );
    let err = run_ending(&args, Err(anyhow::anyhow!("inner").context("outer")));
    assert_eq!(
        (err.code, err.stderr.as_str()),
        (2, "error: outer: inner\n")
    );
}

#[test]
fn a_sweep_of_a_key_the_scenario_does_not_have_names_it_once() {
    let out = temp_dir("sweep-key");
    let e = pacc(&[
        "sweep",
        &shipped("stand.toml"),
        "--out",
        out.to_str().unwrap(),
        "--set",
        "controller.no_such_gain=1,2",
    ]);
    assert_eq!(e.code, 2, "{e:?}");
    assert!(
        e.stderr
            .starts_with("error: the scenario with controller.no_such_gain = 1: "),
        "{}",
        e.stderr
    );
    assert_eq!(e.stderr.matches("unknown field").count(), 1, "{}", e.stderr);
}
