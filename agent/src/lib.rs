//! # pacc-agent
//!
//! One robot's brain, as pure functions of what the robot senses and the time it is given: no
//! async, no Zenoh, no MuJoCo in this library. The `pacc-agent` binary (package `pacc-agent-node`)
//! only adapts Zenoh to [`process::run`]'s [`process::Bus`].
//!
//! ## Layout
//! - [`geometry`]: rotations and frames, the one copy every module uses.
//! - [`kinematics`]: analytic leg kinematics and Jacobians of the Aliengo-class leg.
//! - [`model`]: the single-rigid-body numbers (mass, CoM offset, inertia, home feet).
//! - [`estimator`]: the state estimate from the robot's own sensors (base position and velocity
//!   still from the simulator's ground truth).
//! - [`leg_odometry`]: base position and velocity from the IMU and the stance legs (a linear
//!   Kalman filter); not yet used by [`estimator`].
//! - [`gait`]: periodic gait scheduler, contact flags δ over the horizon.
//! - [`arm`]: PACC arm kinematics, tip-force estimate eq. (6)–(8), guidance angles.
//! - [`guidance`]: the follower guidance of Fig. 3 with its low-pass filter.
//! - [`footholds`]: nominal footholds, eq. (1), (3), (4).
//! - [`swing`]: cubic swing splines.
//! - [`terrain`]: the blind ground-plane estimate from the feet (inclination of eq. (3)).
//! - [`mpc`]: the SRBD MPC, eq. (9)–(21), as a QP solved by a stage-structured interior point
//!   (clarabel as reference and fallback).
//! - [`lowlevel`]: stance −Jᵀf, swing Cartesian PD, torque clipping.
//! - [`locomotion`]: the walking controller tying those together.
//! - [`stand`]: joint PD to the home pose with gravity compensation (τ = −Jᵀf + PD).
//! - [`cmd_vel`]: the store of the leader's velocity windows (deterministic lookup by tick).
//! - [`node`]: the agent's per-tick step: sensors in, joint command and telemetry out.
//! - [`recovery`]: standing a robot up (rising first if it lies) when its agent joins a running
//!   episode.
//! - [`process`]: the agent process loop with its I/O injected (bus, clock, shutdown), and the
//!   [`process::Supervisor`] deciding the robot's mode (rise, stand up, walk, stand fallback, safe).
#![warn(missing_docs)]

pub mod arm;
pub mod cmd_vel;
pub mod estimator;
pub mod footholds;
pub mod gait;
pub mod gait_clock;
pub mod geometry;
pub mod guidance;
pub mod kinematics;
pub mod leg_odometry;
pub mod locomotion;
pub mod lowlevel;
pub mod model;
pub mod mpc;
pub mod node;
pub mod process;
pub mod recovery;
pub mod stand;
pub mod swing;
pub mod terrain;
#[cfg(test)]
mod test_support;

pub use node::Agent;
