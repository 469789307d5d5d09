//! Deterministic fuzz/property test of every decode a process performs (issue 4/4: "a fuzz or
//! property test covers every decode function").
//!
//! The types are exactly those passed to `decode::<T>` in sim-server/src, agent/src, leader/src
//! and deploy/src: `JointCommand` (sim-server), `VelocityWindow` (sim-server's human key and the
//! agent's cmd_vel), `SimToAgent` (agent), `Clock` (leader and recorder), and the recorder's
//! `SimReport`, `AgentReport`, `Telemetry`, `GroundTruth` and `PayloadTruth`.
//!
//! For every type, with a self-contained xorshift PRNG and a fixed seed per type, `CASES`
//! inputs are generated from a mix of: random bytes (with and without a valid version header),
//! random-length truncations of valid encodings, single-bit flips, byte insertions, byte
//! deletions and byte overwrites of valid encodings, a wrong version header in front of a valid
//! body, and oversized payloads. Asserted for every input:
//!
//! - `decode` returns (never panics); an input over `MAX_MESSAGE_BYTES` is `Oversized`, one
//!   under two bytes is `MissingHeader`, one with another version is `WrongVersion`, and every
//!   strict prefix of a valid encoding is refused;
//! - when it decodes, `validate()` (where the type has one) returns without panicking, and the
//!   value re-encodes to bytes that decode to a value re-encoding to the same bytes (byte
//!   comparison, so NaN payloads are covered too);
//! - every valid sample decodes to a value equal (`PartialEq`) to the one encoded.

use pacc_protocol::messages::agent_to_sim::{CommandMode, JointCommand};
use pacc_protocol::messages::clock::{Clock, RunState};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{
    AgentReport, GroundTruth, PayloadStats, PayloadTruth, RobotStats, SimReport, Telemetry,
};
use pacc_protocol::messages::sim_to_agent::{GroundTruthBase, Imu, SensorFrame, SimToAgent};
use pacc_protocol::scenario::{Role, StepMode};
use pacc_protocol::{decode, encode, DecodeError, RobotId, MAX_MESSAGE_BYTES, PROTOCOL_VERSION};
use serde::{de::DeserializeOwned, Serialize};
use std::fmt::Debug;
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::time::Instant;

/// Generated inputs per message type.
const CASES: usize = 20_000;

/// xorshift64* — deterministic, no dependency.
struct Rng(u64);

impl Rng {
    fn new(seed: u64) -> Self {
        Rng(seed.max(1))
    }
    fn next(&mut self) -> u64 {
        let mut x = self.0;
        x ^= x >> 12;
        x ^= x << 25;
        x ^= x >> 27;
        self.0 = x;
        x.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    fn below(&mut self, n: usize) -> usize {
        (self.next() % n.max(1) as u64) as usize
    }
    fn byte(&mut self) -> u8 {
        self.next() as u8
    }
    fn bytes(&mut self, n: usize) -> Vec<u8> {
        (0..n).map(|_| self.byte()).collect()
    }
}

/// What the generator did, for failure messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    RandomBytes,
    RandomBody,
    Truncated,
    BitFlip,
    Inserted,
    Deleted,
    Overwritten,
    WrongVersion,
    Oversized,
}

const KINDS: [Kind; 9] = [
    Kind::RandomBytes,
    Kind::RandomBody,
    Kind::Truncated,
    Kind::BitFlip,
    Kind::Inserted,
    Kind::Deleted,
    Kind::Overwritten,
    Kind::WrongVersion,
    Kind::Oversized,
];

