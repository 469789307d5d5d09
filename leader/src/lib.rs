//! # pacc-leader
//!
//! The operator's side: turns a scenario script (velocity segments or waypoints) or terminal
//! keys into velocity windows for the leader robot's agent (or the simulated human).
//!
//! ## Layout
//! - [`script`]: the scripted plan as a function of the control tick (pure, deterministic).
//! - [`teleop`]: terminal keys → velocity command.

pub mod script;
pub mod teleop;
