//! PNG plots of a run laid out like the paper's Fig. 5: per robot, from top to bottom, the
//! forward velocity command, the estimated longitudinal arm force, the moment in the sagittal
//! plane of the horizontal frame, and the ZMP margin with the desired-margin line.

use anyhow::{anyhow, Result};
use pacc_protocol::messages::report::Telemetry;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // Text needs a registered font: the bitmap backend has no system fonts here.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// Writes `path` (PNG, 1200 × 1400) from the recorded telemetry of every robot.
pub fn fig5(
    path: &Path,
    rows: &BTreeMap<u16, Vec<Telemetry>>,
    roles: &BTreeMap<u16, String>,
    margin_m: f64,
) -> Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (1200, 1400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let panels = root.split_evenly((4, 1));
    let t_max = rows
        .values()
        .flat_map(|r| r.last())
        .map(|t| t.sim_time_s)
        .fold(1.0, f64::max);
    type Series = fn(&Telemetry) -> Option<f64>;
    let series: [(&str, Series); 4] = [
        ("forward velocity command [m/s]", |t| Some(t.cmd_vel[0])),
        ("estimated longitudinal force [N]", |t| {
            Some(t.arm_force_longitudinal_n)
        }),
        ("sagittal moment [N m]", |t| Some(t.arm_moment_sagittal_nm)),
        ("ZMP margin [m]", |t| t.zmp_margin_m),
    ];
    for (panel, (title, get)) in panels.iter().zip(series) {
        let values: Vec<f64> = rows.values().flatten().filter_map(get).collect();
        let (mut lo, mut hi) = values
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                (a.min(*v), b.max(*v))
            });
        if title.starts_with("ZMP") {
            lo = lo.min(0.0);
            hi = hi.max(margin_m * 1.5);
        }
        if !lo.is_finite() || !hi.is_finite() {
            (lo, hi) = (-1.0, 1.0);
        }
        let pad = ((hi - lo) * 0.08).max(1e-3);
        let mut chart = ChartBuilder::on(panel)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(32)
            .y_label_area_size(64)
            .build_cartesian_2d(0.0..t_max, (lo - pad)..(hi + pad))
            .map_err(|e| anyhow!("{e}"))?;
        chart
            .configure_mesh()
            .x_desc("time [s]")
            .label_style(("sans-serif", 15))
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
        for (i, (id, r)) in rows.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let pts: Vec<(f64, f64)> = r
                .iter()
                .filter_map(|t| get(t).map(|v| (t.sim_time_s, v)))
                .collect();
            let label = format!("robot {id} ({})", roles.get(id).map_or("", |s| s.as_str()));
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| anyhow!("{e}"))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(3))
                });
        }
        if title.starts_with("ZMP") {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, margin_m), (t_max, margin_m)],
                    8,
                    6,
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| anyhow!("{e}"))?;
        }
        chart
            .configure_series_labels()
            .label_font(("sans-serif", 15))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .draw()
            .map_err(|e| anyhow!("{e}"))?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}
