//! The run as Foxglove shows it, through the Foxglove SDK: the scene in 3D (every simulated
//! body's transform, its geoms, each robot's arm force, ZMP and support polygon) and the
//! recorded streams with typed schemas. Logged to `run.mcap` and, with `pacc run --foxglove`,
//! served live on Foxglove's WebSocket; stamped with simulated time. With
//! `--foxglove-teleop` the live server also takes the Teleop panel's commands
//! ([`crate::view_teleop`]).

use crate::view_scene::{body_entities, hook_position, robot_markers};
use crate::view_teleop::{OperatorOut, TeleopBridge};
use anyhow::{Context as _, Result};
use foxglove::messages::{FrameTransform, FrameTransforms, Quaternion, SceneUpdate, Vector3};
use foxglove::websocket::Capability;
use foxglove::{Channel, Context, McapWriter, McapWriterHandle, WebSocketServer};
use pacc_protocol::messages::report::{GroundTruth, PayloadTruth, Telemetry};
use pacc_protocol::messages::scene::{BodyPoses, SceneModel};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::Path;
use std::sync::Arc;

/// The 3D channels: transforms, the bodies' geoms.
pub const TF_TOPIC: &str = "/tf";
/// The bodies' geoms, in their bodies' frames.
pub const SCENE_TOPIC: &str = "/scene";
/// The payload's and the human's ground truth.
pub const PAYLOAD_TOPIC: &str = "/payload";
/// Each robot's markers are drawn at most this often (simulated seconds apart).
const MARKERS_EVERY_S: f64 = 0.02;

/// A robot's topic: `/robot/<id>/<what>`.
pub fn robot_topic(id: u16, what: &str) -> String {
    format!("/robot/{id}/{what}")
}

/// Per robot, its channels.
struct RobotChannels {
    telemetry: Channel<Telemetry>,
    truth: Channel<GroundTruth>,
    markers: Channel<SceneUpdate>,
    /// Simulated time of its last markers.
    markers_at_s: f64,
}

/// The Foxglove log of one run: its own context (runs side by side in a campaign do not mix),
/// the MCAP file and the live server as its sinks.
pub struct View {
    ctx: Arc<Context>,
    mcap: Option<McapWriterHandle<BufWriter<File>>>,
    live: Option<foxglove::WebSocketServerHandle>,
    /// The Teleop panel's bridge and where its commands go (with `--foxglove-teleop`).
    teleop: Option<(Arc<TeleopBridge>, OperatorOut)>,
    tf: Channel<FrameTransforms>,
    scene: Channel<SceneUpdate>,
    payload: Channel<PayloadTruth>,
    robots: BTreeMap<u16, RobotChannels>,
    model: Option<SceneModel>,
    poses: Option<BodyPoses>,
}

/// Nanoseconds of simulated time.
fn ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

impl View {
    /// A view logging to `mcap` (if given) and serving live on loopback `live_port` (if given);
    /// with `teleop` (and a live server), clients may publish JSON and their Twists go to it.
    pub fn new(
        mcap: Option<&Path>,
        live_port: Option<u16>,
        teleop: Option<OperatorOut>,
    ) -> Result<Self> {
        let ctx = Context::new();
        let mcap = match mcap {
            // A run into a folder used before replaces its recording.
            Some(p) => Some(
                McapWriter::new()
                    .context(&ctx)
                    .create(BufWriter::new(
                        File::create(p).with_context(|| format!("creating {}", p.display()))?,
                    ))
                    .with_context(|| format!("starting {}", p.display()))?,
            ),
            None => None,
        };
        let teleop = match (live_port, teleop) {
            (Some(_), Some(out)) => Some((Arc::new(TeleopBridge::new(&out)), out)),
            _ => None,
        };
        let live = match live_port {
            Some(port) => {
                let mut server = WebSocketServer::new()
                    .name("pacc")
                    .bind("127.0.0.1", port)
                    .context(&ctx);
                if let Some((bridge, _)) = &teleop {
                    server = server
                        .capabilities([Capability::ClientPublish])
                        .supported_encodings(["json"])
                        .listener(bridge.clone());
                }
                Some(
                    server
                        .start_blocking()
                        .with_context(|| format!("Foxglove WebSocket server on port {port}"))?,
                )
            }
            None => None,
        };
        Ok(Self {
            tf: ctx.channel_builder(TF_TOPIC).build(),
            scene: ctx.channel_builder(SCENE_TOPIC).build(),
            payload: ctx.channel_builder(PAYLOAD_TOPIC).build(),
            ctx,
            mcap,
            live,
            teleop,
            robots: BTreeMap::new(),
            model: None,
            poses: None,
        })
    }

