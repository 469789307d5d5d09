//! `[sensors]`: what a robot's sensors get wrong. The sim-server adds these errors to the
//! simulator's exact readings before a frame leaves for the agent; the agent never sees the
//! simulator's state, only the frame.
//!
//! ```toml
//! [sensors]
//! model = "noisy"               # or "exact": the simulator's readings untouched (unit tests)
//! [sensors.imu]
//! gyro_noise_rad_s = 0.003
//! ```
//!
//! Each value is the standard deviation of one reading (white noise, drawn afresh every tick)
//! or of an offset drawn once per robot from the scenario's seed (a bias). The defaults are an
//! Aliengo-class robot:
//! - IMU: a consumer MEMS IMU of the Bosch BMI088 class (datasheet: gyro noise density
//!   0.014 °/s/√Hz, accelerometer 175 µg/√Hz; at a ≈ 100 Hz bandwidth that is ≈ 0.003 rad/s and
//!   ≈ 0.02 m/s² per reading), biases left after a start-up calibration, and the attitude of
//!   its own filter: roll and pitch referenced to gravity (a fixed error), heading integrated
//!   from the gyro (a drift).
//! - Encoders: a magnetic encoder on the motor behind Aliengo's 9.1:1 gearbox resolves well
//!   under 1e-4 rad at the joint; its velocity is a filtered difference, noisy at 500 Hz. The
//!   arm's joint encoders are of the 12-bit class (AS5600: 1.5e-3 rad a count). Joint torque
//!   comes from the motor current.
//! - Foot force sensors: Aliengo's are uncalibrated pressure sensors; a few newtons of noise.

use super::{invalid, non_negative, ScenarioError};
use serde::{Deserialize, Serialize};

/// Exact readings or the noise model.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SensorModel {
    /// The noise and biases below.
    #[default]
    Noisy,
    /// The simulator's readings as they are (unit tests, controller debugging).
    Exact,
}

/// The trunk IMU's errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ImuNoise {
    /// Gyro white noise of one reading, rad/s.
    pub gyro_noise_rad_s: f64,
    /// Gyro bias per axis (drawn once per robot), rad/s.
    pub gyro_bias_rad_s: f64,
    /// Accelerometer white noise of one reading, m/s².
    pub accel_noise_m_s2: f64,
    /// Accelerometer bias per axis (drawn once per robot), m/s².
    pub accel_bias_m_s2: f64,
    /// Roll and pitch error of the IMU's attitude (drawn once per robot), rad.
    pub tilt_error_rad: f64,
    /// Heading drift of the IMU's attitude (rate drawn once per robot), rad/s.
    pub yaw_drift_rad_s: f64,
}

impl Default for ImuNoise {
    fn default() -> Self {
        Self {
            gyro_noise_rad_s: 0.003,
            gyro_bias_rad_s: 0.001,
            accel_noise_m_s2: 0.02,
            accel_bias_m_s2: 0.05,
            tilt_error_rad: 0.003,
            yaw_drift_rad_s: 0.0005,
        }
    }
}

/// The joint encoders' and torque readings' errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EncoderNoise {
    /// Leg joint angle, white, rad.
    pub leg_q_rad: f64,
    /// Leg joint velocity, white, rad/s.
    pub leg_dq_rad_s: f64,
    /// Leg joint torque, white, N·m.
    pub leg_tau_nm: f64,
    /// Arm joint angle, white, rad.
    pub arm_q_rad: f64,
    /// Arm joint velocity, white, rad/s.
    pub arm_dq_rad_s: f64,
}

impl Default for EncoderNoise {
    fn default() -> Self {
        Self {
            leg_q_rad: 1e-4,
            leg_dq_rad_s: 0.05,
            leg_tau_nm: 0.3,
            arm_q_rad: 5e-4,
            arm_dq_rad_s: 0.05,
        }
    }
}

/// The foot force sensors' errors.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FootNoise {
    /// Each force component, white, N (the contact switch is the noiseless threshold).
    pub force_n: f64,
}

impl Default for FootNoise {
    fn default() -> Self {
        Self { force_n: 3.0 }
    }
}

/// The `[sensors]` section.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Noisy (the default) or exact.
    pub model: SensorModel,
    /// The IMU.
    pub imu: ImuNoise,
    /// Joint encoders and torques.
    pub encoders: EncoderNoise,
    /// Foot force sensors.
    pub feet: FootNoise,
}

impl SensorSpec {
    /// Exact readings.
    pub fn exact() -> Self {
        Self {
            model: SensorModel::Exact,
            ..Self::default()
        }
    }

    /// Checks every value; the error names the first bad field (`sensors.…`).
    pub fn validate(&self) -> Result<(), ScenarioError> {
        let i = &self.imu;
        let e = &self.encoders;
        let fields = [
            ("sensors.imu.gyro_noise_rad_s", i.gyro_noise_rad_s, 1.0),
            ("sensors.imu.gyro_bias_rad_s", i.gyro_bias_rad_s, 1.0),
            ("sensors.imu.accel_noise_m_s2", i.accel_noise_m_s2, 10.0),
            ("sensors.imu.accel_bias_m_s2", i.accel_bias_m_s2, 10.0),
            ("sensors.imu.tilt_error_rad", i.tilt_error_rad, 0.2),
            ("sensors.imu.yaw_drift_rad_s", i.yaw_drift_rad_s, 0.1),
            ("sensors.encoders.leg_q_rad", e.leg_q_rad, 0.1),
            ("sensors.encoders.leg_dq_rad_s", e.leg_dq_rad_s, 10.0),
            ("sensors.encoders.leg_tau_nm", e.leg_tau_nm, 20.0),
            ("sensors.encoders.arm_q_rad", e.arm_q_rad, 0.1),
            ("sensors.encoders.arm_dq_rad_s", e.arm_dq_rad_s, 10.0),
            ("sensors.feet.force_n", self.feet.force_n, 100.0),
        ];
        for (name, v, max) in fields {
            non_negative(name, v)?;
            if v > max {
                return Err(invalid(name, format!("{v} (at most {max})")));
            }
        }
        Ok(())
    }
}
