//! What this file proves about the wire contract of `pacc-protocol`:
//!
//! 1. **Round trips.** Every message type that travels on a key (`SimToAgent::Sensors` with a
//!    fully filled `SensorFrame`, `SimToAgent::Shutdown`, `JointCommand`, `VelocityWindow`,
//!    `OperatorCommand`,
//!    `Clock`, `Telemetry`, `AgentReport`, `GroundTruth`, `PayloadTruth`, `SimReport`) decodes to
//!    exactly the value that was encoded, including extreme values (`u64::MAX`, robot 65535, −0.0,
//!    subnormals) and NaN bit patterns.
//! 2. **The layout is the documented one.** Golden byte strings pin the envelope (`u16` version,
//!    little endian) and postcard's encoding (varints, 8-byte little-endian `f64`, one-byte bools,
//!    length-prefixed `Vec`/`String`, enum variant index, `Option` tag, fixed-size arrays with no
//!    length) that `protocol/README.md` describes for writers of decoders in other languages.
//! 3. **Bad input is refused, never a panic.** For every message type: each strict prefix of a
//!    valid encoding is `MissingHeader` (0 or 1 bytes) or `Truncated`; a wrong version header is
//!    `WrongVersion` with the version read little endian; one trailing byte is `TrailingBytes(1)`;
//!    anything over `MAX_MESSAGE_BYTES` is `Oversized` (while a message of exactly that size is
//!    accepted).
//! 4. **Fuzzing (deterministic).** With a self-written xorshift PRNG and fixed seeds, 20,000
//!    random byte strings per message type, random single-byte mutations and random byte
//!    insertions and deletions of every valid encoding never make `decode` panic; anything with
//!    a wrong header is `WrongVersion`, anything that decodes passes through the type's
//!    `validate()` (where it has one) without a panic and re-encodes to a canonical form that
//!    decodes to itself. The types are every one a process decodes (`decode::<T>` in the
//!    sim-server, the agent, the leader and the launcher's recorder).
//! 5. **`validate()`** refuses what decoding cannot: a `JointCommand` in torque mode without
//!    exactly 12 finite torques (damping mode needs none), a `SensorFrame` with a non-finite
//!    number in any of its 51 `f64` slots or a non-unit quaternion, a `VelocityWindow` that is
//!    empty or carries a non-finite velocity; such messages still decode, so the receiver must
//!    call `validate()`.

use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::{OperatorCommand, VelocityWindow};
use pacc_protocol::messages::report::{
    AgentReport, FallPoint, GroundTruth, PayloadStats, PayloadTruth, RobotStats, SimReport,
    Telemetry,
};
use pacc_protocol::messages::scene::{BodyPoses, GeomShape, SceneGeom, SceneHook, SceneModel};
use pacc_protocol::messages::sim_to_agent::{Imu, SensorFrame, SimToAgent};
use pacc_protocol::scenario::{Role, StepMode};
use pacc_protocol::{decode, encode, DecodeError, RobotId, MAX_MESSAGE_BYTES, PROTOCOL_VERSION};
use serde::{de::DeserializeOwned, Serialize};
use std::fmt::Debug;
use std::panic::{catch_unwind, AssertUnwindSafe};

// ---------------------------------------------------------------------------------------------
// Sample messages
// ---------------------------------------------------------------------------------------------

/// A sensor frame where every field holds a distinct, non-default value (robot id and tick
/// need multi-byte varints, contacts mix true and false).
fn full_frame() -> SensorFrame {
    let leg_q = std::array::from_fn(|i| 0.1 + i as f64 * 0.01);
    let leg_dq = std::array::from_fn(|i| -1.5 + i as f64 * 0.25);
    // A unit quaternion with every component non-zero.
    let h = 0.5_f64;
    SensorFrame {
        robot: RobotId(300),
        tick: 1_234_567,
        sim_time_s: 2469.134,
        leg_q_rad: leg_q,
        leg_dq_rad_s: leg_dq,
        leg_tau_nm: std::array::from_fn(|i| -7.0 + i as f64 * 1.25),
        arm_q_rad: [0.11, -0.22, 0.33],
        arm_dq_rad_s: [-0.04, 0.05, -0.06],
        imu: Imu {
            quat_wxyz: [h, -h, h, -h],
            gyro_rad_s: [0.01, -0.02, 0.03],
            accel_m_s2: [0.1, -0.2, 9.81],
        },
        foot_contact: [true, false, false, true],
        foot_force_n: [61.5, 0.0, 0.25, 58.75],
        foot_force_b_n: [
            [-3.5, 1.25, 61.5],
            [0.0, 0.0, 0.0],
            [0.125, -0.05, 0.25],
            [7.75, -2.5, 58.75],
        ],
    }
}

fn torque_command() -> JointCommand {
    JointCommand {
        robot: RobotId(2),
        tick: 4242,
        mode: CommandMode::Torque,
        tau_nm: (0..12).map(|i| -6.0 + i as f64 * 1.125).collect(),
    }
}

fn damp_command() -> JointCommand {
    JointCommand {
        robot: RobotId(65535),
        tick: u64::MAX,
        mode: CommandMode::Damp,
        tau_nm: vec![],
    }
}

fn velocity_window() -> VelocityWindow {
    VelocityWindow {
        from_tick: 100,
        until_tick: 150,
        vx_m_s: 0.2,
        vy_m_s: -0.05,
        yaw_rate_rad_s: 0.3,
    }
}

fn operator_command() -> OperatorCommand {
    OperatorCommand {
        vx_m_s: 0.3,
        vy_m_s: -0.05,
        yaw_rate_rad_s: 0.1,
    }
}

fn clock() -> Clock {
    Clock {
        tick: 777,
        sim_time_s: 1.554,
        control_dt_s: 0.002,
        step_mode: StepMode::RealTime,
        state: RunState::Finished,
        total_ticks: 5000,
    }
}

