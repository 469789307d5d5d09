//! `pacc` as a process prints an error once: one line, `error: ` and its causes, exit code 2.

use std::process::Command;

#[test]
fn pacc_run_of_a_missing_scenario_prints_one_line_and_exits_2() {
    let out = std::env::temp_dir().join(format!("pacc-errors-{}", std::process::id()));
    let o = Command::new(env!("CARGO_BIN_EXE_pacc"))
        .args(["run", "missing.toml", "--out"])
        .arg(&out)
        .env("RUST_LOG", "off")
        .output()
        .expect("running pacc");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    assert!(
        stderr.starts_with("error: cannot read scenario missing.toml: "),
        "{stderr}"
    );
    let io = std::fs::read("missing.toml").unwrap_err().to_string();
    assert_eq!(stderr.matches(&io).count(), 1, "printed twice: {stderr}");
}
