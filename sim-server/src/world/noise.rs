//! The sensors' errors of the scenario's `[sensors]` section, added to the simulator's exact
//! readings before a frame leaves for its agent.
//!
//! Counter-based: every number is a hash of (seed, robot, tick, channel), so a frame sent again
//! (a lockstep resend) is the same frame, and a seeded run is reproducible whatever the order
//! in which frames are built. A bias is the same hash at a tick no run reaches.

use pacc_protocol::messages::sim_to_agent::SensorFrame;
use pacc_protocol::random::{splitmix64, unit};
use pacc_protocol::scenario::{SensorModel, SensorSpec};

/// The tick at which biases are drawn.
const BIAS_TICK: u64 = u64::MAX;

/// Channels of the hash (one per reading kind; the component is added).
mod channel {
    pub const GYRO: u64 = 0;
    pub const ACCEL: u64 = 8;
    pub const TILT: u64 = 16;
    pub const YAW: u64 = 24;
    pub const LEG_Q: u64 = 32;
    pub const LEG_DQ: u64 = 48;
    pub const LEG_TAU: u64 = 64;
    pub const ARM_Q: u64 = 80;
    pub const ARM_DQ: u64 = 88;
    pub const FOOT: u64 = 96;
}

/// The error model of one run.
#[derive(Debug, Clone, Copy)]
pub struct SensorErrors {
    spec: SensorSpec,
    seed: u64,
}

impl SensorErrors {
    /// The errors of `spec`, drawn from `seed`.
    pub fn new(spec: SensorSpec, seed: u64) -> Self {
        Self { spec, seed }
    }

    /// A standard normal sample, a function of its arguments only (Box–Muller).
    fn normal(&self, robot: u16, tick: u64, channel: u64) -> f64 {
        let h = splitmix64(splitmix64(splitmix64(self.seed) ^ u64::from(robot)) ^ tick);
        let a = splitmix64(h ^ channel.wrapping_mul(0x2545_f491_4f6c_dd1d));
        let b = splitmix64(a);
        let u = ((a >> 11) as f64 + 0.5) / (1u64 << 53) as f64;
        let v = unit(b);
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }

    /// Adds white noise of `sigma` to each value (channels `first..`).
    fn white(&self, robot: u16, tick: u64, first: u64, sigma: f64, values: &mut [f64]) {
        if sigma > 0.0 {
            for (k, v) in values.iter_mut().enumerate() {
                *v += sigma * self.normal(robot, tick, first + k as u64);
            }
        }
    }

    /// A bias of `sigma` per component (channels `first..`), the same all run.
    fn bias<const N: usize>(&self, robot: u16, first: u64, sigma: f64) -> [f64; N] {
        std::array::from_fn(|k| sigma * self.normal(robot, BIAS_TICK, first + k as u64))
    }

    /// Turns the exact readings of `frame` into what the robot's sensors give.
    pub fn apply(&self, frame: &mut SensorFrame) {
        if self.spec.model == SensorModel::Exact {
            return;
        }
        let (r, k) = (frame.robot.0, frame.tick);
        let imu = &self.spec.imu;
        let enc = &self.spec.encoders;
        let gyro_bias: [f64; 3] = self.bias(r, channel::GYRO, imu.gyro_bias_rad_s);
        let accel_bias: [f64; 3] = self.bias(r, channel::ACCEL, imu.accel_bias_m_s2);
        for i in 0..3 {
            frame.imu.gyro_rad_s[i] += gyro_bias[i];
            frame.imu.accel_m_s2[i] += accel_bias[i];
        }
        self.white(
            r,
            k,
            channel::GYRO,
            imu.gyro_noise_rad_s,
            &mut frame.imu.gyro_rad_s,
        );
        self.white(
            r,
            k,
            channel::ACCEL,
            imu.accel_noise_m_s2,
            &mut frame.imu.accel_m_s2,
        );
        // The attitude filter: roll and pitch off by a fixed error, the heading drifting.
        let [tilt_x, tilt_y]: [f64; 2] = self.bias(r, channel::TILT, imu.tilt_error_rad);
        let [drift]: [f64; 1] = self.bias(r, channel::YAW, imu.yaw_drift_rad_s);
        let err = quat_from_rotvec([tilt_x, tilt_y, drift * frame.sim_time_s]);
        frame.imu.quat_wxyz = normalized(quat_mul(err, frame.imu.quat_wxyz));
        self.white(r, k, channel::LEG_Q, enc.leg_q_rad, &mut frame.leg_q_rad);
        self.white(
            r,
            k,
            channel::LEG_DQ,
            enc.leg_dq_rad_s,
            &mut frame.leg_dq_rad_s,
        );
        self.white(
            r,
            k,
            channel::LEG_TAU,
            enc.leg_tau_nm,
            &mut frame.leg_tau_nm,
        );
        self.white(r, k, channel::ARM_Q, enc.arm_q_rad, &mut frame.arm_q_rad);
        self.white(
            r,
            k,
            channel::ARM_DQ,
            enc.arm_dq_rad_s,
            &mut frame.arm_dq_rad_s,
        );
        let f = self.spec.feet.force_n;
        self.white(
            r,
            k,
            channel::FOOT,
            f,
            frame.foot_force_b_n.as_flattened_mut(),
        );
        let mut normal = frame.foot_force_n;
        self.white(r, k, channel::FOOT + 12, f, &mut normal);
        for (n, noisy) in frame.foot_force_n.iter_mut().zip(normal) {
            // A pressure sensor reads no pull, and nothing in the air.
            *n = if *n > 0.0 { noisy.max(0.0) } else { 0.0 };
        }
    }
}

