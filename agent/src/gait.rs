//! Periodic gait scheduler: each leg's phase, whether it is in stance, and the contact flags δ
//! over the MPC horizon (paper Sec. III-B, IV: crawl at 0.5 Hz, duty factor 0.8).
//!
//! Leg `i` is in stance while its phase φᵢ = frac(f·(t − t₀) + oᵢ) is below the duty factor D_f
//! and swings for φᵢ ∈ [D_f, 1).

/// A periodic gait.
#[derive(Debug, Clone, PartialEq)]
pub struct Gait {
    /// Step frequency f_step.
    pub step_frequency_hz: f64,
    /// Duty factor D_f (stance period / step period).
    pub duty_factor: f64,
    /// Phase offsets oᵢ, legs FL, FR, RL, RR.
    pub phase_offsets: [f64; 4],
}

/// What a leg is doing at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LegPhase {
    /// On the ground; `remaining_s` until lift-off.
    Stance {
        /// Time left until lift-off.
        remaining_s: f64,
    },
    /// In the air; `progress` ∈ [0, 1) of the swing, `remaining_s` until touch-down.
    Swing {
        /// Fraction of the swing done.
        progress: f64,
        /// Time left until touch-down.
        remaining_s: f64,
    },
}

impl Gait {
    /// The paper's crawl: 0.5 Hz, duty 0.8, lateral sequence RL → FL → RR → FR (each hind leg
    /// followed by the front leg on its side). The two swings of a side follow each other at
    /// once (the CoM can stay in the region both support triangles share) and the four-foot
    /// phases, 0.2 s each, come where the CoM must cross a diagonal to the other side. The
    /// first swing starts 0.2 s after the gait starts (in a four-foot phase).
    pub fn crawl() -> Self {
        Self::from_swing_starts(0.5, 0.8, [0.2, 0.7, 0.0, 0.5], 0.2)
    }

    /// A trot: diagonal pairs, 1.4 Hz, duty 0.65 (Quadruped-PyMPC's defaults).
    pub fn trot() -> Self {
        Self::from_swing_starts(1.4, 0.65, [0.0, 0.5, 0.5, 0.0], 0.15)
    }

    /// A gait given the cycle fraction at which each leg's swing starts, with all legs in stance
    /// for `lead_s` seconds at t₀ before the cycle begins.
    pub fn from_swing_starts(f: f64, duty: f64, swing_starts: [f64; 4], lead_s: f64) -> Self {
        let lead = lead_s * f;
        Self {
            step_frequency_hz: f,
            duty_factor: duty,
            phase_offsets: swing_starts.map(|s| (duty - s - lead).rem_euclid(1.0)),
        }
    }

    /// Step period.
    pub fn period_s(&self) -> f64 {
        1.0 / self.step_frequency_hz
    }

    /// Swing duration.
    pub fn swing_s(&self) -> f64 {
        (1.0 - self.duty_factor) * self.period_s()
    }

    /// Stance duration.
    pub fn stance_s(&self) -> f64 {
        self.duty_factor * self.period_s()
    }

    /// Phase of `leg` at gait time `t` (seconds since the gait started).
    pub fn phase(&self, leg: usize, t: f64) -> f64 {
        (t * self.step_frequency_hz + self.phase_offsets[leg]).rem_euclid(1.0)
    }

    /// Whether `leg` is in stance at gait time `t`; before the gait starts every leg stands.
    pub fn in_stance(&self, leg: usize, t: f64) -> bool {
        t < 0.0 || self.phase(leg, t) < self.duty_factor
    }

    /// What `leg` does at gait time `t`.
    pub fn leg_phase(&self, leg: usize, t: f64) -> LegPhase {
        let p = self.phase(leg, t);
        let period = self.period_s();
        if t < 0.0 {
            return LegPhase::Stance {
                remaining_s: -t + (self.duty_factor - self.phase(leg, 0.0)) * period,
            };
        }
        if p < self.duty_factor {
            LegPhase::Stance {
                remaining_s: (self.duty_factor - p) * period,
            }
        } else {
            let progress = (p - self.duty_factor) / (1.0 - self.duty_factor);
            LegPhase::Swing {
                progress,
                remaining_s: (1.0 - p) * period,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crawl_swings_one_leg_at_a_time_for_a_fifth_of_the_cycle() {
        let g = Gait::crawl();
        assert_eq!(g.period_s(), 2.0);
        assert!((g.swing_s() - 0.4).abs() < 1e-12);
        let n = 20_000;
        let mut swing_time = [0.0; 4];
        let mut order = Vec::new();
        for s in 0..n {
            let t = 4.0 * s as f64 / n as f64;
            let swinging: Vec<usize> = (0..4).filter(|&l| !g.in_stance(l, t)).collect();
            assert!(
                swinging.len() <= 1,
                "two legs in the air at t = {t}: {swinging:?}"
            );
            for &l in &swinging {
                swing_time[l] += 4.0 / n as f64;
                if order.last() != Some(&l) {
                    order.push(l);
                }
            }
        }
        for st in swing_time {
            assert!((st - 0.8).abs() < 1e-3, "swing time over two cycles {st}");
        }
        // RL (2) → FL (0) → RR (3) → FR (1), starting 0.2 s in.
        assert_eq!(&order[..4], &[2, 0, 3, 1]);
        assert!(g.in_stance(2, 0.199) && !g.in_stance(2, 0.201));
        // FL swings right after RL; RR starts 0.2 s after FL lands.
        assert!(!g.in_stance(0, 0.601) && !g.in_stance(0, 0.999) && g.in_stance(0, 1.001));
        assert!(g.in_stance(3, 1.199) && !g.in_stance(3, 1.201));
    }

    #[test]
    fn trot_moves_diagonal_pairs_together() {
        let g = Gait::trot();
        for s in 0..1000 {
            let t = s as f64 * 0.003;
            assert_eq!(g.in_stance(0, t), g.in_stance(3, t));
            assert_eq!(g.in_stance(1, t), g.in_stance(2, t));
            assert!(
                g.in_stance(0, t) || g.in_stance(1, t),
                "flight phase at {t}"
            );
        }
    }

    #[test]
    fn leg_phase_and_in_stance_agree() {
        let g = Gait::crawl();
        assert!((0..4).all(|l| g.in_stance(l, 0.0)));
        // RL lifts off at 0.2 s and lands at 0.6 s.
        assert!(g.in_stance(2, 0.18) && !g.in_stance(2, 0.22) && !g.in_stance(2, 0.58));
        assert!(g.in_stance(2, 0.62));
        match g.leg_phase(2, 0.4) {
            LegPhase::Swing {
                progress,
                remaining_s,
            } => {
                assert!((progress - 0.5).abs() < 1e-9 && (remaining_s - 0.2).abs() < 1e-9)
            }
            other => panic!("{other:?}"),
        }
        match g.leg_phase(0, 0.0) {
            LegPhase::Stance { remaining_s } => assert!((remaining_s - 0.6).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
    }
}
