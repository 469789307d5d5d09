//! `falls.png`: a top view (x–y) of the campaign's terrain (on the circuit the pallet stairs
//! and the rock field, [`pacc_protocol::circuit`]), the robots' start points and one marker
//! per fall, coloured by the robot's role and labelled with the run's number.

use super::doc::CampaignDoc;
use anyhow::{anyhow, Result};
use pacc_protocol::circuit::{self, Layout};
use pacc_protocol::scenario::{Role, Scenario, Terrain};
use plotters::prelude::*;
use std::path::Path;

/// A fall on the map.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fall {
    /// The run.
    pub k: u32,
    /// The robot's role.
    pub role: Role,
    /// Where its trunk was (world x, y).
    pub xy_m: [f64; 2],
}

/// Every fall of the document's runs.
pub fn falls_of(doc: &CampaignDoc) -> Vec<Fall> {
    doc.runs
        .iter()
        .filter_map(|r| Some((r.k, r.outcome.as_ref()?)))
        .flat_map(|(k, o)| {
            o.robots.iter().filter_map(move |b| {
                Some(Fall {
                    k,
                    role: b.role,
                    xy_m: b.fell_at_xy_m?,
                })
            })
        })
        .collect()
}

fn role_colour(role: Role) -> RGBColor {
    match role {
        Role::Leader => RGBColor(31, 119, 180),
        Role::Follower => RGBColor(214, 39, 40),
    }
}

/// The corners of a yawed box centred at `c` with half extents `h`.
fn corners(c: [f64; 2], h: [f64; 2], yaw: f64) -> Vec<(f64, f64)> {
    let (s, co) = yaw.sin_cos();
    [[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]]
        .iter()
        .map(|[a, b]| {
            let (x, y) = (a * h[0], b * h[1]);
            (c[0] + co * x - s * y, c[1] + s * x + co * y)
        })
        .collect()
}

