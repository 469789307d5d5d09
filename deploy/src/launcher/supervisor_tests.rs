//! The supervisor's decisions on scripted children, a fake clock and a scripted inbox.

use super::*;
use crate::metrics::Metrics;
use pacc_protocol::messages::clock::{Clock as SimClock, RunState};
use pacc_protocol::scenario::StepMode;
use pacc_protocol::RobotId;
use std::cell::{Cell, RefCell};
use std::collections::VecDeque;
use std::rc::Rc;

/// Time that moves only when waited on.
#[derive(Clone)]
struct FakeClock {
    start: Instant,
    elapsed: Rc<Cell<Duration>>,
}

impl FakeClock {
    fn new() -> Self {
        Self {
            start: Instant::now(),
            elapsed: Rc::new(Cell::new(Duration::ZERO)),
        }
    }
    fn t(&self) -> Duration {
        self.elapsed.get()
    }
    fn advance_to(&self, t: Duration) {
        self.elapsed.set(self.elapsed.get().max(t));
    }
}

impl Clock for FakeClock {
    fn now(&self) -> Instant {
        self.start + self.elapsed.get()
    }
    fn sleep(&self, d: Duration) {
        self.elapsed.set(self.elapsed.get() + d);
    }
}

/// Records due at given times.
struct FakeInbox {
    clock: FakeClock,
    due: VecDeque<(Duration, Record)>,
}

impl Inbox for FakeInbox {
    fn recv_timeout(&mut self, d: Duration) -> Option<Record> {
        let now = self.clock.t();
        match self.due.front() {
            Some((at, _)) if *at <= now + d => {
                self.clock.advance_to(*at);
                self.due.pop_front().map(|(_, r)| r)
            }
            _ => {
                self.clock.sleep(d);
                None
            }
        }
    }
    fn try_recv(&mut self) -> Option<Record> {
        match self.due.front() {
            Some((at, _)) if *at <= self.clock.t() => self.due.pop_front().map(|(_, r)| r),
            _ => None,
        }
    }
}

/// What happened to a fake child.
#[derive(Default, Debug)]
struct Seen {
    terminated_at: Option<Duration>,
    killed: bool,
}

/// A child that exits on its own at a scripted time, and on SIGTERM unless it ignores it.
struct FakeChild {
    name: String,
    log: String,
    clock: FakeClock,
    exits: Option<(Duration, Option<i32>)>,
    ignores_term: bool,
    seen: Rc<RefCell<Seen>>,
}

impl Child for FakeChild {
    fn name(&self) -> &str {
        &self.name
    }
    fn log(&self) -> &str {
        &self.log
    }
    fn poll(&mut self) -> Option<Option<i32>> {
        self.exits
            .filter(|(at, _)| *at <= self.clock.t())
            .map(|(_, code)| code)
    }
    fn terminate(&mut self) {
        let now = self.clock.t();
        let mut seen = self.seen.borrow_mut();
        seen.terminated_at.get_or_insert(now);
        if !self.ignores_term && self.exits.is_none_or(|(at, _)| at > now) {
            self.exits = Some((now, Some(0)));
        }
    }
    fn kill(&mut self) {
        self.seen.borrow_mut().killed = true;
        self.exits = Some((self.clock.t(), None));
    }
}

/// What the observer was told, in order, and when the outputs were flushed.
struct Log {
    clock: FakeClock,
    events: Vec<String>,
    flushed_at: Option<Duration>,
}

impl Observer for Log {
    fn record(&mut self, rec: Record) {
        if let Record::Clock(c) = rec {
            self.events.push(format!("clock {}", c.tick));
        }
    }
    fn notice(&mut self, n: &Notice) {
        self.events.push(format!("{n:?}"));
    }
    fn flush(&mut self) {
        self.flushed_at = Some(self.clock.t());
        self.events.push("flush".into());
    }
}

fn s(secs: f64) -> Duration {
    Duration::from_secs_f64(secs)
}

fn scenario() -> Scenario {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/stand.toml");
    Scenario::from_path(path).expect("stand.toml")
}

fn sim_report(completed: bool) -> SimReport {
    SimReport {
        scenario: "t".into(),
        completed,
        stop_reason: None,
        sim_time_s: 10.0,
        wall_time_s: 12.0,
        step_mode: StepMode::Lockstep,
        ticks: 5000,
        physics_steps: 10_000,
        bad_messages_unattributed: 0,
        robots: Vec::new(),
        payload: None,
        circuit_completed: None,
    }
}

