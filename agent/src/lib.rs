//! # pacc-agent
//!
//! One robot's brain, as pure functions of what the robot senses and the time it is given: no
//! async, no Zenoh, no MuJoCo in this library. The `pacc-agent` binary (`src/main.rs` and
//! [`node`]'s plain data types) only moves messages between Zenoh and [`Agent`].
//!
//! ## Layout
//! - [`geometry`]: rotations and frames, the one copy every module uses.
//! - [`kinematics`]: analytic leg kinematics and Jacobians of the Aliengo-class leg.
//! - [`stand`]: joint PD to the home pose with gravity compensation (τ = −Jᵀf + PD).
//! - [`cmd_vel`]: the store of the leader's velocity windows (deterministic lookup by tick).
//! - [`node`]: the agent's per-tick step: sensors in, joint command and telemetry out.
#![warn(missing_docs)]

pub mod cmd_vel;
pub mod geometry;
pub mod kinematics;
pub mod node;
pub mod stand;

pub use node::Agent;
