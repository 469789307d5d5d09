//! The terrain boxes of [`crate::circuit`] as MJCF geoms.

use crate::circuit::layout;
use crate::names::{PALLET_PREFIX, ROCK_PREFIX};
use pacc_protocol::scenario::Scenario;
use std::fmt::Write;

/// Writes the scenario's pallets then rocks.
pub(super) fn terrain_xml(x: &mut String, s: &Scenario) {
    let l = layout(s);
    for (i, p) in l.pallets.iter().enumerate() {
        let (cx, y, h, d, w) = (
            p.center_x_m,
            p.center_y_m,
            p.height_m,
            p.half_depth_m,
            p.half_width_m,
        );
        let _ = writeln!(
            x,
            r#"<geom name="{PALLET_PREFIX}{i}" type="box" pos="{cx} {y} {}" size="{d} {w} {}" contype="1" conaffinity="1" rgba="0.7 0.55 0.35 1"/>"#,
            h / 2.0,
            h / 2.0
        );
    }
    for (i, r) in l.rocks.iter().enumerate() {
        let (cx, cy, h, yaw) = (r.center_x_m, r.center_y_m, r.height_m, r.yaw_rad);
        let [sx, sy] = r.half_size_m;
        let _ = writeln!(
            x,
            r#"<geom name="{ROCK_PREFIX}{i}" type="box" pos="{cx} {cy} {}" size="{sx} {sy} {}" euler="0 0 {yaw}" contype="1" conaffinity="1" rgba="0.5 0.5 0.48 1"/>"#,
            h / 2.0,
            h / 2.0
        );
    }
}
