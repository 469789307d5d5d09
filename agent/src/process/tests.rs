//! The loop driven by a scripted bus and a fake clock: no Zenoh, no MuJoCo.

use super::*;
use crate::test_support::upright_frame;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::messages::report::Telemetry;
use pacc_protocol::scenario::Scenario;
use pacc_protocol::RobotId;
use std::cell::Cell;
use std::collections::VecDeque;
use std::rc::Rc;
use std::time::Instant;

/// A clock that moves only when the bus says time passes.
#[derive(Clone)]
struct FakeClock {
    base: Instant,
    at: Rc<Cell<Duration>>,
}

impl FakeClock {
    fn new() -> Self {
        Self {
            base: Instant::now(),
            at: Rc::new(Cell::new(Duration::ZERO)),
        }
    }
    fn advance(&self, d: Duration) {
        self.at.set(self.at.get() + d);
    }
}

impl Clock for FakeClock {
    fn now(&self) -> Instant {
        self.base + self.at.get()
    }
}

/// One step of the script: an event arriving, or silence for a while.
#[allow(clippy::large_enum_variant)]
enum Item {
    Ev(Event),
    Silence(Duration),
}

/// Plays a script; records what the loop publishes, with the fake time it was published at.
struct FakeBus {
    clock: FakeClock,
    script: VecDeque<Item>,
    commands: Vec<(Duration, JointCommand)>,
    telemetry: Vec<Telemetry>,
    report: Option<AgentReport>,
    refused: Vec<(String, u64)>,
    /// Joint commands cannot be published.
    cut: bool,
}

/// Each event takes this long to arrive.
const TRAVEL: Duration = Duration::from_millis(1);

impl FakeBus {
    fn new(clock: &FakeClock, script: Vec<Item>) -> Self {
        Self {
            clock: clock.clone(),
            script: script.into(),
            commands: Vec::new(),
            telemetry: Vec::new(),
            report: None,
            refused: Vec::new(),
            cut: false,
        }
    }

    /// The commands' ticks and modes, in order.
    fn answers(&self) -> Vec<(u64, CommandMode)> {
        self.commands
            .iter()
            .map(|(_, c)| (c.tick, c.mode))
            .collect()
    }
}

impl Bus for FakeBus {
    fn next(&mut self, timeout: Duration) -> Result<Option<Event>, Closed> {
        match self.script.pop_front() {
            None => {
                self.clock.advance(timeout);
                Err(Closed)
            }
            Some(Item::Silence(d)) => {
                self.clock.advance(d);
                Ok(None)
            }
            Some(Item::Ev(ev)) => {
                self.clock.advance(TRAVEL);
                Ok(Some(ev))
            }
        }
    }
    fn try_next(&mut self) -> Option<Event> {
        match self.script.front() {
            Some(Item::Ev(_)) => match self.script.pop_front() {
                Some(Item::Ev(ev)) => Some(ev),
                _ => None,
            },
            _ => None,
        }
    }
    fn put_command(&mut self, command: &JointCommand) -> Result<(), BusError> {
        if self.cut {
            return Err(BusError("cut".into()));
        }
        self.commands.push((self.clock.at.get(), command.clone()));
        Ok(())
    }
    fn put_telemetry(&mut self, telemetry: &Telemetry) {
        self.telemetry.push(telemetry.clone());
    }
    fn put_report(&mut self, report: &AgentReport) -> Result<(), BusError> {
        self.report = Some(report.clone());
        Ok(())
    }
    fn refused(&mut self, key: &str, _reason: &str, n: u64) {
        self.refused.push((key.to_string(), n));
    }
}

fn scenario(kind: &str, step_mode: &str) -> Scenario {
    Scenario::from_toml(&format!(
        "name = \"t\"\nduration_s = 10.0\nstep_mode = \"{step_mode}\"\n[[robots]]\nid = 0\nrole = \"leader\"\n[controller]\nkind = \"{kind}\"\n"
    ))
    .unwrap()
}

/// Robot 0's frame at `tick` (2 ms ticks), standing at home.
fn at(s: &Scenario, tick: u64) -> Item {
    let mut f = upright_frame(tick as f64 * 0.002, s.robot.home_q_rad);
    f.tick = tick;
    Item::Ev(Event::Sim(SimToAgent::Sensors(f)))
}

fn window(from_tick: u64, until_tick: u64) -> Item {
    Item::Ev(Event::Window(VelocityWindow {
        from_tick,
        until_tick,
        vx_m_s: 0.0,
        vy_m_s: 0.0,
        yaw_rate_rad_s: 0.0,
    }))
}

fn shutdown(reason: &str) -> Item {
    Item::Ev(Event::Sim(SimToAgent::Shutdown {
        reason: reason.into(),
    }))
}

fn ms(n: u64) -> Item {
    Item::Silence(Duration::from_millis(n))
}

