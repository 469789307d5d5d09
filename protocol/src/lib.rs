//! # pacc-protocol
//!
//! The contract between the PACC processes: typed ids, every Zenoh key expression, the messages
//! that travel on them, their binary encoding, and the scenario file that every process reads.
//! This crate opens no Zenoh session and does no I/O, so a hardware driver (or a test) can use it
//! to speak the protocol without pulling the rest of the system in. `protocol/README.md` is the
//! page a hardware driver needs.
//!
//! ## Layout
//! - [`ids`]: [`WorldName`] and [`RobotId`], the typed ids keys are built from.
//! - [`keys`]: the one place where key expressions are built and parsed.
//! - [`circuit`]: the terrain's geometry (pallet stairs, seeded rock field, the two-stage
//!   circuit's lanes and stages), shared by the sim-server (its world) and the launcher (its maps).
//! - [`codec`]: the versioned postcard envelope: [`encode`] / [`decode`] and [`DecodeError`].
//! - [`messages`]: message structs, one module per direction.
//! - [`random`]: counter-based random numbers (splitmix64), for reproducible seeded runs.
//! - [`robot`]: the robot and PACC-arm description (Aliengo-class numbers by default), shared by the
//!   sim-server (to build the MuJoCo world) and the agent (its kinematic model).
//! - [`controller`]: the agents' controller settings (gait, MPC weights, low-level gains, follower
//!   guidance), each struct with its `validate`, and the named walk presets.
//! - [`scenario`]: the TOML scenario file, parsed with serde and validated field by field.
#![warn(missing_docs)]

pub mod circuit;
pub mod codec;
pub mod controller;
pub mod ids;
pub mod keys;
pub mod messages;
pub mod random;
pub mod robot;
pub mod scenario;

pub use codec::{decode, encode, DecodeError, MAX_MESSAGE_BYTES, PROTOCOL_VERSION};
pub use ids::{IdError, RobotId, WorldName};