fn telemetry() -> Telemetry {
    Telemetry {
        robot: RobotId(1),
        tick: 990,
        sim_time_s: 1.98,
        controller: "stand — ü".into(),
        cmd_vel: [0.2, 0.0, -0.1],
        base_pos_m: [1.25, -0.5, 0.337],
        base_vel_m_s: [0.2, -0.01, 0.003],
        zmp_margin_m: Some(0.031),
        zmp_xy_m: Some([0.5, -0.01]),
        arm_force_world_n: [-12.0, 1.5, -34.0],
        arm_moment_world_nm: [0.1, 17.0, -0.2],
        arm_force_longitudinal_n: -12.0,
        arm_moment_sagittal_nm: 17.0,
        guidance_theta_psi_rad: [0.2, -0.05],
        mpc_status: "solved".into(),
        stance: [true, false, true, true],
        foot_contact: [true, false, false, true],
        late_feet: [false, false, true, false],
        normal_force_n: Some(281.5),
        mpc_zmp_slack_m: Some(0.093),
        clipped_joints: 3,
        feet_m: [
            [0.7, 0.13, 0.02],
            [0.72, -0.13, 0.09],
            [0.2, 0.13, 0.18],
            [0.21, -0.14, 0.02],
        ],
        com_xy_m: [0.45, 0.0],
        yaw_rad: 0.1,
        foot_force_w_n: [
            [-3.0, 1.5, 60.0],
            [0.0, 0.0, 0.0],
            [0.5, -0.25, 30.0],
            [6.0, -2.0, 59.0],
        ],
        swing_target_m: Some([
            [0.9, 0.14, -0.08],
            [0.72, -0.13, -0.1],
            [0.4, 0.13, 0.05],
            [0.21, -0.14, -0.1],
        ]),
        joint_q_rad: [
            [0.0, 0.67, -1.3],
            [-0.05, 0.8, -1.5],
            [0.1, 2.61, -2.78],
            [0.0, 0.67, -1.3],
        ],
        joint_dq_rad_s: [
            [0.0, 0.5, -1.0],
            [0.25, -13.3, 2.0],
            [0.0, 0.0, 0.0],
            [-0.5, 1.0, 0.125],
        ],
        joint_tau_nm: [
            [1.0, -8.5, 20.0],
            [0.0, 4.25, -3.0],
            [-2.0, -30.0, 44.4],
            [0.5, 0.0, 12.0],
        ],
    }
}

fn agent_report() -> AgentReport {
    AgentReport {
        robot: RobotId(129),
        ticks_answered: 5000,
        bad_messages: 3,
        cmd_vel_timeouts: 1,
        stale_sensor_events: 0,
        reinits: 0,
        mpc_solve_ms_median: Some(2.5),
        mpc_solve_ms_p99: Some(4.25),
        mpc_failures: 0,
        mpc_solver_fallbacks: 0,
        mpc_solves: 999,
        stand_fallback_ticks: 0,
        clipped_joint_ticks: 2346,
        zmp_margin_min_m: Some(-0.004),
        zmp_margin_p5_m: Some(0.01),
        zmp_inside_fraction: Some(0.999),
        plan_wait_ticks: 2,
        plan_wait_ms_total: 3.5,
        plan_wait_ms_max: Some(2.25),
    }
}

fn ground_truth() -> GroundTruth {
    GroundTruth {
        robot: RobotId(4),
        tick: 128,
        sim_time_s: 0.256,
        base_pos_m: [3.0, -1.0, 0.34],
        base_rpy_rad: [0.01, -0.02, 3.1],
        base_lin_vel_m_s: [0.19, 0.01, -0.002],
        hook_force_world_n: Some([-3.0, 0.5, -34.3]),
    }
}

fn robot_stats(id: u16, role: Role, fell: bool) -> RobotStats {
    RobotStats {
        robot: RobotId(id),
        role,
        fall: fell.then_some(FallPoint {
            time_s: 38.75,
            pos_m: [2.0, -0.1, 0.12],
        }),
        distance_m: 2.5 + id as f64,
        min_base_height_m: 0.30,
        mean_base_height_m: 0.335,
        max_abs_roll_rad: 0.05,
        max_abs_pitch_rad: 0.07,
        yaw_change_rad: -0.4,
        lateral_drift_m: 0.03,
        mean_vx_m_s: 0.19,
        missed_ticks: 2,
        bad_messages: 1,
        damped_ticks: 10,
        safe_stops: 0,
        round_trip_us_median: Some(412.5),
        round_trip_us_p99: Some(1890.0),
        final_qpos: (0..22).map(|i| i as f64 * 0.1).collect(),
    }
}

fn sim_report() -> SimReport {
    SimReport {
        scenario: "carry_bar".into(),
        completed: false,
        stop_reason: Some("robot 1 fell".into()),
        sim_time_s: 7.5,
        wall_time_s: 12.25,
        step_mode: StepMode::Lockstep,
        ticks: 3750,
        physics_steps: 7500,
        bad_messages_unattributed: 4,
        robots: vec![
            robot_stats(0, Role::Leader, false),
            robot_stats(1, Role::Follower, true),
        ],
        payload: Some(PayloadStats {
            kind: "rigid_bar".into(),
            min_height_m: 0.21,
            min_clearance_m: 0.2,
            touched_ground: false,
            touching_ticks: 0,
        }),
        circuit_completed: Some(false),
    }
}

fn sim_report_completed() -> SimReport {
    SimReport {
        completed: true,
        stop_reason: None,
        robots: vec![],
        ..sim_report()
    }
}

fn payload_truth() -> PayloadTruth {
    PayloadTruth {
        tick: 4200,
        sim_time_s: 8.4,
        pos_m: [1.0, -0.2, 0.21],
        bottom_z_m: 0.19,
        clearance_m: 0.18,
        touching_ground: false,
        human: Some([2.0, 0.0, 0.3, 0.1]),
    }
}

