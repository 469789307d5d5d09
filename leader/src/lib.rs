//! # pacc-leader
//!
//! The operator's side: turns a scenario script (velocity segments or waypoints), terminal
//! keys, a gamepad or a remote operator's commands into velocity windows for the leader robot's agent (or the simulated human).
//!
//! ## Layout
//! - [`script`]: the scripted plan as a function of the control tick (pure, deterministic).
//! - [`follow`]: the closed-loop waypoint steering law on the leader robot's pose.
//! - [`feedback`]: when each window is computed and from which reported pose, so that the
//!   closed loop keeps lockstep runs deterministic.
//! - [`teleop`]: terminal keys → velocity command; [`terminal`]: the terminal in
//!   key-at-a-time mode while the leader is teleoperated; [`gamepad`]: a gamepad's events →
//!   velocity command, with a dead-man button; [`remote`]: a remote operator's command
//!   (Foxglove's Teleop panel through the launcher) with a dead-man timeout.
//! - [`plan`]: where the windows go (the route) and what they come from (script or feedback).
//! - [`run`]: the leader's loop, on a [`run::Bus`] (publish windows, hear the clock, the
//!   leader robot's pose and keys), tested without Zenoh.
//! - [`zenoh_bus`]: that bus on a Zenoh session.

pub mod feedback;
pub mod follow;
pub mod gamepad;
pub mod plan;
pub mod remote;
pub mod run;
pub mod script;
pub mod teleop;
pub mod terminal;
pub mod zenoh_bus;