/// Runs robot 0 of `s` on `script` until it ends.
fn play(s: &Scenario, script: Vec<Item>) -> (Outcome, FakeBus) {
    let clock = FakeClock::new();
    let mut bus = FakeBus::new(&clock, script);
    let sup = Supervisor::new(s, RobotId(0)).unwrap();
    let out = run(sup, &mut bus, &clock, &|| false).unwrap();
    (out, bus)
}

const T: CommandMode = CommandMode::Torque;

#[test]
fn a_duplicate_tick_is_skipped_and_the_report_counts_the_answers() {
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(
        &s,
        vec![
            window(0, 1000),
            at(&s, 1),
            at(&s, 2),
            at(&s, 2),
            at(&s, 3),
            shutdown("done"),
        ],
    );
    assert_eq!(bus.answers(), [(1, T), (2, T), (3, T)]);
    assert_eq!(out.reason, "done");
    assert_eq!((out.counters.answered, out.counters.skipped), (3, 1));
    assert_eq!(out.counters.reinits, 0);
    assert_eq!(bus.report.as_ref(), Some(&out.report));
    assert_eq!(out.report.ticks_answered, 3);
    assert_eq!(out.report.robot, RobotId(0));
}

#[test]
fn a_tick_going_backwards_starts_a_new_episode() {
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(
        &s,
        // A new agent holds no window yet: the leader's next one covers the new episode.
        vec![
            window(0, 1000),
            at(&s, 10),
            at(&s, 11),
            at(&s, 5),
            window(0, 1000),
            at(&s, 6),
        ],
    );
    assert_eq!(bus.answers(), [(10, T), (11, T), (5, T), (6, T)]);
    assert_eq!(out.reason, "subscribers closed");
    assert_eq!((out.counters.reinits, out.counters.skipped), (1, 0));
}

#[test]
fn frames_resuming_after_a_gap_restart_the_agent() {
    // The link was down (a router restart): the sim-server went on for 0.8 s without this agent.
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(
        &s,
        vec![
            window(0, 1000),
            at(&s, 10),
            at(&s, 11),
            at(&s, 400),
            window(0, 1000),
            at(&s, 401),
        ],
    );
    assert_eq!(bus.answers(), [(10, T), (11, T), (400, T), (401, T)]);
    assert_eq!((out.counters.reinits, out.counters.skipped), (1, 0));
}

#[test]
fn a_sim_server_gone_and_back_restarts_even_on_the_same_tick() {
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(
        &s,
        vec![
            window(0, 1000),
            at(&s, 10),
            Item::Ev(Event::SimAlive(false)),
            Item::Ev(Event::SimAlive(true)),
            at(&s, 10),
            window(0, 1000),
            at(&s, 11),
        ],
    );
    assert_eq!(bus.answers(), [(10, T), (10, T), (11, T)]);
    assert_eq!((out.counters.reinits, out.counters.skipped), (1, 0));
}

#[test]
fn real_time_answers_only_the_newest_queued_frame() {
    let s = scenario("stand", "real_time");
    let (out, bus) = play(&s, vec![at(&s, 1), at(&s, 2), at(&s, 3), ms(2), at(&s, 4)]);
    assert_eq!(bus.answers(), [(3, T), (4, T)]);
    assert_eq!(out.counters.skipped, 2);
}

#[test]
fn real_time_stale_data_damps_the_robot_and_it_resyncs_after_100_ms() {
    let s = scenario("stand", "real_time");
    let (out, bus) = play(
        &s,
        vec![
            at(&s, 1),
            ms(2),
            at(&s, 2),
            // Silence past 4 × stale_command_s (0.2 s at least).
            ms(150),
            ms(60),
            // Frames back: the first 100 ms of them are skipped, the robot stays damped.
            at(&s, 3),
            ms(50),
            at(&s, 4),
            ms(40),
            at(&s, 5),
            ms(10),
            at(&s, 6),
            ms(2),
            at(&s, 7),
        ],
    );
    use CommandMode::Damp;
    assert_eq!(bus.answers(), [(1, T), (2, T), (2, Damp), (6, T), (7, T)]);
    let damp_at = bus.commands[2].0;
    assert!(damp_at > Duration::from_millis(200), "{damp_at:?}");
    let n = &out.counters;
    assert_eq!((n.stale_events, n.reinits, n.skipped), (1, 1, 3));
}

#[test]
fn real_time_stale_data_is_noticed_while_windows_keep_coming() {
    let s = scenario("stand", "real_time");
    let mut script = vec![at(&s, 1)];
    script.extend((0..30).map(|i| window(i, i + 10)).flat_map(|w| [ms(10), w]));
    let (out, bus) = play(&s, script);
    assert_eq!(bus.answers(), [(1, T), (1, CommandMode::Damp)]);
    assert_eq!(out.counters.stale_events, 1);
}

#[test]
fn lockstep_never_goes_stale() {
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(&s, vec![window(0, 100), at(&s, 1), ms(5000), at(&s, 2)]);
    assert_eq!(bus.answers(), [(1, T), (2, T)]);
    assert_eq!(out.counters.stale_events, 0);
}

