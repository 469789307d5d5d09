//! What `pacc sweep` and `pacc campaign` share: setting a dotted key in a scenario document
//! ([`apply`], [`lookup`]), running many scenario variants side by side, each in its own folder
//! ([`run_all`]), and the per-run summary of falls, ZMP and payload ([`SweepRun`]).

use crate::launcher::{self, LaunchOptions, RunArgs};
use crate::metrics::Metrics;
use anyhow::{bail, Context, Result};
use pacc_protocol::scenario::Role;
use pacc_runtime::process::Shutdown;
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Sets `key` (a dotted path; a number indexes an array) to `value` in `doc`, creating the
/// tables on the way that are missing.
pub fn apply(doc: &mut toml::Table, key: &str, value: toml::Value) -> Result<()> {
    let parts: Vec<&str> = key.split('.').collect();
    let (first, rest) = parts.split_first().context("empty key")?;
    set_in_table(doc, first, rest, value, key)
}

/// The value at `key` (a dotted path as in [`apply`]) in `doc`, if there is one.
pub fn lookup<'a>(doc: &'a toml::Table, key: &str) -> Option<&'a toml::Value> {
    let mut parts = key.split('.');
    let mut v = doc.get(parts.next()?)?;
    for part in parts {
        v = match v {
            toml::Value::Table(t) => t.get(part)?,
            toml::Value::Array(a) => a.get(part.parse::<usize>().ok()?)?,
            _ => return None,
        };
    }
    Some(v)
}

fn set_in_table(
    t: &mut toml::Table,
    part: &str,
    rest: &[&str],
    value: toml::Value,
    key: &str,
) -> Result<()> {
    match rest.split_first() {
        None => {
            t.insert(part.to_string(), value);
            Ok(())
        }
        Some((next, rest)) => {
            let slot = t
                .entry(part.to_string())
                .or_insert_with(|| toml::Value::Table(toml::Table::new()));
            set_in_value(slot, part, next, rest, value, key)
        }
    }
}

/// Sets `part` (then `rest`) inside `slot`, the value called `name`.
fn set_in_value(
    slot: &mut toml::Value,
    name: &str,
    part: &str,
    rest: &[&str],
    value: toml::Value,
    key: &str,
) -> Result<()> {
    match slot {
        toml::Value::Table(t) => set_in_table(t, part, rest, value, key),
        toml::Value::Array(a) => {
            let idx: usize = part.parse().with_context(|| {
                format!("{key}: `{name}` is an array, `{part}` is not an index")
            })?;
            let len = a.len();
            let item = a
                .get_mut(idx)
                .with_context(|| format!("{key}: `{name}` has {len} entries, no [{idx}]"))?;
            match rest.split_first() {
                None => {
                    *item = value;
                    Ok(())
                }
                Some((next, rest)) => {
                    set_in_value(item, &format!("{name}[{idx}]"), next, rest, value, key)
                }
            }
        }
        other => bail!("{key}: `{name}` is a {}, not a table", other.type_str()),
    }
}

/// One robot's outcome in one run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRobot {
    /// Robot id.
    pub id: u16,
    /// Role.
    pub role: Role,
    /// When it first fell (None: it did not).
    pub fell_at_s: Option<f64>,
    /// Where (world x, y).
    pub fell_at_xy_m: Option<[f64; 2]>,
    /// Fraction of ticks with the ZMP inside the support polygon (walking only).
    pub zmp_inside_fraction: Option<f64>,
    /// Horizontal distance from start to end.
    pub distance_m: f64,
}

impl SweepRobot {
    /// Every robot's line of a run's metrics.
    pub fn all(m: &Metrics) -> Vec<Self> {
        m.robots
            .iter()
            .map(|r| SweepRobot {
                id: r.id,
                role: r.role,
                fell_at_s: r.fell_at_s,
                fell_at_xy_m: r.fell_at_xy_m,
                zmp_inside_fraction: r.zmp_inside_fraction,
                distance_m: r.distance_m,
            })
            .collect()
    }
}

/// One run's line of `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRun {
    /// Its folder under the sweep's output folder.
    pub dir: String,
    /// The settings of this run (key, value as TOML).
    pub settings: Vec<(String, String)>,
    /// Whether the run reached its duration with every process healthy.
    pub completed: bool,
    /// On the circuit: whether it was completed.
    pub circuit_completed: Option<bool>,
    /// With a payload: whether it touched the ground.
    pub payload_touched_ground: Option<bool>,
    /// Per robot.
    pub robots: Vec<SweepRobot>,
}

impl SweepRun {
    /// The summary of run `dir` with `settings` from its metrics.
    pub fn new(dir: String, settings: &[(String, toml::Value)], m: &Metrics) -> Self {
        Self {
            dir,
            settings: settings
                .iter()
                .map(|(k, v)| (k.clone(), v.to_string()))
                .collect(),
            completed: m.completed,
            circuit_completed: m.circuit_completed,
            payload_touched_ground: m.payload.as_ref().map(|p| p.touched_ground),
            robots: SweepRobot::all(m),
        }
    }
}

