//! The leader's loop on a scripted bus.

use super::*;
use crate::script::Script;
use pacc_protocol::encode;
use pacc_protocol::keys::Keys;
use pacc_protocol::scenario::{StepMode, Waypoint};
use pacc_protocol::{RobotId, WorldName};
use std::collections::VecDeque;

/// Events in batches: a wait gives the first of the next batch (an empty batch: a timeout; no
/// batch left: closed), the rest arrive at once after it. Every window published is kept with
/// the number of the wait it followed.
struct FakeBus {
    batches: VecDeque<Vec<Event>>,
    current: VecDeque<Event>,
    round: usize,
    targets: u64,
    published: Vec<(usize, VelocityWindow)>,
}

impl FakeBus {
    fn new(batches: Vec<Vec<Event>>) -> Self {
        Self {
            batches: batches.into(),
            current: VecDeque::new(),
            round: 0,
            targets: 2,
            published: Vec::new(),
        }
    }

    fn round(&self, r: usize) -> Vec<VelocityWindow> {
        self.published
            .iter()
            .filter(|(n, _)| *n == r)
            .map(|(_, w)| *w)
            .collect()
    }
}

impl Bus for FakeBus {
    fn recv(&mut self, _timeout: Duration) -> Received {
        self.round += 1;
        let Some(batch) = self.batches.pop_front() else {
            return Received::Closed;
        };
        self.current = batch.into();
        match self.current.pop_front() {
            Some(ev) => Received::Event(ev),
            None => Received::Timeout,
        }
    }
    fn try_recv(&mut self) -> Option<Event> {
        self.current.pop_front()
    }
    fn publish(&mut self, w: &VelocityWindow) -> Result<u64> {
        self.published.push((self.round, *w));
        Ok(self.targets)
    }
}

fn walk() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../deploy/scenarios/walk.toml");
    Scenario::from_path(path).expect("walk.toml")
}

fn keys() -> Keys {
    Keys::new(WorldName::new("w".to_string()).unwrap())
}

fn clock(tick: u64, state: RunState) -> Event {
    Event::Clock(Clock {
        tick,
        sim_time_s: tick as f64 * 0.002,
        control_dt_s: 0.002,
        step_mode: StepMode::Lockstep,
        state,
        total_ticks: 11_000,
    })
}

fn running(tick: u64) -> Event {
    clock(tick, RunState::Running)
}

fn lead(scenario: &Scenario, teleop: bool, bus: &mut FakeBus) -> Summary {
    let route = Route::of(scenario, &keys()).unwrap();
    run(scenario, &route, teleop, bus, &Shutdown::manual()).unwrap()
}

#[test]
fn scripted_segments_give_the_script_windows_at_every_tick() {
    let s = walk();
    let ticks = [0u64, 450, 500, 10_450];
    let mut bus = FakeBus::new(ticks.iter().map(|t| vec![running(*t)]).collect());
    let summary = lead(&s, false, &mut bus);
    let script = Script::new(&s.leader, Pose2::default(), s.control_dt_s);
    for (i, t) in ticks.iter().enumerate() {
        assert_eq!(
            bus.round(i + 1),
            script.windows(*t, LOOKAHEAD_TICKS),
            "tick {t}"
        );
    }
    // The start delay (1 s = 500 ticks) stands, then the segment walks, until its end.
    let vx = s.leader.segments[0].vx_m_s;
    let w = bus.round(2);
    assert_eq!(w.len(), 2);
    assert_eq!(
        (w[0].from_tick, w[0].until_tick, w[0].vx_m_s),
        (450, 500, 0.0)
    );
    assert_eq!(
        (w[1].from_tick, w[1].until_tick, w[1].vx_m_s),
        (500, 550, vx)
    );
    let w = bus.round(4);
    assert_eq!(
        (w[0].vx_m_s, w[1].from_tick, w[1].vx_m_s),
        (vx, 10_500, 0.0)
    );
    assert_eq!(summary.published, 2 * bus.published.len() as u64);
    assert_eq!((summary.bad, summary.feedback_gaps), (0, 0));
}

#[test]
fn a_wait_without_events_publishes_again_and_a_finished_run_stops() {
    let s = walk();
    let mut bus = FakeBus::new(vec![
        vec![running(600)],
        vec![],
        vec![running(610), clock(620, RunState::Finished)],
        vec![running(700)],
    ]);
    lead(&s, false, &mut bus);
    assert_eq!(bus.round(2), bus.round(1), "re-sent after a timeout");
    assert!(bus.round(3).is_empty() && bus.round(4).is_empty());
    assert_eq!(bus.batches.len(), 1, "stopped at the finished clock");
}

