//! `pacc sweep`: one scenario run once per combination of overridden settings, with a table of
//! the outcomes. A single closed-loop run on the circuit is one sample: a quarter of a second in
//! the leader's start can move a fall by tens of seconds (RESULTS.md). A sweep tells whether a
//! result holds across start conditions or settings.
//!
//! Every run gets its own folder `<out>/run-NN/` holding the scenario file it ran
//! (`scenario.toml`) and everything `pacc run` writes; `<out>/sweep.json` and `<out>/sweep.md`
//! summarise them. Every combination is checked against the scenario schema before the first
//! run starts, so a wrong key fails at once, naming the field.

use crate::batch::{self, Job};
pub use crate::batch::{apply, SweepRobot, SweepRun};
use crate::launcher::LaunchOptions;
use anyhow::{bail, Context, Result};
use pacc_protocol::scenario::Scenario;
use pacc_runtime::process::Shutdown;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// What `pacc sweep` was asked to do.
#[derive(Debug, Clone, clap::Args)]
pub struct SweepArgs {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Output folder: one `run-NN/` per run, `sweep.json` and `sweep.md`.
    #[arg(long)]
    pub out: PathBuf,
    /// A setting and its values, `KEY=V1,V2,…`: KEY is a dotted path into the scenario file
    /// (`leader.start_delay_s=3.0,3.25,3.5`, `controller.walk.low_level.kp_swing_n_per_m=500,2000`;
    /// a number indexes an array: `robots.1.start.x_m=-2.0,-2.1`). Values are TOML values; an
    /// inline table (`{ a = 1, b = 2 }`) replaces the whole table, to vary settings together.
    /// Repeat `--set` to sweep several settings: every combination runs.
    #[arg(long = "set", required = true)]
    pub set: Vec<String>,
    /// How many runs at once. Each run is its own set of processes on its own loopback
    /// network, and a lockstep run's numbers do not depend on how many run beside it, only its
    /// wall time does. On a shared Zenoh network (`--zenoh-config`) the runs are kept apart by
    /// their world names.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub jobs: u16,
    /// Duration, binaries and network of every run.
    #[command(flatten)]
    pub launch: LaunchOptions,
}

/// One swept setting: a dotted path and the values it takes.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    /// The path, as given.
    pub key: String,
    /// Its values.
    pub values: Vec<toml::Value>,
}

/// Parses `KEY=V1,V2,…`. A value that is not a TOML value is taken as a string.
pub fn parse_setting(arg: &str) -> Result<Setting> {
    let Some((key, values)) = arg.split_once('=') else {
        bail!("--set {arg:?}: expected KEY=V1,V2,…");
    };
    let key = key.trim();
    if key.is_empty() || key.split('.').any(str::is_empty) {
        bail!("--set {arg:?}: the key must be a dotted path such as leader.start_delay_s");
    }
    let values: Vec<toml::Value> = split_values(values)
        .into_iter()
        .map(str::trim)
        .filter(|v| !v.is_empty())
        .map(parse_value)
        .collect();
    if values.is_empty() {
        bail!("--set {arg:?}: no values");
    }
    Ok(Setting {
        key: key.to_string(),
        values,
    })
}

/// Splits at the commas that are outside quotes, `[…]` and `{…}` (so that an inline table or
/// an array is one value).
fn split_values(text: &str) -> Vec<&str> {
    let (mut out, mut depth, mut quote, mut start) = (Vec::new(), 0i32, None, 0);
    for (i, c) in text.char_indices() {
        match (quote, c) {
            (Some(q), c) if c == q => quote = None,
            (Some(_), _) => {}
            (None, '"' | '\'') => quote = Some(c),
            (None, '[' | '{') => depth += 1,
            (None, ']' | '}') => depth -= 1,
            (None, ',') if depth == 0 => {
                out.push(&text[start..i]);
                start = i + 1;
            }
            _ => {}
        }
    }
    out.push(&text[start..]);
    out
}

fn parse_value(text: &str) -> toml::Value {
    format!("v = {text}")
        .parse::<toml::Table>()
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(text.to_string()))
}