fn payload_truth_alone() -> PayloadTruth {
    PayloadTruth {
        touching_ground: true,
        human: None,
        ..payload_truth()
    }
}

fn shutdown() -> SimToAgent {
    SimToAgent::Shutdown {
        reason: "run finished".into(),
    }
}

// ---------------------------------------------------------------------------------------------
// One table of every message type, for the tests that treat them all alike
// ---------------------------------------------------------------------------------------------

/// Decodes `bytes` as `T` and, when that succeeds, returns the value's re-encoding.
/// The receiver-side check a process runs after decoding (nothing for types without one).
trait Received {
    fn received(&self) {}
}
impl Received for JointCommand {
    fn received(&self) {
        let _ = self.validate();
    }
}
impl Received for VelocityWindow {
    fn received(&self) {
        let _ = self.validate();
    }
}
impl Received for OperatorCommand {
    fn received(&self) {
        let _ = self.validate().map(|()| self.clamped());
    }
}
impl Received for SimToAgent {
    fn received(&self) {
        if let SimToAgent::Sensors(f) = self {
            let _ = f.validate();
        }
    }
}
impl Received for Clock {}
impl Received for Telemetry {}
impl Received for AgentReport {}
impl Received for GroundTruth {}
impl Received for PayloadTruth {}
impl Received for SimReport {}
impl Received for SceneModel {
    fn received(&self) {
        let _ = self.validate();
    }
}
impl Received for BodyPoses {
    fn received(&self) {
        let _ = self.validate();
    }
}

fn scene_model() -> SceneModel {
    SceneModel {
        bodies: vec!["world".into(), "r0_trunk".into()],
        geoms: vec![
            SceneGeom {
                body: 0,
                shape: GeomShape::Plane { half_m: 10.0 },
                pos_m: [0.0; 3],
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
                rgba: [0.5, 0.5, 0.5, 1.0],
            },
            SceneGeom {
                body: 1,
                shape: GeomShape::Capsule {
                    radius_m: 0.02,
                    half_length_m: 0.125,
                },
                pos_m: [0.0, 0.0, -0.125],
                quat_wxyz: [0.0, 1.0, 0.0, 0.0],
                rgba: [0.25, 0.25, 0.28, 1.0],
            },
        ],
        hooks: vec![SceneHook {
            robot: RobotId(0),
            body: 1,
            pos_m: [0.5, 0.0, 0.25],
        }],
    }
}

fn body_poses() -> BodyPoses {
    BodyPoses {
        tick: 500,
        sim_time_s: 1.0,
        poses: vec![
            [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0],
            [0.5, -0.25, 0.375, 1.0, 0.0, 0.0, 0.0],
        ],
    }
}

fn decode_reencode<T: Serialize + DeserializeOwned + Received>(
    bytes: &[u8],
) -> Result<Vec<u8>, DecodeError> {
    decode::<T>(bytes).map(|v| {
        v.received();
        encode(&v)
    })
}

/// One message type: its name, valid encodings, and a decoder into that type.
struct Kind {
    name: &'static str,
    valid: Vec<Vec<u8>>,
    decode: fn(&[u8]) -> Result<Vec<u8>, DecodeError>,
}

fn kinds() -> Vec<Kind> {
    fn kind<T: Serialize + DeserializeOwned + Received>(name: &'static str, samples: &[T]) -> Kind {
        Kind {
            name,
            valid: samples.iter().map(encode).collect(),
            decode: decode_reencode::<T>,
        }
    }
    vec![
        kind("SimToAgent::Sensors", &[SimToAgent::Sensors(full_frame())]),
        kind("SimToAgent::Shutdown", &[shutdown()]),
        kind("JointCommand", &[torque_command(), damp_command()]),
        kind("VelocityWindow", &[velocity_window()]),
        kind("OperatorCommand", &[operator_command()]),
        kind("Clock", &[clock()]),
        kind("Telemetry", &[telemetry()]),
        kind("AgentReport", &[agent_report()]),
        kind("GroundTruth", &[ground_truth()]),
        kind("PayloadTruth", &[payload_truth(), payload_truth_alone()]),
        kind("SimReport", &[sim_report(), sim_report_completed()]),
        kind("SceneModel", &[scene_model()]),
        kind("BodyPoses", &[body_poses()]),
    ]
}

fn hex(bytes: &[u8]) -> String {
    bytes
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect::<Vec<_>>()
        .join(" ")
}

/// Decodes without letting a panic escape unnoticed: a panic fails the test with the input.
fn decode_no_panic(kind: &Kind, bytes: &[u8], what: &str) -> Result<Vec<u8>, DecodeError> {
    match catch_unwind(AssertUnwindSafe(|| (kind.decode)(bytes))) {
        Ok(r) => r,
        Err(_) => panic!(
            "decoding {what} as {} panicked; input: {}",
            kind.name,
            hex(bytes)
        ),
    }
}

