//! The run loop against a fake bus (scripted agents on a virtual clock) and a fake world that
//! records what was applied to each robot at each tick: no Zenoh, no MuJoCo.

use super::*;
use crate::world::{BasePose, PayloadState, Snapshot};
use pacc_protocol::encode;
use pacc_protocol::keys::RobotChannel;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::{GroundTruth, PayloadTruth};
use pacc_protocol::messages::scene::{BodyPoses, SceneModel};
use pacc_protocol::messages::sim_to_agent::{Imu, SensorFrame};
use pacc_protocol::RobotId;

/// What a robot was driven with during one tick: the first torque, or damping.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Applied {
    Torque(f64),
    Damp,
}

struct FakeWorld {
    ids: Vec<RobotId>,
    /// Whether there is a simulated human, and its commands, one per tick.
    human: bool,
    human_moves: Vec<[f64; 3]>,
    now: Vec<Option<Applied>>,
    /// Per stepped tick, per robot.
    applied: Vec<Vec<Option<Applied>>>,
}

impl FakeWorld {
    fn new(n: u16) -> Self {
        Self {
            ids: (0..n).map(RobotId).collect(),
            human: false,
            human_moves: Vec::new(),
            now: vec![None; n as usize],
            applied: Vec::new(),
        }
    }
}

impl SimWorld for FakeWorld {
    fn robot_ids(&self) -> Vec<RobotId> {
        self.ids.clone()
    }
    fn sensor_frame(&self, idx: usize, tick: u64) -> SensorFrame {
        SensorFrame {
            robot: self.ids[idx],
            tick,
            sim_time_s: self.time_s(),
            leg_q_rad: [0.0; 12],
            leg_dq_rad_s: [0.0; 12],
            leg_tau_nm: [0.0; 12],
            arm_q_rad: [0.0; 3],
            arm_dq_rad_s: [0.0; 3],
            imu: Imu {
                quat_wxyz: [1.0, 0.0, 0.0, 0.0],
                gyro_rad_s: [0.0; 3],
                accel_m_s2: [0.0, 0.0, 9.81],
            },
            foot_contact: [true; 4],
            foot_force_n: [50.0; 4],
            foot_force_b_n: [[0.0; 3]; 4],
        }
    }
    fn set_torques(&mut self, idx: usize, tau_nm: &[f64]) {
        self.now[idx] = Some(Applied::Torque(tau_nm[0]));
    }
    fn sit_down(&mut self, idx: usize) {
        self.now[idx] = Some(Applied::Damp);
    }
    fn step_tick(&mut self) {
        self.applied
            .push(std::mem::replace(&mut self.now, vec![None; self.ids.len()]));
    }
    fn time_s(&self) -> f64 {
        self.applied.len() as f64 * 0.002
    }
    fn physics_steps(&self) -> u64 {
        self.applied.len() as u64 * 4
    }
    fn base_pose(&self, idx: usize) -> BasePose {
        BasePose {
            pos_m: [0.001 * self.applied.len() as f64, idx as f64, 0.3],
            quat_wxyz: [1.0, 0.0, 0.0, 0.0],
            lin_vel_m_s: [0.5, 0.0, 0.0],
        }
    }
    fn robot_qpos(&self, _idx: usize) -> Vec<f64> {
        vec![0.0; 22]
    }
    fn payload_state(&self) -> Option<PayloadState> {
        None
    }
    fn hook_forces(&self) -> Vec<(crate::mjcf::Carrier, [f64; 3])> {
        Vec::new()
    }
    fn has_human(&self) -> bool {
        self.human
    }
    fn human_pose(&self) -> Option<[f64; 4]> {
        None
    }
    fn move_human(&mut self, cmd: [f64; 3], _dt: f64) {
        self.human_moves.push(cmd);
    }
    fn scene_model(&self) -> SceneModel {
        SceneModel {
            bodies: vec!["world".into()],
            geoms: Vec::new(),
            hooks: Vec::new(),
        }
    }
    fn body_poses(&mut self, tick: u64) -> BodyPoses {
        BodyPoses {
            tick,
            sim_time_s: self.time_s(),
            poses: vec![[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]],
        }
    }
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            time_s: self.time_s(),
            qpos: Vec::new(),
            mocap_pos: Vec::new(),
            mocap_quat: Vec::new(),
        }
    }
    fn xml(&self) -> &str {
        "<mujoco/>"
    }
}

