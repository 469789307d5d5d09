//! Message structs, one module per direction (as dora's `message` crate splits them).
//!
//! Every message is encoded with [`crate::encode`] and decoded with [`crate::decode`]. Values
//! that come off the wire are checked by the receiver (`validate` methods) before use: a message
//! that decodes but carries NaN, infinities or the wrong number of joints is a bad message too.

pub mod agent_to_sim;
pub mod clock;
pub mod leader;
pub mod report;
pub mod scene;
pub mod sim_to_agent;

/// Number of legs of the robot.
pub const N_LEGS: usize = 4;
/// Number of actuated leg joints (hip, thigh, calf per leg, legs in the order FL, FR, RL, RR).
pub const N_LEG_JOINTS: usize = 12;
/// Number of passive PACC arm joints (yaw, pitch, pitch).
pub const N_ARM_JOINTS: usize = 3;

/// Checks that every value is finite.
pub fn all_finite(values: &[f64]) -> bool {
    values.iter().all(|v| v.is_finite())
}
