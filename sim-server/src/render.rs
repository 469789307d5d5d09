//! Offscreen pictures of recorded states (EGL, Mesa's software rasterizer: no GPU or display
//! needed), for the snapshot strip and the video. Used by the `pacc-snapshots` and `pacc-video`
//! binaries only, after the run: a machine without GL loses the pictures, never the run.

use crate::world::{Snapshot, SnapshotFile};
use anyhow::{Context, Result};
use mujoco_rs::prelude::*;
use mujoco_rs::renderer::MjRenderer;
use std::path::Path;

/// The camera: how far from what it looks at, from which side, from how high.
#[derive(Debug, Clone, Copy)]
pub struct View {
    /// Distance to the point looked at.
    pub distance_m: f64,
    /// Azimuth (degrees).
    pub azimuth_deg: f64,
    /// Elevation (degrees, negative from above).
    pub elevation_deg: f64,
}

/// The view of the snapshot strip and the video: from behind the team's left, a little above.
pub const TEAM_VIEW: View = View {
    distance_m: 3.2,
    azimuth_deg: 125.0,
    elevation_deg: -22.0,
};

/// Reads a file of recorded states (`pacc-sim --snapshots` or `--frames`) with its model,
/// refusing one of fewer than `min` states.
pub fn read_states(path: &Path, min: usize) -> Result<(SnapshotFile, MjModel)> {
    let file: SnapshotFile = serde_json::from_str(
        &std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?,
    )
    .with_context(|| format!("{} is not a states file", path.display()))?;
    anyhow::ensure!(
        file.snapshots.len() >= min,
        "{} holds {} states, fewer than {min}",
        path.display(),
        file.snapshots.len()
    );
    let model = MjModel::from_xml_string(&file.xml).map_err(|e| anyhow::anyhow!("{e}"))?;
    Ok((file, model))
}

/// Renders states of one model at one size.
pub struct Frames<'m> {
    data: MjData<&'m MjModel>,
    renderer: MjRenderer,
    trunks: Vec<usize>,
    /// Width and height in pixels.
    pub size: (usize, usize),
}

impl<'m> Frames<'m> {
    /// A renderer of `model`'s states at `width` × `height`.
    pub fn new(model: &'m MjModel, width: u32, height: u32) -> Result<Self> {
        let renderer = MjRenderer::builder()
            .width(width)
            .height(height)
            .rgb(true)
            .build(model)
            .map_err(|e| anyhow::anyhow!("creating the offscreen renderer: {e:?}"))?;
        let trunks = (0..256)
            .filter_map(|id| model.name_to_id(MjtObjBase::mjOBJ_BODY, &format!("r{id}_trunk")))
            .collect();
        Ok(Self {
            data: MjData::new(model),
            renderer,
            trunks,
            size: (width as usize, height as usize),
        })
    }

    /// Puts the state `s` in place and returns the robots' centre (the trunks' mean position).
    pub fn set_state(&mut self, s: &Snapshot) -> [f64; 3] {
        let d = &mut self.data;
        d.qpos_mut().copy_from_slice(&s.qpos);
        for (dst, src) in d.mocap_pos_mut().iter_mut().zip(&s.mocap_pos) {
            *dst = *src;
        }
        for (dst, src) in d.mocap_quat_mut().iter_mut().zip(&s.mocap_quat) {
            *dst = *src;
        }
        d.forward();
        let mut centre = [0.0; 3];
        for b in &self.trunks {
            let p = d.xpos()[*b];
            (0..3).for_each(|k| centre[k] += p[k] / self.trunks.len().max(1) as f64);
        }
        centre
    }

    /// Renders the state in place, looking at `at` as `view` says; RGB, top row first.
    pub fn render(&mut self, at: [f64; 3], view: View) -> Result<&[u8]> {
        let cam = self.renderer.camera_mut();
        cam.free();
        cam.lookat = at;
        cam.distance = view.distance_m;
        cam.azimuth = view.azimuth_deg;
        cam.elevation = view.elevation_deg;
        self.renderer
            .sync_data(&mut self.data)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        self.renderer
            .render()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        self.renderer.rgb_flat().context("renderer returned no RGB")
    }
}
