//! `fig5.png` of a circuit run, laid out like the paper's Fig. 5: the stairs in the left column
//! and the rock field in the right, each with the forward velocity command, the estimated
//! longitudinal arm force, the sagittal moment and the ZMP margin. The phases come from the
//! robots' true positions, not from times: the stairs from the start until every robot is past
//! the last pallet, the rocks from the first robot entering the field on lane B until the last
//! one is back past its start (or the run's end). The ZMP margin is drawn as its running mean
//! (solid) and minimum (thin) over [`ZMP_WINDOW_S`], with the desired-margin line.

use crate::plots::{
    draw_legend, draw_line, panel_range, register_font, time_panel, COLORS, FIG5_ROWS, ZMP_TITLE,
};
use anyhow::{anyhow, Result};
use pacc_protocol::circuit::{back_past_the_rocks, on_lane_b, past_the_stairs, CIRCUIT_ROCKS_X_M};
use pacc_protocol::messages::report::{GroundTruth, Telemetry};
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;

/// The window of the ZMP margin's running mean and minimum, s.
pub const ZMP_WINDOW_S: f64 = 1.0;

/// The two phases of a circuit run, (start, end) in simulated seconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Phases {
    /// From the start until every robot is past the stairs.
    pub stairs: (f64, f64),
    /// From the first robot entering the rock field until the last is back past it; None when
    /// no robot reached it.
    pub rocks: Option<(f64, f64)>,
}

/// The phases from every robot's ground truth; None when a robot never got past the stairs.
pub fn phases(truth: &BTreeMap<u16, Vec<GroundTruth>>) -> Option<Phases> {
    let start = truth
        .values()
        .filter_map(|r| r.first())
        .map(|g| g.sim_time_s)
        .fold(f64::INFINITY, f64::min);
    let end = truth
        .values()
        .filter_map(|r| r.last())
        .map(|g| g.sim_time_s)
        .fold(f64::NEG_INFINITY, f64::max);
    let first = |r: &[GroundTruth], after: f64, f: &dyn Fn([f64; 3]) -> bool| {
        r.iter()
            .find(|g| g.sim_time_s >= after && f(g.base_pos_m))
            .map(|g| g.sim_time_s)
    };
    let mut stairs_end = f64::NEG_INFINITY;
    for r in truth.values() {
        stairs_end = stairs_end.max(first(r, start, &past_the_stairs)?);
    }
    let entering = |p: [f64; 3]| on_lane_b(p) && p[0] < CIRCUIT_ROCKS_X_M[1] + 0.3;
    let rocks_start = truth
        .values()
        .filter_map(|r| first(r, stairs_end, &entering))
        .fold(f64::INFINITY, f64::min);
    let rocks = rocks_start.is_finite().then(|| {
        let out = truth
            .values()
            .map(|r| first(r, rocks_start, &back_past_the_rocks).unwrap_or(end))
            .fold(rocks_start, f64::max);
        (rocks_start, out.max(rocks_start + 1.0))
    });
    start.is_finite().then_some(Phases {
        stairs: (start, stairs_end),
        rocks,
    })
}

/// Running mean and minimum of `(t, v)` over the trailing `window` (time order).
pub fn running_mean_min(samples: &[(f64, f64)], window: f64) -> Vec<(f64, f64, f64)> {
    let mut out = Vec::with_capacity(samples.len());
    let mut lo = 0;
    for (i, (t, _)) in samples.iter().enumerate() {
        while samples[lo].0 < t - window {
            lo += 1;
        }
        let w = &samples[lo..=i];
        let mean = w.iter().map(|s| s.1).sum::<f64>() / w.len() as f64;
        let min = w.iter().map(|s| s.1).fold(f64::INFINITY, f64::min);
        out.push((*t, mean, min));
    }
    out
}