fn agent_report(id: u16) -> AgentReport {
    AgentReport {
        robot: RobotId(id),
        ticks_answered: 5000,
        bad_messages: 0,
        cmd_vel_timeouts: 0,
        stale_sensor_events: 0,
        reinits: 0,
        mpc_solve_ms_median: None,
        mpc_solve_ms_p99: None,
        mpc_failures: 0,
        mpc_solver_fallbacks: 0,
        mpc_solves: 0,
        stand_fallback_ticks: 0,
        clipped_joint_ticks: 0,
        zmp_margin_min_m: None,
        zmp_margin_p5_m: None,
        zmp_inside_fraction: None,
        plan_wait_ticks: 0,
        plan_wait_ms_total: 0.0,
        plan_wait_ms_max: None,
    }
}

fn clock_at(tick: u64) -> Record {
    Record::Clock(SimClock {
        tick,
        sim_time_s: tick as f64 * 0.002,
        control_dt_s: 0.002,
        step_mode: StepMode::Lockstep,
        state: RunState::Running,
        total_ticks: 5000,
    })
}

/// A run: sim, agent-0, agent-1, leader; `exits[i]` is child i's own exit.
struct Run {
    clock: FakeClock,
    children: Vec<FakeChild>,
    seen: Vec<Rc<RefCell<Seen>>>,
    inbox: FakeInbox,
}

impl Run {
    fn new(exits: [Option<(f64, Option<i32>)>; 4], records: Vec<(f64, Record)>) -> Self {
        let clock = FakeClock::new();
        let names = ["sim", "agent-0", "agent-1", "leader"];
        let seen: Vec<_> = names.iter().map(|_| Rc::default()).collect();
        let children = names
            .iter()
            .zip(exits)
            .zip(&seen)
            .map(|((n, e), seen)| FakeChild {
                name: n.to_string(),
                log: format!("logs/{n}.log"),
                clock: clock.clone(),
                exits: e.map(|(t, c)| (s(t), c)),
                ignores_term: false,
                seen: Rc::clone(seen),
            })
            .collect();
        let inbox = FakeInbox {
            clock: clock.clone(),
            due: records.into_iter().map(|(t, r)| (s(t), r)).collect(),
        };
        Self {
            clock,
            children,
            seen,
            inbox,
        }
    }

    fn supervise(&mut self, shutdown: &Shutdown) -> (Verdict, Log) {
        let mut log = Log {
            clock: self.clock.clone(),
            events: Vec::new(),
            flushed_at: None,
        };
        let v = supervise(
            &mut self.children,
            2,
            &self.clock,
            &mut self.inbox,
            shutdown,
            &mut log,
        );
        (v, log)
    }

    fn terminated(&self, i: usize) -> Option<Duration> {
        self.seen[i].borrow().terminated_at
    }
}

/// The reports of a run that went well, then every child's exit.
fn reports() -> Vec<(f64, Record)> {
    vec![
        (1.0, clock_at(500)),
        (9.9, Record::Sim(sim_report(true))),
        (9.95, Record::Agent(agent_report(0))),
        (9.96, Record::Agent(agent_report(1))),
    ]
}

#[test]
fn all_reports_in_and_every_child_exiting_cleanly_is_a_completed_run() {
    let ok = Some(0);
    let mut run = Run::new(
        [
            Some((10.0, ok)),
            Some((10.1, ok)),
            Some((10.1, ok)),
            Some((10.2, ok)),
        ],
        reports(),
    );
    let (mut v, log) = run.supervise(&Shutdown::manual());
    assert_eq!(v.problem, None);
    assert_eq!(v.agents.len(), 2);
    assert!(
        (0..4).all(|i| run.terminated(i).is_none()),
        "nobody signalled"
    );
    assert!(v.processes.iter().all(|p| p.exit_code == Some(0)));
    assert_eq!(log.events, ["clock 500", "flush"]);
    let sim = v.sim_report(&scenario());
    let m = Metrics::assemble("w", &sim, &v.agents, v.processes.clone(), v.problem.clone());
    assert!(m.completed && m.stop_reason.is_none());
}

