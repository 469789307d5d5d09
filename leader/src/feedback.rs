//! Closing the operator's loop without losing lockstep determinism.
//!
//! Time is cut into blocks of `block` control ticks. The command of block k (ticks
//! `[kB, (k+1)B)`) is computed once, by the [`WaypointFollower`], from the leader robot's pose
//! at tick `kB − B` (the sim-server's ground truth, what an operator watching the robot sees;
//! rounded down to a ground-truth tick). That
//! pose exists one block before the window is needed, so an agent in lockstep (which answers
//! tick k only once a window covers it) never waits long, and whatever the delivery timing the
//! same poses give the same windows: a seeded run stays reproducible.
//!
//! When the scheduled pose never comes (its sample was lost, or the agent is down and the sim
//! moves on without it) the block is computed from the nearest pose there is, and counted in
//! [`FeedbackPlan::gaps`].

use crate::follow::WaypointFollower;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::scenario::{LeaderSpec, Pose2};
use std::collections::{BTreeMap, VecDeque};

/// Ticks per block (0.1 s at the 500 Hz control rate).
pub const BLOCK_TICKS: u64 = 50;
/// Poses averaged into one input: one crawl cycle (2 s at 500 Hz).
pub const SMOOTH_TICKS: u64 = 1000;
/// Computed windows kept for re-sending.
const KEEP_WINDOWS: usize = 64;

/// The closed-loop plan of a robot leader following waypoints.
#[derive(Debug, Clone)]
pub struct FeedbackPlan {
    follower: WaypointFollower,
    start: Pose2,
    block: u64,
    pose_every: u64,
    /// First block that walks (blocks before it, the start delay, are zero).
    first_walking_block: u64,
    poses: BTreeMap<u64, Pose2>,
    /// The newest pose received (tick, pose).
    latest: Option<(u64, Pose2)>,
    windows: VecDeque<VelocityWindow>,
    next_block: u64,
    gaps: u64,
}

impl FeedbackPlan {
    /// The plan of `spec` for a robot starting at `start`; control period `dt`, poses reported
    /// every `pose_every` ticks.
    pub fn new(spec: &LeaderSpec, start: Pose2, dt: f64, pose_every: u64) -> Self {
        let block = BLOCK_TICKS;
        let start_tick = (spec.start_delay_s / dt).round() as u64;
        Self {
            follower: WaypointFollower::new(spec, start),
            start,
            block,
            pose_every: pose_every.max(1),
            first_walking_block: start_tick.div_ceil(block),
            poses: BTreeMap::new(),
            latest: None,
            windows: VecDeque::new(),
            next_block: 0,
            gaps: 0,
        }
    }

    /// A pose reported by the leader robot's agent for `tick`.
    pub fn on_pose(&mut self, tick: u64, pose: Pose2) {
        if self.latest.is_none_or(|(t, _)| tick >= t) {
            self.latest = Some((tick, pose));
        }
        if tick + SMOOTH_TICKS >= self.input_tick(self.next_block) {
            self.poses.insert(tick, pose);
        }
    }

    /// Computes every block whose input is there. `clock_tick` is the latest tick of the sim's
    /// clock: a block the sim has already reached is computed from the newest pose held (no
    /// agent is waiting for it, and its scheduled pose would come too late).
    pub fn advance(&mut self, clock_tick: u64) {
        loop {
            let k = self.next_block;
            let cmd = if k < self.first_walking_block {
                [0.0; 3]
            } else if k == 0 {
                self.follower.command(self.start)
            } else {
                let want = self.input_tick(k);
                let pose = if self.poses.contains_key(&want) {
                    self.smoothed(want)
                } else if let Some((_, p)) = self.poses.range(want..).next() {
                    self.gaps += 1;
                    *p
                } else if clock_tick >= k * self.block {
                    self.gaps += 1;
                    self.latest.map_or(self.start, |(_, p)| p)
                } else {
                    return;
                };
                self.follower.command(pose)
            };
            self.push(k, cmd);
            self.next_block += 1;
            let keep_from = self
                .input_tick(self.next_block)
                .saturating_sub(SMOOTH_TICKS);
            self.poses = self.poses.split_off(&keep_from);
        }
    }

    /// The computed windows overlapping `[tick, tick + lookahead)`.
    pub fn windows(&self, tick: u64, lookahead: u64) -> Vec<VelocityWindow> {
        let end = tick.saturating_add(lookahead);
        self.windows
            .iter()
            .filter(|w| w.until_tick > tick && w.from_tick < end)
            .copied()
            .collect()
    }

    /// Blocks computed from a pose other than the scheduled one.
    pub fn gaps(&self) -> u64 {
        self.gaps
    }

    /// Whether the last waypoint has been reached.
    pub fn done(&self) -> bool {
        self.follower.done()
    }

    /// Index of the waypoint being walked to.
    pub fn target(&self) -> Option<usize> {
        self.follower.target()
    }

    /// The pose at `tick` with its position averaged over `(tick − SMOOTH_TICKS, tick]` (the
    /// heading is not averaged: it barely sways, and a lagging heading would overshoot turns).
    fn smoothed(&self, tick: u64) -> Pose2 {
        let from = (tick + 1).saturating_sub(SMOOTH_TICKS);
        let (mut x, mut y, mut n) = (0.0, 0.0, 0.0);
        for p in self.poses.range(from..=tick).map(|(_, p)| p) {
            x += p.x_m;
            y += p.y_m;
            n += 1.0;
        }
        Pose2 {
            x_m: x / n,
            y_m: y / n,
            yaw_rad: self.poses[&tick].yaw_rad,
        }
    }

