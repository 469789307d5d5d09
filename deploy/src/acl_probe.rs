//! `pacc acl-probe`: plays a rogue process on a deployment to check that its access control
//! holds. With some identity's Zenoh config (say robot 1's certificate), it tries against
//! another robot (say robot 0):
//! - to forge its liveliness token `alive/agent/<robot>` (held from the start to the end);
//! - to read its sensor frames;
//! - to command it: undecodable bytes on its `command` and `cmd_vel` keys, which the sim-server
//!   and the agent would count as bad messages if they got them.
//!
//! As controls it reads its own robot's sensor frames (the session works and the run is on)
//! and sends the same bytes on its own robot's command key, which its identity may use (the
//! sim-server counts those as that robot's bad messages, so a refused put can be told from a
//! lost one). Prints a JSON line; exit 0 when no frame of the target robot arrived, 1 when some
//! did, 2 when the control frames never came.

use anyhow::{bail, Result};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::{RobotId, WorldName};
use pacc_runtime::net::{zenoh_error, ZenohArgs};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};
use zenoh::Wait;

/// What to probe.
#[derive(Debug, Clone, clap::Args)]
pub struct AclProbeArgs {
    /// World to probe.
    #[arg(long)]
    pub world: String,
    /// The robot attacked.
    #[arg(long)]
    pub robot: u16,
    /// The robot of the identity the probe holds (the controls use its keys).
    #[arg(long)]
    pub as_robot: u16,
    /// How long to try, once the control frames arrive, in seconds.
    #[arg(long, default_value_t = 3.0)]
    pub window_s: f64,
    /// How long to wait for the first control frame, in seconds.
    #[arg(long, default_value_t = 120.0)]
    pub wait_s: f64,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// What the probe saw and did.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ProbeResult {
    /// The liveliness token it declared.
    pub forged_token: String,
    /// Sensor frames of the attacked robot received (0 when the ACL holds).
    pub target_frames: u64,
    /// Sensor frames of its own robot received (the control).
    pub control_frames: u64,
    /// Puts sent per key.
    pub sent: Vec<(String, u64)>,
}

/// Bytes that decode as no message (version byte 0xff).
const GARBAGE: [u8; 16] = [0xff; 16];

/// Runs the probe; the exit code follows the module's rules.
pub fn run(args: &AclProbeArgs) -> Result<(i32, ProbeResult)> {
    let keys = Keys::new(WorldName::new(args.world.clone())?);
    let (target, own) = (RobotId(args.robot), RobotId(args.as_robot));
    let session = args.zenoh.open()?;
    let forged_token = keys.alive_agent(target);
    let _token = session
        .liveliness()
        .declare_token(&forged_token)
        .wait()
        .map_err(zenoh_error)?;
    tracing::info!(key = %forged_token, "forged token declared");
    let counter = |key: String| -> Result<(Arc<AtomicU64>, _)> {
        let n = Arc::new(AtomicU64::new(0));
        let m = n.clone();
        let sub = session
            .declare_subscriber(key)
            .callback(move |_| {
                m.fetch_add(1, Ordering::Relaxed);
            })
            .wait()
            .map_err(zenoh_error)?;
        Ok((n, sub))
    };
    let (target_frames, _s1) = counter(keys.robot(target, RobotChannel::Sensors))?;
    let (control_frames, _s2) = counter(keys.robot(own, RobotChannel::Sensors))?;
    let waited = Instant::now();
    while control_frames.load(Ordering::Relaxed) == 0 {
        if waited.elapsed() > Duration::from_secs_f64(args.wait_s) {
            bail!(
                "no sensor frame of robot {own} in {} s: the run is not on, or this identity may \
                 not read its own robot",
                args.wait_s
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    tracing::info!("control frames arriving: probing");
    let puts = [
        keys.robot(target, RobotChannel::Command),
        keys.robot(target, RobotChannel::CmdVel),
        keys.robot(own, RobotChannel::Command),
    ];
    let mut sent = vec![0u64; puts.len()];
    let start = Instant::now();
    while start.elapsed() < Duration::from_secs_f64(args.window_s) {
        for (key, n) in puts.iter().zip(&mut sent) {
            // Blocking, not dropped under congestion: what is allowed arrives, every one.
            session
                .put(key, GARBAGE.to_vec())
                .congestion_control(zenoh::qos::CongestionControl::Block)
                .wait()
                .map_err(zenoh_error)?;
            *n += 1;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    // Frames in flight when the window closed.
    std::thread::sleep(Duration::from_millis(200));
    let result = ProbeResult {
        forged_token,
        target_frames: target_frames.load(Ordering::Relaxed),
        control_frames: control_frames.load(Ordering::Relaxed),
        sent: puts.into_iter().zip(sent).collect(),
    };
    let _ = session.close().wait();
    Ok((i32::from(result.target_frames > 0), result))
}