/// Every combination of the settings' values, the first setting varying slowest.
pub fn combinations(settings: &[Setting]) -> Vec<Vec<(String, toml::Value)>> {
    settings.iter().fold(vec![Vec::new()], |acc, s| {
        acc.iter()
            .flat_map(|combo| {
                s.values.iter().map(move |v| {
                    let mut c = combo.clone();
                    c.push((s.key.clone(), v.clone()));
                    c
                })
            })
            .collect()
    })
}

/// The markdown table of `sweep.md`: one line per run.
pub fn table(runs: &[SweepRun]) -> String {
    let Some(first) = runs.first() else {
        return String::new();
    };
    let mut s = String::from("| run |");
    for (k, _) in &first.settings {
        let _ = write!(s, " {k} |");
    }
    s.push_str(
        " robot: first fall (t, x, y), ZMP inside | circuit | payload touched | completed |\n|",
    );
    for _ in 0..first.settings.len() + 5 {
        s.push_str("---|");
    }
    s.push('\n');
    let yes_no = |b: Option<bool>| b.map_or("–", |b| if b { "yes" } else { "no" });
    for r in runs {
        let _ = write!(s, "| {} |", r.dir);
        for (_, v) in &r.settings {
            let _ = write!(s, " {v} |");
        }
        let robots: Vec<String> = r
            .robots
            .iter()
            .map(|b| {
                let fall = match (b.fell_at_s, b.fell_at_xy_m) {
                    (Some(t), Some([x, y])) => format!("fell {t:.1} s, {x:.2}, {y:.2} m"),
                    _ => "no fall".to_string(),
                };
                let zmp = b
                    .zmp_inside_fraction
                    .map_or(String::new(), |f| format!(", {:.2} %", 100.0 * f));
                format!("{} {:?}: {fall}{zmp}", b.id, b.role)
            })
            .collect();
        let _ = writeln!(
            s,
            " {} | {} | {} | {} |",
            robots.join("; "),
            yes_no(r.circuit_completed),
            yes_no(r.payload_touched_ground),
            if r.completed { "yes" } else { "no" }
        );
    }
    s
}

/// Runs the sweep; returns every run's line (also written to `sweep.json` and `sweep.md`).
pub fn run(args: &SweepArgs, shutdown: &Shutdown) -> Result<Vec<SweepRun>> {
    let text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("reading {}", args.scenario.display()))?;
    let settings = args
        .set
        .iter()
        .map(|s| parse_setting(s))
        .collect::<Result<Vec<_>>>()?;
    // Build and check every variant before the first run.
    let combos = combinations(&settings);
    let mut jobs = Vec::new();
    for (k, combo) in combos.iter().enumerate() {
        let mut doc: toml::Table = text
            .parse()
            .with_context(|| format!("parsing {}", args.scenario.display()))?;
        for (key, v) in combo {
            apply(&mut doc, key, v.clone())?;
        }
        let variant = toml::to_string(&doc)?;
        let what: Vec<String> = combo.iter().map(|(k, v)| format!("{k} = {v}")).collect();
        Scenario::from_toml(&variant)
            .with_context(|| format!("the scenario with {}", what.join(", ")))?;
        let dir = format!("run-{k:02}");
        jobs.push(Job {
            label: format!("sweep run {dir}"),
            dir,
            what: what.join(", "),
            scenario: variant,
        });
    }
    let mut finished: Vec<Option<SweepRun>> = vec![None; jobs.len()];
    batch::run_all(
        &args.out,
        &jobs,
        &args.launch,
        args.jobs,
        shutdown,
        |k, m| {
            finished[k] = Some(SweepRun::new(jobs[k].dir.clone(), &combos[k], &m));
            // Rewritten after every run: an interrupted sweep keeps what it measured.
            write_tables(&args.out, &finished)
        },
    )?;
    Ok(finished.into_iter().flatten().collect())
}