/// One run of a batch.
#[derive(Debug, Clone)]
pub struct Job {
    /// Its folder under the batch's output folder (`run-07`).
    pub dir: String,
    /// How the log and errors name it (`sweep run run-07`).
    pub label: String,
    /// What it varies, for the log.
    pub what: String,
    /// The scenario file it runs (written to `<dir>/scenario.toml`).
    pub scenario: String,
}

/// Runs every job, `parallel` at once (each its own set of processes on its own loopback
/// network), in `out/<job.dir>/`. `done(i, metrics)` is called after job `i`, one call at a
/// time, so that it can rewrite the batch's tables. Stops starting jobs on Ctrl-C or at the
/// first error (a run that could not be launched, or an error of `done`), and returns it.
pub fn run_all(
    out: &Path,
    jobs: &[Job],
    launch: &LaunchOptions,
    parallel: u16,
    shutdown: &Shutdown,
    done: impl FnMut(usize, Metrics) -> Result<()> + Send,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let n = jobs.len();
    let next = AtomicUsize::new(0);
    let done = Mutex::new(done);
    let failure: Mutex<Option<anyhow::Error>> = Mutex::new(None);
    let quiet = parallel > 1;
    let worker = || loop {
        if shutdown.requested() || lock(&failure).is_some() {
            break;
        }
        let i = next.fetch_add(1, Ordering::SeqCst);
        let Some(job) = jobs.get(i) else {
            break;
        };
        tracing::info!("{} ({}/{n}): {}", job.label, i + 1, job.what);
        let outcome = run_one(out, job, launch, quiet, shutdown)
            .and_then(|m| (lock(&done))(i, m).with_context(|| job.label.clone()));
        if let Err(e) = outcome {
            lock(&failure).get_or_insert(e);
        }
    };
    std::thread::scope(|s| {
        for _ in 0..usize::from(parallel).min(n) {
            s.spawn(worker);
        }
    });
    let failure = failure.into_inner().unwrap_or_else(|e| e.into_inner());
    failure.map_or(Ok(()), Err)
}

/// A mutex's data, also after a panic in another run's thread (the data stays consistent:
/// every writer replaces a whole entry).
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Runs `job` in `out/<job.dir>/` with its `scenario.toml`.
fn run_one(
    out: &Path,
    job: &Job,
    launch: &LaunchOptions,
    quiet: bool,
    shutdown: &Shutdown,
) -> Result<Metrics> {
    let dir = out.join(&job.dir);
    std::fs::create_dir_all(&dir)?;
    let path = dir.join("scenario.toml");
    std::fs::write(&path, &job.scenario)?;
    launcher::run(
        &RunArgs {
            scenario: path,
            out: dir,
            world: None,
            launch: launch.clone(),
            port: None,
            teleop: false,
            gamepad: None,
            foxglove: None,
            foxglove_teleop: false,
            video: false,
            paced: false,
            quiet,
        },
        shutdown,
    )
    .with_context(|| job.label.clone())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn apply_sets_nested_keys_array_entries_and_creates_missing_tables() {
        let mut doc: toml::Table = r#"
            name = "x"
            [leader]
            start_delay_s = 3.0
            [[robots]]
            id = 0
            [[robots]]
            id = 1
            start = { x_m = -2.0, y_m = 0.0 }
        "#
        .parse()
        .unwrap();
        apply(&mut doc, "leader.start_delay_s", toml::Value::Float(3.5)).unwrap();
        apply(&mut doc, "robots.1.start.x_m", toml::Value::Float(-2.1)).unwrap();
        apply(
            &mut doc,
            "controller.walk.low_level.kp_swing_n_per_m",
            toml::Value::Float(2000.0),
        )
        .unwrap();
        assert_eq!(doc["leader"]["start_delay_s"].as_float(), Some(3.5));
        assert_eq!(doc["robots"][1]["start"]["x_m"].as_float(), Some(-2.1));
        assert_eq!(doc["robots"][1]["start"]["y_m"].as_float(), Some(0.0));
        assert_eq!(doc["robots"][0]["id"].as_integer(), Some(0));
        assert_eq!(
            doc["controller"]["walk"]["low_level"]["kp_swing_n_per_m"].as_float(),
            Some(2000.0)
        );
        assert_eq!(
            lookup(&doc, "robots.1.start.x_m").and_then(toml::Value::as_float),
            Some(-2.1)
        );
        for missing in ["robots.2.id", "robots.x.id", "name.inner", "leader.no", ""] {
            assert_eq!(lookup(&doc, missing), None, "{missing}");
        }
        // A whole array entry can be replaced too.
        apply(&mut doc, "robots.0", toml::Value::Table(toml::Table::new())).unwrap();
        assert!(doc["robots"][0].as_table().unwrap().is_empty());
        let err = apply(&mut doc, "robots.5.id", toml::Value::Integer(5)).unwrap_err();
        assert!(format!("{err:#}").contains("no [5]"), "{err:#}");
        let err = apply(&mut doc, "robots.first.id", toml::Value::Integer(5)).unwrap_err();
        assert!(format!("{err:#}").contains("not an index"), "{err:#}");
        let err = apply(&mut doc, "name.inner", toml::Value::Integer(5)).unwrap_err();
        assert!(format!("{err:#}").contains("not a table"), "{err:#}");
    }
}
