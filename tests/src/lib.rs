//! Helpers for the multi-process integration tests in `tests/tests/`: find the release
//! binaries, run `pacc run` into a temporary folder, read `metrics.json`.

use anyhow::{bail, Context, Result};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The workspace root.
pub fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace")
        .to_path_buf()
}

/// The folder of the binaries built with the test's profile (`target/<profile>`), found from the
/// test executable's own path (`target/<profile>/deps/<test>`).
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test exe");
    exe.parent()
        .and_then(Path::parent)
        .expect("target/<profile>")
        .to_path_buf()
}

/// Path of a workspace binary; panics with the build command if it is missing.
pub fn bin(name: &str) -> PathBuf {
    let p = bin_dir().join(name);
    assert!(
        p.exists(),
        "{} missing: build the binaries first (cargo build --release --workspace --bins)",
        p.display()
    );
    p
}

/// A fresh output folder under `target/test-runs/<name>`.
pub fn out_dir(name: &str) -> PathBuf {
    let d = bin_dir().join("test-runs").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("out dir");
    d
}

/// Outcome of one `pacc run`.
pub struct RunOutcome {
    /// Exit status code of the launcher.
    pub code: Option<i32>,
    /// Its stderr.
    pub stderr: String,
    /// metrics.json, if written.
    pub metrics: Option<Value>,
    /// The output folder.
    pub out: PathBuf,
}

/// Runs `pacc run <scenario> --out <out> <extra…>` and reads the metrics.
pub fn pacc_run(scenario: &Path, out: &Path, extra: &[&str]) -> Result<RunOutcome> {
    let output = Command::new(bin("pacc"))
        .arg("run")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .args(extra)
        .output()
        .context("running pacc")?;
    let metrics = std::fs::read_to_string(out.join("metrics.json"))
        .ok()
        .map(|t| serde_json::from_str(&t))
        .transpose()?;
    Ok(RunOutcome {
        code: output.status.code(),
        stderr: String::from_utf8_lossy(&output.stderr).into_owned(),
        metrics,
        out: out.to_path_buf(),
    })
}

/// The per-robot entries of a metrics document.
pub fn robots(metrics: &Value) -> Result<Vec<Value>> {
    match metrics.get("robots").and_then(Value::as_array) {
        Some(r) => Ok(r.clone()),
        None => bail!("metrics has no robots[]: {metrics}"),
    }
}

/// A log file of a run, for assertion messages.
pub fn log(out: &Path, name: &str) -> String {
    std::fs::read_to_string(out.join("logs").join(format!("{name}.log"))).unwrap_or_default()
}