/// What every decode result must satisfy, whatever the input.
fn check_outcome(kind: &Kind, bytes: &[u8], result: &Result<Vec<u8>, DecodeError>, what: &str) {
    if bytes.len() > MAX_MESSAGE_BYTES {
        assert_eq!(
            result,
            &Err(DecodeError::Oversized(bytes.len())),
            "{what} as {}",
            kind.name
        );
        return;
    }
    if bytes.len() < 2 {
        assert_eq!(
            result,
            &Err(DecodeError::MissingHeader(bytes.len())),
            "{what} as {}",
            kind.name
        );
        return;
    }
    let got = u16::from_le_bytes([bytes[0], bytes[1]]);
    if got != PROTOCOL_VERSION {
        assert_eq!(
            result,
            &Err(DecodeError::WrongVersion { got }),
            "{what} as {}",
            kind.name
        );
        return;
    }
    match result {
        Ok(canonical) => {
            // Postcard accepts non-minimal varints, so the re-encoding may differ from the input,
            // but it must be a valid message that re-encodes to itself.
            assert!(
                canonical.len() <= bytes.len(),
                "{what} as {}: re-encoding grew",
                kind.name
            );
            let again = (kind.decode)(canonical);
            assert_eq!(
                again.as_ref(),
                Ok(canonical),
                "{what} as {}: unstable re-encoding",
                kind.name
            );
        }
        Err(DecodeError::TrailingBytes(n)) => {
            assert!(
                *n >= 1 && *n <= bytes.len() - 2,
                "{what} as {}: TrailingBytes({n})",
                kind.name
            )
        }
        Err(DecodeError::Truncated) | Err(DecodeError::Malformed(_)) => {}
        Err(e) => panic!(
            "{what} as {}: unexpected {e:?} for a well-headed payload",
            kind.name
        ),
    }
}

// ---------------------------------------------------------------------------------------------
// 1. Round trips
// ---------------------------------------------------------------------------------------------

fn round_trip<T: Serialize + DeserializeOwned + PartialEq + Debug>(msg: &T) {
    let bytes = encode(msg);
    assert_eq!(
        &bytes[..2],
        &PROTOCOL_VERSION.to_le_bytes(),
        "header of {msg:?}"
    );
    let back: T = decode(&bytes).unwrap_or_else(|e| panic!("{msg:?} does not decode: {e}"));
    assert_eq!(&back, msg);
    // Encoding is deterministic.
    assert_eq!(encode(&back), bytes);
}

#[test]
fn sensors_round_trip() {
    let msg = SimToAgent::Sensors(full_frame());
    round_trip(&msg);
    // The round trip is not vacuous: changing any one reading changes the bytes.
    let mut other = full_frame();
    other.foot_contact[1] = true;
    assert_ne!(encode(&SimToAgent::Sensors(other)), encode(&msg));
}

#[test]
fn shutdown_round_trips() {
    round_trip(&shutdown());
    round_trip(&SimToAgent::Shutdown {
        reason: String::new(),
    });
    round_trip(&SimToAgent::Shutdown {
        reason: "x".repeat(300),
    });
}

#[test]
fn joint_command_round_trips() {
    round_trip(&torque_command());
    round_trip(&damp_command());
    round_trip(&JointCommand {
        robot: RobotId(0),
        tick: 0,
        mode: CommandMode::Torque,
        tau_nm: vec![
            -0.0,
            f64::MIN_POSITIVE / 2.0,
            f64::MAX,
            f64::MIN,
            1e-300,
            -44.4,
            35.278,
            0.0,
            1.0,
            -1.0,
            2.0,
            -2.0,
        ],
    });
}

#[test]
fn velocity_window_round_trips() {
    round_trip(&velocity_window());
    round_trip(&VelocityWindow {
        from_tick: 0,
        until_tick: u64::MAX,
        vx_m_s: -0.0,
        vy_m_s: 0.0,
        yaw_rate_rad_s: -1.5,
    });
}

#[test]
fn operator_command_round_trips() {
    round_trip(&operator_command());
}

#[test]
fn clock_round_trips() {
    round_trip(&clock());
    for step_mode in [StepMode::Lockstep, StepMode::RealTime] {
        for state in [RunState::Waiting, RunState::Running, RunState::Finished] {
            round_trip(&Clock {
                step_mode,
                state,
                ..clock()
            });
        }
    }
}

#[test]
fn telemetry_round_trips() {
    round_trip(&telemetry());
    round_trip(&Telemetry {
        controller: String::new(),
        ..telemetry()
    });
}

#[test]
fn agent_report_round_trips() {
    round_trip(&agent_report());
    round_trip(&AgentReport {
        robot: RobotId(65535),
        ticks_answered: u64::MAX,
        bad_messages: 0,
        cmd_vel_timeouts: u64::MAX - 1,
        stale_sensor_events: 0,
        reinits: 0,
        mpc_solve_ms_median: None,
        mpc_solve_ms_p99: Some(f64::MAX),
        mpc_failures: u64::MAX,
        mpc_solver_fallbacks: 0,
        mpc_solves: 0,
        stand_fallback_ticks: 1,
        clipped_joint_ticks: u64::MAX,
        zmp_margin_min_m: None,
        zmp_margin_p5_m: None,
        zmp_inside_fraction: Some(0.0),
        plan_wait_ticks: u64::MAX,
        plan_wait_ms_total: 0.0,
        plan_wait_ms_max: None,
    });
}

#[test]
fn ground_truth_round_trips() {
    round_trip(&ground_truth());
}

#[test]
fn sim_report_round_trips() {
    round_trip(&sim_report());
    round_trip(&sim_report_completed());
}