#[test]
fn a_child_dying_early_fails_the_run_naming_it_and_stops_the_sim() {
    let mut run = Run::new(
        [None, Some((2.0, Some(101))), None, None],
        vec![(1.0, clock_at(500))],
    );
    let (mut v, log) = run.supervise(&Shutdown::manual());
    let why = "agent-0 exited early with code Some(101) (see logs/agent-0.log)";
    assert_eq!(v.problem.as_deref(), Some(why));
    assert_eq!(
        log.events[1],
        format!("{:?}", Notice::ExitedEarly(why.into()))
    );
    let sim_stopped = run.terminated(0).expect("the sim-server is asked to stop");
    assert!(
        sim_stopped >= s(2.0) && sim_stopped < s(2.2),
        "{sim_stopped:?}"
    );
    // No report: it is still the first problem that is the run's reason.
    let sim = v.sim_report(&scenario());
    assert_eq!(v.problem.as_deref(), Some(why));
    assert_eq!((sim.completed, sim.ticks), (false, 500));
    let m = Metrics::assemble("w", &sim, &v.agents, v.processes.clone(), v.problem.clone());
    assert!(!m.completed && m.stop_reason.unwrap().contains("agent-0"));
}

#[test]
fn ctrl_c_signals_the_children_and_flushes_the_outputs_first() {
    let mut run = Run::new([None, None, None, None], vec![(1.0, clock_at(500))]);
    let shutdown = Shutdown::manual();
    shutdown.request();
    let (v, log) = run.supervise(&shutdown);
    assert_eq!(v.problem.as_deref(), Some("interrupted"));
    assert_eq!(log.events.first().map(String::as_str), Some("Interrupted"));
    let flushed_at = log.flushed_at.expect("the outputs are flushed");
    assert!(
        flushed_at >= COLLECT_FOR,
        "reports were waited for: {flushed_at:?}"
    );
    // The sim-server at once, the others once the outputs were flushed.
    let sim_at = run.terminated(0).expect("the sim-server is signalled");
    assert!(sim_at <= Duration::from_millis(100), "{sim_at:?}");
    for i in 1..4 {
        let at = run.terminated(i).expect("every child is signalled");
        assert!(at >= flushed_at, "child {i} at {at:?}");
        assert!(!run.seen[i].borrow().killed);
    }
    assert!(v.processes.iter().all(|p| p.exit_code == Some(0)));
}

#[test]
fn a_child_that_ignores_sigterm_is_killed_and_fails_the_run() {
    let ok = Some(0);
    let mut run = Run::new(
        [Some((10.0, ok)), Some((10.1, ok)), Some((10.1, ok)), None],
        reports(),
    );
    run.children[3].ignores_term = true;
    let (v, log) = run.supervise(&Shutdown::manual());
    assert!(run.seen[3].borrow().killed);
    assert!(run.terminated(3).is_some());
    assert!(log
        .events
        .contains(&format!("{:?}", Notice::Killing("leader".into()))));
    assert_eq!(
        v.problem.as_deref(),
        Some("leader exited with code None (see logs/leader.log)")
    );
}

#[test]
fn a_sim_report_that_never_comes_fails_the_run_after_waiting_for_it() {
    let ok = Some(0);
    let mut run = Run::new(
        [
            Some((10.0, ok)),
            Some((10.1, ok)),
            Some((10.1, ok)),
            Some((10.2, ok)),
        ],
        vec![(9.0, clock_at(4500))],
    );
    let (mut v, _) = run.supervise(&Shutdown::manual());
    assert!(run.clock.t() >= s(10.0) + COLLECT_FOR);
    assert_eq!(v.problem, None);
    let sim = v.sim_report(&scenario());
    assert_eq!(
        v.problem.as_deref(),
        Some("the sim-server's report never arrived")
    );
    assert_eq!(sim.ticks, 4500);
    assert!((sim.sim_time_s - 9.0).abs() < 1e-9);
}

#[test]
fn a_sim_that_does_not_stop_after_ctrl_c_is_given_up_on() {
    let mut run = Run::new([None, None, None, None], Vec::new());
    run.children[0].ignores_term = true;
    let shutdown = Shutdown::manual();
    shutdown.request();
    let (v, _) = run.supervise(&shutdown);
    assert!(run.seen[0].borrow().killed);
    assert_eq!(v.processes[0].exit_code, None);
    assert_eq!(v.problem.as_deref(), Some("interrupted"));
    assert!(run.clock.t() > INTERRUPT_GRACE + COLLECT_FOR + STOP_WITHIN);
}