/// A message in flight: a command (stamped when delivered) or any other event.
enum Msg {
    Command(JointCommand),
    Event(Event),
}

/// How the fake agents answer robot `idx`'s frame of `tick`: messages and their delays.
type Agents = Box<dyn FnMut(usize, u64) -> Vec<(Duration, Msg)>>;

struct FakeBus {
    start: Instant,
    t: Duration,
    queue: Vec<(Duration, Msg)>,
    agents: Agents,
    /// Requests this shutdown when the clock of this tick goes out.
    shutdown_at: Option<(u64, Shutdown)>,
    frames: Vec<(usize, u64)>,
    goodbyes: Vec<(usize, String)>,
    /// The clocks published, each with the virtual time it went out.
    clocks: Vec<Clock>,
    clock_times: Vec<Duration>,
    truths: usize,
    /// Ticks of the body poses published, and how many scene models.
    poses: Vec<u64>,
    scene_models: usize,
    reports: Vec<SimReport>,
}

impl FakeBus {
    /// Every agent and the leader up at t = 0, answering as `agents` says.
    fn new(n: u16, agents: Agents) -> Self {
        let mut queue: Vec<(Duration, Msg)> = (0..n)
            .map(|i| {
                (
                    Duration::ZERO,
                    Msg::Event(Event::AgentAlive(RobotId(i), true)),
                )
            })
            .collect();
        queue.push((Duration::ZERO, Msg::Event(Event::LeaderAlive(true))));
        Self {
            start: Instant::now(),
            t: Duration::ZERO,
            queue,
            agents,
            shutdown_at: None,
            frames: Vec::new(),
            goodbyes: Vec::new(),
            clocks: Vec::new(),
            clock_times: Vec::new(),
            truths: 0,
            poses: Vec::new(),
            scene_models: 0,
            reports: Vec::new(),
        }
    }

    /// The earliest message due by `by`, taken out of the queue.
    fn pop_due(&mut self, by: Duration) -> Option<Event> {
        let (k, _) = self
            .queue
            .iter()
            .enumerate()
            .filter(|(_, (at, _))| *at <= by)
            .min_by_key(|(_, (at, _))| *at)?;
        let (at, msg) = self.queue.remove(k);
        self.t = self.t.max(at);
        Some(match msg {
            Msg::Command(c) => Event::Command(c.robot, c, self.start + at),
            Msg::Event(e) => e,
        })
    }
}

impl Bus for FakeBus {
    fn now(&self) -> Instant {
        self.start + self.t
    }
    fn try_recv(&mut self) -> Option<Event> {
        self.pop_due(self.t)
    }
    fn recv_timeout(&mut self, timeout: Duration) -> Option<Event> {
        let ev = self.pop_due(self.t + timeout);
        if ev.is_none() {
            self.t += timeout;
        }
        ev
    }
    fn publish_clock(&mut self, clock: &Clock) -> Result<()> {
        if let Some((tick, s)) = &self.shutdown_at {
            if clock.state == RunState::Running && clock.tick == *tick {
                s.request();
            }
        }
        self.clocks.push(*clock);
        self.clock_times.push(self.t);
        Ok(())
    }
    fn publish_sensors(&mut self, idx: usize, msg: &SimToAgent) -> Result<()> {
        match msg {
            SimToAgent::Sensors(f) => {
                self.frames.push((idx, f.tick));
                for (delay, m) in (self.agents)(idx, f.tick) {
                    self.queue.push((self.t + delay, m));
                }
            }
            SimToAgent::Shutdown { reason } => self.goodbyes.push((idx, reason.clone())),
        }
        Ok(())
    }
    fn publish_ground_truth(&mut self, _idx: usize, _truth: &GroundTruth) -> Result<()> {
        self.truths += 1;
        Ok(())
    }
    fn publish_payload_truth(&mut self, _truth: &PayloadTruth) -> Result<()> {
        Ok(())
    }
    fn publish_scene_model(&mut self, _model: &SceneModel) -> Result<()> {
        self.scene_models += 1;
        Ok(())
    }
    fn publish_body_poses(&mut self, poses: &BodyPoses) -> Result<()> {
        self.poses.push(poses.tick);
        Ok(())
    }
    fn publish_report(&mut self, report: &SimReport) -> Result<()> {
        self.reports.push(report.clone());
        Ok(())
    }
}

