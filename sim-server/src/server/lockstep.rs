//! Lockstep: tick k is stepped once every live agent has answered tick k's sensor frame (or
//! `lockstep_timeout_s` has passed), so the run is deterministic whatever the network's speed.

use super::bus::{Bus, SimWorld};
use super::{apply, damp, Loop};
use anyhow::Result;
use pacc_protocol::messages::sim_to_agent::SimToAgent;
use std::time::Duration;

impl<B: Bus, W: SimWorld> Loop<'_, B, W> {
    /// Waits for tick `tick`'s commands and applies them: a live agent that did not answer
    /// holds its last command; a robot whose agent is gone is damped.
    pub(super) fn lockstep_tick(&mut self, tick: u64) -> Result<()> {
        let timeout = Duration::from_secs_f64(self.scenario.lockstep_timeout_s);
        let period = Duration::from_secs_f64(self.scenario.control_dt_s);
        let tick_start = self.bus.now();
        // Paced, or while a robot's agent is gone (its robot lies damped and nothing answers for
        // it, and a restarted agent must find the episode still running), a tick starts no
        // sooner than a period after the one before: the run goes at most at real time. A tick
        // that started late does not let the next ones catch up.
        let not_before = if self.paced || self.intake.slots.iter().any(|s| !s.live) {
            self.next_wall = (self.next_wall + period).max(tick_start);
            Some(self.next_wall)
        } else {
            self.next_wall = tick_start;
            None
        };
        let deadline = (tick_start + timeout).max(not_before.unwrap_or(tick_start));
        loop {
            self.drain(tick);
            // An agent that came up after this tick's frame went out gets it again (its
            // subscriber is declared before its token, so it is in place now).
            for i in 0..self.intake.slots.len() {
                if std::mem::take(&mut self.intake.slots[i].resend) {
                    let frame = SimToAgent::Sensors(self.world.sensor_frame(i, tick));
                    self.intake.slots[i].sent_at = Some((tick, self.bus.now()));
                    self.bus.publish_sensors(i, &frame)?;
                }
            }
            let human_ready = self.intake.human_ready(self.has_human, tick);
            let now = self.bus.now();
            let paced = not_before.is_none_or(|t| now >= t);
            let answered = self
                .intake
                .slots
                .iter()
                .all(|s| !s.live || s.pending.is_some());
            if paced && human_ready && answered {
                break;
            }
            if now >= deadline {
                // Past `not_before` too: someone live did not answer.
                self.lockstep_timeouts += 1;
                break;
            }
            if self.shutdown.requested() {
                break;
            }
            let wake = match not_before {
                Some(t) if !paced => t,
                _ => deadline,
            };
            self.wait_event(wake - now, tick, true);
        }
        let waited = self.bus.now().saturating_duration_since(tick_start);
        self.max_wait = self.max_wait.max(waited);
        let world = &mut *self.world;
        for (i, s) in self.intake.slots.iter_mut().enumerate() {
            match s.pending.take() {
                Some(c) => apply(world, i, &mut s.commanded, &mut s.stats, &c),
                None => {
                    s.stats.missed_ticks += 1;
                    // Hold the last command of a live agent; damp a robot whose agent is gone.
                    match (&s.last, s.live) {
                        (Some((c, _)), true) => apply(world, i, &mut s.commanded, &mut s.stats, c),
                        _ => damp(world, i, s, tick, self.scenario, waited),
                    }
                }
            }
        }
        Ok(())
    }
}
