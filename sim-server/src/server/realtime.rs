//! Real time: each tick lasts one control period of wall time; a robot is driven by its
//! agent's latest command while that is fresh, and damped once it is stale.

use super::bus::{Bus, SimWorld};
use super::{apply, damp, Loop};
use std::time::Duration;

impl<B: Bus, W: SimWorld> Loop<'_, B, W> {
    /// Paces tick `tick` to the wall clock, then applies each robot's latest command if fresh.
    pub(super) fn realtime_tick(&mut self, tick: u64) {
        let period = Duration::from_secs_f64(self.scenario.control_dt_s);
        let stale = Duration::from_secs_f64(self.scenario.stale_command_s);
        let stale_ticks =
            (self.scenario.stale_command_s / self.scenario.control_dt_s).ceil() as u64;
        self.next_wall += period;
        loop {
            let now = self.bus.now();
            if now >= self.next_wall {
                break;
            }
            self.wait_event(self.next_wall - now, tick, true);
        }
        self.drain(tick);
        let now = self.bus.now();
        let world = &mut *self.world;
        for (i, s) in self.intake.slots.iter_mut().enumerate() {
            s.resend = false;
            // Fresh: received within `stale_command_s` of wall time and computed from a frame
            // at most that much simulated time old (a burst of commands queued behind a cut
            // link is not fresh).
            let fresh = s.live
                && s.last.as_ref().is_some_and(|(c, at)| {
                    now.saturating_duration_since(*at) <= stale
                        && tick.saturating_sub(c.tick) <= stale_ticks
                });
            match &s.last {
                Some((c, _)) if fresh => {
                    if let Some(since) = s.stale_since.take() {
                        let pos = world.base_pose(i).pos_m;
                        tracing::warn!(
                            robot = %s.id,
                            tick,
                            stale_since = since,
                            stale_ticks = tick - since,
                            x_m = pos[0],
                            y_m = pos[1],
                            z_m = pos[2],
                            "commands fresh again: robot driven by its agent"
                        );
                    }
                    if c.tick != tick {
                        s.stats.missed_ticks += 1;
                    }
                    apply(world, i, &mut s.commanded, &mut s.stats, c)
                }
                last => {
                    if s.stale_since.is_none() && s.commanded {
                        let pos = world.base_pose(i).pos_m;
                        tracing::warn!(
                            robot = %s.id,
                            tick,
                            last_command_tick = last.as_ref().map(|(c, _)| c.tick),
                            live = s.live,
                            x_m = pos[0],
                            y_m = pos[1],
                            "commands stale: the robot sits down (safe mode)"
                        );
                        s.stale_since = Some(tick);
                    }
                    s.stats.missed_ticks += 1;
                    damp(world, i, s, tick, self.scenario, Duration::ZERO);
                }
            }
        }
    }
}
