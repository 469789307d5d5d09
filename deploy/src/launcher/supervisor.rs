//! The supervision of a run's children: watch them until the sim-server exits (or one of the
//! others fails, or Ctrl-C), collect the reports, let the outputs be flushed, stop whatever
//! still runs, and decide the run's outcome. Children, time and the inbox of records are
//! behind small traits, so that every decision is tested without processes or Zenoh.

use super::reports::Record;
use crate::metrics::ProcessOutcome;
use pacc_protocol::messages::report::{AgentReport, SimReport};
use pacc_protocol::scenario::Scenario;
use pacc_runtime::process::Shutdown;
use std::time::{Duration, Instant};

/// How long the children may take to stop after Ctrl-C before the launcher stops waiting.
pub const INTERRUPT_GRACE: Duration = Duration::from_secs(10);
/// How long the reports are waited for once the sim-server has exited.
pub const COLLECT_FOR: Duration = Duration::from_secs(5);
/// How long the children may take to exit once the reports are in, before they are killed.
pub const STOP_WITHIN: Duration = Duration::from_secs(10);
/// When, in [`STOP_WITHIN`], the children still running get SIGTERM.
pub const TERMINATE_AFTER: Duration = Duration::from_secs(3);

/// A child process as the supervisor sees it.
pub trait Child {
    /// Its name (`sim`, `agent-<id>`, `leader`).
    fn name(&self) -> &str;
    /// Its log file, relative to the output folder.
    fn log(&self) -> &str;
    /// Its exit once it has exited: the code, or `None` inside when a signal ended it.
    fn poll(&mut self) -> Option<Option<i32>>;
    /// Asks it to stop (SIGTERM), if it still runs.
    fn terminate(&mut self);
    /// Kills it and reaps it; its exit is then `Some(None)`.
    fn kill(&mut self);
}

/// The time the supervisor waits on.
pub trait Clock {
    /// Now.
    fn now(&self) -> Instant;
    /// Waits `d`.
    fn sleep(&self, d: Duration);
}

/// The wall clock.
pub struct WallClock;

impl Clock for WallClock {
    fn now(&self) -> Instant {
        Instant::now()
    }
    fn sleep(&self, d: Duration) {
        std::thread::sleep(d);
    }
}

/// Where the records arrive.
pub trait Inbox {
    /// The next record, waiting up to `d`.
    fn recv_timeout(&mut self, d: Duration) -> Option<Record>;
    /// The next record if one is there.
    fn try_recv(&mut self) -> Option<Record>;
}

impl Inbox for std::sync::mpsc::Receiver<Record> {
    fn recv_timeout(&mut self, d: Duration) -> Option<Record> {
        std::sync::mpsc::Receiver::recv_timeout(self, d).ok()
    }
    fn try_recv(&mut self) -> Option<Record> {
        std::sync::mpsc::Receiver::try_recv(self).ok()
    }
}

/// Something the supervisor reports while the run goes on.
#[derive(Debug, Clone, PartialEq)]
pub enum Notice {
    /// Ctrl-C: the run is being stopped.
    Interrupted,
    /// A child other than the sim-server failed; the run is being stopped.
    ExitedEarly(String),
    /// A child did not stop in time and is killed.
    Killing(String),
}

/// What the supervisor hands on: the records it does not keep, its notices, and the moment the
/// outputs are to be flushed.
pub trait Observer {
    /// A record other than a report (telemetry, ground truth, payload, clock, bad message).
    fn record(&mut self, rec: Record);
    /// A notice to log.
    fn notice(&mut self, notice: &Notice);
    /// The reports are in (or no longer waited for): flush the outputs, before the children
    /// still running are stopped.
    fn flush(&mut self);
}

/// The outcome of a supervised run.
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    /// Why the run failed, if the launcher saw it fail (an early exit, Ctrl-C, a lost report).
    pub problem: Option<String>,
    /// The sim-server's report, if it came.
    pub sim: Option<SimReport>,
    /// The agents' reports (the last one of each robot).
    pub agents: Vec<AgentReport>,
    /// Every child's exit.
    pub processes: Vec<ProcessOutcome>,
    /// The last tick of the sim-server's clock heard.
    pub last_tick: u64,
}

impl Verdict {
    /// The sim-server's report, or, when it never came, a stand-in (not completed, up to the
    /// last tick heard) and the problem saying so.
    pub fn sim_report(&mut self, scenario: &Scenario) -> SimReport {
        match &self.sim {
            Some(r) => r.clone(),
            None => {
                self.problem
                    .get_or_insert_with(|| "the sim-server's report never arrived".into());
                SimReport {
                    scenario: scenario.name.clone(),
                    completed: false,
                    stop_reason: None,
                    sim_time_s: self.last_tick as f64 * scenario.control_dt_s,
                    wall_time_s: 0.0,
                    step_mode: scenario.step_mode,
                    ticks: self.last_tick,
                    physics_steps: 0,
                    bad_messages_unattributed: 0,
                    robots: Vec::new(),
                    payload: None,
                    circuit_completed: None,
                }
            }
        }
    }
}

struct State {
    sim: Option<SimReport>,
    agents: Vec<AgentReport>,
    last_tick: u64,
    problem: Option<String>,
}