#[test]
fn non_finite_values_survive_the_wire_bit_for_bit() {
    // Decoding does not police values (validate() does), so NaN payloads and infinities must
    // arrive unchanged for the receiver to see and refuse them.
    let weird = [
        f64::NAN,
        -f64::NAN,
        f64::from_bits(0x7ff0_0000_dead_beef),
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut frame = full_frame();
    frame.leg_q_rad[..5].copy_from_slice(&weird);
    let back: SimToAgent = decode(&encode(&SimToAgent::Sensors(frame.clone()))).unwrap();
    let SimToAgent::Sensors(back) = back else {
        panic!("decoded as the wrong variant")
    };
    for (a, b) in frame.leg_q_rad.iter().zip(&back.leg_q_rad) {
        assert_eq!(a.to_bits(), b.to_bits());
    }
    assert!(back.validate().is_err());
}

// ---------------------------------------------------------------------------------------------
// 2. The documented layout (golden bytes)
// ---------------------------------------------------------------------------------------------

#[test]
fn envelope_is_a_little_endian_u16_version() {
    assert_eq!(
        PROTOCOL_VERSION, 12,
        "a version bump must update protocol/README.md"
    );
    assert_eq!(
        MAX_MESSAGE_BYTES, 65536,
        "a new limit must update protocol/README.md"
    );
    assert_eq!(&encode(&agent_report())[..2], &[0x0c, 0x00]);
}

#[test]
fn joint_command_layout() {
    let damp = JointCommand {
        robot: RobotId(3),
        tick: 300,
        mode: CommandMode::Damp,
        tau_nm: vec![],
    };
    // version 9 = 09 00 | robot varint 3 | tick varint 300 = ac 02 | variant 1 (Damp) | length 0
    assert_eq!(encode(&damp), [0x0c, 0x00, 0x03, 0xac, 0x02, 0x01, 0x00]);

    let torque = JointCommand {
        robot: RobotId(200),
        tick: 0,
        mode: CommandMode::Torque,
        tau_nm: vec![1.0; 12],
    };
    let mut expected = vec![0x0c, 0x00, 0xc8, 0x01, 0x00, 0x00, 12];
    for _ in 0..12 {
        expected.extend_from_slice(&1.0f64.to_le_bytes()); // 00 00 00 00 00 00 f0 3f
    }
    assert_eq!(encode(&torque), expected);
}

#[test]
fn velocity_window_layout() {
    let w = VelocityWindow {
        from_tick: 127,
        until_tick: 128,
        vx_m_s: 0.5,
        vy_m_s: -2.0,
        yaw_rate_rad_s: 0.0,
    };
    let mut expected = vec![0x0c, 0x00, 0x7f, 0x80, 0x01];
    expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0xe0, 0x3f]);
    expected.extend_from_slice(&[0, 0, 0, 0, 0, 0, 0x00, 0xc0]);
    expected.extend_from_slice(&[0; 8]);
    assert_eq!(encode(&w), expected);
}

#[test]
fn sim_to_agent_layout() {
    // Enum: variant index varint, then the fields. String: varint length then UTF-8.
    let s = SimToAgent::Shutdown {
        reason: "ok".into(),
    };
    assert_eq!(encode(&s), [0x0c, 0x00, 0x01, 0x02, b'o', b'k']);

    // Sensors: variant 0, then the frame's fields in order; fixed-size arrays carry no length,
    // bools are one byte each.
    let f = full_frame();
    let bytes = encode(&SimToAgent::Sensors(f.clone()));
    let mut expected = vec![0x0c, 0x00, 0x00];
    expected.extend_from_slice(&[0xac, 0x02]); // robot 300
    expected.extend_from_slice(&[0x87, 0xad, 0x4b]); // tick 1_234_567
    let mut push = |v: &[f64]| {
        v.iter()
            .for_each(|x| expected.extend_from_slice(&x.to_le_bytes()))
    };
    push(&[f.sim_time_s]);
    push(&f.leg_q_rad);
    push(&f.leg_dq_rad_s);
    push(&f.leg_tau_nm);
    push(&f.arm_q_rad);
    push(&f.arm_dq_rad_s);
    push(&f.imu.quat_wxyz);
    push(&f.imu.gyro_rad_s);
    push(&f.imu.accel_m_s2);
    expected.extend_from_slice(&[1, 0, 0, 1]);
    let mut push = |v: &[f64]| {
        v.iter()
            .for_each(|x| expected.extend_from_slice(&x.to_le_bytes()))
    };
    push(&f.foot_force_n);
    push(f.foot_force_b_n.as_flattened());
    assert_eq!(bytes, expected);
}

#[test]
fn clock_and_report_layout() {
    let c = Clock {
        tick: 1,
        sim_time_s: 0.0,
        control_dt_s: 0.0,
        step_mode: StepMode::RealTime,
        state: RunState::Running,
        total_ticks: 2,
    };
    let mut expected = vec![0x0c, 0x00, 0x01];
    expected.extend_from_slice(&[0; 16]);
    expected.extend_from_slice(&[0x01, 0x01, 0x02]);
    assert_eq!(encode(&c), expected);

    // Option: 0 = None, 1 then the value = Some.
    let r = SimReport {
        scenario: "s".into(),
        completed: true,
        stop_reason: None,
        sim_time_s: 0.0,
        wall_time_s: 0.0,
        step_mode: StepMode::Lockstep,
        ticks: 0,
        physics_steps: 0,
        bad_messages_unattributed: 0,
        robots: vec![],
        payload: None,
        circuit_completed: None,
    };
    let mut expected = vec![0x0c, 0x00, 0x01, b's', 0x01, 0x00];
    expected.extend_from_slice(&[0; 16]);
    // step mode, ticks, physics steps, unattributed, robots length, payload None, circuit None
    expected.extend_from_slice(&[0x00, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00]);
    assert_eq!(encode(&r), expected);
    let some = encode(&SimReport {
        stop_reason: Some("f".into()),
        ..r
    });
    assert_eq!(&some[4..8], &[0x01, 0x01, 0x01, b'f']);
}

// ---------------------------------------------------------------------------------------------
// 3. Bad input
// ---------------------------------------------------------------------------------------------

#[test]
fn every_strict_prefix_is_refused() {
    for kind in kinds() {
        for valid in &kind.valid {
            for len in 0..valid.len() {
                let prefix = &valid[..len];
                let r = decode_no_panic(&kind, prefix, "a prefix");
                let expected = if len < 2 {
                    DecodeError::MissingHeader(len)
                } else {
                    DecodeError::Truncated
                };
                assert_eq!(
                    r,
                    Err(expected),
                    "{}: prefix of {len}/{} bytes",
                    kind.name,
                    valid.len()
                );
            }
            // The full encoding itself is accepted (so the loop above stops at the right place).
            assert_eq!(
                decode_no_panic(&kind, valid, "a valid message").as_ref(),
                Ok(valid)
            );
        }
    }
}