#[test]
fn a_restarted_clock_is_a_new_episode_from_its_tick() {
    let s = walk();
    let route = Route::of(&s, &keys()).unwrap();
    let mut l = Leader::new(&s, &route, false);
    assert!(!l.on_event(running(5000)));
    assert!(!l.on_event(running(4950)), "late clock samples are ignored");
    assert_eq!(l.tick(), 5000);
    l.on_event(running(10));
    assert_eq!(l.tick(), 10, "far behind: the sim restarted");
    l.on_event(running(500));
    l.on_event(clock(0, RunState::Waiting));
    assert_eq!(l.tick(), 0);
    assert_eq!(l.windows()[0].from_tick, 0);
}

#[test]
fn teleop_keys_drive_short_windows_from_the_tick() {
    let s = walk();
    let mut bus = FakeBus::new(vec![vec![running(300), Event::Keys("ww".into())]]);
    lead(&s, true, &mut bus);
    let w = bus.round(1);
    assert_eq!(w.len(), 1);
    assert_eq!(
        (w[0].from_tick, w[0].until_tick),
        (300, 300 + TELEOP_WINDOW_TICKS)
    );
    assert!((w[0].vx_m_s - 0.1).abs() < 1e-12 && w[0].yaw_rate_rad_s == 0.0);
}

#[test]
fn shutdown_stops_before_anything_is_published() {
    let s = walk();
    let route = Route::of(&s, &keys()).unwrap();
    let mut bus = FakeBus::new(vec![vec![running(0)]]);
    let shutdown = Shutdown::manual();
    shutdown.request();
    let summary = run(&s, &route, false, &mut bus, &shutdown).unwrap();
    assert_eq!(summary.published, 0);
    assert!(bus.published.is_empty());
}

/// `walk.toml` with one waypoint 2 m to the robot's left, the robot starting towards it.
fn waypoint_walk() -> Scenario {
    let mut s = walk();
    s.leader.segments.clear();
    s.leader.waypoints = vec![Waypoint { x_m: 0.0, y_m: 2.0 }];
    s.leader.start_delay_s = 0.0;
    s.robots[0].start.yaw_rad = std::f64::consts::FRAC_PI_2;
    s
}

fn truth(tick: u64, x: f64, y: f64, yaw: f64) -> GroundTruth {
    GroundTruth {
        robot: RobotId(0),
        tick,
        sim_time_s: tick as f64 * 0.002,
        base_pos_m: [x, y, 0.4],
        base_rpy_rad: [0.0, 0.0, yaw],
        base_lin_vel_m_s: [0.0; 3],
        hook_force_world_n: None,
    }
}

#[test]
fn the_waypoint_loop_is_closed_on_the_leader_robots_true_pose() {
    let s = waypoint_walk();
    let route = Route::of(&s, &keys()).unwrap();
    let key = route
        .pose_key
        .clone()
        .expect("a closed loop listens to the leader's pose");
    assert_eq!(key, keys().ground_truth(RobotId(0)));
    // The robot reports it has turned away to face +x: the waypoint is now to its left.
    let pose = encode(&truth(0, 0.0, 0.0, 0.0));
    let mut bus = FakeBus::new(vec![vec![pose_event(&key, &pose), running(0)]]);
    let summary = lead(&s, false, &mut bus);
    let w = bus.round(1);
    assert_eq!(w.len(), 2, "{w:?}");
    // Block 0 from the start pose, facing the waypoint: walk straight.
    assert!(
        w[0].vx_m_s > 0.0 && w[0].yaw_rate_rad_s.abs() < 1e-9,
        "{:?}",
        w[0]
    );
    // Block 1 from the reported pose of tick 0: turn left, in place, toward the waypoint.
    assert_eq!(w[1].from_tick, crate::feedback::BLOCK_TICKS);
    assert!(
        w[1].yaw_rate_rad_s > 0.0 && w[1].vx_m_s == 0.0,
        "{:?}",
        w[1]
    );
    assert_eq!((summary.bad, summary.feedback_gaps), (0, 0));
}

#[test]
fn a_script_leader_does_not_listen_to_a_pose() {
    assert_eq!(Route::of(&walk(), &keys()).unwrap().pose_key, None);
}

#[test]
fn malformed_or_non_finite_poses_are_counted_and_ignored() {
    let s = waypoint_walk();
    let key = "pacc/w/diag/robot/0/ground_truth";
    let garbage = pose_event(key, b"\x01\x00not a pose");
    assert!(
        matches!(&garbage, Event::Bad(k, _) if k == key),
        "{garbage:?}"
    );
    let nan = pose_event(key, &encode(&truth(0, f64::NAN, 0.0, 0.0)));
    assert_eq!(nan, Event::Bad(key.into(), "non-finite pose".into()));
    let bad_clock = clock_event("pacc/w/clock", b"");
    assert!(matches!(bad_clock, Event::Bad(..)));
    let mut bus = FakeBus::new(vec![vec![garbage, nan, bad_clock, running(0)]]);
    let summary = lead(&s, false, &mut bus);
    assert_eq!(summary.bad, 3);
    // No pose of tick 0 arrived: only block 0 (from the start) is computed.
    assert_eq!(bus.round(1).len(), 1);
}
