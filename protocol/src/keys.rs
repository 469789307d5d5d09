//! Every Zenoh key expression of the system, built from typed ids. No other crate formats a key.
//!
//! | key | from → to | message |
//! |---|---|---|
//! | `pacc/<world>/robot/<id>/sensors` | sim → agent `id` | [`SimToAgent`](crate::messages::sim_to_agent::SimToAgent) |
//! | `pacc/<world>/robot/<id>/command` | agent `id` → sim | [`JointCommand`](crate::messages::agent_to_sim::JointCommand) |
//! | `pacc/<world>/robot/<id>/cmd_vel` | leader → agent `id` | [`VelocityWindow`](crate::messages::leader::VelocityWindow) |
//! | `pacc/<world>/robot/<id>/telemetry` | agent `id` → recorder | [`Telemetry`](crate::messages::report::Telemetry) |
//! | `pacc/<world>/robot/<id>/report` | agent `id` → recorder | [`AgentReport`](crate::messages::report::AgentReport) |
//! | `pacc/<world>/human/cmd_vel` | leader → sim | [`VelocityWindow`](crate::messages::leader::VelocityWindow) |
//! | `pacc/<world>/operator/cmd_vel` | operator (the launcher's Foxglove Teleop bridge) → leader | [`OperatorCommand`](crate::messages::leader::OperatorCommand) |
//! | `pacc/<world>/clock` | sim → leader, recorder | [`Clock`](crate::messages::clock::Clock) |
//! | `pacc/<world>/diag/robot/<id>/ground_truth` | sim → recorder; the leader robot's → leader (waypoint loop, the operator's eyes) | [`GroundTruth`](crate::messages::report::GroundTruth) |
//! | `pacc/<world>/diag/payload` | sim → recorder | [`PayloadTruth`](crate::messages::report::PayloadTruth) |
//! | `pacc/<world>/diag/report` | sim → recorder | [`SimReport`](crate::messages::report::SimReport) |
//! | `pacc/<world>/alive/sim` | liveliness token of the sim-server | — |
//! | `pacc/<world>/alive/leader` | liveliness token of the leader | — |
//! | `pacc/<world>/alive/agent/<id>` | liveliness token of agent `id` | — |
//!
//! Keys are plain `String`s so that this crate does not depend on Zenoh; every one of them is a
//! valid Zenoh key expression (checked in the tests of the crates that open sessions).

use crate::ids::{RobotId, WorldName};

const ROOT: &str = "pacc";

/// The per-robot channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum RobotChannel {
    /// Sensor frames from the sim-server (or a hardware driver) to the robot's agent.
    Sensors,
    /// Joint commands from the agent to the sim-server.
    Command,
    /// Velocity commands from the leader to the robot's agent.
    CmdVel,
    /// Controller telemetry from the agent, for recording only.
    Telemetry,
    /// The agent's end-of-run report, for recording only.
    Report,
}

impl RobotChannel {
    /// All channels, for exhaustive tests.
    pub const ALL: [RobotChannel; 5] = [
        RobotChannel::Sensors,
        RobotChannel::Command,
        RobotChannel::CmdVel,
        RobotChannel::Telemetry,
        RobotChannel::Report,
    ];

    fn chunk(self) -> &'static str {
        match self {
            RobotChannel::Sensors => "sensors",
            RobotChannel::Command => "command",
            RobotChannel::CmdVel => "cmd_vel",
            RobotChannel::Telemetry => "telemetry",
            RobotChannel::Report => "report",
        }
    }

    fn from_chunk(chunk: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|c| c.chunk() == chunk)
    }
}

/// Builds the keys of one world.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    world: WorldName,
}

impl Keys {
    /// The key builder of `world`.
    pub fn new(world: WorldName) -> Self {
        Self { world }
    }

    /// The world these keys belong to.
    pub fn world(&self) -> &WorldName {
        &self.world
    }

    fn prefix(&self) -> String {
        format!("{ROOT}/{}", self.world)
    }

    /// `pacc/<world>/robot/<id>/<channel>`.
    pub fn robot(&self, id: RobotId, channel: RobotChannel) -> String {
        format!("{}/robot/{id}/{}", self.prefix(), channel.chunk())
    }

    /// `pacc/<world>/robot/*/<channel>`: the channel of every robot (sim-server and recorder only).
    pub fn every_robot(&self, channel: RobotChannel) -> String {
        format!("{}/robot/*/{}", self.prefix(), channel.chunk())
    }

    /// Parses `pacc/<world>/robot/<id>/<channel>` of this world.
    pub fn parse_robot(&self, key: &str) -> Option<(RobotId, RobotChannel)> {
        let rest = key.strip_prefix(&self.prefix())?.strip_prefix("/robot/")?;
        let (id, channel) = rest.split_once('/')?;
        Some((id.parse().ok()?, RobotChannel::from_chunk(channel)?))
    }

    /// `pacc/<world>/human/cmd_vel`: velocity commands for the simulated human.
    pub fn human_cmd_vel(&self) -> String {
        format!("{}/human/cmd_vel", self.prefix())
    }

    /// `pacc/<world>/operator/cmd_vel`: a remote operator's velocity command for the leader
    /// (Foxglove's Teleop panel through `pacc run --foxglove-teleop`; read by
    /// `pacc-leader --remote`).
    pub fn operator_cmd_vel(&self) -> String {
        format!("{}/operator/cmd_vel", self.prefix())
    }

