//! What one campaign run measured, whether it was clean (and why not), the table of
//! `campaign.md` and the success rate with its Wilson interval.

use super::spec::Success;
use crate::batch::SweepRobot;
use crate::metrics::Metrics;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// One run's outcome, from its `metrics.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Whether the run reached its duration with every process healthy.
    pub completed: bool,
    /// Why not, if not.
    pub stop_reason: Option<String>,
    /// Per robot: its first fall (time, place) and ZMP-inside share.
    pub robots: Vec<SweepRobot>,
    /// On the circuit: whether it was completed.
    pub circuit_completed: Option<bool>,
    /// With a payload: whether it touched the ground or the terrain.
    pub payload_touched_ground: Option<bool>,
    /// With a payload: its lowest clearance above the terrain beneath it.
    pub payload_min_clearance_m: Option<f64>,
}

impl Outcome {
    /// The outcome of a run with metrics `m`.
    pub fn new(m: &Metrics) -> Self {
        Self {
            completed: m.completed,
            stop_reason: m.stop_reason.clone(),
            robots: SweepRobot::all(m),
            circuit_completed: m.circuit_completed,
            payload_touched_ground: m.payload.as_ref().map(|p| p.touched_ground),
            payload_min_clearance_m: m.payload.as_ref().map(|p| p.min_clearance_m),
        }
    }
}

/// A number with at most `decimals` decimals and no trailing zeros (`99`, `98.7`).
fn short(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// Why the run was not clean under `success` (empty: it was): a run that did not complete,
/// a fall, a walking robot's ZMP inside share below the minimum, the payload on the ground or
/// below its clearance, the circuit not completed.
pub fn verdict(o: &Outcome, success: &Success) -> Vec<String> {
    let mut why = Vec::new();
    if !o.completed {
        why.push(format!(
            "run did not complete: {}",
            o.stop_reason.as_deref().unwrap_or("no reason given")
        ));
    }
    for r in &o.robots {
        if let Some(t) = r.fell_at_s {
            let place = r
                .fell_at_xy_m
                .map_or(String::new(), |[x, y]| format!(" ({x:.2}, {y:.2})"));
            why.push(format!("robot {} fell at {t:.1} s{place}", r.id));
        }
        if let Some(f) = r
            .zmp_inside_fraction
            .filter(|f| *f < success.zmp_inside_min)
        {
            why.push(format!(
                "robot {}: ZMP inside {} % < {} %",
                r.id,
                // Rounded down, so that a share just under the minimum never reads as equal to it.
                short((1e4 * f).floor() / 1e2, 2),
                short(100.0 * success.zmp_inside_min, 2)
            ));
        }
    }
    let touched = o.payload_touched_ground == Some(true);
    if touched {
        why.push("payload touched the ground".to_string());
    }
    // A payload on the ground is below any clearance: said once.
    if let Some(c) = o
        .payload_min_clearance_m
        .filter(|c| !touched && *c < success.payload_clearance_min_m)
    {
        why.push(format!(
            "payload {} cm < {} cm",
            short(100.0 * c, 1),
            short(100.0 * success.payload_clearance_min_m, 1)
        ));
    }
    if o.circuit_completed == Some(false) {
        why.push("circuit not completed".to_string());
    }
    why
}

/// The 95 % Wilson score interval of `s` successes in `n` trials (Wilson 1927); [0, 1] for
/// no trials.
pub fn wilson(s: u32, n: u32) -> (f64, f64) {
    if n == 0 {
        return (0.0, 1.0);
    }
    let z = 1.959_963_984_540_054_f64;
    let (n, p) = (f64::from(n), f64::from(s) / f64::from(n));
    let denom = 1.0 + z * z / n;
    let centre = (p + z * z / (2.0 * n)) / denom;
    let half = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / denom;
    ((centre - half).max(0.0), (centre + half).min(1.0))
}

/// "S of N (xx %), 95 % interval [lo, hi] (Wilson)".
pub fn rate_line(s: u32, n: u32) -> String {
    let (lo, hi) = wilson(s, n);
    let pct = if n == 0 {
        "–".to_string()
    } else {
        format!("{:.0} %", 100.0 * f64::from(s) / f64::from(n))
    };
    format!("{s} of {n} clean ({pct}), 95 % interval [{lo:.3}, {hi:.3}] (Wilson)")
}

/// One line of the table: the run's number and folder, its draws and its outcome.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    /// Global run index.
    pub k: u32,
    /// Its folder (relative to the table's).
    pub dir: &'a str,
    /// Its draws (key, value).
    pub draws: &'a [(String, toml::Value)],
    /// Its outcome (None: not run).
    pub outcome: Option<&'a Outcome>,
    /// Why it was not clean.
    pub reasons: &'a [String],
}