/// Robot `idx`'s command answering `tick`: its first torque names both.
fn cmd(idx: usize, tick: u64) -> JointCommand {
    JointCommand {
        robot: RobotId(idx as u16),
        tick,
        mode: CommandMode::Torque,
        tau_nm: vec![torque(idx, tick); 12],
    }
}

fn torque(idx: usize, tick: u64) -> f64 {
    1000.0 * idx as f64 + tick as f64
}

/// Two robots, 20 ticks of 2 ms, lockstep unless `extra` says otherwise.
fn scenario(extra: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "name = \"t\"\nduration_s = 0.04\n{extra}\n[[robots]]\nid = 0\nrole = \"leader\"\n[[robots]]\nid = 1\nrole = \"follower\"\nstart = {{ x_m = -1.2 }}\n"
    ))
    .unwrap()
}

fn keys() -> Keys {
    Keys::new(pacc_protocol::WorldName::new("t").unwrap())
}

fn run_with(bus: &mut FakeBus, scenario: &Scenario, shutdown: &Shutdown) -> (FakeWorld, RunOutput) {
    let world = FakeWorld::new(scenario.robots.len() as u16);
    run_on(world, bus, scenario, shutdown, false)
}

/// Runs `scenario` on `world` behind `bus`, waiting for the leader.
fn run_on(
    mut world: FakeWorld,
    bus: &mut FakeBus,
    scenario: &Scenario,
    shutdown: &Shutdown,
    paced: bool,
) -> (FakeWorld, RunOutput) {
    let options = SimOptions {
        wait_for_leader: true,
        snapshots: 0,
        frames_per_s: None,
        paced,
    };
    let out = run(bus, &mut world, &keys(), scenario, &options, shutdown).unwrap();
    (world, out)
}

#[test]
fn lockstep_steps_a_tick_only_once_every_live_agent_answered_it() {
    // Robot 1's agent is 30 ms slow, robot 0's 1 ms.
    let agents: Agents = Box::new(|idx, tick| {
        let delay = Duration::from_millis(if idx == 1 { 30 } else { 1 });
        vec![(delay, Msg::Command(cmd(idx, tick)))]
    });
    let mut bus = FakeBus::new(2, agents);
    let s = scenario("");
    let (world, out) = run_with(&mut bus, &s, &Shutdown::manual());
    assert_eq!(world.applied.len(), 20);
    for (tick, robots) in world.applied.iter().enumerate() {
        for (idx, a) in robots.iter().enumerate() {
            assert_eq!(
                *a,
                Some(Applied::Torque(torque(idx, tick as u64))),
                "tick {tick}"
            );
        }
    }
    for r in &out.report.robots {
        assert_eq!(r.missed_ticks, 0);
        assert_eq!(r.round_trip_us_median.map(|us| us > 500.0), Some(true));
    }
    assert!(
        bus.t >= Duration::from_millis(20 * 30),
        "waited for the slow agent"
    );
}