fn generate(rng: &mut Rng, valid: &[Vec<u8>], case: usize) -> (Kind, Vec<u8>) {
    let kind = KINDS[case % KINDS.len()];
    let v = &valid[rng.below(valid.len())];
    let out = match kind {
        Kind::RandomBytes => {
            let n = rng.below(2 * v.len() + 8);
            rng.bytes(n)
        }
        Kind::RandomBody => {
            let mut b = PROTOCOL_VERSION.to_le_bytes().to_vec();
            let n = rng.below(2 * v.len() + 8);
            b.extend(rng.bytes(n));
            b
        }
        Kind::Truncated => v[..rng.below(v.len())].to_vec(),
        Kind::BitFlip => {
            let mut b = v.clone();
            let i = rng.below(b.len());
            b[i] ^= 1 << rng.below(8);
            b
        }
        Kind::Inserted => {
            let mut b = v.clone();
            let i = rng.below(b.len() + 1);
            let x = rng.byte();
            b.insert(i, x);
            b
        }
        Kind::Deleted => {
            let mut b = v.clone();
            b.remove(rng.below(b.len()));
            b
        }
        Kind::Overwritten => {
            let mut b = v.clone();
            for _ in 0..1 + rng.below(4) {
                let i = rng.below(b.len());
                b[i] = rng.byte();
            }
            b
        }
        Kind::WrongVersion => {
            let mut b = v.clone();
            let mut ver = rng.next() as u16;
            if ver == PROTOCOL_VERSION {
                ver = ver.wrapping_add(1);
            }
            b[..2].copy_from_slice(&ver.to_le_bytes());
            b
        }
        Kind::Oversized => {
            // Only a few distinct sizes: allocation, not decoding, would dominate otherwise.
            let mut b = v.clone();
            b.resize(MAX_MESSAGE_BYTES + 1 + rng.below(3) * 4096, rng.byte());
            b
        }
    };
    (kind, out)
}

/// Runs the fuzz for one type; returns how many inputs decoded Ok.
fn fuzz<T>(name: &str, seed: u64, samples: &[T], validate: fn(&T) -> Result<(), String>) -> usize
where
    T: Serialize + DeserializeOwned + PartialEq + Debug,
{
    assert!(!samples.is_empty());
    // Valid encodings decode to an equal value (and pass `validate` where the sample is valid,
    // which the caller's samples all are).
    let valid: Vec<Vec<u8>> = samples.iter().map(|s| encode(s)).collect();
    for (s, bytes) in samples.iter().zip(&valid) {
        let back: T = decode(bytes).unwrap_or_else(|e| panic!("{name}: valid sample refused: {e}"));
        assert_eq!(&back, s, "{name}: round trip changed the value");
        assert_eq!(
            validate(&back),
            Ok(()),
            "{name}: valid sample fails validate"
        );
        // Every strict prefix is refused.
        for cut in 0..bytes.len() {
            assert!(
                decode::<T>(&bytes[..cut]).is_err(),
                "{name}: prefix of {cut}/{} bytes accepted",
                bytes.len()
            );
        }
    }

    let mut rng = Rng::new(seed);
    let mut ok = 0;
    for case in 0..CASES {
        let (kind, bytes) = generate(&mut rng, &valid, case);
        let r = catch_unwind(AssertUnwindSafe(|| decode::<T>(&bytes)));
        let r = match r {
            Ok(r) => r,
            Err(_) => panic!("{name}: decode panicked on case {case} ({kind:?}): {bytes:02x?}"),
        };
        let header = (bytes.len() >= 2).then(|| u16::from_le_bytes([bytes[0], bytes[1]]));
        if bytes.len() > MAX_MESSAGE_BYTES {
            assert_eq!(
                r,
                Err(DecodeError::Oversized(bytes.len())),
                "{name} {kind:?}"
            );
        } else if bytes.len() < 2 {
            assert_eq!(
                r,
                Err(DecodeError::MissingHeader(bytes.len())),
                "{name} {kind:?}"
            );
        } else if header != Some(PROTOCOL_VERSION) {
            assert_eq!(
                r,
                Err(DecodeError::WrongVersion {
                    got: header.unwrap()
                }),
                "{name} {kind:?}"
            );
        }
        if kind == Kind::Truncated || kind == Kind::Oversized || kind == Kind::WrongVersion {
            assert!(r.is_err(), "{name}: {kind:?} case {case} accepted");
        }
        let Ok(msg) = r else { continue };
        ok += 1;
        if catch_unwind(AssertUnwindSafe(|| validate(&msg))).is_err() {
            panic!("{name}: validate panicked on case {case} ({kind:?}): {msg:?}");
        }
        let again = encode(&msg);
        let back: T = decode(&again).unwrap_or_else(|e| {
            panic!("{name}: re-encoding of case {case} ({kind:?}) refused: {e}")
        });
        assert_eq!(
            encode(&back),
            again,
            "{name}: re-encoding of case {case} ({kind:?}) does not round-trip"
        );
    }
    ok
}

