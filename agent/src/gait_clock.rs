//! The gait's clock: the time since the gait started, and what the schedule says each leg does
//! now and over the MPC's horizon.

use crate::gait::{Gait, LegPhase};

/// The gait clock of one robot.
#[derive(Debug, Clone)]
pub struct GaitClock {
    gait: Gait,
    /// Gait start (real time); None until the first tick.
    t0: Option<f64>,
    /// The gait starts this long after the first tick.
    start_s: f64,
    /// The last tick's real time and gait time.
    last: Option<(f64, f64)>,
}

impl GaitClock {
    /// A clock for `gait` that starts `start_s` after its first tick.
    pub fn new(gait: Gait, start_s: f64) -> Self {
        Self {
            gait,
            t0: None,
            start_s,
            last: None,
        }
    }

    /// The gait.
    pub fn gait(&self) -> &Gait {
        &self.gait
    }

    /// The real time the gait started (None before the first tick).
    pub fn start(&self) -> Option<f64> {
        self.t0
    }

    /// Advances the clock to real time `t` (idempotent for the same `t`) and returns the gait
    /// time.
    pub fn advance(&mut self, t: f64) -> f64 {
        if let Some((tl, tg)) = self.last {
            if tl == t {
                return tg;
            }
        }
        let t0 = *self.t0.get_or_insert(t + self.start_s);
        let tg = t - t0;
        self.last = Some((t, tg));
        tg
    }

    /// The gait time of the last tick (before the first: minus the start delay).
    pub fn time(&self) -> f64 {
        self.last.map_or(-self.start_s, |(_, tg)| tg)
    }

    /// What `leg` does by the schedule at the last tick.
    pub fn phase(&self, leg: usize) -> LegPhase {
        self.gait.leg_phase(leg, self.time())
    }

    /// Contact flags δ of the `n` MPC stages of length `dt` from the last tick, each sampled at
    /// the middle of its stage.
    pub fn contact_plan(&self, dt: f64, n: usize) -> Vec<[bool; 4]> {
        (0..n)
            .map(|k| {
                let tk = self.time() + (k as f64 + 0.5) * dt;
                std::array::from_fn(|leg| self.gait.in_stance(leg, tk))
            })
            .collect()
    }

    /// Time from the last tick until `leg`'s next touch-down.
    pub fn touch_down_in(&self, leg: usize) -> f64 {
        match self.phase(leg) {
            LegPhase::Stance { remaining_s } => remaining_s + self.gait.swing_s(),
            LegPhase::Swing { remaining_s, .. } => remaining_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_gait_time_is_the_real_time_after_the_start_delay() {
        let mut c = GaitClock::new(Gait::crawl(), 0.5);
        assert_eq!(c.time(), -0.5);
        assert_eq!(c.advance(1.0), -0.5);
        assert_eq!(c.start(), Some(1.5));
        assert_eq!(c.advance(2.0), 0.5);
        // The same tick again changes nothing.
        assert_eq!(c.advance(2.0), 0.5);
    }

    #[test]
    fn the_plan_samples_the_schedule_at_stage_middles() {
        let mut c = GaitClock::new(Gait::crawl(), 0.0);
        c.advance(0.0);
        let plan = c.contact_plan(0.04, 15);
        assert_eq!(plan.len(), 15);
        assert!(plan[0].iter().all(|s| *s));
        // RL lifts off at 0.2 s and lands at 0.6 s: stages centred in (0.2, 0.6) are swing.
        assert!(plan[4][2] && !plan[5][2] && !plan[14][2]);
        assert!(plan.iter().all(|s| s[0] && s[1] && s[3]));
        assert!((c.touch_down_in(2) - 0.6).abs() < 1e-9);
    }
}