#[test]
fn paced_lockstep_never_runs_faster_than_the_wall_clock_and_does_not_catch_up() {
    // Agents answer within 10 µs, but robot 1 takes 9 ms over tick 5.
    let agents = || -> Agents {
        Box::new(|idx, tick| {
            let us = if idx == 1 && tick == 5 { 9000 } else { 10 };
            vec![(Duration::from_micros(us), Msg::Command(cmd(idx, tick)))]
        })
    };
    let starts = |paced: bool| -> Vec<Duration> {
        let mut bus = FakeBus::new(2, agents());
        let s = scenario("");
        let (world, _) = run_on(FakeWorld::new(2), &mut bus, &s, &Shutdown::manual(), paced);
        assert_eq!(world.applied.len(), 20);
        (bus.clocks.iter().zip(&bus.clock_times))
            .filter(|(c, _)| c.state == RunState::Running)
            .map(|(_, t)| *t)
            .collect()
    };
    let period = Duration::from_millis(2);
    let free = starts(false);
    assert!(free[1] - free[0] < period, "unpaced: {free:?}");
    // Paced: n ticks last at least n − 1 periods, over every stretch of the run; after the slow
    // tick the ticks are a period apart again (no burst to catch up).
    let paced = starts(true);
    assert_eq!(paced.len(), 20);
    for j in 0..paced.len() {
        for k in j + 1..paced.len() {
            assert!(
                paced[k] - paced[j] >= period * (k - j - 1) as u32,
                "ticks {j}..{k}: {paced:?}"
            );
        }
    }
    assert!(
        paced[8..].windows(2).all(|w| w[1] - w[0] >= period),
        "{paced:?}"
    );
}

#[test]
fn a_missing_answer_times_out_is_counted_and_the_last_command_is_held() {
    // Robot 1's agent never answers tick 3.
    let agents: Agents = Box::new(|idx, tick| {
        if idx == 1 && tick == 3 {
            return Vec::new();
        }
        vec![(Duration::from_millis(1), Msg::Command(cmd(idx, tick)))]
    });
    let mut bus = FakeBus::new(2, agents);
    let s = scenario("lockstep_timeout_s = 0.25");
    let (world, out) = run_with(&mut bus, &s, &Shutdown::manual());
    assert_eq!(world.applied[3][0], Some(Applied::Torque(torque(0, 3))));
    assert_eq!(
        world.applied[3][1],
        Some(Applied::Torque(torque(1, 2))),
        "held"
    );
    assert_eq!(world.applied[4][1], Some(Applied::Torque(torque(1, 4))));
    assert_eq!(out.report.robots[0].missed_ticks, 0);
    assert_eq!(out.report.robots[1].missed_ticks, 1);
    assert!(
        bus.t >= Duration::from_millis(250),
        "waited out the timeout"
    );
    assert!(bus.t < Duration::from_millis(300), "and only once");
    assert!(out.report.completed);
}

#[test]
fn refused_commands_are_counted_never_applied() {
    let k = keys();
    let key1 = k.robot(RobotId(1), RobotChannel::Command);
    let agents: Agents = Box::new(move |idx, tick| {
        let mut out = vec![(Duration::from_millis(2), Msg::Command(cmd(idx, tick)))];
        if idx == 1 && tick == 2 {
            let t0 = Instant::now();
            let mut short = cmd(1, 2);
            short.tau_nm.pop();
            let bad = [
                command_event(&k, &key1, b"\x01garbage", t0),
                command_event(&k, &key1, &encode(&cmd(0, 2)), t0),
                command_event(&k, &key1, &encode(&short), t0),
                command_event(&k, "nonsense/key", &encode(&cmd(1, 2)), t0),
            ];
            for ev in bad {
                out.push((Duration::from_millis(1), Msg::Event(ev)));
            }
            // A valid command for a robot the scenario does not have.
            let mut stranger = cmd(9, 2);
            stranger.robot = RobotId(9);
            out.push((Duration::from_millis(1), Msg::Command(stranger)));
        }
        out
    });
    let mut bus = FakeBus::new(2, agents);
    let (world, out) = run_with(&mut bus, &scenario(""), &Shutdown::manual());
    assert_eq!(out.report.robots[1].bad_messages, 3);
    assert_eq!(out.report.robots[0].bad_messages, 0);
    assert_eq!(out.report.bad_messages_unattributed, 2);
    assert_eq!(world.applied[2][1], Some(Applied::Torque(torque(1, 2))));
    assert_eq!(world.applied[2][0], Some(Applied::Torque(torque(0, 2))));
    assert!(out.report.completed);
}

