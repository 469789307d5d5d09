//! A run's outputs after the children have stopped: `metrics.json`, the Fig. 5 plot of a walk,
//! the state estimate against the truth, and the snapshot strip.

use super::supervisor::Verdict;
use crate::metrics::Metrics;
use crate::recorder::Recorder;
use anyhow::{Context, Result};
use pacc_protocol::scenario::{Scenario, Terrain};
use std::path::Path;
use std::process::Command;

/// Where a run's outputs go and what renders them.
pub struct Outputs<'a> {
    /// The output folder.
    pub out: &'a Path,
    /// The folder of the binaries (for `pacc-snapshots`).
    pub bin_dir: &'a Path,
    /// The sim-server's snapshots file.
    pub snapshots_json: &'a Path,
    /// Whether to render `run.mp4`.
    pub video: bool,
}

/// The states a run recorded for its video, in its output folder.
pub const FRAMES_FILE: &str = "frames.json";
/// The video of a run, in its output folder.
pub const VIDEO_FILE: &str = "run.mp4";

/// Renders `<run>/run.mp4` from `<run>/frames.json` with `pacc-video` (offscreen GL, H.264).
pub fn render_video(bin_dir: &Path, run: &Path) -> Result<()> {
    let frames = run.join(FRAMES_FILE);
    anyhow::ensure!(
        frames.exists(),
        "{} has no {FRAMES_FILE} (not a run's output folder, or a run older than the video)",
        run.display()
    );
    let bin = bin_dir.join("pacc-video");
    let mp4 = run.join(VIDEO_FILE);
    let o = Command::new(&bin)
        .arg(&frames)
        .arg("--out")
        .arg(&mp4)
        .output()
        .with_context(|| format!("starting {}", bin.display()))?;
    anyhow::ensure!(
        o.status.success(),
        "{} failed ({}): {}",
        bin.display(),
        o.status,
        String::from_utf8_lossy(&o.stderr).trim()
    );
    tracing::info!("video: {}", mp4.display());
    Ok(())
}

impl Outputs<'_> {
    /// Assembles the metrics of the run (from the supervisor's verdict and the recorded
    /// series), writes the plots, the snapshots and `metrics.json`.
    pub fn write(
        &self,
        world: &str,
        scenario: &Scenario,
        mut verdict: Verdict,
        recorder: &Recorder,
    ) -> Result<Metrics> {
        let sim = verdict.sim_report(scenario);
        let mut metrics = Metrics::assemble(
            world,
            &sim,
            &verdict.agents,
            verdict.processes,
            verdict.problem,
        );
        metrics.add_force_analysis(&recorder.force_series, scenario.leader.start_delay_s + 2.0);
        // The pendulum check over the same window as the force analysis.
        metrics.add_pendulum_check(
            scenario,
            &recorder.rows,
            scenario.leader.start_delay_s + 2.0,
        );
        metrics.add_after_stop(
            scenario,
            &recorder.rows,
            &recorder.truth_rows,
            &recorder.hand,
        );
        // The agents' estimates against the truth of the same ticks.
        let pairs = crate::estimation::pairs_by_robot(&recorder.rows, &recorder.truth_rows);
        metrics.add_estimator_analysis(&pairs);
        let roles = scenario
            .robots
            .iter()
            .map(|r| (r.id, format!("{:?}", r.role).to_lowercase()))
            .collect();
        if recorder
            .rows
            .values()
            .any(|r| r.iter().any(|t| t.controller == "walk"))
        {
            let margin = scenario.controller.walk.mpc.zmp_margin_m;
            let fig5 = self.out.join("fig5.png");
            // The circuit in the paper's two columns once every robot got past the stairs.
            let phases = matches!(scenario.terrain, Terrain::Circuit)
                .then(|| crate::fig5_circuit::phases(&recorder.truth_rows))
                .flatten();
            let written = match phases {
                Some(p) => {
                    crate::fig5_circuit::fig5_circuit(&fig5, &recorder.rows, &roles, margin, &p)
                }
                None => crate::plots::fig5(&fig5, &recorder.rows, &roles, margin),
            };
            if let Err(e) = written {
                tracing::warn!("plot not written: {e:#}");
            }
        }
        if !pairs.is_empty() {
            if let Err(e) = crate::plots::estimate(&self.out.join("estimate.png"), &pairs, &roles) {
                tracing::warn!("estimate plot not written: {e:#}");
            }
        }
        render_snapshots(
            self.bin_dir,
            self.snapshots_json,
            &self.out.join("snapshots.png"),
        );
        if self.video {
            if let Err(e) = render_video(self.bin_dir, self.out) {
                tracing::warn!("video not rendered: {e:#}");
            }
        }
        let path = self.out.join("metrics.json");
        std::fs::write(&path, serde_json::to_string_pretty(&metrics)?)
            .with_context(|| format!("writing {}", path.display()))?;
        Ok(metrics)
    }
}

/// Renders the recorded snapshots into a numbered strip with `pacc-snapshots` (offscreen GL). A
/// machine without EGL loses only the picture: failures are logged, the run stands.
fn render_snapshots(bin_dir: &Path, json: &Path, png: &Path) {
    if !json.exists() {
        return;
    }
    let bin = bin_dir.join("pacc-snapshots");
    match Command::new(&bin).arg(json).arg("--out").arg(png).output() {
        Ok(o) if o.status.success() => tracing::info!("snapshots: {}", png.display()),
        Ok(o) => tracing::warn!(
            "snapshots not rendered ({}): {}",
            o.status,
            String::from_utf8_lossy(&o.stderr)
                .lines()
                .last()
                .unwrap_or("")
        ),
        Err(e) => tracing::warn!("snapshots not rendered: {} ({e})", bin.display()),
    }
}