#[test]
fn wrong_version_is_refused() {
    let wrong = [0u16, 1, 2, 3, 4, 5, 6, 8, 9, 0x0a00, 0xffff];
    for kind in kinds() {
        for valid in &kind.valid {
            for v in wrong {
                let mut bytes = valid.clone();
                bytes[..2].copy_from_slice(&v.to_le_bytes());
                let r = decode_no_panic(&kind, &bytes, "a wrong version");
                assert_eq!(
                    r,
                    Err(DecodeError::WrongVersion { got: v }),
                    "{}",
                    kind.name
                );
            }
            // Big-endian 12 is version 3072, not 12.
            let mut bytes = valid.clone();
            bytes[..2].copy_from_slice(&PROTOCOL_VERSION.to_be_bytes());
            assert_eq!(
                decode_no_panic(&kind, &bytes, "a big-endian header"),
                Err(DecodeError::WrongVersion { got: 3072 })
            );
            // A wrong version alone, with no body, is still a wrong version.
            assert_eq!(
                decode_no_panic(&kind, &[4, 0], "a bare header"),
                Err(DecodeError::WrongVersion { got: 4 })
            );
        }
    }
}

#[test]
fn one_trailing_byte_is_refused() {
    for kind in kinds() {
        for valid in &kind.valid {
            for extra in [0x00u8, 0x01, 0xff] {
                let mut bytes = valid.clone();
                bytes.push(extra);
                let r = decode_no_panic(&kind, &bytes, "a trailing byte");
                assert_eq!(
                    r,
                    Err(DecodeError::TrailingBytes(1)),
                    "{} + {extra:#04x}",
                    kind.name
                );
            }
            let mut bytes = valid.clone();
            bytes.extend_from_slice(&[0; 5]);
            assert_eq!(
                decode_no_panic(&kind, &bytes, "trailing bytes"),
                Err(DecodeError::TrailingBytes(5))
            );
        }
    }
}

#[test]
fn oversized_payloads_are_refused_before_decoding() {
    for kind in kinds() {
        for valid in &kind.valid {
            // A valid message padded past the limit: the size check comes first.
            let mut bytes = valid.clone();
            bytes.resize(MAX_MESSAGE_BYTES + 1, 0);
            let r = decode_no_panic(&kind, &bytes, "an oversized payload");
            assert_eq!(
                r,
                Err(DecodeError::Oversized(MAX_MESSAGE_BYTES + 1)),
                "{}",
                kind.name
            );
            // Even with a wrong header.
            bytes[0] = 0xee;
            assert_eq!(
                decode_no_panic(&kind, &bytes, "an oversized payload"),
                Err(DecodeError::Oversized(MAX_MESSAGE_BYTES + 1))
            );
            // Exactly at the limit it is decoded (and here refused for its trailing bytes).
            let mut bytes = valid.clone();
            bytes.resize(MAX_MESSAGE_BYTES, 0);
            assert_eq!(
                decode_no_panic(&kind, &bytes, "a payload at the limit"),
                Err(DecodeError::TrailingBytes(MAX_MESSAGE_BYTES - valid.len()))
            );
        }
    }
    let huge = vec![0u8; 10 * MAX_MESSAGE_BYTES];
    assert_eq!(
        decode::<AgentReport>(&huge),
        Err(DecodeError::Oversized(huge.len()))
    );
}

#[test]
fn a_message_of_exactly_the_limit_is_accepted() {
    // Find the Shutdown reason length that makes the whole message exactly MAX_MESSAGE_BYTES.
    let msg_of = |n: usize| SimToAgent::Shutdown {
        reason: "r".repeat(n),
    };
    let n = (0..MAX_MESSAGE_BYTES)
        .rev()
        .find(|&n| encode(&msg_of(n)).len() == MAX_MESSAGE_BYTES)
        .expect("some reason length hits the limit exactly");
    let msg = msg_of(n);
    assert_eq!(decode::<SimToAgent>(&encode(&msg)), Ok(msg));
    let over = msg_of(n + 1);
    assert_eq!(
        decode::<SimToAgent>(&encode(&over)),
        Err(DecodeError::Oversized(MAX_MESSAGE_BYTES + 1))
    );
}

#[test]
fn empty_and_one_byte_payloads_have_no_header() {
    for kind in kinds() {
        assert_eq!(
            decode_no_panic(&kind, &[], "empty"),
            Err(DecodeError::MissingHeader(0)),
            "{}",
            kind.name
        );
        for b in [0x00, 0x01, 0xff] {
            assert_eq!(
                decode_no_panic(&kind, &[b], "one byte"),
                Err(DecodeError::MissingHeader(1)),
                "{}",
                kind.name
            );
        }
    }
}

#[test]
fn a_message_decoded_as_another_type_is_refused() {
    // A body for one type fed to another decoder must not come out as a valid message of the
    // wrong type when the layouts are incompatible; here: a Shutdown read as a SensorFrame
    // (too short), a JointCommand with an out-of-range mode, a bad bool and a bad Option tag.
    assert!(matches!(
        decode::<SimToAgent>(&encode(&agent_report())),
        Err(DecodeError::Malformed(_))
    ));
    let mut cmd = encode(&damp_command());
    let mode_at = 2 + 3 + 10; // header, robot 65535 (3 bytes), tick u64::MAX (10 bytes)
    assert_eq!(cmd[mode_at], 1);
    cmd[mode_at] = 2;
    assert!(matches!(
        decode::<JointCommand>(&cmd),
        Err(DecodeError::Malformed(_))
    ));

    let mut frame = encode(&SimToAgent::Sensors(full_frame()));
    let contact_at = 2 + 1 + 2 + 3 + 8 * (1 + 12 + 12 + 12 + 3 + 3 + 4 + 3 + 3);
    assert_eq!(&frame[contact_at..contact_at + 4], &[1, 0, 0, 1]);
    frame[contact_at + 1] = 2;
    assert!(matches!(
        decode::<SimToAgent>(&frame),
        Err(DecodeError::Malformed(_))
    ));

    let mut report = encode(&sim_report());
    let option_at = 2 + 1 + "carry_bar".len() + 1;
    assert_eq!(report[option_at], 1);
    report[option_at] = 7;
    assert!(matches!(
        decode::<SimReport>(&report),
        Err(DecodeError::Malformed(_))
    ));

    // Invalid UTF-8 in a string.
    let mut t = encode(&SimToAgent::Shutdown {
        reason: "ab".into(),
    });
    t[4] = 0xff;
    assert!(matches!(
        decode::<SimToAgent>(&t),
        Err(DecodeError::Malformed(_))
    ));
}