    /// `pacc/<world>/clock`: the sim-server's tick, for the leader and the recorder.
    pub fn clock(&self) -> String {
        format!("{}/clock", self.prefix())
    }

    /// `pacc/<world>/diag/robot/<id>/ground_truth`: simulator ground truth, read by no agent (the
    /// recorder; the leader steering by the leader robot's true pose).
    pub fn ground_truth(&self, id: RobotId) -> String {
        format!("{}/diag/robot/{id}/ground_truth", self.prefix())
    }

    /// `pacc/<world>/diag/robot/*/ground_truth`.
    pub fn every_ground_truth(&self) -> String {
        format!("{}/diag/robot/*/ground_truth", self.prefix())
    }

    /// Parses a ground-truth key of this world.
    pub fn parse_ground_truth(&self, key: &str) -> Option<RobotId> {
        let rest = key
            .strip_prefix(&self.prefix())?
            .strip_prefix("/diag/robot/")?;
        rest.strip_suffix("/ground_truth")?.parse().ok()
    }

    /// `pacc/<world>/diag/payload`: payload and human ground truth.
    pub fn payload_truth(&self) -> String {
        format!("{}/diag/payload", self.prefix())
    }

    /// `pacc/<world>/diag/scene/model`: what the simulated scene's bodies look like.
    pub fn scene_model(&self) -> String {
        format!("{}/diag/scene/model", self.prefix())
    }

    /// `pacc/<world>/diag/scene/poses`: where every simulated body is.
    pub fn body_poses(&self) -> String {
        format!("{}/diag/scene/poses", self.prefix())
    }

    /// `pacc/<world>/diag/report`: the sim-server's end-of-run report.
    pub fn sim_report(&self) -> String {
        format!("{}/diag/report", self.prefix())
    }

    /// `pacc/<world>/alive/sim`: liveliness token of the sim-server.
    pub fn alive_sim(&self) -> String {
        format!("{}/alive/sim", self.prefix())
    }

    /// `pacc/<world>/alive/leader`: liveliness token of the leader.
    pub fn alive_leader(&self) -> String {
        format!("{}/alive/leader", self.prefix())
    }

    /// `pacc/<world>/alive/agent/<id>`: liveliness token of agent `id`.
    pub fn alive_agent(&self, id: RobotId) -> String {
        format!("{}/alive/agent/{id}", self.prefix())
    }

    /// `pacc/<world>/alive/agent/*`.
    pub fn every_alive_agent(&self) -> String {
        format!("{}/alive/agent/*", self.prefix())
    }

    /// Parses an agent liveliness key of this world.
    pub fn parse_alive_agent(&self, key: &str) -> Option<RobotId> {
        key.strip_prefix(&self.prefix())?
            .strip_prefix("/alive/agent/")?
            .parse()
            .ok()
    }

    /// `pacc/<world>/**`: everything of this world (for tools that watch all traffic).
    pub fn everything(&self) -> String {
        format!("{}/**", self.prefix())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn keys() -> Keys {
        Keys::new(WorldName::new("w1").unwrap())
    }

    #[test]
    fn robot_keys_round_trip() {
        let k = keys();
        for id in [0u16, 7, 65535] {
            for ch in RobotChannel::ALL {
                let key = k.robot(RobotId(id), ch);
                assert_eq!(k.parse_robot(&key), Some((RobotId(id), ch)), "{key}");
            }
        }
        assert_eq!(
            k.robot(RobotId(3), RobotChannel::Sensors),
            "pacc/w1/robot/3/sensors"
        );
        assert_eq!(
            k.every_robot(RobotChannel::Command),
            "pacc/w1/robot/*/command"
        );
    }

    #[test]
    fn foreign_and_malformed_keys_are_refused() {
        let k = keys();
        let other = Keys::new(WorldName::new("w2").unwrap());
        assert_eq!(
            k.parse_robot(&other.robot(RobotId(1), RobotChannel::Command)),
            None
        );
        for bad in [
            "pacc/w1/robot/x/command",
            "pacc/w1/robot/1/unknown",
            "pacc/w1/robot/1",
            "pacc/w1/robot/01/command",
            "pacc/w10/robot/1/command",
            "pacc/w1/robot/1/command/extra",
        ] {
            assert_eq!(k.parse_robot(bad), None, "{bad}");
        }
    }

    #[test]
    fn liveliness_and_diag_keys_parse() {
        let k = keys();
        assert_eq!(
            k.parse_alive_agent(&k.alive_agent(RobotId(4))),
            Some(RobotId(4))
        );
        assert_eq!(k.parse_alive_agent(&k.alive_sim()), None);
        assert_eq!(
            k.parse_ground_truth(&k.ground_truth(RobotId(2))),
            Some(RobotId(2))
        );
        assert_eq!(k.alive_sim(), "pacc/w1/alive/sim");
        assert_eq!(k.clock(), "pacc/w1/clock");
    }

    #[test]
    fn the_operator_key_is_no_robot_key() {
        let k = keys();
        assert_eq!(k.operator_cmd_vel(), "pacc/w1/operator/cmd_vel");
        assert_eq!(k.parse_robot(&k.operator_cmd_vel()), None);
        assert_ne!(k.operator_cmd_vel(), k.human_cmd_vel());
    }
}
