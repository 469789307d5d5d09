//! `pacc inject`: sends malformed traffic on one robot's keys, the simulated human's cmd_vel, the
//! clock and the recorder's keys from an outside Zenoh session, to check that every receiver
//! counts and drops it (and never panics or stalls). Prints a JSON line with the number of
//! messages sent per key.
//!
//! Every data key a process subscribes to gets traffic: the sim-server's robot command and human
//! cmd_vel keys, the agent's sensors and cmd_vel keys, the clock (leader and recorder), and the
//! recorder's telemetry, ground-truth, payload-truth and report keys. The recorder stores
//! whatever decodes, so its keys get only envelope variants (none of which decodes), never a
//! decodable message with bad values that would end up in the recording.

use anyhow::Result;
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{
    AgentReport, GroundTruth, PayloadTruth, SimReport, Telemetry,
};
use pacc_protocol::messages::sim_to_agent::{Imu, SensorFrame, SimToAgent};
use pacc_protocol::scenario::StepMode;
use pacc_protocol::{encode, RobotId, WorldName, MAX_MESSAGE_BYTES};
use pacc_runtime::net::zenoh_error;
use pacc_runtime::net::ZenohArgs;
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
        leg_tau_nm: [0.0; 12],
        arm_q_rad: [0.0; 3],
        arm_dq_rad_s: [0.0; 3],
        imu: Imu {
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            gyro_rad_s: [0.0; 3],
            accel_m_s2: [0.0; 3],
        },
        foot_contact: [true; 4],
        foot_force_n: [0.0; 4],
        foot_force_b_n: [[0.0; 3]; 4],
    }
}

/// The malformed payloads for each key of `robot`, the human's cmd_vel, the clock and the
/// recorder's keys.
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
    let window_variants = || {
        let mut v = envelope_variants(&encode(&w));
        v.push(encode(&VelocityWindow {
            vx_m_s: f64::NAN,
            ..w
        }));
        v.push(encode(&VelocityWindow {
            yaw_rate_rad_s: f64::NEG_INFINITY,
            ..w
        }));
        v.push(encode(&VelocityWindow { until_tick: 0, ..w }));
        v
    };

    let clock = Clock {
        tick: 0,
        sim_time_s: 0.0,
        control_dt_s: 0.002,
        step_mode: StepMode::Lockstep,
        state: RunState::Running,
        total_ticks: 1,
    };
    let clock_bad = envelope_variants(&encode(&clock));

    // Recorder keys: undecodable variants only (see the module doc).
    let telemetry = envelope_variants(&encode(&Telemetry {
        robot,
        tick: 0,
        sim_time_s: 0.0,
        controller: "stand".into(),
        cmd_vel: [0.0; 3],
        base_pos_m: [0.0, 0.0, 0.35],
        base_vel_m_s: [0.0; 3],
        zmp_margin_m: None,
        zmp_xy_m: None,
        arm_force_world_n: [0.0; 3],
        arm_moment_world_nm: [0.0; 3],
        arm_force_longitudinal_n: 0.0,
        arm_moment_sagittal_nm: 0.0,
        guidance_theta_psi_rad: [0.0; 2],
        mpc_status: String::new(),
        stance: [true; 4],
        foot_contact: [true; 4],
        late_feet: [false; 4],
        normal_force_n: None,
        mpc_zmp_slack_m: None,
        clipped_joints: 0,
        feet_m: [[0.0; 3]; 4],
        com_xy_m: [0.0; 2],
        yaw_rad: 0.0,
        foot_force_w_n: [[0.0; 3]; 4],
        swing_target_m: None,
        joint_q_rad: [[0.0; 3]; 4],
        joint_dq_rad_s: [[0.0; 3]; 4],
        joint_tau_nm: [[0.0; 3]; 4],
    }));
    let truth = envelope_variants(&encode(&GroundTruth {
        robot,
        tick: 0,
        sim_time_s: 0.0,
        base_pos_m: [0.0, 0.0, 0.35],
        base_rpy_rad: [0.0; 3],
        base_lin_vel_m_s: [0.0; 3],
        hook_force_world_n: None,
    }));
    let payload = envelope_variants(&encode(&PayloadTruth {
        tick: 0,
        sim_time_s: 0.0,
        pos_m: [0.0; 3],
        bottom_z_m: 0.0,
        clearance_m: 0.0,
        touching_ground: false,
        human: None,
    }));
    let agent_report = envelope_variants(&encode(&AgentReport {
        robot,
        ticks_answered: 0,
        bad_messages: 0,
        cmd_vel_timeouts: 0,
        stale_sensor_events: 0,
        reinits: 0,
        mpc_solve_ms_median: None,
        mpc_solve_ms_p99: None,
        mpc_failures: 0,
        mpc_solver_fallbacks: 0,
        mpc_solves: 0,
        stand_fallback_ticks: 0,
        clipped_joint_ticks: 0,
        zmp_margin_min_m: None,
        zmp_margin_p5_m: None,
        zmp_inside_fraction: None,
        plan_wait_ticks: 0,
        plan_wait_ms_total: 0.0,
        plan_wait_ms_max: None,
    }));
    let sim_report = envelope_variants(&encode(&SimReport {
        scenario: "injected".into(),
        completed: true,
        stop_reason: None,
        sim_time_s: 0.0,
        wall_time_s: 0.0,
        step_mode: StepMode::Lockstep,
        ticks: 0,
        physics_steps: 0,
        bad_messages_unattributed: 0,
        robots: Vec::new(),
        payload: None,
        circuit_completed: None,
    }));
    vec![
        (keys.robot(robot, RobotChannel::Command), command),
        (keys.robot(robot, RobotChannel::Sensors), sensors),
        (keys.robot(robot, RobotChannel::CmdVel), window_variants()),
        (keys.human_cmd_vel(), window_variants()),
        (keys.clock(), clock_bad),
        (keys.robot(robot, RobotChannel::Telemetry), telemetry),
        (keys.robot(robot, RobotChannel::Report), agent_report),
        (keys.ground_truth(robot), truth),
        (keys.payload_truth(), payload),
        (keys.sim_report(), sim_report),
    ]
}

/// Sends the traffic; returns the count per key.
pub fn run(args: &InjectArgs) -> Result<BTreeMap<String, u64>> {
    let keys = Keys::new(WorldName::new(args.world.clone())?);
    let robot = RobotId(args.robot);
    let session = args.zenoh.open()?;
    // Seeing the tokens means the direct peer links to the sim-server and the agent are up.
    let deadline = Instant::now() + Duration::from_secs_f64(args.wait_s);
    for key in [
        keys.alive_sim(),
        keys.alive_agent(robot),
        keys.alive_leader(),
    ] {
        loop {
            let replies = session.liveliness().get(&key).wait().map_err(zenoh_error)?;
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
                    .map_err(zenoh_error)?;
                *sent.entry(key.clone()).or_insert(0) += 1;
            }
        }
    }
    std::thread::sleep(Duration::from_millis(500));
    let _ = session.close().wait();
    Ok(sent)
}