#[test]
fn huge_declared_lengths_do_not_allocate_or_panic() {
    // A Vec<f64> or String that claims u64::MAX / usize::MAX elements is refused quickly.
    let mut cmd = vec![0x0c, 0x00, 0x00, 0x00, 0x00];
    cmd.extend_from_slice(&[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x01]);
    cmd.extend_from_slice(&[0; 16]);
    assert!(decode::<JointCommand>(&cmd).is_err());
    let mut s = vec![0x0c, 0x00, 0x01];
    s.extend_from_slice(&[0xff, 0xff, 0xff, 0xff, 0x0f]);
    s.extend_from_slice(b"abc");
    assert_eq!(decode::<SimToAgent>(&s), Err(DecodeError::Truncated));
}

// ---------------------------------------------------------------------------------------------
// 4. Deterministic fuzzing
// ---------------------------------------------------------------------------------------------

/// xorshift64* (Vigna): small, deterministic, good enough to spread bytes.
struct XorShift(u64);

impl XorShift {
    fn new(seed: u64) -> Self {
        Self(seed.max(1))
    }
    fn next_u64(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next_u64() % n as u64) as usize
    }
    fn byte(&mut self) -> u8 {
        (self.next_u64() >> 56) as u8
    }
}

#[test]
fn xorshift_is_deterministic_and_spreads() {
    let mut a = XorShift::new(7);
    let mut b = XorShift::new(7);
    let xs: Vec<u64> = (0..1000).map(|_| a.next_u64()).collect();
    assert!(xs.iter().all(|&x| x == b.next_u64()));
    let mut seen = [false; 256];
    let mut r = XorShift::new(1);
    (0..10_000).for_each(|_| seen[r.byte() as usize] = true);
    assert!(seen.iter().all(|&s| s), "the PRNG misses some byte values");
}

#[test]
fn random_bytes_never_panic() {
    const CASES: usize = 20_000;
    for (k, kind) in kinds().iter().enumerate() {
        let mut rng = XorShift::new(0x9e37_79b9_7f4a_7c15 ^ k as u64);
        let mut headed = 0;
        for i in 0..CASES {
            let len = rng.below(600);
            let mut bytes: Vec<u8> = (0..len).map(|_| rng.byte()).collect();
            // Most inputs get the right header, so that the body decoder is exercised.
            if len >= 2 && rng.below(4) != 0 {
                bytes[..2].copy_from_slice(&PROTOCOL_VERSION.to_le_bytes());
            }
            // Some inputs are a valid message's prefix followed by noise.
            if rng.below(8) == 0 {
                let valid = &kind.valid[rng.below(kind.valid.len())];
                let keep = rng.below(valid.len() + 1).min(bytes.len());
                bytes[..keep].copy_from_slice(&valid[..keep]);
            }
            let what = format!("random input #{i}");
            let r = decode_no_panic(kind, &bytes, &what);
            check_outcome(kind, &bytes, &r, &what);
            headed += usize::from(bytes.len() >= 2 && bytes[..2] == PROTOCOL_VERSION.to_le_bytes());
        }
        assert!(
            headed > CASES / 2,
            "{}: only {headed} inputs reached the body decoder",
            kind.name
        );
    }
}