#[test]
fn a_robot_whose_agent_is_lost_is_damped_while_the_others_go_on() {
    let agents: Agents = Box::new(|idx, tick| {
        if idx == 1 && tick == 5 {
            let gone = Event::AgentAlive(RobotId(1), false);
            return vec![(Duration::from_millis(1), Msg::Event(gone))];
        }
        if idx == 1 && tick > 5 {
            return Vec::new();
        }
        vec![(Duration::from_millis(1), Msg::Command(cmd(idx, tick)))]
    });
    let mut bus = FakeBus::new(2, agents);
    let (world, out) = run_with(&mut bus, &scenario(""), &Shutdown::manual());
    for tick in 5..20 {
        assert_eq!(world.applied[tick][1], Some(Applied::Damp), "tick {tick}");
        assert_eq!(
            world.applied[tick][0],
            Some(Applied::Torque(torque(0, tick as u64)))
        );
    }
    assert_eq!(out.report.robots[1].damped_ticks, 15);
    // With an agent gone the run goes on at real time, not waiting out any timeout.
    assert!(bus.t < Duration::from_millis(20 * 2 + 20));
}

#[test]
fn real_time_damps_a_robot_whose_commands_are_stale() {
    // Robot 1's agent falls silent after tick 10; its commands are stale after 10 ms.
    let agents: Agents = Box::new(|idx, tick| {
        if idx == 1 && tick > 10 {
            return Vec::new();
        }
        vec![(Duration::from_micros(500), Msg::Command(cmd(idx, tick)))]
    });
    let mut bus = FakeBus::new(2, agents);
    let s = scenario("step_mode = \"real_time\"\nstale_command_s = 0.01");
    let (world, out) = run_with(&mut bus, &s, &Shutdown::manual());
    assert_eq!(world.applied.len(), 20);
    for tick in 0..20 {
        let a = world.applied[tick][0];
        assert_eq!(
            a,
            Some(Applied::Torque(torque(0, tick as u64))),
            "tick {tick}"
        );
    }
    for tick in 0..=12 {
        assert_ne!(world.applied[tick][1], Some(Applied::Damp), "tick {tick}");
    }
    assert_eq!(
        world.applied[12][1],
        Some(Applied::Torque(torque(1, 10))),
        "held, fresh"
    );
    for tick in 17..20 {
        assert_eq!(
            world.applied[tick][1],
            Some(Applied::Damp),
            "stale at tick {tick}"
        );
    }
    assert!(out.report.robots[1].damped_ticks > 0);
    assert_eq!(out.report.robots[0].damped_ticks, 0);
    assert!(
        bus.t >= Duration::from_millis(40),
        "paced to the wall clock"
    );
}

#[test]
fn the_episode_ends_at_its_duration_with_the_report_published() {
    let agents: Agents =
        Box::new(|idx, tick| vec![(Duration::from_millis(1), Msg::Command(cmd(idx, tick)))]);
    let mut bus = FakeBus::new(2, agents);
    let (_, out) = run_with(&mut bus, &scenario(""), &Shutdown::manual());
    assert_eq!(bus.reports, vec![out.report.clone()]);
    let r = &out.report;
    assert!(r.completed);
    assert_eq!((r.ticks, r.physics_steps), (20, 80));
    assert_eq!(r.robots.len(), 2);
    assert_eq!(bus.frames.len(), 40);
    assert_eq!(bus.truths, 2 * 2, "ground truth every 10 ticks");
    assert_eq!(bus.poses, vec![10, 20], "the bodies' poses with it");
    assert_eq!(bus.scene_models, 1, "the scene's model at the start");
    let last = bus.clocks.last().unwrap();
    assert_eq!((last.state, last.tick), (RunState::Finished, 20));
    let bye = |i| (i, "run complete".to_string());
    assert_eq!(bus.goodbyes, vec![bye(0), bye(1)]);
}

