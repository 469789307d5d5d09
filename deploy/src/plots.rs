//! PNG plots of a run laid out like the paper's Fig. 5: per robot, from top to bottom, the
//! forward velocity command, the estimated longitudinal arm force, the moment in the sagittal
//! plane of the horizontal frame, and the ZMP margin with the desired-margin line. In the same
//! style, the state estimate against the truth ([`estimate`]).

use crate::estimation::{unwrap_angles, wrap_angle, Pair};
use anyhow::{anyhow, Result};
use pacc_protocol::messages::report::Telemetry;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

/// Registers the bundled DejaVu font once (text needs it: the bitmap backend has no system
/// fonts here).
pub(crate) fn register_font() {
    FONT.call_once(|| {
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

pub(crate) const COLORS: [RGBColor; 4] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
];

/// What a panel of Fig. 5 plots of a telemetry row.
pub(crate) type Series = fn(&Telemetry) -> Option<f64>;

/// The ZMP panel's title.
pub(crate) const ZMP_TITLE: &str = "ZMP margin [m]";

/// The four rows of Fig. 5, top to bottom.
pub(crate) const FIG5_ROWS: [(&str, Series); 4] = [
    ("forward velocity command [m/s]", |t| Some(t.cmd_vel[0])),
    ("estimated longitudinal force [N]", |t| {
        Some(t.arm_force_longitudinal_n)
    }),
    ("sagittal moment [N m]", |t| Some(t.arm_moment_sagittal_nm)),
    (ZMP_TITLE, |t| t.zmp_margin_m),
];

/// A panel's value range over `values`; the ZMP panel's always holds 0 and 1.5 × the margin.
pub(crate) fn panel_range(
    values: impl Iterator<Item = f64>,
    zmp: bool,
    margin_m: f64,
) -> (f64, f64) {
    let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
        (a.min(v), b.max(v))
    });
    if zmp {
        (lo.min(0.0), hi.max(margin_m * 1.5))
    } else {
        (lo, hi)
    }
}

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
    for (panel, (title, get)) in panels.iter().zip(FIG5_ROWS) {
        let range = panel_range(
            rows.values().flatten().filter_map(get),
            title == ZMP_TITLE,
            margin_m,
        );
        let mut chart = time_panel(panel, title, (0.0, t_max), range)?;
        for (i, (id, r)) in rows.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let pts: Vec<(f64, f64)> = r
                .iter()
                .filter_map(|t| get(t).map(|v| (t.sim_time_s, v)))
                .collect();
            let label = format!("robot {id} ({})", roles.get(id).map_or("", |s| s.as_str()));
            draw_line(&mut chart, pts, color, 2, label)?;
        }
        if title == ZMP_TITLE {
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(0.0, margin_m), (t_max, margin_m)],
                    8,
                    6,
                    BLACK.stroke_width(1),
                ))
                .map_err(|e| anyhow!("{e}"))?;
        }
        draw_legend(&mut chart)?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// How one panel of [`estimate`] reads a pair: (estimate, truth).
type PairSeries = fn(&Pair) -> (f64, f64);
/// One robot's (time, value) lines in one panel of [`estimate`]: estimate, then truth.
type EstimateLines = [Vec<(f64, f64)>; 2];

/// One panel's (time, estimate) and (time, truth) lines of one robot. Headings are unwrapped
/// so that a turn past ±π stays a continuous line, the estimate within π of the truth.
fn estimate_lines(pairs: &[Pair], get: PairSeries, angle: bool) -> EstimateLines {
    let (est, truth): (Vec<f64>, Vec<f64>) = pairs.iter().map(get).unzip();
    let (est, truth) = if angle {
        let truth = unwrap_angles(&truth);
        let est = est
            .iter()
            .zip(&truth)
            .map(|(e, g)| g + wrap_angle(e - g))
            .collect();
        (est, truth)
    } else {
        (est, truth)
    };
    let t = pairs.iter().map(|p| p.t_s);
    [t.clone().zip(est).collect(), t.zip(truth).collect()]
}

