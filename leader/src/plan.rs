//! What the leader drives and from what: the keys it publishes on, the start pose, the key of
//! the pose that closes a waypoint loop, and the plan the windows come from.

use crate::feedback::FeedbackPlan;
use crate::script::Script;
use anyhow::{Context, Result};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::GROUND_TRUTH_EVERY_TICKS;
use pacc_protocol::scenario::{LeaderKind, Pose2, Scenario};
use pacc_protocol::RobotId;

/// Ticks ahead of the sim's clock that the leader covers with windows.
pub const LOOKAHEAD_TICKS: u64 = 100;

/// Where the leader's windows go.
#[derive(Debug, Clone, PartialEq)]
pub struct Route {
    /// The keys the windows are published on: every leader robot's cmd_vel, or the human's.
    pub targets: Vec<String>,
    /// The pose the plan starts from (the first leader robot's start; the human's origin).
    pub start: Pose2,
    /// The first leader robot's ground truth, when its waypoints are followed closed loop on it:
    /// the operator watches the robot, as a human steering by eye would (no agent reads it).
    pub pose_key: Option<String>,
}

impl Route {
    /// The route of `scenario`'s leader.
    pub fn of(scenario: &Scenario, keys: &Keys) -> Result<Self> {
        match scenario.leader.kind {
            LeaderKind::Robot => {
                let ids = scenario.leader_robots();
                let first = *ids.first().context("no leader robot in the scenario")?;
                let start = scenario
                    .robot_spec(first)
                    .map(|r| r.start)
                    .unwrap_or_default();
                let targets = ids
                    .iter()
                    .map(|id| keys.robot(RobotId(*id), RobotChannel::CmdVel))
                    .collect();
                let pose_key =
                    Plan::closes_the_loop(scenario).then(|| keys.ground_truth(RobotId(first)));
                Ok(Self {
                    targets,
                    start,
                    pose_key,
                })
            }
            LeaderKind::Human => Ok(Self {
                targets: vec![keys.human_cmd_vel()],
                start: Pose2::default(),
                pose_key: None,
            }),
        }
    }
}

/// What the windows come from.
#[derive(Debug, Clone)]
pub enum Plan {
    /// Segments, or the human's waypoints: a function of the tick.
    Script(Script),
    /// A robot leader's waypoints, closed loop on its true pose.
    Feedback(FeedbackPlan),
}

impl Plan {
    /// Whether `scenario`'s leader follows waypoints closed loop (a robot leader with waypoints).
    pub fn closes_the_loop(scenario: &Scenario) -> bool {
        let spec = &scenario.leader;
        spec.kind == LeaderKind::Robot && !spec.waypoints.is_empty()
    }

    /// The plan of `scenario`'s leader, starting at `start`.
    pub fn new(scenario: &Scenario, start: Pose2) -> Self {
        let spec = &scenario.leader;
        if Self::closes_the_loop(scenario) {
            Plan::Feedback(FeedbackPlan::new(
                spec,
                start,
                scenario.control_dt_s,
                GROUND_TRUTH_EVERY_TICKS,
            ))
        } else {
            Plan::Script(Script::new(spec, start, scenario.control_dt_s))
        }
    }

    /// The windows to publish at `tick` (a closed-loop plan first computes what it can).
    pub fn windows(&mut self, tick: u64) -> Vec<VelocityWindow> {
        match self {
            Plan::Script(s) => s.windows(tick, LOOKAHEAD_TICKS),
            Plan::Feedback(f) => {
                let target = f.target();
                f.advance(tick);
                if f.target() != target {
                    tracing::info!(tick, waypoint = ?f.target(), gaps = f.gaps(), "waypoint reached");
                }
                f.windows(tick, LOOKAHEAD_TICKS)
            }
        }
    }

    /// A pose reported by the leader robot (used by a closed-loop plan only).
    pub fn on_pose(&mut self, tick: u64, pose: Pose2) {
        if let Plan::Feedback(f) = self {
            f.on_pose(tick, pose);
        }
    }

    /// Blocks of a closed-loop plan computed from a pose other than the scheduled one.
    pub fn gaps(&self) -> u64 {
        match self {
            Plan::Feedback(f) => f.gaps(),
            Plan::Script(_) => 0,
        }
    }
}