#[test]
fn single_byte_mutations_never_panic() {
    const MUTATIONS: usize = 4_000;
    for (k, kind) in kinds().iter().enumerate() {
        let mut rng = XorShift::new(0x51f1_5eed ^ ((k as u64) << 32));
        for valid in &kind.valid {
            // Every position once with a random new value, then random positions.
            let positions: Vec<usize> = (0..valid.len())
                .chain((0..MUTATIONS).map(|_| rng.below(valid.len())))
                .collect();
            for (i, at) in positions.into_iter().enumerate() {
                let mut bytes = valid.clone();
                let new = loop {
                    let b = rng.byte();
                    if b != valid[at] {
                        break b;
                    }
                };
                bytes[at] = new;
                let what = format!(
                    "mutation #{i} (byte {at}: {:#04x} -> {new:#04x})",
                    valid[at]
                );
                let r = decode_no_panic(kind, &bytes, &what);
                check_outcome(kind, &bytes, &r, &what);
                if at < 2 {
                    assert!(
                        matches!(r, Err(DecodeError::WrongVersion { .. })),
                        "{what}: {r:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn byte_insertions_and_deletions_never_panic() {
    const EDITS: usize = 2_000;
    for (k, kind) in kinds().iter().enumerate() {
        let mut rng = XorShift::new(0x1d5e_ed17 ^ ((k as u64) << 24));
        for valid in &kind.valid {
            for i in 0..EDITS {
                let mut bytes = valid.clone();
                // 1–4 bytes inserted or deleted past the header, at a random place.
                let n = 1 + rng.below(4);
                let at = 2 + rng.below(valid.len() - 1);
                let what = if i % 2 == 0 {
                    for _ in 0..n {
                        bytes.insert(at.min(bytes.len()), rng.byte());
                    }
                    format!("insertion #{i} ({n} bytes at {at})")
                } else {
                    let end = (at + n).min(bytes.len());
                    bytes.drain(at.min(end)..end);
                    format!("deletion #{i} ({n} bytes at {at})")
                };
                let r = decode_no_panic(kind, &bytes, &what);
                check_outcome(kind, &bytes, &r, &what);
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// 5. validate()
// ---------------------------------------------------------------------------------------------

#[test]
fn joint_command_validation() {
    assert_eq!(torque_command().validate(), Ok(()));
    for n in [0, 1, 11, 13, 24] {
        let cmd = JointCommand {
            tau_nm: vec![0.5; n],
            ..torque_command()
        };
        assert!(cmd.validate().is_err(), "{n} torques accepted");
    }
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..12 {
            let mut cmd = torque_command();
            cmd.tau_nm[i] = bad;
            assert!(cmd.validate().is_err(), "tau_nm[{i}] = {bad} accepted");
        }
    }
    // Damping needs no torques (and ignores any).
    assert_eq!(damp_command().validate(), Ok(()));
    let damp_with_junk = JointCommand {
        mode: CommandMode::Damp,
        tau_nm: vec![f64::NAN; 3],
        ..torque_command()
    };
    assert_eq!(damp_with_junk.validate(), Ok(()));
    // Validation is separate from decoding: a wrong-length command decodes, then is refused.
    let eleven = JointCommand {
        tau_nm: vec![0.0; 11],
        ..torque_command()
    };
    let decoded: JointCommand = decode(&encode(&eleven)).unwrap();
    assert!(decoded.validate().is_err());
}

/// Every `f64` of a sensor frame, in wire order.
fn f64_slots(f: &mut SensorFrame) -> Vec<&mut f64> {
    let mut v: Vec<&mut f64> = vec![&mut f.sim_time_s];
    v.extend(f.leg_q_rad.iter_mut());
    v.extend(f.leg_dq_rad_s.iter_mut());
    v.extend(f.leg_tau_nm.iter_mut());
    v.extend(f.arm_q_rad.iter_mut());
    v.extend(f.arm_dq_rad_s.iter_mut());
    v.extend(f.imu.quat_wxyz.iter_mut());
    v.extend(f.imu.gyro_rad_s.iter_mut());
    v.extend(f.imu.accel_m_s2.iter_mut());
    v.extend(f.foot_force_n.iter_mut());
    v.extend(f.foot_force_b_n.as_flattened_mut().iter_mut());
    v
}

#[test]
fn f64_slots_cover_the_whole_frame() {
    // Ties the slot list to the wire: if a float field is added to SensorFrame, the encoded size
    // grows and this fails until f64_slots (and so the NaN test below) covers it.
    let mut f = full_frame();
    let n = f64_slots(&mut f).len();
    assert_eq!(n, 69);
    let encoded = encode(&SimToAgent::Sensors(f));
    // header + variant + robot 300 (2 bytes) + tick (3 bytes) + floats + 4 contact bools
    assert_eq!(encoded.len(), 2 + 1 + 2 + 3 + 8 * n + 4);
}

#[test]
fn sensor_frame_validation() {
    assert_eq!(full_frame().validate(), Ok(()));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..f64_slots(&mut full_frame()).len() {
            let mut f = full_frame();
            *f64_slots(&mut f)[i] = bad;
            assert!(f.validate().is_err(), "slot {i} = {bad} accepted");
        }
    }
    let quat = |q: [f64; 4]| {
        let mut f = full_frame();
        f.imu.quat_wxyz = q;
        f.validate()
    };
    assert_eq!(quat([1.0, 0.0, 0.0, 0.0]), Ok(()));
    assert_eq!(quat([0.0, 0.0, 0.0, -1.0]), Ok(()));
    let (s, c) = 0.3f64.sin_cos();
    assert_eq!(quat([c, 0.0, 0.0, s]), Ok(()));
    for q in [
        [0.0; 4],
        [1.01, 0.0, 0.0, 0.0],
        [0.99, 0.0, 0.0, 0.0],
        [1.0, 1.0, 0.0, 0.0],
        [0.5, 0.5, 0.5, 0.6],
    ] {
        assert!(quat(q).is_err(), "quaternion {q:?} accepted");
    }
}

#[test]
fn velocity_window_validation_and_coverage() {
    assert_eq!(velocity_window().validate(), Ok(()));
    let w = |from_tick, until_tick| VelocityWindow {
        from_tick,
        until_tick,
        ..velocity_window()
    };
    assert!(w(10, 10).validate().is_err(), "empty window accepted");
    assert!(w(11, 10).validate().is_err(), "reversed window accepted");
    assert!(w(0, 0).validate().is_err(), "empty window at 0 accepted");
    assert_eq!(w(10, 11).validate(), Ok(()));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..3 {
            let mut v = velocity_window();
            *[&mut v.vx_m_s, &mut v.vy_m_s, &mut v.yaw_rate_rad_s][i] = bad;
            assert!(v.validate().is_err(), "velocity {i} = {bad} accepted");
        }
    }
    // [from_tick, until_tick): the start is covered, the end is not.
    let v = w(100, 150);
    assert!(!v.covers(99));
    assert!(v.covers(100));
    assert!(v.covers(149));
    assert!(!v.covers(150));
}

#[test]
fn payload_truth_round_trips_and_refuses_bad_input() {
    let p = payload_truth();
    let bytes = encode(&p);
    assert_eq!(decode::<PayloadTruth>(&bytes), Ok(p));
    for n in 0..bytes.len() {
        assert!(
            decode::<PayloadTruth>(&bytes[..n]).is_err(),
            "prefix {n} accepted"
        );
    }
    let mut extra = bytes.clone();
    extra.push(0);
    assert_eq!(
        decode::<PayloadTruth>(&extra),
        Err(DecodeError::TrailingBytes(1))
    );
}