/// The markdown table of `campaign.md`: one line per run (draws, falls with time and place,
/// ZMP inside, payload, success).
pub fn table(rows: &[Row<'_>]) -> String {
    let Some(first) = rows.first() else {
        return String::new();
    };
    let mut s = String::from("| run |");
    for (k, _) in first.draws {
        let _ = write!(s, " {k} |");
    }
    s.push_str(" falls (t, x, y) | ZMP inside | payload | clean |\n|");
    for _ in 0..first.draws.len() + 5 {
        s.push_str("---|");
    }
    s.push('\n');
    for r in rows {
        let _ = write!(s, "| [{:03}]({}) |", r.k, r.dir);
        for (_, v) in r.draws {
            let _ = write!(s, " {v} |");
        }
        let Some(o) = r.outcome else {
            s.push_str(" – | – | – | not run |\n");
            continue;
        };
        let falls: Vec<String> = o
            .robots
            .iter()
            .filter_map(|b| {
                let t = b.fell_at_s?;
                let [x, y] = b.fell_at_xy_m.unwrap_or([f64::NAN; 2]);
                Some(format!("{} {:?} {t:.1} s, {x:.2}, {y:.2}", b.id, b.role))
            })
            .collect();
        let zmp: Vec<String> = o
            .robots
            .iter()
            .filter_map(|b| Some(format!("{}: {:.2} %", b.id, 100.0 * b.zmp_inside_fraction?)))
            .collect();
        let payload = match (o.payload_touched_ground, o.payload_min_clearance_m) {
            (Some(true), _) => "touched".to_string(),
            (_, Some(c)) => format!("{:.1} cm", 100.0 * c),
            _ => "–".to_string(),
        };
        let clean = if r.reasons.is_empty() {
            "yes".to_string()
        } else {
            format!("no: {}", r.reasons.join("; "))
        };
        let _ = writeln!(
            s,
            " {} | {} | {payload} | {clean} |",
            if falls.is_empty() {
                "none".to_string()
            } else {
                falls.join("; ")
            },
            if zmp.is_empty() {
                "–".to_string()
            } else {
                zmp.join(", ")
            },
        );
    }
    s
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    pub(crate) fn outcome(fall: Option<(f64, [f64; 2])>, zmp: f64, clearance: f64) -> Outcome {
        let robot = |id, fall| crate::test_support::robot(id, fall, zmp);
        Outcome {
            completed: true,
            stop_reason: None,
            robots: vec![robot(0, None), robot(1, fall)],
            circuit_completed: Some(fall.is_none()),
            payload_touched_ground: Some(clearance <= 0.0),
            payload_min_clearance_m: Some(clearance),
        }
    }

    #[test]
    fn a_run_is_clean_only_with_no_fall_the_zmp_inside_and_the_payload_clear() {
        let rope = Success {
            zmp_inside_min: 0.99,
            payload_clearance_min_m: 0.05,
        };
        assert!(verdict(&outcome(None, 0.995, 0.08), &rope).is_empty());
        assert_eq!(
            verdict(&outcome(Some((33.94, [3.4, -0.02])), 0.987, 0.031), &rope),
            [
                "robot 0: ZMP inside 98.7 % < 99 %",
                "robot 1 fell at 33.9 s (3.40, -0.02)",
                "robot 1: ZMP inside 98.7 % < 99 %",
                "payload 3.1 cm < 5 cm",
                "circuit not completed",
            ]
        );
        assert_eq!(
            verdict(&outcome(None, 0.995, 0.0), &Success::default()),
            ["payload touched the ground"]
        );
        // On the ground is said once, not also as a clearance under the rope's 5 cm.
        assert_eq!(
            verdict(&outcome(None, 0.995, -0.02), &rope),
            ["payload touched the ground"]
        );
        // A share just under the minimum does not read as the minimum.
        assert_eq!(
            verdict(&outcome(None, 0.98999, 0.08), &rope),
            [
                "robot 0: ZMP inside 98.99 % < 99 %",
                "robot 1: ZMP inside 98.99 % < 99 %"
            ]
        );
        let mut o = outcome(None, 0.995, 0.08);
        o.completed = false;
        o.stop_reason = Some("agent-1 exited with code 101".into());
        assert_eq!(
            verdict(&o, &rope),
            ["run did not complete: agent-1 exited with code 101"]
        );
        // A robot that does not walk has no ZMP share and is not judged by it.
        o.completed = true;
        o.robots[0].zmp_inside_fraction = None;
        assert!(verdict(&o, &rope).is_empty());
    }

    #[test]
    fn the_wilson_interval_matches_known_values() {
        let r = |(lo, hi): (f64, f64)| {
            (
                (lo * 1000.0).round() / 1000.0,
                (hi * 1000.0).round() / 1000.0,
            )
        };
        assert_eq!(r(wilson(19, 20)), (0.764, 0.991));
        assert_eq!(r(wilson(20, 20)), (0.839, 1.0));
        assert_eq!(r(wilson(0, 20)), (0.0, 0.161));
        assert_eq!(r(wilson(5, 10)), (0.237, 0.763));
        assert_eq!(wilson(0, 0), (0.0, 1.0));
        assert_eq!(
            rate_line(19, 20),
            "19 of 20 clean (95 %), 95 % interval [0.764, 0.991] (Wilson)"
        );
    }

    #[test]
    fn the_table_has_one_line_per_run_with_draws_falls_and_the_verdict() {
        let draws = vec![
            ("leader.start_delay_s".to_string(), toml::Value::Float(3.4)),
            ("seed".to_string(), toml::Value::Integer(77)),
        ];
        let (clean, fell) = (
            outcome(None, 0.995, 0.08),
            outcome(Some((33.94, [3.4, -0.02])), 0.995, 0.08),
        );
        let reasons = verdict(&fell, &Success::default());
        let rows = [
            Row {
                k: 0,
                dir: "run-000",
                draws: &draws,
                outcome: Some(&clean),
                reasons: &[],
            },
            Row {
                k: 3,
                dir: "../s2/run-003",
                draws: &draws,
                outcome: Some(&fell),
                reasons: &reasons,
            },
            Row {
                k: 5,
                dir: "run-005",
                draws: &draws,
                outcome: None,
                reasons: &[],
            },
        ];
        let t = table(&rows);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines.len(), 5, "{t}");
        assert!(
            lines[0].starts_with("| run | leader.start_delay_s | seed | falls"),
            "{t}"
        );
        assert!(
            lines[2].starts_with(
                "| [000](run-000) | 3.4 | 77 | none | 0: 99.50 %, 1: 99.50 % | 8.0 cm | yes |"
            ),
            "{t}"
        );
        assert!(lines[3].starts_with("| [003](../s2/run-003) |"), "{t}");
        assert!(
            lines[3].contains("| 1 Follower 33.9 s, 3.40, -0.02 |"),
            "{t}"
        );
        assert!(
            lines[3]
                .ends_with("| no: robot 1 fell at 33.9 s (3.40, -0.02); circuit not completed |"),
            "{t}"
        );
        assert!(lines[4].ends_with("| not run |"), "{t}");
    }
}
