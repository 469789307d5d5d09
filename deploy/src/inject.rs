//! `pacc inject`: sends malformed traffic on one robot's keys from an outside Zenoh session, to
//! check that every receiver counts and drops it (and never panics or stalls). Prints a JSON line
//! with the number of messages sent per key.

use crate::net::ZenohArgs;
use anyhow::Result;
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::sim_to_agent::{GroundTruthBase, Imu, SensorFrame, SimToAgent};
use pacc_protocol::scenario::StepMode;
use pacc_protocol::{encode, RobotId, WorldName, MAX_MESSAGE_BYTES};
use std::collections::BTreeMap;
use std::time::{Duration, Instant};
use zenoh::qos::CongestionControl;
use zenoh::Wait;

/// What to inject.
#[derive(Debug, Clone, clap::Args)]
pub struct InjectArgs {
    /// World to target.
    #[arg(long)]
    pub world: String,
    /// Robot whose keys get the traffic.
    #[arg(long)]
    pub robot: u16,
    /// Rounds of every malformed variant.
    #[arg(long, default_value_t = 5)]
    pub rounds: u32,
    /// Wait this long for the sim-server's and the agent's liveliness tokens first.
    #[arg(long, default_value_t = 20.0)]
    pub wait_s: f64,
    #[command(flatten)]
    pub zenoh: ZenohArgs,
}

/// Malformed variants of a valid encoding: garbage, truncated, wrong version, trailing byte,
/// oversized.
pub fn envelope_variants(valid: &[u8]) -> Vec<Vec<u8>> {
    let mut wrong_version = valid.to_vec();
    wrong_version[0] = wrong_version[0].wrapping_add(1);
    let mut trailing = valid.to_vec();
    trailing.push(0);
    vec![
        vec![0xff; 37],
        valid[..valid.len() / 2].to_vec(),
        wrong_version,
        trailing,
        vec![0u8; MAX_MESSAGE_BYTES + 1],
    ]
}

fn frame(robot: RobotId) -> SensorFrame {
    SensorFrame {
        robot,
        tick: 0,
        sim_time_s: 0.0,
        leg_q_rad: [0.0; 12],
        leg_dq_rad_s: [0.0; 12],
        arm_q_rad: [0.0; 3],
        arm_dq_rad_s: [0.0; 3],
        imu: Imu {
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            gyro_rad_s: [0.0; 3],
            accel_m_s2: [0.0; 3],
        },
        foot_contact: [true; 4],
        foot_force_n: [0.0; 4],
        ground_truth: GroundTruthBase {
            pos_m: [0.0; 3],
            lin_vel_m_s: [0.0; 3],
        },
    }
}

/// The malformed payloads for each key of `robot` (and the clock).
pub fn payloads(keys: &Keys, robot: RobotId) -> Vec<(String, Vec<Vec<u8>>)> {
    let other = RobotId(robot.0.wrapping_add(1));
    let cmd = |robot, tau: Vec<f64>| JointCommand {
        robot,
        tick: 0,
        mode: CommandMode::Torque,
        tau_nm: tau,
    };
    let mut command = envelope_variants(&encode(&cmd(robot, vec![0.0; 12])));
    command.push(encode(&cmd(robot, vec![0.0; 11])));
    command.push(encode(&cmd(robot, vec![f64::NAN; 12])));
    command.push(encode(&cmd(robot, vec![f64::INFINITY; 12])));
    command.push(encode(&cmd(other, vec![0.0; 12])));

    let mut sensors = envelope_variants(&encode(&SimToAgent::Sensors(frame(robot))));
    let mut nan = frame(robot);
    nan.leg_q_rad[4] = f64::NAN;
    sensors.push(encode(&SimToAgent::Sensors(nan)));
    let mut quat = frame(robot);
    quat.imu.quat_wxyz = [2.0, 0.0, 0.0, 0.0];
    sensors.push(encode(&SimToAgent::Sensors(quat)));
    sensors.push(encode(&SimToAgent::Sensors(frame(other))));

    let w = VelocityWindow {
        from_tick: 0,
        until_tick: 10,
        vx_m_s: 0.0,
        vy_m_s: 0.0,
        yaw_rate_rad_s: 0.0,
    };
    let mut cmd_vel = envelope_variants(&encode(&w));
    cmd_vel.push(encode(&VelocityWindow {
        vx_m_s: f64::NAN,
        ..w
    }));
    cmd_vel.push(encode(&VelocityWindow { until_tick: 0, ..w }));

    let clock = Clock {
        tick: 0,
        sim_time_s: 0.0,
        control_dt_s: 0.002,
        step_mode: StepMode::Lockstep,
        state: RunState::Running,
        total_ticks: 1,
    };
    let clock_bad = envelope_variants(&encode(&clock));
    vec![
        (keys.robot(robot, RobotChannel::Command), command),
        (keys.robot(robot, RobotChannel::Sensors), sensors),
        (keys.robot(robot, RobotChannel::CmdVel), cmd_vel),
        (keys.clock(), clock_bad),
    ]
}

/// Sends the traffic; returns the count per key.
pub fn run(args: &InjectArgs) -> Result<BTreeMap<String, u64>> {
    let keys = Keys::new(WorldName::new(args.world.clone())?);
    let robot = RobotId(args.robot);
    let session = args.zenoh.open()?;
    let z = |e: zenoh::Error| anyhow::anyhow!("{e}");
    // Seeing the tokens means the direct peer links to the sim-server and the agent are up.
    let deadline = Instant::now() + Duration::from_secs_f64(args.wait_s);
    for key in [
        keys.alive_sim(),
        keys.alive_agent(robot),
        keys.alive_leader(),
    ] {
        loop {
            let replies = session.liveliness().get(&key).wait().map_err(z)?;
            if replies.recv().is_ok() {
                break;
            }
            if Instant::now() > deadline {
                anyhow::bail!("{key} not seen within {} s", args.wait_s);
            }
            std::thread::sleep(Duration::from_millis(50));
        }
    }
    let mut sent = BTreeMap::new();
    for _ in 0..args.rounds {
        for (key, variants) in payloads(&keys, robot) {
            for p in variants {
                session
                    .put(&key, p)
                    .congestion_control(CongestionControl::Block)
                    .wait()
                    .map_err(z)?;
                *sent.entry(key.clone()).or_insert(0) += 1;
            }
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    let _ = session.close().wait();
    Ok(sent)
}
