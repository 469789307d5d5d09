//! The gait's clock, and the feet that are late: a foot still in the air at its scheduled
//! touch-down searches downwards for the ground (blind stepping, RESULTS.md), and the clock
//! may hold the gait while it does.
//!
//! Without a hold the gait time is the time since the gait started, and the crawl lifts the next
//! leg on schedule even while a foot is still searching. In the crawl the front leg lifts at the
//! instant the hind leg on its side is due down, so a late hind foot leaves the robot on two feet
//! of one side. With `hold` the clock stops just before any leg's lift-off while a foot is late
//! and runs on once every late foot has found the ground or ended its search (at most
//! `search_max_s` of real time). The searches run in real time either way.

use crate::gait::{Gait, LegPhase};

/// How far before a held lift-off the clock stops (so the lifting leg is still in stance).
const HOLD_EPS_S: f64 = 1e-6;

/// The gait clock of one robot.
#[derive(Debug, Clone)]
pub struct GaitClock {
    gait: Gait,
    /// Gait start (real time); None until the first tick.
    t0: Option<f64>,
    /// The gait starts this long after the first tick.
    start_s: f64,
    /// Whether a late foot holds the next lift-off.
    hold: bool,
    /// A late foot searches for at most this long (real time), then is taken as standing.
    search_max_s: f64,
    /// Gait time lost to holds so far.
    paused_s: f64,
    /// The gait time the clock is held at.
    held_at: Option<f64>,
    /// Per leg: the real time of its scheduled touch-down, while its foot is late.
    late_since: [Option<f64>; 4],
    /// The last tick's real time and gait time.
    last: Option<(f64, f64)>,
}