/// Writes `path` (PNG, 1800 × 1400): two columns (stairs | rocks) of four panels.
pub fn fig5_circuit(
    path: &Path,
    rows: &BTreeMap<u16, Vec<Telemetry>>,
    roles: &BTreeMap<u16, String>,
    margin_m: f64,
    phases: &Phases,
) -> Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (1800, 1400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let columns = root.split_evenly((1, 2));
    let spans = [
        ("stairs", Some(phases.stairs)),
        ("rock field", phases.rocks),
    ];
    for (column, (phase, span)) in columns.iter().zip(spans) {
        let Some((t0, t1)) = span else {
            column
                .titled(&format!("{phase}: not reached"), ("sans-serif", 26))
                .map_err(|e| anyhow!("{e}"))?;
            continue;
        };
        let panels = column.split_evenly((4, 1));
        for (panel, (title, get)) in panels.iter().zip(FIG5_ROWS) {
            let zmp = title == ZMP_TITLE;
            let caption = format!("{phase}: {title}");
            let in_span = |t: &&Telemetry| t.sim_time_s >= t0 && t.sim_time_s <= t1;
            let range = panel_range(
                rows.values()
                    .flat_map(|r| r.iter().filter(in_span))
                    .filter_map(get),
                zmp,
                margin_m,
            );
            let mut chart = time_panel(panel, &caption, (t0, t1), range)?;
            for (i, (id, r)) in rows.iter().enumerate() {
                let color = COLORS[i % COLORS.len()];
                let pts: Vec<(f64, f64)> = r
                    .iter()
                    .filter(in_span)
                    .filter_map(|t| get(t).map(|v| (t.sim_time_s, v)))
                    .collect();
                let role = roles.get(id).map_or("", |s| s.as_str());
                let (line, min) = if zmp {
                    let run = running_mean_min(&pts, ZMP_WINDOW_S);
                    (
                        run.iter().map(|p| (p.0, p.1)).collect::<Vec<_>>(),
                        Some(run.iter().map(|p| (p.0, p.2)).collect::<Vec<_>>()),
                    )
                } else {
                    (pts, None)
                };
                let label = if zmp {
                    format!("robot {id} ({role}), {ZMP_WINDOW_S} s mean")
                } else {
                    format!("robot {id} ({role})")
                };
                draw_line(&mut chart, line, color, 2, label)?;
                if let Some(min) = min {
                    let label = format!("robot {id}, {ZMP_WINDOW_S} s minimum");
                    draw_line(&mut chart, min, color, 1, label)?;
                }
            }
            if zmp {
                chart
                    .draw_series(DashedLineSeries::new(
                        vec![(t0, margin_m), (t1, margin_m)],
                        8,
                        6,
                        BLACK.stroke_width(1),
                    ))
                    .map_err(|e| anyhow!("{e}"))?;
            }
            draw_legend(&mut chart)?;
        }
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::RobotId;

    fn at(t: f64, x: f64, y: f64) -> GroundTruth {
        GroundTruth {
            robot: RobotId(0),
            tick: (t * 500.0) as u64,
            sim_time_s: t,
            base_pos_m: [x, y, 0.3],
            base_rpy_rad: [0.0; 3],
            base_lin_vel_m_s: [0.0; 3],
            hook_force_world_n: None,
        }
    }

    /// Along lane A past the stairs by 60 s, round the turn, back along lane B over the rocks.
    fn lap(delay: f64) -> Vec<GroundTruth> {
        (0..=1700)
            .map(|i| {
                let t = i as f64 * 0.1;
                let s = (t - delay).max(0.0);
                let (x, y) = if s < 60.0 {
                    (s * 0.07, 0.0)
                } else if s < 80.0 {
                    (4.2, -(s - 60.0) * 0.1)
                } else {
                    (4.2 - (s - 80.0) * 0.06, -2.0)
                };
                at(t, x, y)
            })
            .collect()
    }

    #[test]
    fn the_phases_come_from_where_the_robots_are() {
        let mut truth = BTreeMap::new();
        truth.insert(0, lap(0.0));
        truth.insert(1, lap(10.0));
        let p = phases(&truth).unwrap();
        // The stairs end when the second robot, 10 s behind, is past them too.
        assert!(
            p.stairs.0 == 0.0 && p.stairs.1 > 60.0 && p.stairs.1 < 61.0,
            "{p:?}"
        );
        let (r0, r1) = p.rocks.unwrap();
        assert!(r0 > 80.0 && r0 < 90.0, "{p:?}");
        assert!(r1 > 140.0 && r1 <= 170.0, "{p:?}");
        // A robot that never gets past the stairs: no phases.
        truth.insert(2, (0..100).map(|i| at(i as f64, 1.0, 0.0)).collect());
        assert_eq!(phases(&truth), None);
    }

    #[test]
    fn the_running_mean_and_minimum_cover_the_trailing_window() {
        let s: Vec<(f64, f64)> = (0..10).map(|i| (i as f64 * 0.5, i as f64)).collect();
        let r = running_mean_min(&s, 1.0);
        // At t = 2.0 the window [1.0, 2.0] holds 2, 3, 4.
        assert_eq!(r[4], (2.0, 3.0, 2.0));
        assert_eq!(r[0], (0.0, 0.0, 0.0));
    }
}
