//! Command intake: messages decoded and checked into [`Event`]s, and events into each robot's
//! slot (its latest and pending commands, its agent's liveliness, its statistics).

use super::bus::Event;
use crate::stats::StatsAccumulator;
use anyhow::{Context, Result};
use pacc_protocol::keys::{Keys, RobotChannel};
use pacc_protocol::messages::agent_to_sim::JointCommand;
use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::scenario::Scenario;
use pacc_protocol::{decode, RobotId};
use pacc_runtime::process::BadMessages;
use std::collections::{HashMap, VecDeque};
use std::time::Instant;

/// A message on key `key` of the command channel, received at `received`: a command for the
/// robot its key names, or refused (unparsable key, undecodable, another robot's, invalid).
pub fn command_event(keys: &Keys, key: &str, payload: &[u8], received: Instant) -> Event {
    let Some((id, _)) = keys.parse_robot(key) else {
        return Event::Bad(None, key.to_string(), "unparsable key".into());
    };
    match decode::<JointCommand>(payload) {
        Err(e) => Event::Bad(Some(id), key.to_string(), e.to_string()),
        Ok(c) if c.robot != id => Event::Bad(
            Some(id),
            key.to_string(),
            format!("robot {} on robot {id}'s key", c.robot),
        ),
        Ok(c) => match c.validate() {
            Err(e) => Event::Bad(Some(id), key.to_string(), e),
            Ok(()) => Event::Command(id, c, received),
        },
    }
}

/// A message on the human leader's key: a velocity window, or refused.
pub fn human_window_event(key: &str, payload: &[u8]) -> Event {
    match decode::<VelocityWindow>(payload) {
        Err(e) => Event::Bad(None, key.to_string(), e.to_string()),
        Ok(w) => match w.validate() {
            Err(e) => Event::Bad(None, key.to_string(), e),
            Ok(()) => Event::HumanWindow(w),
        },
    }
}

/// What the loop knows of one robot and its agent.
pub(super) struct RobotSlot {
    pub(super) id: RobotId,
    pub(super) stats: StatsAccumulator,
    pub(super) live: bool,
    pub(super) last: Option<(JointCommand, Instant)>,
    pub(super) pending: Option<JointCommand>,
    /// Tick at which the agent's liveliness token disappeared, until the robot is first damped.
    pub(super) lost_at: Option<u64>,
    /// Tick at which the agent came (back) up mid-run, until its first command.
    pub(super) rejoined_at: Option<u64>,
    /// Lockstep: publish this tick's frame again (the agent came up after it went out).
    pub(super) resend: bool,
    /// Real time: the robot is damped for stale commands since this tick.
    pub(super) stale_since: Option<u64>,
    /// Whether any command of this robot was ever applied.
    pub(super) commanded: bool,
    /// Lockstep: the tick of the latest sensor frame sent and when it went out (for the round
    /// trip to that tick's command).
    pub(super) sent_at: Option<(u64, Instant)>,
}

/// Every robot's slot, the leader's liveliness, the human leader's windows, refused messages.
pub(super) struct Intake {
    pub(super) slots: Vec<RobotSlot>,
    index: HashMap<RobotId, usize>,
    pub(super) leader_live: bool,
    pub(super) human_windows: VecDeque<VelocityWindow>,
    /// Refused messages not attributable to a robot of the scenario.
    pub(super) unattributed: BadMessages,
    bad_log: BadMessages,
    lockstep: bool,
    keys: Keys,
}

impl Intake {
    /// The slots of robots `ids` (scenario order), every agent not yet up.
    pub(super) fn new(ids: &[RobotId], scenario: &Scenario, keys: &Keys) -> Result<Self> {
        let mut slots = Vec::new();
        for &id in ids {
            let role = scenario
                .robot_spec(id.0)
                .map(|r| r.role)
                .context("robot missing from scenario")?;
            slots.push(RobotSlot {
                id,
                stats: StatsAccumulator::new(id, role),
                live: false,
                last: None,
                pending: None,
                lost_at: None,
                rejoined_at: None,
                resend: false,
                stale_since: None,
                commanded: false,
                sent_at: None,
            });
        }
        let index = slots.iter().enumerate().map(|(i, s)| (s.id, i)).collect();
        Ok(Self {
            slots,
            index,
            leader_live: false,
            human_windows: VecDeque::new(),
            unattributed: BadMessages::default(),
            bad_log: BadMessages::default(),
            lockstep: scenario.step_mode == pacc_protocol::scenario::StepMode::Lockstep,
            keys: keys.clone(),
        })
    }