/// The x and y ranges that hold every point, padded, with a minimum extent.
fn bounds(points: &[(f64, f64)]) -> ((f64, f64), (f64, f64)) {
    let fold = |f: fn(&(f64, f64)) -> f64| {
        points
            .iter()
            .map(f)
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let pad = |(lo, hi): (f64, f64)| {
        let (lo, hi) = if lo.is_finite() {
            (lo, hi)
        } else {
            (-1.0, 1.0)
        };
        let extra = (1.0 - (hi - lo)).max(0.0) / 2.0;
        (lo - 0.4 - extra, hi + 0.4 + extra)
    };
    (pad(fold(|p| p.0)), pad(fold(|p| p.1)))
}

/// Writes `path` (PNG, 1400 px wide, x and y to the same scale).
pub fn falls(path: &Path, scenario: &Scenario, doc: &CampaignDoc) -> Result<()> {
    crate::plots::register_font();
    let e = |e: DrawingAreaErrorKind<_>| anyhow!("drawing {}: {e}", path.display());
    let layout: Layout = circuit::layout(scenario);
    let falls = falls_of(doc);
    let starts: Vec<(u16, Role, (f64, f64))> = scenario
        .robots
        .iter()
        .map(|r| (r.id, r.role, (r.start.x_m, r.start.y_m)))
        .collect();
    let mut pts: Vec<(f64, f64)> = starts.iter().map(|s| s.2).collect();
    pts.extend(falls.iter().map(|f| (f.xy_m[0], f.xy_m[1])));
    for p in &layout.pallets {
        pts.extend(corners(
            [p.center_x_m, p.center_y_m],
            [p.half_depth_m, p.half_width_m],
            0.0,
        ));
    }
    let circuit = matches!(scenario.terrain, Terrain::Circuit);
    if circuit {
        let [x0, x1] = circuit::CIRCUIT_ROCKS_X_M;
        let y = circuit::CIRCUIT_LANE_B_Y_M;
        pts.extend([(x0, y - 0.5), (x1, y + 0.5)]);
    }
    pts.extend(layout.rocks.iter().map(|r| (r.center_x_m, r.center_y_m)));
    let ((x0, x1), (y0, y1)) = bounds(&pts);
    // Same scale on both axes: the plot's height follows its width.
    let (w, chrome_w, chrome_h) = (1400u32, 110u32, 130u32);
    let plot_h = (f64::from(w - chrome_w) * (y1 - y0) / (x1 - x0)).round() as u32;
    let h = (plot_h + chrome_h).clamp(360, 1600);
    let root = BitMapBackend::new(path, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(e)?;
    let seed_note = match (&scenario.terrain, layout.rocks.is_empty()) {
        (Terrain::Flat, _) => "; flat ground".to_string(),
        (_, true) => String::new(),
        (_, false) => format!(
            "; rocks of scenario seed {} (a run with its own seed has its own)",
            scenario.seed
        ),
    };
    let (clean, ran) = doc.rate();
    let title = format!(
        "{}: {} fall{} in {ran} runs ({clean} clean){seed_note}",
        scenario.name,
        falls.len(),
        if falls.len() == 1 { "" } else { "s" }
    );
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 22))
        .margin(16)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m]")
        .light_line_style(RGBColor(244, 244, 244))
        .label_style(("sans-serif", 15))
        .draw()
        .map_err(e)?;
    if circuit {
        let [rx0, rx1] = circuit::CIRCUIT_ROCKS_X_M;
        let y = circuit::CIRCUIT_LANE_B_Y_M;
        chart
            .draw_series(std::iter::once(Rectangle::new(
                [(rx0, y - 0.5), (rx1, y + 0.5)],
                RGBColor(235, 235, 235).filled(),
            )))
            .map_err(e)?
            .label("rock field")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 18, y + 6)],
                    RGBColor(150, 150, 150).filled(),
                )
            });
    }
    if !layout.pallets.is_empty() {
        let top = layout
            .pallets
            .iter()
            .map(|p| p.height_m)
            .fold(0.0, f64::max);
        chart
            .draw_series(layout.pallets.iter().map(|p| {
                let shade = if p.height_m >= top { 0.9 } else { 0.55 };
                Polygon::new(
                    corners(
                        [p.center_x_m, p.center_y_m],
                        [p.half_depth_m, p.half_width_m],
                        0.0,
                    ),
                    RGBColor(160, 110, 50).mix(shade).filled(),
                )
            }))
            .map_err(e)?
            .label("pallet stairs (darker: higher)")
            .legend(|(x, y)| {
                Rectangle::new(
                    [(x, y - 6), (x + 18, y + 6)],
                    RGBColor(160, 110, 50).filled(),
                )
            });
    }
    chart
        .draw_series(layout.rocks.iter().map(|r| {
            Polygon::new(
                corners([r.center_x_m, r.center_y_m], r.half_size_m, r.yaw_rad),
                RGBColor(120, 120, 120).filled(),
            )
        }))
        .map_err(e)?;
    for role in [Role::Leader, Role::Follower] {
        let c = role_colour(role);
        let mine: Vec<&(u16, Role, (f64, f64))> = starts.iter().filter(|s| s.1 == role).collect();
        if !mine.is_empty() {
            chart
                .draw_series(mine.iter().map(|s| Circle::new(s.2, 9, c.stroke_width(3))))
                .map_err(e)?
                .label(format!("start, {}", role_name(role)))
                .legend(move |(x, y)| Circle::new((x + 9, y), 6, c.stroke_width(2)));
            chart
                .draw_series(mine.iter().map(|s| {
                    EmptyElement::at(s.2)
                        + Text::new(
                            format!("robot {}", s.0),
                            (12, 2),
                            ("sans-serif", 15).into_font(),
                        )
                }))
                .map_err(e)?;
        }
        let fell: Vec<&Fall> = falls.iter().filter(|f| f.role == role).collect();
        if !fell.is_empty() {
            chart
                .draw_series(
                    fell.iter()
                        .map(|f| Cross::new((f.xy_m[0], f.xy_m[1]), 8, c.stroke_width(3))),
                )
                .map_err(e)?
                .label(format!("fall, {} (run number)", role_name(role)))
                .legend(move |(x, y)| Cross::new((x + 9, y), 6, c.stroke_width(3)));
            chart
                .draw_series(fell.iter().map(|f| {
                    EmptyElement::at((f.xy_m[0], f.xy_m[1]))
                        + Text::new(
                            format!("{}", f.k),
                            (9, -20),
                            ("sans-serif", 15).into_font().color(&c),
                        )
                }))
                .map_err(e)?;
        }
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 15))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()
        .map_err(e)?;
    root.present().map_err(e)?;
    Ok(())
}

fn role_name(role: Role) -> &'static str {
    match role {
        Role::Leader => "leader",
        Role::Follower => "follower",
    }
}
