//! `pacc-video`: renders the states a `pacc-sim --frames FILE` run recorded into `run.mp4`
//! (H.264), offscreen ([`pacc_sim::render`]), at real speed, the camera following the team.
use anyhow::Result;
use clap::Parser;
use mujoco_rs::prelude::*;
use pacc_sim::render::{read_states, Frames, TEAM_VIEW};
use pacc_sim::video::VideoWriter;
use std::path::PathBuf;

/// Render a run's recorded frames into an MP4 video.
#[derive(Parser, Debug)]
#[command(name = "pacc-video", version)]
struct Cli {
    /// The frames file written by `pacc-sim --frames`.
    input: PathBuf,
    /// Output MP4.
    #[arg(long)]
    out: PathBuf,
    /// Width (even).
    #[arg(long, default_value_t = 640)]
    width: u32,
    /// Height (even).
    #[arg(long, default_value_t = 360)]
    height: u32,
}

/// The camera's point of view moves towards the team's centre with this time constant (s), so
/// that the trunks' sway does not shake the picture.
const FOLLOW_TAU_S: f64 = 0.5;

/// Shadows and reflections cost most of a software-rendered frame: the video goes without.
fn without_shadows_or_reflections(model: &mut MjModel) {
    // SAFETY: plain values of the compiled model, changed before any renderer reads them;
    // `mat_reflectance` holds `nmat` floats.
    unsafe {
        let m = model.ffi_mut();
        m.vis.quality.shadowsize = 0;
        for i in 0..m.nmat as usize {
            *m.mat_reflectance.add(i) = 0.0;
        }
    }
}

fn main() -> Result<()> {
    let cli = Cli::parse();
    let (file, mut model) = read_states(&cli.input, 2)?;
    let span = file.snapshots.last().map_or(0.0, |s| s.time_s) - file.snapshots[0].time_s;
    let fps = (file.snapshots.len() - 1) as f64 / span;
    without_shadows_or_reflections(&mut model);
    let mut frames = Frames::new(&model, cli.width, cli.height)?;
    let (w, h) = frames.size;
    let mut video = VideoWriter::create(&cli.out, w, h, fps)?;
    let mut at: Option<[f64; 3]> = None;
    let a = 1.0 - (-1.0 / (fps * FOLLOW_TAU_S)).exp();
    for s in &file.snapshots {
        let c = frames.set_state(s);
        let target = [c[0], c[1], 0.2];
        let p = at.get_or_insert(target);
        (0..3).for_each(|k| p[k] += a * (target[k] - p[k]));
        let rgb = frames.render(*p, TEAM_VIEW)?;
        video.push(rgb)?;
    }
    let n = video.finish()?;
    println!("{n} frames at {fps:.1} fps -> {}", cli.out.display());
    Ok(())
}
