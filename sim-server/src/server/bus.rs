//! What the run loop sees of the outside: the [`Bus`] (the agents, the leader, the wall clock)
//! and the [`SimWorld`] (the physics), so that its logic runs without Zenoh or MuJoCo in tests.

use crate::mjcf::Carrier;
use crate::world::{BasePose, PayloadState, Snapshot, World};
use anyhow::Result;
use pacc_protocol::messages::agent_to_sim::JointCommand;
use pacc_protocol::messages::clock::Clock;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{GroundTruth, PayloadTruth, SimReport};
use pacc_protocol::messages::scene::{BodyPoses, SceneModel};
use pacc_protocol::messages::sim_to_agent::{SensorFrame, SimToAgent};
use pacc_protocol::RobotId;
use std::time::{Duration, Instant};

/// One thing the sim-server hears.
#[derive(Debug, Clone, PartialEq)]
pub enum Event {
    /// A valid command on its robot's key, and when it was received.
    Command(RobotId, JointCommand, Instant),
    /// A velocity window of the human leader.
    HumanWindow(VelocityWindow),
    /// A refused message: the robot its key names (if any), the key, and why.
    Bad(Option<RobotId>, String, String),
    /// A robot's agent came up (true) or went away (false).
    AgentAlive(RobotId, bool),
    /// The leader process came up (true) or went away (false).
    LeaderAlive(bool),
}

/// The sim-server's network and the wall clock it paces and times out on. Publications index
/// robots by their position in the scenario.
pub trait Bus {
    /// The wall clock.
    fn now(&self) -> Instant;
    /// The next event already received, if any.
    fn try_recv(&mut self) -> Option<Event>;
    /// The next event, waiting at most `timeout` for one.
    fn recv_timeout(&mut self, timeout: Duration) -> Option<Event>;
    /// Publishes the run clock.
    fn publish_clock(&mut self, clock: &Clock) -> Result<()>;
    /// Publishes to robot `idx`'s agent (a sensor frame, or the end of the run).
    fn publish_sensors(&mut self, idx: usize, msg: &SimToAgent) -> Result<()>;
    /// Publishes robot `idx`'s ground truth (diagnostics).
    fn publish_ground_truth(&mut self, idx: usize, truth: &GroundTruth) -> Result<()>;
    /// Publishes the payload's ground truth (diagnostics).
    fn publish_payload_truth(&mut self, truth: &PayloadTruth) -> Result<()>;
    /// Publishes what the scene's bodies look like (for viewers).
    fn publish_scene_model(&mut self, model: &SceneModel) -> Result<()>;
    /// Publishes where every body is (for viewers).
    fn publish_body_poses(&mut self, poses: &BodyPoses) -> Result<()>;
    /// Publishes the end-of-run report; must not be lost.
    fn publish_report(&mut self, report: &SimReport) -> Result<()>;
}

/// The physics the run loop steps; robots are indexed by their position in the scenario.
pub trait SimWorld {
    /// The robots, in scenario order.
    fn robot_ids(&self) -> Vec<RobotId>;
    /// The sensor frame of robot `idx` for `tick`.
    fn sensor_frame(&self, idx: usize, tick: u64) -> SensorFrame;
    /// Applies leg torques to robot `idx`.
    fn set_torques(&mut self, idx: usize, tau_nm: &[f64]);
    /// The safe mode of robot `idx`: it sits down under damping.
    fn sit_down(&mut self, idx: usize);
    /// Steps one control tick.
    fn step_tick(&mut self);
    /// Simulated time.
    fn time_s(&self) -> f64;
    /// Physics steps taken so far.
    fn physics_steps(&self) -> u64;
    /// Ground-truth base pose of robot `idx`.
    fn base_pose(&self, idx: usize) -> BasePose;
    /// Generalized position of robot `idx` (for the report).
    fn robot_qpos(&self, idx: usize) -> Vec<f64>;
    /// The payload's state, if there is a payload.
    fn payload_state(&self) -> Option<PayloadState>;
    /// Each hook's force on its carrier.
    fn hook_forces(&self) -> Vec<(Carrier, [f64; 3])>;
    /// Whether there is a simulated human.
    fn has_human(&self) -> bool;
    /// The human's hand pose (x, y, z, heading).
    fn human_pose(&self) -> Option<[f64; 4]>;
    /// Moves the human's hand by one tick of `cmd` (vx, vy, yaw rate in its heading frame).
    fn move_human(&mut self, cmd: [f64; 3], dt: f64);
    /// The state worth rendering now.
    fn snapshot(&self) -> Snapshot;
    /// What the bodies look like.
    fn scene_model(&self) -> SceneModel;
    /// Where every body is, stamped `tick`.
    fn body_poses(&mut self, tick: u64) -> BodyPoses;
    /// The world's MJCF.
    fn xml(&self) -> &str;
}

impl SimWorld for World {
    fn robot_ids(&self) -> Vec<RobotId> {
        World::robot_ids(self)
    }
    fn sensor_frame(&self, idx: usize, tick: u64) -> SensorFrame {
        World::sensor_frame(self, idx, tick)
    }
    fn set_torques(&mut self, idx: usize, tau_nm: &[f64]) {
        World::set_torques(self, idx, tau_nm)
    }
    fn sit_down(&mut self, idx: usize) {
        World::sit_down(self, idx)
    }
    fn step_tick(&mut self) {
        World::step_tick(self)
    }
    fn time_s(&self) -> f64 {
        World::time_s(self)
    }
    fn physics_steps(&self) -> u64 {
        World::physics_steps(self)
    }
    fn base_pose(&self, idx: usize) -> BasePose {
        World::base_pose(self, idx)
    }
    fn robot_qpos(&self, idx: usize) -> Vec<f64> {
        World::robot_qpos(self, idx)
    }
    fn payload_state(&self) -> Option<PayloadState> {
        World::payload_state(self)
    }
    fn hook_forces(&self) -> Vec<(Carrier, [f64; 3])> {
        World::hook_forces(self)
    }
    fn has_human(&self) -> bool {
        World::has_human(self)
    }
    fn human_pose(&self) -> Option<[f64; 4]> {
        World::human_pose(self)
    }
    fn move_human(&mut self, cmd: [f64; 3], dt: f64) {
        World::move_human(self, cmd, dt)
    }
    fn snapshot(&self) -> Snapshot {
        World::snapshot(self)
    }
    fn scene_model(&self) -> SceneModel {
        World::scene_model(self)
    }
    fn body_poses(&mut self, tick: u64) -> BodyPoses {
        World::body_poses(self, tick)
    }
    fn xml(&self) -> &str {
        World::xml(self)
    }
}