impl GaitClock {
    /// A clock for `gait` that starts `start_s` after its first tick.
    pub fn new(gait: Gait, start_s: f64, hold: bool, search_max_s: f64) -> Self {
        Self {
            gait,
            t0: None,
            start_s,
            hold,
            search_max_s,
            paused_s: 0.0,
            held_at: None,
            late_since: [None; 4],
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
    /// time. `searching[leg]`: the leg's foot has not been on the ground since its lift-off and
    /// is not in contact now (always false without blind stepping).
    pub fn advance(&mut self, t: f64, searching: [bool; 4]) -> f64 {
        if let Some((tl, tg)) = self.last {
            if tl == t {
                return tg;
            }
        }
        let t0 = *self.t0.get_or_insert(t + self.start_s);
        let running = t - t0 - self.paused_s;
        let prev = self.last.map_or(running, |(_, tg)| tg);
        let mut tg = self.held_at.unwrap_or(running);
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
        let late = self.late(t).map(|l| l.is_some());
        if let Some(h) = self.held_at {
            if !late.contains(&true) {
                // Run on from just past the held lift-off.
                tg = h + 2.0 * HOLD_EPS_S;
                self.paused_s = t - t0 - tg;
                self.held_at = None;
            }
        } else if self.hold && late.contains(&true) {
            let lifting = |l: usize| self.gait.in_stance(l, prev) && !self.gait.in_stance(l, tg);
            let other_swing =
                (0..4).any(|l| !late[l] && !lifting(l) && !self.gait.in_stance(l, prev));
            let lift_off = (0..4)
                .filter(|&l| !late[l] && lifting(l))
                .filter_map(|l| match self.gait.leg_phase(l, tg) {
                    LegPhase::Swing { progress, .. } => Some(tg - progress * self.gait.swing_s()),
                    LegPhase::Stance { .. } => None,
                })
                .reduce(f64::min);
            if let (Some(b), false) = (lift_off, other_swing) {
                tg = b - HOLD_EPS_S;
                self.held_at = Some(tg);
            }
        }
        self.last = Some((t, tg));
        tg
    }

    /// The gait time of the last tick (before the first: minus the start delay).
    pub fn time(&self) -> f64 {
        self.last.map_or(-self.start_s, |(_, tg)| tg)
    }

    /// Whether the clock is holding the gait for a late foot.
    pub fn held(&self) -> bool {
        self.held_at.is_some()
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

    /// The hold the plan should expect at real time `t`: from `a` to `r` seconds from now the
    /// gait time stays at `time() + a`. Held now: from 0 until the last late foot's search ends;
    /// else, with a foot late, from just before the next lift-off if that comes first.
    fn expected_hold(&self, t: f64) -> Option<(f64, f64)> {
        let late = self.late(t);
        let r = late
            .iter()
            .flatten()
            .map(|into| self.search_max_s - into)
            .reduce(f64::max)?;
        if !self.hold {
            return None;
        }
        if self.held() {
            return Some((0.0, r));
        }
        let a = (0..4)
            .filter(|&l| late[l].is_none())
            .filter_map(|l| match self.phase(l) {
                LegPhase::Stance { remaining_s } => Some(remaining_s - HOLD_EPS_S),
                LegPhase::Swing { .. } => None,
            })
            .reduce(f64::min)?
            .max(0.0);
        (a < r).then_some((a, r))
    }

    /// The gait time `s` seconds after `t`, with the expected hold.
    fn time_after(&self, hold: Option<(f64, f64)>, s: f64) -> f64 {
        let tg = self.time();
        match hold {
            Some((a, r)) if s >= a => tg + if s < r { a } else { s - (r - a) },
            _ => tg + s,
        }
    }

    /// Contact flags δ of the `n` MPC stages of length `dt` from real time `t`, each sampled
    /// at the middle of its stage. A late foot carries nothing until its search ends; with the
    /// hold, the lift-offs wait for it.
    pub fn contact_plan(&self, t: f64, dt: f64, n: usize) -> Vec<[bool; 4]> {
        let hold = self.expected_hold(t);
        let late = self.late(t);
        (0..n)
            .map(|k| {
                let tk = self.time_after(hold, (k as f64 + 0.5) * dt);
                std::array::from_fn(|leg| {
                    let searching =
                        late[leg].is_some_and(|into| (k as f64) * dt < self.search_max_s - into);
                    self.gait.in_stance(leg, tk) && !searching
                })
            })
            .collect()
    }

    /// Time from real time `t` until `leg`'s next touch-down, with the expected hold.
    pub fn touch_down_in(&self, t: f64, leg: usize) -> f64 {
        match self.phase(leg) {
            LegPhase::Stance { remaining_s } => {
                let hold = self.expected_hold(t).map_or(0.0, |(a, r)| r - a);
                remaining_s + self.gait.swing_s() + hold
            }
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
    fn run(hold: bool, until: f64) -> Vec<(f64, f64, bool, bool)> {
        let mut c = GaitClock::new(Gait::crawl(), 0.0, hold, 0.5);
        let mut out = Vec::new();
        let mut rl_down = false;
        let mut k = 0;
        while (k as f64) * TICK < until {
            let t = k as f64 * TICK;
            // RL lifts at 0.2 s (searching from then on) and is taken as standing once its
            // search ends; the other feet are on the ground whenever the schedule says stance.
            let tg = c.advance(t, [false, false, !rl_down && t >= 0.2, false]);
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
    fn without_the_hold_the_front_leg_lifts_while_the_hind_foot_searches() {
        let ticks = run(false, 1.0);
        let both = ticks
            .iter()
            .filter(|(_, _, fl_stance, rl_late)| !fl_stance && *rl_late)
            .count();
        assert!(both > 100, "FL swinging while RL is late on {both} ticks");
        // The gait time is the real time.
        assert!(ticks.iter().all(|(t, tg, ..)| (t - tg).abs() < 1e-12));
    }

    #[test]
    fn the_hold_keeps_the_front_leg_down_until_the_search_ends() {
        let ticks = run(true, 1.4);
        assert!(
            !ticks
                .iter()
                .any(|(_, _, fl_stance, rl_late)| !fl_stance && *rl_late),
            "FL lifted while RL was late"
        );
        let late: Vec<f64> = ticks.iter().filter(|x| x.3).map(|x| x.0).collect();
        let (first, last) = (late[0], *late.last().unwrap());
        assert!((first - 0.6).abs() < 2.5 * TICK, "late from {first}");
        assert!(
            (last - first - 0.5).abs() < 2.5 * TICK,
            "searched {} s",
            last - first
        );
        // Held at RL's touch-down / FL's lift-off for the search, then FL lifts.
        for (t, tg, ..) in &ticks {
            if *t > first && *t < last {
                assert!((tg - 0.6).abs() < 1e-5, "gait time {tg} at {t}");
            }
        }
        let fl_lift = ticks.iter().find(|x| x.0 > 0.6 && !x.2).unwrap().0;
        assert!((fl_lift - 1.1).abs() < 2.5 * TICK, "FL lifted at {fl_lift}");
        let (t, tg, ..) = *ticks.last().unwrap();
        assert!((t - tg - 0.5).abs() < 2.5 * TICK, "{} s paused", t - tg);
    }

    #[test]
    fn without_a_late_foot_the_plan_samples_the_schedule_at_stage_middles() {
        let mut c = GaitClock::new(Gait::crawl(), 0.0, true, 0.5);
        c.advance(0.0, [false; 4]);
        let plan = c.contact_plan(0.0, 0.04, 15);
        assert_eq!(plan.len(), 15);
        assert!(plan[0].iter().all(|s| *s));
        // RL lifts off at 0.2 s and lands at 0.6 s: stages centred in (0.2, 0.6) are swing.
        assert!(plan[4][2] && !plan[5][2] && !plan[14][2]);
        assert!(plan.iter().all(|s| s[0] && s[1] && s[3]));
        assert!((c.touch_down_in(0.0, 2) - 0.6).abs() < 1e-9);
    }

    #[test]
    fn the_plan_expects_the_hold() {
        let mut c = GaitClock::new(Gait::crawl(), 0.0, true, 0.5);
        // RL in the air from lift-off to past its touch-down at 0.6 s.
        let mut t = 0.0;
        while t < 0.7 {
            let rl = !c.gait().in_stance(2, c.time()) || t > 0.55;
            c.advance(t, [false, false, rl, false]);
            t += TICK;
        }
        assert!(c.held());
        let into = c.late(t - TICK)[2].unwrap();
        let plan = c.contact_plan(t - TICK, 0.04, 25);
        let wait = ((0.5 - into) / 0.04).floor() as usize;
        for (k, stage) in plan.iter().enumerate() {
            if k < wait {
                assert_eq!(*stage, [true, true, false, true], "stage {k}");
            }
        }
        // After the wait RL stands and FL swings for 0.4 s.
        assert_eq!(plan[wait + 2], [false, true, true, true]);
        let swing = plan.iter().filter(|s| !s[0]).count();
        assert!((9..=11).contains(&swing), "FL swings {swing} stages");
        let fl_td = c.touch_down_in(t - TICK, 0);
        assert!(
            (fl_td - (0.5 - into + 0.4)).abs() < 1e-3,
            "FL lands in {fl_td}"
        );
    }
}