impl State {
    fn take(&mut self, rec: Record, observer: &mut impl Observer) {
        match rec {
            Record::Sim(r) => self.sim = Some(r),
            Record::Agent(a) => {
                self.agents.retain(|x| x.robot != a.robot);
                self.agents.push(a);
            }
            Record::Clock(c) => {
                self.last_tick = c.tick;
                observer.record(Record::Clock(c));
            }
            other => observer.record(other),
        }
    }
}

/// Supervises `children` (the sim-server first) until the run is over; `expected_agents`
/// reports are waited for.
pub fn supervise<C: Child>(
    children: &mut [C],
    expected_agents: usize,
    clock: &impl Clock,
    inbox: &mut impl Inbox,
    shutdown: &Shutdown,
    observer: &mut impl Observer,
) -> Verdict {
    let mut s = State {
        sim: None,
        agents: Vec::new(),
        last_tick: 0,
        problem: None,
    };
    watch(children, &mut s, clock, inbox, shutdown, observer);
    collect(children, &mut s, expected_agents, clock, inbox, observer);
    observer.flush();
    stop(children, clock, observer);
    let processes: Vec<ProcessOutcome> = children
        .iter_mut()
        .map(|p| ProcessOutcome {
            name: p.name().to_string(),
            exit_code: p.poll().flatten(),
            log: p.log().to_string(),
        })
        .collect();
    if s.problem.is_none() {
        if let Some(p) = processes.iter().find(|p| p.exit_code != Some(0)) {
            s.problem = Some(format!(
                "{} exited with code {:?} (see {})",
                p.name, p.exit_code, p.log
            ));
        }
    }
    Verdict {
        problem: s.problem,
        sim: s.sim,
        agents: s.agents,
        processes,
        last_tick: s.last_tick,
    }
}

/// Until the sim-server exits: on Ctrl-C, or when another child fails, the sim-server is asked
/// to stop (it then tells the others); after Ctrl-C it gets [`INTERRUPT_GRACE`].
fn watch<C: Child>(
    children: &mut [C],
    s: &mut State,
    clock: &impl Clock,
    inbox: &mut impl Inbox,
    shutdown: &Shutdown,
    observer: &mut impl Observer,
) {
    let mut interrupted_at: Option<Instant> = None;
    loop {
        if let Some(rec) = inbox.recv_timeout(Duration::from_millis(100)) {
            s.take(rec, observer);
        }
        if shutdown.requested() && interrupted_at.is_none() {
            observer.notice(&Notice::Interrupted);
            s.problem.get_or_insert_with(|| "interrupted".into());
            interrupted_at = Some(clock.now());
            children[0].terminate();
        }
        if children[0].poll().is_some() {
            break;
        }
        if let Some(at) = interrupted_at {
            if clock.now().saturating_duration_since(at) > INTERRUPT_GRACE {
                break;
            }
        }
        if s.problem.is_none() {
            if let Some(p) = children[1..]
                .iter_mut()
                .find_map(|p| matches!(p.poll(), Some(c) if c != Some(0)).then_some(p))
            {
                let code = p.poll().flatten();
                let msg = format!(
                    "{} exited early with code {:?} (see {})",
                    p.name(),
                    code,
                    p.log()
                );
                observer.notice(&Notice::ExitedEarly(msg.clone()));
                s.problem = Some(msg);
                children[0].terminate();
            }
        }
    }
}

/// The reports, for up to [`COLLECT_FOR`]; the others stop on the sim-server's shutdown message.
fn collect<C: Child>(
    children: &mut [C],
    s: &mut State,
    expected_agents: usize,
    clock: &impl Clock,
    inbox: &mut impl Inbox,
    observer: &mut impl Observer,
) {
    let deadline = clock.now() + COLLECT_FOR;
    while clock.now() < deadline && (s.sim.is_none() || s.agents.len() < expected_agents) {
        if let Some(rec) = inbox.recv_timeout(Duration::from_millis(50)) {
            s.take(rec, observer);
        }
        if children[1..].iter_mut().all(|p| p.poll().is_some()) && s.sim.is_some() {
            while let Some(rec) = inbox.try_recv() {
                s.take(rec, observer);
            }
            break;
        }
    }
}

/// Waits up to [`STOP_WITHIN`] for every child to exit: SIGTERM after [`TERMINATE_AFTER`], then
/// SIGKILL.
fn stop<C: Child>(children: &mut [C], clock: &impl Clock, observer: &mut impl Observer) {
    let deadline = clock.now() + STOP_WITHIN;
    let mut termed = false;
    while children.iter_mut().any(|p| p.poll().is_none()) {
        if clock.now() > deadline {
            for p in children.iter_mut() {
                if p.poll().is_none() {
                    observer.notice(&Notice::Killing(p.name().to_string()));
                    p.kill();
                }
            }
            break;
        }
        if !termed && clock.now() + (STOP_WITHIN - TERMINATE_AFTER) > deadline {
            children.iter_mut().for_each(|p| p.terminate());
            termed = true;
        }
        clock.sleep(Duration::from_millis(50));
    }
}

#[cfg(test)]
#[path = "supervisor_tests.rs"]
mod tests;
