//! # pacc-sim
//!
//! The shared simulator of a PACC run: composes the MuJoCo world of a scenario (robots, PACC
//! arms, ground), publishes each robot's sensors on that robot's own key, applies the torques
//! each agent sends back, and steps in lockstep (deterministic) or real time.
//!
//! ## Layout
//! - [`names`]: MuJoCo element names of each robot, in one place.
//! - [`circuit`]: the terrain's geometry (stairs, rocks, the circuit's lanes and stages),
//!   re-exported from `pacc_protocol::circuit` (pure Rust, shared with the launcher's plots).
//! - [`mjcf`]: the scenario → MJCF text (pure; unit-tested without MuJoCo).
//! - [`world`]: the compiled MuJoCo world: sensors, torques, stepping.
//! - [`render`], [`video`]: offscreen pictures of recorded states, and `run.mp4` (H.264).
//! - [`stats`]: per-robot ground-truth statistics (falls, heights, distance).
//! - [`server`]: the run loop (lockstep / real time) with its I/O injected, its Zenoh adapter,
//!   and the end-of-run report.

pub use pacc_protocol::circuit;
pub mod mjcf;
pub mod names;
pub mod render;
pub mod server;
pub mod stats;
pub mod video;
pub mod world;