    /// Takes in `event` during `tick` (`running`: past the startup wait).
    pub(super) fn handle(&mut self, event: Event, tick: u64, running: bool) {
        match event {
            Event::HumanWindow(w) => {
                let human = &mut self.human_windows;
                human.push_back(w);
                while human.len() > 4096
                    || human.front().is_some_and(|f| f.until_tick + 2000 < tick)
                {
                    human.pop_front();
                }
            }
            Event::Command(id, c, received) => self.command(id, c, received, tick, running),
            Event::Bad(id, key, why) => {
                match id.and_then(|id| self.index.get(&id)) {
                    Some(&i) => self.slots[i].stats.bad_messages += 1,
                    None => self.unattributed.record(&key, &why),
                }
                self.bad_log.record(&key, &why);
            }
            Event::AgentAlive(id, up) => self.agent_alive(id, up, tick, running),
            Event::LeaderAlive(up) => self.leader_live = up,
        }
    }

    fn command(
        &mut self,
        id: RobotId,
        c: JointCommand,
        received: Instant,
        tick: u64,
        running: bool,
    ) {
        let Some(&i) = self.index.get(&id) else {
            self.unattributed.record(
                &self.keys.robot(id, RobotChannel::Command),
                "robot not in the scenario",
            );
            return;
        };
        let s = &mut self.slots[i];
        if let Some((sent_tick, sent)) = s.sent_at {
            if running && sent_tick == tick && c.tick == tick && s.pending.is_none() {
                let us = received.saturating_duration_since(sent).as_secs_f64() * 1e6;
                s.stats.round_trip_us.push(us);
            }
        }
        let answers = !self.lockstep || c.tick == tick;
        if answers && running {
            if let Some(since) = s.rejoined_at.take() {
                tracing::warn!(
                    robot = %id,
                    rejoined_tick = since,
                    tick,
                    command_tick = c.tick,
                    "robot commanded again after its agent rejoined"
                );
            }
        }
        if self.lockstep && c.tick == tick {
            s.pending = Some(c.clone());
        }
        s.last = Some((c, received));
    }

    fn agent_alive(&mut self, id: RobotId, up: bool, tick: u64, running: bool) {
        let Some(&i) = self.index.get(&id) else {
            return;
        };
        let s = &mut self.slots[i];
        if s.live != up {
            match (up, running) {
                (true, false) => tracing::info!(robot = %id, "agent up"),
                (false, false) => {
                    tracing::warn!(robot = %id, "agent gone before the start")
                }
                (true, true) => {
                    tracing::warn!(robot = %id, tick, "agent rejoined");
                    s.rejoined_at = Some(tick);
                    s.resend = true;
                }
                (false, true) => {
                    tracing::warn!(robot = %id, tick, "agent liveliness lost");
                    s.lost_at = Some(tick);
                    s.rejoined_at = None;
                    // Never hold a dead agent's torques, nor apply them to its successor.
                    s.last = None;
                    s.pending = None;
                }
            }
        }
        s.live = up;
    }

    /// Whether the human leader's command for `tick` is in (or none is to be waited for).
    pub(super) fn human_ready(&self, has_human: bool, tick: u64) -> bool {
        !has_human || !self.leader_live || self.human_windows.iter().any(|w| w.covers(tick))
    }

    /// The human's command for `tick`: the latest window covering it; none (leader gone or
    /// late): the human stops.
    pub(super) fn human_command(&self, tick: u64) -> [f64; 3] {
        self.human_windows
            .iter()
            .rev()
            .find(|w| w.covers(tick))
            .map_or([0.0; 3], |w| [w.vx_m_s, w.vy_m_s, w.yaw_rate_rad_s])
    }
}
