//! The gait's clock, and the feet that are late: a foot still in the air at its scheduled
//! touch-down searches downwards for the ground (blind stepping) for at most `search_max_s`.
//!
//! The gait time is the time since the gait started: the gait lifts the next leg on schedule
//! even while a foot is still searching. A robot asked to stand still holds its gait time at
//! the next instant all four feet are down (the clock is paused) until it is asked to walk.

use crate::gait::{Gait, LegPhase};

/// The gait clock of one robot.
#[derive(Debug, Clone)]
pub struct GaitClock {
    gait: Gait,
    /// Gait start (real time); None until the first tick.
    t0: Option<f64>,
    /// The gait starts this long after the first tick.
    start_s: f64,
    /// A late foot searches for at most this long (real time), then is taken as standing.
    search_max_s: f64,
    /// Per leg: the real time of its scheduled touch-down, while its foot is late.
    late_since: [Option<f64>; 4],
    /// The last tick's real time and gait time.
    last: Option<(f64, f64)>,
    /// Paused: the gait time stands still, every foot on the ground.
    paused: bool,
}

impl GaitClock {
    /// A clock for `gait` that starts `start_s` after its first tick.
    pub fn new(gait: Gait, start_s: f64, search_max_s: f64) -> Self {
        Self {
            gait,
            t0: None,
            start_s,
            search_max_s,
            late_since: [None; 4],
            last: None,
            paused: false,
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
    /// time. `searching[leg]`: the leg's foot has not been on the ground since its lift-off and
    /// is not in contact now (always false without blind stepping). `hold`: stand still — the
    /// clock pauses once every foot is down by the schedule and none is late, and runs on as
    /// soon as `hold` is false.
    pub fn advance(&mut self, t: f64, searching: [bool; 4], hold: bool) -> f64 {
        if let Some((tl, tg)) = self.last {
            if tl == t {
                return tg;
            }
        }
        let mut t0 = *self.t0.get_or_insert(t + self.start_s);
        if self.paused {
            match (hold, self.last) {
                (true, Some((tl, _))) => t0 += t - tl,
                _ => self.paused = false,
            }
            self.t0 = Some(t0);
        }
        let tg = t - t0;
        for (leg, searching) in searching.into_iter().enumerate() {
            match self.gait.leg_phase(leg, tg) {
                LegPhase::Swing { progress, .. } if progress < 0.5 => self.late_since[leg] = None,
                _ if !searching => self.late_since[leg] = None,
                LegPhase::Stance { remaining_s } if self.late_since[leg].is_none() => {
                    let since_touch_down = self.gait.stance_s() - remaining_s;
                    self.late_since[leg] = Some(t - since_touch_down);
                }
                _ => {}
            }
        }
        let all_down = (0..4).all(|l| self.gait.in_stance(l, tg) && self.late_since[l].is_none());
        self.paused = hold && (self.paused || all_down);
        self.last = Some((t, tg));
        tg
    }

    /// Whether the gait is paused (the robot stands still on four feet).
    pub fn paused(&self) -> bool {
        self.paused
    }

    /// The gait time of the last tick (before the first: minus the start delay).
    pub fn time(&self) -> f64 {
        self.last.map_or(-self.start_s, |(_, tg)| tg)
    }

    /// What `leg` does by the schedule at the last tick.
    pub fn phase(&self, leg: usize) -> LegPhase {
        self.gait.leg_phase(leg, self.time())
    }

    /// Per leg: how long (real time, at `t`) a late foot has been searching, while it may.
    pub fn late(&self, t: f64) -> [Option<f64>; 4] {
        self.late_since
            .map(|s| s.map(|s| t - s).filter(|into| *into < self.search_max_s))
    }

    /// Contact flags δ of the `n` MPC stages of length `dt` from real time `t`, each sampled
    /// at the middle of its stage. A late foot carries nothing until its search ends; a paused
    /// gait stands on four feet.
    pub fn contact_plan(&self, t: f64, dt: f64, n: usize) -> Vec<[bool; 4]> {
        if self.paused {
            return vec![[true; 4]; n];
        }
        let late = self.late(t);
        (0..n)
            .map(|k| {
                let tk = self.time() + (k as f64 + 0.5) * dt;
                std::array::from_fn(|leg| {
                    let searching =
                        late[leg].is_some_and(|into| (k as f64) * dt < self.search_max_s - into);
                    self.gait.in_stance(leg, tk) && !searching
                })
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

    const TICK: f64 = 0.002;

    /// Runs the crawl's clock from 0 to `until` with RL's foot searching (never finding the
    /// ground) from its first scheduled touch-down at 0.6 s gait time; returns per tick
    /// (t, gait time, FL in stance, RL late).
    fn run(until: f64) -> Vec<(f64, f64, bool, bool)> {
        let mut c = GaitClock::new(Gait::crawl(), 0.0, 0.5);
        let mut out = Vec::new();
        let mut rl_down = false;
        let mut k = 0;
        while (k as f64) * TICK < until {
            let t = k as f64 * TICK;
            // RL lifts at 0.2 s (searching from then on) and is taken as standing once its
            // search ends; the other feet are on the ground whenever the schedule says stance.
            let tg = c.advance(t, [false, false, !rl_down && t >= 0.2, false], false);
            if c.time() > 0.6 && c.late(t)[2].is_none() && c.gait().in_stance(2, tg) {
                rl_down = true;
            }
            out.push((
                t,
                tg,
                matches!(c.phase(0), LegPhase::Stance { .. }),
                c.late(t)[2].is_some(),
            ));
            k += 1;
        }
        out
    }

    #[test]
    fn the_front_leg_lifts_on_schedule_while_the_hind_foot_searches() {
        let ticks = run(1.0);
        let both = ticks
            .iter()
            .filter(|(_, _, fl_stance, rl_late)| !fl_stance && *rl_late)
            .count();
        assert!(both > 100, "FL swinging while RL is late on {both} ticks");
        // The gait time is the real time.
        assert!(ticks.iter().all(|(t, tg, ..)| (t - tg).abs() < 1e-12));
    }

    #[test]
    fn without_a_late_foot_the_plan_samples_the_schedule_at_stage_middles() {
        let mut c = GaitClock::new(Gait::crawl(), 0.0, 0.5);
        c.advance(0.0, [false; 4], false);
        let plan = c.contact_plan(0.0, 0.04, 15);
        assert_eq!(plan.len(), 15);
        assert!(plan[0].iter().all(|s| *s));
        // RL lifts off at 0.2 s and lands at 0.6 s: stages centred in (0.2, 0.6) are swing.
        assert!(plan[4][2] && !plan[5][2] && !plan[14][2]);
        assert!(plan.iter().all(|s| s[0] && s[1] && s[3]));
        assert!((c.touch_down_in(2) - 0.6).abs() < 1e-9);
    }

    #[test]
    fn a_held_gait_pauses_with_every_foot_down_and_runs_on_when_released() {
        let mut c = GaitClock::new(Gait::crawl(), 0.0, 0.5);
        let mut k = 0;
        let mut step = |c: &mut GaitClock, hold: bool| {
            let t = k as f64 * TICK;
            k += 1;
            (t, c.advance(t, [false; 4], hold))
        };
        // Walk to 0.3 s gait time (RL in swing), then hold: RL lands first.
        while step(&mut c, false).1 < 0.3 {}
        let mut paused_at = None;
        for _ in 0..1000 {
            let (_, tg) = step(&mut c, true);
            if c.paused() && paused_at.is_none() {
                paused_at = Some(tg);
            }
        }
        let tg = paused_at.expect("paused");
        // The next four-foot phase after RL's and FL's swings: gait time 1.0 s.
        assert!((tg - 1.0).abs() < 2.0 * TICK, "paused at {tg}");
        assert!((c.time() - tg).abs() < 1e-9, "the gait time stood still");
        assert!((0..4).all(|l| matches!(c.phase(l), LegPhase::Stance { .. })));
        assert!(c
            .contact_plan(0.0, 0.04, 15)
            .iter()
            .all(|s| s.iter().all(|x| *x)));
        // Released: the gait runs on from where it stood.
        let (_, tg2) = step(&mut c, false);
        assert!(!c.paused() && (tg2 - tg - TICK).abs() < 1e-9, "{tg2}");
    }
}