fn no_validate<T>(_: &T) -> Result<(), String> {
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Samples
// ---------------------------------------------------------------------------------------------

fn frame(robot: u16, tick: u64) -> SensorFrame {
    let h = 0.5;
    SensorFrame {
        robot: RobotId(robot),
        tick,
        sim_time_s: tick as f64 * 0.002,
        leg_q_rad: std::array::from_fn(|i| 0.1 + i as f64 * 0.01),
        leg_dq_rad_s: std::array::from_fn(|i| -1.5 + i as f64 * 0.25),
        arm_q_rad: [0.11, -0.22, 0.33],
        arm_dq_rad_s: [-0.04, 0.05, -0.06],
        imu: Imu {
            quat_wxyz: [h, -h, h, -h],
            gyro_rad_s: [0.01, -0.02, 0.03],
            accel_m_s2: [0.1, 0.2, 9.81],
        },
        foot_contact: [true, false, true, false],
        foot_force_n: [40.0, 0.0, 41.5, 0.0],
        ground_truth: GroundTruthBase {
            pos_m: [1.0, -2.0, 0.35],
            lin_vel_m_s: [0.2, 0.0, -0.01],
        },
    }
}

fn sim_to_agent() -> Vec<SimToAgent> {
    vec![
        SimToAgent::Sensors(frame(0, 0)),
        SimToAgent::Sensors(frame(300, 1_234_567)),
        SimToAgent::Shutdown {
            reason: "run finished".into(),
        },
        SimToAgent::Shutdown {
            reason: String::new(),
        },
    ]
}

fn validate_sim_to_agent(m: &SimToAgent) -> Result<(), String> {
    match m {
        SimToAgent::Sensors(f) => f.validate(),
        SimToAgent::Shutdown { .. } => Ok(()),
    }
}

fn joint_commands() -> Vec<JointCommand> {
    vec![
        JointCommand {
            robot: RobotId(0),
            tick: 0,
            mode: CommandMode::Torque,
            tau_nm: vec![0.0; 12],
        },
        JointCommand {
            robot: RobotId(65535),
            tick: u64::MAX,
            mode: CommandMode::Torque,
            tau_nm: (0..12).map(|i| i as f64 * -1.25).collect(),
        },
        JointCommand {
            robot: RobotId(7),
            tick: 300,
            mode: CommandMode::Damp,
            tau_nm: vec![],
        },
    ]
}

fn windows() -> Vec<VelocityWindow> {
    vec![
        VelocityWindow {
            from_tick: 0,
            until_tick: 10,
            vx_m_s: 0.0,
            vy_m_s: 0.0,
            yaw_rate_rad_s: 0.0,
        },
        VelocityWindow {
            from_tick: 1_000_000,
            until_tick: u64::MAX,
            vx_m_s: 0.3,
            vy_m_s: -0.1,
            yaw_rate_rad_s: 0.25,
        },
    ]
}

fn clocks() -> Vec<Clock> {
    vec![
        Clock {
            tick: 0,
            sim_time_s: 0.0,
            control_dt_s: 0.002,
            step_mode: StepMode::Lockstep,
            state: RunState::Waiting,
            total_ticks: 10_000,
        },
        Clock {
            tick: 9_999,
            sim_time_s: 19.998,
            control_dt_s: 0.002,
            step_mode: StepMode::RealTime,
            state: RunState::Finished,
            total_ticks: 10_000,
        },
    ]
}

fn telemetry() -> Vec<Telemetry> {
    vec![Telemetry {
        robot: RobotId(1),
        tick: 500,
        sim_time_s: 1.0,
        controller: "crawl".into(),
        cmd_vel: [0.2, 0.0, 0.1],
        base_height_m: 0.34,
        zmp_margin_m: Some(0.03),
        zmp_xy_m: Some([0.1, -0.2]),
        arm_force_world_n: [1.0, 2.0, -3.0],
        arm_moment_world_nm: [0.1, 0.2, 0.3],
        arm_force_longitudinal_n: 1.5,
        arm_moment_sagittal_nm: -0.2,
        guidance_theta_psi_rad: [0.3, -0.1],
        mpc_status: "solved".into(),
        stance: [true, false, false, true],
        feet_xy_m: [[0.2, 0.1], [0.2, -0.1], [-0.2, 0.1], [-0.2, -0.1]],
        com_xy_m: [0.0, 0.01],
    }]
}

fn agent_reports() -> Vec<AgentReport> {
    vec![AgentReport {
        robot: RobotId(0),
        ticks_answered: 10_000,
        bad_messages: 3,
        cmd_vel_timeouts: 0,
        mpc_solve_ms_median: Some(1.5),
        mpc_solve_ms_p99: None,
        mpc_failures: 0,
        mpc_solves: 400,
        stand_fallback_ticks: 0,
        zmp_margin_min_m: Some(0.01),
        zmp_margin_p5_m: None,
        zmp_inside_fraction: Some(1.0),
    }]
}

fn ground_truths() -> Vec<GroundTruth> {
    vec![
        GroundTruth {
            robot: RobotId(2),
            tick: 40,
            sim_time_s: 0.08,
            base_pos_m: [0.0, 1.0, 0.35],
            base_rpy_rad: [0.01, -0.02, 1.5],
            base_lin_vel_m_s: [0.2, 0.0, 0.0],
            hook_force_world_n: Some([1.0, 0.0, -20.0]),
        },
        GroundTruth {
            robot: RobotId(0),
            tick: 0,
            sim_time_s: 0.0,
            base_pos_m: [0.0; 3],
            base_rpy_rad: [0.0; 3],
            base_lin_vel_m_s: [0.0; 3],
            hook_force_world_n: None,
        },
    ]
}

fn payload_truths() -> Vec<PayloadTruth> {
    vec![
        PayloadTruth {
            tick: 10,
            sim_time_s: 0.02,
            pos_m: [0.5, 0.0, 0.6],
            bottom_z_m: 0.55,
            touching_ground: false,
            human: Some([1.0, 0.0, 1.0, 0.0]),
        },
        PayloadTruth {
            tick: 0,
            sim_time_s: 0.0,
            pos_m: [0.0; 3],
            bottom_z_m: 0.0,
            touching_ground: true,
            human: None,
        },
    ]
}

fn sim_reports() -> Vec<SimReport> {
    let stats = |id| RobotStats {
        robot: RobotId(id),
        role: if id == 0 {
            Role::Leader
        } else {
            Role::Follower
        },
        fell: false,
        distance_m: 1.2,
        min_base_height_m: 0.33,
        mean_base_height_m: 0.35,
        max_abs_roll_rad: 0.02,
        max_abs_pitch_rad: 0.03,
        yaw_change_rad: 0.1,
        lateral_drift_m: 0.01,
        mean_vx_m_s: 0.2,
        missed_ticks: 0,
        bad_messages: 5,
        damped_ticks: 0,
        round_trip_us_median: Some(120.0),
        round_trip_us_p99: None,
        final_qpos: (0..22).map(|i| i as f64 * 0.1).collect(),
    };
    vec![SimReport {
        scenario: "stand".into(),
        completed: false,
        stop_reason: Some("robot 1 fell".into()),
        sim_time_s: 20.0,
        wall_time_s: 25.0,
        step_mode: StepMode::Lockstep,
        ticks: 10_000,
        physics_steps: 40_000,
        bad_messages_unattributed: 2,
        robots: vec![stats(0), stats(1)],
        payload: Some(PayloadStats {
            kind: "rigid_bar".into(),
            min_height_m: 0.4,
            touched_ground: false,
            touching_ticks: 0,
        }),
        circuit_completed: None,
    }]
}

#[test]
fn every_decoded_message_type_survives_fuzzing() {
    let start = Instant::now();
    let mut summary = Vec::new();
    let mut run = |name: &str, ok: usize| summary.push(format!("{name}: {CASES} cases, {ok} Ok"));
    run(
        "JointCommand",
        fuzz(
            "JointCommand",
            0x9e37_79b9_7f4a_7c15,
            &joint_commands(),
            JointCommand::validate,
        ),
    );
    run(
        "VelocityWindow",
        fuzz(
            "VelocityWindow",
            0xd1b5_4a32_d192_ed03,
            &windows(),
            VelocityWindow::validate,
        ),
    );
    run(
        "SimToAgent",
        fuzz(
            "SimToAgent",
            0x8cb9_2ba7_2f3d_8dd7,
            &sim_to_agent(),
            validate_sim_to_agent,
        ),
    );
    run(
        "Clock",
        fuzz("Clock", 0xa076_1d64_78bd_642f, &clocks(), no_validate),
    );
    run(
        "Telemetry",
        fuzz(
            "Telemetry",
            0xe703_7ed1_a0b4_28db,
            &telemetry(),
            no_validate,
        ),
    );
    run(
        "AgentReport",
        fuzz(
            "AgentReport",
            0x8ebc_6af0_9c88_c6e3,
            &agent_reports(),
            no_validate,
        ),
    );
    run(
        "GroundTruth",
        fuzz(
            "GroundTruth",
            0x5899_65cc_7537_4cc3,
            &ground_truths(),
            no_validate,
        ),
    );
    run(
        "PayloadTruth",
        fuzz(
            "PayloadTruth",
            0x1d8e_4e27_c47d_124f,
            &payload_truths(),
            no_validate,
        ),
    );
    run(
        "SimReport",
        fuzz(
            "SimReport",
            0xbf58_476d_1ce4_e5b9,
            &sim_reports(),
            no_validate,
        ),
    );
    eprintln!(
        "fuzz_decode: {} in {:.2} s",
        summary.join("; "),
        start.elapsed().as_secs_f64()
    );
}

/// `validate()` is what catches NaN/inf and wrong shapes that decode fine: each such message
/// decodes Ok and is refused by `validate`, never a panic.
#[test]
fn non_finite_values_decode_but_fail_validate() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let mut c = joint_commands().remove(0);
        c.tau_nm[3] = bad;
        let d: JointCommand = decode(&encode(&c)).unwrap();
        assert!(d.validate().is_err());

        let w = VelocityWindow {
            yaw_rate_rad_s: bad,
            ..windows()[0]
        };
        let d: VelocityWindow = decode(&encode(&w)).unwrap();
        assert!(d.validate().is_err());

        let mut f = frame(0, 0);
        f.imu.gyro_rad_s[1] = bad;
        let d: SimToAgent = decode(&encode(&SimToAgent::Sensors(f))).unwrap();
        assert!(validate_sim_to_agent(&d).is_err());
    }
    let short = JointCommand {
        tau_nm: vec![0.0; 11],
        ..joint_commands().remove(0)
    };
    assert!(decode::<JointCommand>(&encode(&short))
        .unwrap()
        .validate()
        .is_err());
    let empty = VelocityWindow {
        until_tick: 0,
        ..windows()[0]
    };
    assert!(decode::<VelocityWindow>(&encode(&empty))
        .unwrap()
        .validate()
        .is_err());
}