    /// The live server's port (None without one).
    pub fn live_port(&self) -> Option<u16> {
        self.live.as_ref().map(|h| h.port())
    }

    fn robot(&mut self, id: u16) -> &mut RobotChannels {
        let ctx = &self.ctx;
        self.robots.entry(id).or_insert_with(|| RobotChannels {
            telemetry: ctx.channel_builder(robot_topic(id, "telemetry")).build(),
            truth: ctx.channel_builder(robot_topic(id, "ground_truth")).build(),
            markers: ctx.channel_builder(robot_topic(id, "markers")).build(),
            markers_at_s: f64::NEG_INFINITY,
        })
    }

    /// Logs a robot's telemetry, and its markers (arm force, ZMP, support polygon) now and then.
    pub fn telemetry(&mut self, t: &Telemetry) {
        let hook = match (&self.model, &self.poses) {
            (Some(m), Some(p)) => hook_position(m, p, t.robot),
            _ => None,
        };
        let r = self.robot(t.robot.0);
        r.telemetry.log_with_time(t, ns(t.sim_time_s));
        // A hair under the period: telemetry exactly that far apart is not skipped by rounding.
        if t.sim_time_s >= r.markers_at_s + MARKERS_EVERY_S - 1e-9 {
            r.markers_at_s = t.sim_time_s;
            r.markers
                .log_with_time(&robot_markers(t, hook), ns(t.sim_time_s));
        }
    }

    /// Logs a robot's ground truth.
    pub fn ground_truth(&mut self, g: &GroundTruth) {
        self.robot(g.robot.0)
            .truth
            .log_with_time(g, ns(g.sim_time_s));
    }

    /// Logs the payload's ground truth.
    pub fn payload(&mut self, p: &PayloadTruth) {
        self.payload.log_with_time(p, ns(p.sim_time_s));
    }

    /// Logs the scene's geoms (again: a viewer seeking or joining late finds them).
    pub fn scene_model(&mut self, m: SceneModel) {
        let t = self.poses.as_ref().map_or(0.0, |p| p.sim_time_s);
        let update = SceneUpdate {
            deletions: Vec::new(),
            entities: body_entities(&m),
        };
        self.scene.log_with_time(&update, ns(t));
        self.model = Some(m);
    }

    /// Logs every body's transform (needs the scene's body names: before the first model,
    /// the poses are only kept).
    pub fn body_poses(&mut self, p: BodyPoses) {
        if let Some(m) = &self.model {
            let transforms = m
                .bodies
                .iter()
                .zip(&p.poses)
                .skip(1)
                .map(|(name, q)| FrameTransform {
                    timestamp: None,
                    parent_frame_id: m.bodies[0].clone(),
                    child_frame_id: name.clone(),
                    translation: Some(Vector3 {
                        x: f64::from(q[0]),
                        y: f64::from(q[1]),
                        z: f64::from(q[2]),
                    }),
                    rotation: Some(Quaternion {
                        w: f64::from(q[3]),
                        x: f64::from(q[4]),
                        y: f64::from(q[5]),
                        z: f64::from(q[6]),
                    }),
                })
                .collect();
            self.tf
                .log_with_time(&FrameTransforms { transforms }, ns(p.sim_time_s));
        }
        self.poses = Some(p);
    }

    /// Ends the MCAP file's current chunk and writes it out (what a killed recorder would lose).
    pub fn flush(&mut self) -> Result<()> {
        if let Some(m) = &self.mcap {
            m.flush().context("flushing run.mcap")?;
        }
        Ok(())
    }

    /// Closes the MCAP file (its summary and index) and stops the live server (and the
    /// Teleop panel's bridge, whose counts it logs).
    pub fn finish(&mut self) -> Result<()> {
        if let Some(live) = self.live.take() {
            let _ = live.stop();
        }
        if let Some((bridge, out)) = self.teleop.take() {
            drop(out);
            let c = bridge.counts();
            tracing::info!(
                forwarded = c.forwarded,
                other_channels = c.other_channels,
                malformed = c.malformed,
                dropped = c.dropped,
                "Foxglove teleop bridge stopped"
            );
        }
        if let Some(m) = self.mcap.take() {
            m.close().context("closing run.mcap")?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_run_into_a_used_folder_replaces_its_recording() {
        let dir = crate::test_support::temp_dir("view-reuse");
        let path = dir.join("run.mcap");
        for _ in 0..2 {
            let mut v =
                View::new(Some(&path), None, None).expect("a recording, also over an old one");
            v.finish().unwrap();
        }
        let bytes = std::fs::read(&path).unwrap();
        assert!(mcap::Summary::read(&bytes).unwrap().is_some());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