#[test]
fn joining_a_running_episode_rises_and_stands_before_walking() {
    let s = scenario("walk", "lockstep");
    let splayed = [0.0, 0.2, -0.6];
    let lying = |t: f64| Item::Ev(Event::Sim(SimToAgent::Sensors(upright_frame(t, splayed))));
    let home = |t: f64| {
        Item::Ev(Event::Sim(SimToAgent::Sensors(upright_frame(
            t,
            s.robot.home_q_rad,
        ))))
    };
    let (out, bus) = play(
        &s,
        vec![
            lying(1.0),
            window(0, 10_000),
            lying(1.5),
            lying(2.0),
            lying(2.5),
            home(3.0),
            home(3.5),
            home(3.9),
            home(4.1),
        ],
    );
    assert_eq!(out.counters.reinits, 1, "joined at 1 s");
    assert_eq!(bus.commands.len(), 8);
    // Rising sends no telemetry; the stand controller's hold does, then the walking controller.
    let controllers: Vec<&str> = bus
        .telemetry
        .iter()
        .map(|t| t.controller.as_str())
        .collect();
    assert_eq!(controllers, ["stand", "stand", "stand", "walk"]);
    assert_eq!(bus.telemetry[0].tick, 1500);
}

#[test]
fn an_early_first_frame_is_an_ordinary_start() {
    let s = scenario("walk", "lockstep");
    let (out, bus) = play(&s, vec![window(0, 10_000), at(&s, 10)]);
    assert_eq!(out.counters.reinits, 0);
    assert_eq!(bus.telemetry[0].controller, "walk");
}

#[test]
fn a_lockstep_leader_waits_for_a_window_covering_its_tick_and_counts_a_timeout() {
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(
        &s,
        vec![
            at(&s, 1),
            ms(400),
            // Does not cover tick 1.
            window(5, 10),
            ms(100),
            window(0, 10),
            // Nothing covers tick 20: answered after lockstep_timeout_s / 2 anyway.
            at(&s, 20),
            ms(700),
            ms(700),
            shutdown("done"),
        ],
    );
    assert_eq!(bus.answers(), [(1, T), (20, T)]);
    assert!(
        bus.commands[0].0 >= Duration::from_millis(500),
        "answered before its window"
    );
    assert_eq!(out.counters.cmd_vel_timeouts, 1);
    assert_eq!(out.report.cmd_vel_timeouts, 1);
}

#[test]
fn a_waiting_leader_answers_a_newer_frame_instead() {
    let s = scenario("stand", "lockstep");
    let (out, bus) = play(
        &s,
        vec![
            at(&s, 1),
            at(&s, 1),
            at(&s, 2),
            window(0, 10),
            shutdown("done"),
        ],
    );
    assert_eq!(bus.answers(), [(2, T)]);
    assert_eq!(out.counters.skipped, 2);
}

#[test]
fn refused_messages_are_counted_and_passed_to_the_bus_log() {
    let s = scenario("stand", "lockstep");
    let refused = |key: &str| {
        Item::Ev(Event::Refused {
            key: key.into(),
            reason: "garbage".into(),
        })
    };
    let (out, bus) = play(
        &s,
        vec![
            refused("a"),
            window(0, 10),
            at(&s, 1),
            refused("b"),
            shutdown("done"),
        ],
    );
    assert_eq!(bus.answers(), [(1, T)]);
    assert_eq!(bus.refused, [("a".to_string(), 1), ("b".to_string(), 2)]);
    assert_eq!(out.report.bad_messages, 2);
}

#[test]
fn a_shutdown_request_stops_the_loop_and_the_report_is_published() {
    let s = scenario("stand", "lockstep");
    let clock = FakeClock::new();
    let script = vec![window(0, 100), at(&s, 1), at(&s, 2), at(&s, 3)];
    let mut bus = FakeBus::new(&clock, script);
    let polls = Cell::new(0);
    let stop = || {
        polls.set(polls.get() + 1);
        polls.get() > 3
    };
    let sup = Supervisor::new(&s, RobotId(0)).unwrap();
    let out = run(sup, &mut bus, &clock, &stop).unwrap();
    assert_eq!(out.reason, "interrupted");
    assert_eq!(bus.answers(), [(1, T), (2, T)]);
    assert_eq!(bus.report.expect("published").ticks_answered, 2);
}

#[test]
fn a_command_that_cannot_be_published_ends_the_loop_with_an_error_and_no_report() {
    let s = scenario("stand", "lockstep");
    let clock = FakeClock::new();
    let mut bus = FakeBus::new(&clock, vec![window(0, 100), at(&s, 1), shutdown("done")]);
    bus.cut = true;
    let sup = Supervisor::new(&s, RobotId(0)).unwrap();
    let err = run(sup, &mut bus, &clock, &|| false).unwrap_err();
    assert!(
        matches!(err, RunError::Command(BusError(ref why)) if why == "cut"),
        "{err}"
    );
    assert!(bus.report.is_none());
}