#[test]
fn shutdown_ends_the_episode_early_with_the_report_published() {
    let agents: Agents =
        Box::new(|idx, tick| vec![(Duration::from_millis(1), Msg::Command(cmd(idx, tick)))]);
    let mut bus = FakeBus::new(2, agents);
    let shutdown = Shutdown::manual();
    bus.shutdown_at = Some((5, shutdown.clone()));
    let (world, out) = run_with(&mut bus, &scenario(""), &shutdown);
    let r = &out.report;
    assert!(!r.completed);
    assert_eq!(r.stop_reason.as_deref(), Some("interrupted"));
    assert_eq!(r.ticks, 6, "the tick under way is finished");
    assert_eq!(world.applied.len(), 6);
    assert_eq!(bus.reports.len(), 1);
    assert_eq!(bus.goodbyes.len(), 2);
    assert!(bus.goodbyes.iter().all(|(_, why)| why == "interrupted"));
}

#[test]
fn an_agent_that_never_comes_up_ends_the_startup_with_a_reason() {
    let agents: Agents =
        Box::new(|idx, tick| vec![(Duration::from_millis(1), Msg::Command(cmd(idx, tick)))]);
    let mut bus = FakeBus::new(1, agents);
    let s = scenario("startup_timeout_s = 1.5");
    let (world, out) = run_with(&mut bus, &s, &Shutdown::manual());
    let r = &out.report;
    assert!(!r.completed);
    assert_eq!(
        r.stop_reason.as_deref(),
        Some("startup timeout after 1.5 s waiting for agent 1")
    );
    assert_eq!(r.ticks, 0);
    assert!(world.applied.is_empty());
    assert!(bus.t >= Duration::from_millis(1500));
    assert!(bus.clocks.iter().any(|c| c.state == RunState::Waiting));
}

#[test]
fn lockstep_waits_for_the_human_leaders_window_and_moves_the_human_by_it() {
    let window = |from_tick, until_tick, vx_m_s| {
        Msg::Event(Event::HumanWindow(VelocityWindow {
            from_tick,
            until_tick,
            vx_m_s,
            vy_m_s: 0.0,
            yaw_rate_rad_s: 0.0,
        }))
    };
    // The window for ticks 10.. comes 40 ms after tick 10's frames went out.
    let agents: Agents = Box::new(move |idx, tick| {
        let mut out = vec![(Duration::from_millis(1), Msg::Command(cmd(idx, tick)))];
        match (idx, tick) {
            (0, 0) => out.push((Duration::from_millis(1), window(0, 10, 0.1))),
            (0, 10) => out.push((Duration::from_millis(40), window(10, 20, 0.2))),
            _ => {}
        }
        out
    });
    let mut bus = FakeBus::new(2, agents);
    let mut world = FakeWorld::new(2);
    world.human = true;
    let (world, out) = run_on(world, &mut bus, &scenario(""), &Shutdown::manual(), false);
    assert_eq!(world.human_moves.len(), 20);
    assert_eq!(world.human_moves[9], [0.1, 0.0, 0.0]);
    assert_eq!(
        world.human_moves[10],
        [0.2, 0.0, 0.0],
        "tick 10 waited for its window"
    );
    assert!(bus.t >= Duration::from_millis(40));
    assert!(out.report.robots.iter().all(|r| r.missed_ticks == 0));
}