    /// The telemetry tick block `k` is computed from.
    fn input_tick(&self, k: u64) -> u64 {
        let t = (k * self.block).saturating_sub(self.block);
        t / self.pose_every * self.pose_every
    }

    fn push(&mut self, k: u64, [vx, vy, wz]: [f64; 3]) {
        self.windows.push_back(VelocityWindow {
            from_tick: k * self.block,
            until_tick: (k + 1) * self.block,
            vx_m_s: vx,
            vy_m_s: vy,
            yaw_rate_rad_s: wz,
        });
        if self.windows.len() > KEEP_WINDOWS {
            self.windows.pop_front();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::scenario::Waypoint;

    fn spec() -> LeaderSpec {
        LeaderSpec {
            waypoints: vec![Waypoint { x_m: 2.0, y_m: 0.0 }],
            waypoint_speed_m_s: 0.1,
            start_delay_s: 0.2,
            ..Default::default()
        }
    }

    fn at(x: f64, y: f64) -> Pose2 {
        Pose2 {
            x_m: x,
            y_m: y,
            yaw_rad: 0.0,
        }
    }

    #[test]
    fn start_delay_blocks_need_no_pose_and_later_blocks_wait_for_theirs() {
        let mut p = FeedbackPlan::new(&spec(), Pose2::default(), 0.002, 10);
        p.advance(0);
        // 0.2 s = 100 ticks = blocks 0 and 1 standing; block 2 needs the pose of tick 50.
        let w = p.windows(0, 1000);
        assert_eq!(w.len(), 2);
        assert!(w.iter().all(|w| w.vx_m_s == 0.0));
        p.on_pose(40, at(0.0, 0.0));
        p.advance(60);
        assert_eq!(p.windows(0, 1000).len(), 2);
        p.on_pose(50, at(0.0, 0.0));
        p.advance(60);
        let w = p.windows(100, 50);
        assert_eq!((w.len(), w[0].from_tick, w[0].until_tick), (1, 100, 150));
        assert_eq!(w[0].vx_m_s, 0.1);
        assert_eq!(p.gaps(), 0);
    }

    #[test]
    fn the_same_poses_give_the_same_windows_whatever_the_arrival_order() {
        let poses: Vec<(u64, Pose2)> = (0..40)
            .map(|i| (i * 10, at(0.0, 0.01 * i as f64)))
            .collect();
        let run = |order: &[(u64, Pose2)], clock_every: usize| {
            let mut p = FeedbackPlan::new(&spec(), Pose2::default(), 0.002, 10);
            for (i, (t, pose)) in order.iter().enumerate() {
                p.on_pose(*t, *pose);
                if i % clock_every == 0 {
                    p.advance(*t);
                }
            }
            p.advance(0);
            p.windows(0, 10_000)
        };
        let a = run(&poses, 1);
        let b = run(&poses, 7);
        assert_eq!(a, b);
        assert!(a.len() >= 7);
        // Drifting left, the later blocks steer right.
        assert!(a.last().unwrap().yaw_rate_rad_s < 0.0);
    }

    #[test]
    fn the_trunk_sway_of_a_crawl_cycle_is_averaged_out() {
        let spec = LeaderSpec {
            waypoints: vec![Waypoint { x_m: 5.0, y_m: 0.0 }],
            waypoint_speed_m_s: 0.1,
            ..Default::default()
        };
        let mut p = FeedbackPlan::new(&spec, Pose2::default(), 0.002, 10);
        for i in 0..600u64 {
            let t = i as f64 * 0.02;
            // ±5 cm lateral sway with the 2 s crawl cycle, walking at 0.1 m/s.
            let sway = 0.05 * (std::f64::consts::TAU * t / 2.0).sin();
            p.on_pose(i * 10, at(0.1 * t, sway));
            p.advance(i * 10);
        }
        let w = p.windows(1000, 5000);
        assert!(w.len() > 50);
        let worst = w.iter().map(|w| w.yaw_rate_rad_s.abs()).fold(0.0, f64::max);
        assert!(worst < 0.005, "heading commands from the sway: {worst}");
    }

    #[test]
    fn a_lost_pose_or_a_clock_that_moved_on_is_a_counted_gap() {
        let mut p = FeedbackPlan::new(&spec(), Pose2::default(), 0.002, 10);
        p.advance(0);
        // The pose of tick 50 is lost; tick 60's comes: block 2 is computed from it.
        p.on_pose(60, at(0.0, 0.0));
        p.advance(60);
        assert_eq!(p.gaps(), 1);
        assert_eq!(p.windows(100, 50).len(), 1);
        // No pose for block 3 (tick 100), but the sim is already at tick 150: the newest pose
        // (off the lane to the left) steers it right.
        p.on_pose(70, at(0.5, 0.3));
        p.advance(150);
        assert_eq!(p.gaps(), 2);
        let w = p.windows(150, 50);
        assert_eq!(w.len(), 1);
        assert!(w[0].yaw_rate_rad_s < 0.0);
    }
}