/// `sweep.json` and `sweep.md` of the runs finished so far, in run order.
fn write_tables(out: &Path, done: &[Option<SweepRun>]) -> Result<()> {
    let runs: Vec<SweepRun> = done.iter().flatten().cloned().collect();
    std::fs::write(out.join("sweep.json"), serde_json::to_string_pretty(&runs)?)?;
    std::fs::write(out.join("sweep.md"), table(&runs))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_setting_is_a_dotted_key_and_toml_values() {
        let s = parse_setting("leader.start_delay_s=3.0, 3.25,3.5").unwrap();
        assert_eq!(s.key, "leader.start_delay_s");
        assert_eq!(
            s.values,
            vec![
                toml::Value::Float(3.0),
                toml::Value::Float(3.25),
                toml::Value::Float(3.5)
            ]
        );
        let s = parse_setting("controller.mpc=plain,\"pacc\",true,7").unwrap();
        assert_eq!(
            s.values,
            vec![
                toml::Value::String("plain".into()),
                toml::Value::String("pacc".into()),
                toml::Value::Boolean(true),
                toml::Value::Integer(7)
            ]
        );
        // Inline tables, arrays and quoted strings keep their commas.
        let s = parse_setting(
            "controller.walk.low_level={ kp_swing_n_per_m = 500.0, kd_swing_n_s_per_m = 10.0 },\
             { kp_swing_n_per_m = 2000.0, kd_swing_n_s_per_m = 40.0 }",
        )
        .unwrap();
        assert_eq!(s.values.len(), 2);
        assert_eq!(s.values[1]["kd_swing_n_s_per_m"].as_float(), Some(40.0));
        let s = parse_setting("a=[1, 2],\"x, y\"").unwrap();
        assert_eq!(
            s.values,
            vec![
                toml::Value::Array(vec![toml::Value::Integer(1), toml::Value::Integer(2)]),
                toml::Value::String("x, y".into())
            ]
        );
        for bad in ["no_equals", "=1", "a..b=1", "a.b=", "a.b= , "] {
            assert!(parse_setting(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn combinations_are_the_cartesian_product_first_setting_slowest() {
        let a = parse_setting("a=1,2").unwrap();
        let b = parse_setting("b=x,y,z").unwrap();
        let c = combinations(&[a, b]);
        assert_eq!(c.len(), 6);
        let flat: Vec<String> = c
            .iter()
            .map(|combo| {
                combo
                    .iter()
                    .map(|(k, v)| format!("{k}{v}"))
                    .collect::<String>()
            })
            .collect();
        assert_eq!(
            flat,
            ["a1b\"x\"", "a1b\"y\"", "a1b\"z\"", "a2b\"x\"", "a2b\"y\"", "a2b\"z\""]
        );
    }

    #[test]
    fn the_table_has_one_line_per_run_with_falls_and_settings() {
        let robot = |id, fell: Option<(f64, f64)>| {
            crate::test_support::robot(id, fell.map(|(t, x)| (t, [x, 0.0])), 0.995)
        };
        let runs = vec![
            SweepRun {
                dir: "run-00".into(),
                settings: vec![("leader.start_delay_s".into(), "3.0".into())],
                completed: true,
                circuit_completed: Some(true),
                payload_touched_ground: Some(false),
                robots: vec![robot(0, None), robot(1, None)],
            },
            SweepRun {
                dir: "run-01".into(),
                settings: vec![("leader.start_delay_s".into(), "3.25".into())],
                completed: true,
                circuit_completed: Some(false),
                payload_touched_ground: Some(true),
                robots: vec![robot(0, None), robot(1, Some((33.04, 1.4)))],
            },
        ];
        let t = table(&runs);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 4, "{t}");
        assert!(lines[0].contains("leader.start_delay_s"));
        assert!(
            lines[2].starts_with("| run-00 | 3.0 |") && lines[2].contains("| yes | no | yes |")
        );
        assert!(
            lines[3].contains("1 Follower: fell 33.0 s, 1.40, 0.00 m, 99.50 %"),
            "{t}"
        );
        assert!(lines[3].contains("| no | yes | yes |"), "{t}");
    }
}