/// Writes `path` (PNG, 1200 × 1400): per robot, the state estimate (solid) against the truth
/// (dashed, lighter) of the world x and y velocities, the trunk height and the heading, from
/// the estimate/truth pairs of each robot ([`crate::estimation::pairs_by_robot`]).
pub fn estimate(
    path: &Path,
    pairs: &BTreeMap<u16, Vec<Pair>>,
    roles: &BTreeMap<u16, String>,
) -> Result<()> {
    register_font();
    let root = BitMapBackend::new(path, (1200, 1400)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| anyhow!("{e}"))?;
    let panels = root.split_evenly((4, 1));
    let t_max = pairs
        .values()
        .flat_map(|p| p.last())
        .map(|p| p.t_s)
        .fold(1.0, f64::max);
    let series: [(&str, PairSeries, bool); 4] = [
        (
            "forward velocity, world x [m/s]",
            |p| (p.est_vel_m_s[0], p.true_vel_m_s[0]),
            false,
        ),
        (
            "lateral velocity, world y [m/s]",
            |p| (p.est_vel_m_s[1], p.true_vel_m_s[1]),
            false,
        ),
        (
            "trunk height z [m]",
            |p| (p.est_pos_m[2], p.true_pos_m[2]),
            false,
        ),
        (
            "heading yaw [rad]",
            |p| (p.est_yaw_rad, p.true_yaw_rad),
            true,
        ),
    ];
    for (panel, (title, get, angle)) in panels.iter().zip(series) {
        let lines: Vec<(u16, EstimateLines)> = pairs
            .iter()
            .map(|(id, p)| (*id, estimate_lines(p, get, angle)))
            .collect();
        let (lo, hi) = lines
            .iter()
            .flat_map(|(_, l)| l.iter().flatten())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), (_, v)| {
                (a.min(*v), b.max(*v))
            });
        let mut chart = time_panel(panel, title, (0.0, t_max), (lo, hi))?;
        for (i, (id, [est, truth])) in lines.into_iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let label = format!("robot {id} ({})", roles.get(&id).map_or("", |s| s.as_str()));
            chart
                .draw_series(DashedLineSeries::new(
                    truth,
                    8,
                    5,
                    color.mix(0.6).stroke_width(2),
                ))
                .map_err(|e| anyhow!("{e}"))?;
            chart
                .draw_series(LineSeries::new(est, color.stroke_width(2)))
                .map_err(|e| anyhow!("{e}"))?
                .label(label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(3))
                });
        }
        // The line styles: no data, legend entries only.
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(|e| anyhow!("{e}"))?
            .label("estimate")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(2)));
        chart
            .draw_series(std::iter::empty::<PathElement<(f64, f64)>>())
            .map_err(|e| anyhow!("{e}"))?
            .label("truth")
            .legend(|(x, y)| {
                let style = BLACK.mix(0.6).stroke_width(2);
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (6, 0)], style)
                    + PathElement::new(vec![(11, 0), (18, 0)], style)
            });
        draw_legend(&mut chart)?;
    }
    root.present().map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

/// One time-series panel of a figure: its caption, a time axis over `(t0, t1)` and a value axis
/// over `(lo, hi)` padded by 8 % (−1…1 when there are no values).
pub(crate) fn time_panel<'a, 'b>(
    panel: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    title: &str,
    (t0, t1): (f64, f64),
    (mut lo, mut hi): (f64, f64),
) -> Result<ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>> {
    if !lo.is_finite() || !hi.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.08).max(1e-3);
    let mut chart = ChartBuilder::on(panel)
        .caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(32)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1.max(t0 + 1e-3), (lo - pad)..(hi + pad))
        .map_err(|e| anyhow!("{e}"))?;
    chart
        .configure_mesh()
        .x_desc("time [s]")
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(chart)
}

/// One labelled line of `color`, `width` pixels wide (its legend mark one pixel wider).
pub(crate) fn draw_line<'a, 'b: 'a>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    pts: Vec<(f64, f64)>,
    color: RGBColor,
    width: u32,
    label: String,
) -> Result<()> {
    chart
        .draw_series(LineSeries::new(pts, color.stroke_width(width)))
        .map_err(|e| anyhow!("{e}"))?
        .label(label)
        .legend(move |(x, y)| {
            PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(width + 1))
        });
    Ok(())
}

/// The legend box of a panel.
pub(crate) fn draw_legend<'a, 'b: 'a>(
    chart: &mut ChartContext<'a, BitMapBackend<'b>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
) -> Result<()> {
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| anyhow!("{e}"))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_the_estimate_plot_from_synthetic_pairs() {
        let pairs: BTreeMap<u16, Vec<Pair>> = [0u16, 1]
            .into_iter()
            .map(|id| {
                let series = (0..200)
                    .map(|i| {
                        let t = i as f64 * 0.02;
                        // A turn past ±π, to go through the unwrapping.
                        let yaw = wrap_angle(3.0 + 0.5 * t);
                        Pair {
                            tick: i * 10,
                            t_s: t,
                            est_pos_m: [0.3 * t, 0.0, 0.3 + 0.01 * (5.0 * t).sin()],
                            est_vel_m_s: [0.3 + 0.02 * (7.0 * t).sin(), 0.01 * id as f64, 0.0],
                            est_yaw_rad: yaw + 0.01 * t,
                            true_pos_m: [0.3 * t, 0.0, 0.3],
                            true_vel_m_s: [0.3, 0.0, 0.0],
                            true_yaw_rad: yaw,
                        }
                    })
                    .collect();
                (id, series)
            })
            .collect();
        let roles = BTreeMap::from([(0, "leader".to_string()), (1, "follower".to_string())]);
        let dir = std::env::temp_dir().join(format!("pacc-plots-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("estimate.png");
        estimate(&path, &pairs, &roles).unwrap();
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        std::fs::remove_dir_all(&dir).ok();
        assert!(size > 0, "estimate.png is empty");
    }
}