/// The quaternion (w, x, y, z) of the rotation vector `v` (world frame when left-multiplied).
/// Plain arithmetic rather than nalgebra's: the shipped lockstep runs depend on its rounding.
fn quat_from_rotvec(v: [f64; 3]) -> [f64; 4] {
    let angle = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    if angle < 1e-12 {
        return [1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]];
    }
    let (s, c) = (0.5 * angle).sin_cos();
    [c, s * v[0] / angle, s * v[1] / angle, s * v[2] / angle]
}

fn quat_mul(a: [f64; 4], b: [f64; 4]) -> [f64; 4] {
    [
        a[0] * b[0] - a[1] * b[1] - a[2] * b[2] - a[3] * b[3],
        a[0] * b[1] + a[1] * b[0] + a[2] * b[3] - a[3] * b[2],
        a[0] * b[2] - a[1] * b[3] + a[2] * b[0] + a[3] * b[1],
        a[0] * b[3] + a[1] * b[2] - a[2] * b[1] + a[3] * b[0],
    ]
}

fn normalized(q: [f64; 4]) -> [f64; 4] {
    let n = q.iter().map(|v| v * v).sum::<f64>().sqrt();
    q.map(|v| v / n)
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::messages::sim_to_agent::Imu;
    use pacc_protocol::RobotId;

    fn frame(tick: u64) -> SensorFrame {
        SensorFrame {
            robot: RobotId(1),
            tick,
            sim_time_s: tick as f64 * 0.002,
            leg_q_rad: [0.5; 12],
            leg_dq_rad_s: [0.0; 12],
            leg_tau_nm: [1.0; 12],
            arm_q_rad: [0.0; 3],
            arm_dq_rad_s: [0.0; 3],
            imu: Imu {
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
                gyro_rad_s: [0.0; 3],
                accel_m_s2: [0.0, 0.0, 9.81],
            },
            foot_contact: [true, true, true, false],
            foot_force_n: [60.0, 60.0, 60.0, 0.0],
            foot_force_b_n: [
                [0.0, 0.0, 60.0],
                [0.0, 0.0, 60.0],
                [0.0, 0.0, 60.0],
                [0.0; 3],
            ],
        }
    }

    #[test]
    fn exact_mode_leaves_the_frame_alone_and_noise_is_reproducible() {
        let mut f = frame(7);
        SensorErrors::new(SensorSpec::exact(), 3).apply(&mut f);
        assert_eq!(f, frame(7));
        let noisy = SensorErrors::new(SensorSpec::default(), 3);
        let (mut a, mut b) = (frame(7), frame(7));
        noisy.apply(&mut a);
        noisy.apply(&mut b);
        assert_eq!(a, b, "the same frame built twice must be the same");
        assert_ne!(a, frame(7));
        assert_eq!(a.foot_force_n[3], 0.0, "a foot in the air reads nothing");
    }

    #[test]
    fn white_noise_and_biases_have_the_configured_spread() {
        let spec = SensorSpec::default();
        let e = SensorErrors::new(spec, 11);
        let n = 20_000;
        let (mut sum, mut sq) = (0.0, 0.0);
        for k in 0..n {
            let x = e.normal(0, k, channel::LEG_Q);
            sum += x;
            sq += x * x;
        }
        let mean = sum / n as f64;
        let sd = (sq / n as f64 - mean * mean).sqrt();
        assert!(mean.abs() < 0.03 && (sd - 1.0).abs() < 0.03, "{mean} {sd}");
        // A bias is fixed over the run; the heading error grows with time at its rate.
        let yaw = |tick: u64| {
            let mut f = frame(tick);
            e.apply(&mut f);
            crate::stats::rpy(f.imu.quat_wxyz)[2]
        };
        let rate = (yaw(20_000) - yaw(10_000)) / 20.0;
        let [drift]: [f64; 1] = e.bias(1, channel::YAW, spec.imu.yaw_drift_rad_s);
        assert!((rate - drift).abs() < 0.01 * drift.abs(), "{rate} {drift}");
    }
}
