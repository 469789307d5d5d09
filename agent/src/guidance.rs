//! Follower guidance (paper Sec. III-A, Fig. 3, Sec. IV): the follower's forward velocity from
//! θ, the third arm link's angle to gravity, and its heading rate from ψ, joint 1's angle, each
//! in three zones (neutral, first level, second level), smoothed by a second-order low-pass
//! filter because the zone output is discontinuous.
//!
//! A zone's output is zero while its angle's mean over a window is neutral: the payload swings
//! on the arms, as a pendulum along the bar (θ, 0.8 s) and about the vertical (ψ, near the
//! crawl's 2 s cycle that excites it), up to ±0.4 rad once the team stands, and a swing about a
//! neutral mean is neither a distance nor a heading to correct. Read raw, it flickers the
//! command at the neutral zones' edges and keeps a stopped follower stepping and turning.
//! Outside the neutral zone the zones read the raw angles, as the paper's.

use pacc_protocol::scenario::GuidanceSpec;
use std::collections::VecDeque;

/// θ is averaged over this window (s): the payload's pendulum period and more.
pub const THETA_WINDOW_S: f64 = 1.0;
/// ψ over this one (s): the crawl's cycle.
pub const PSI_WINDOW_S: f64 = 2.0;

/// The mean of a signal over the last `window` seconds.
#[derive(Debug, Clone, Default)]
struct WindowMean {
    samples: VecDeque<(f64, f64)>,
    sum: f64,
}

impl WindowMean {
    /// Adds the sample of time `t`; returns the mean over `(t − window, t]`.
    fn push(&mut self, t: f64, x: f64, window: f64) -> f64 {
        self.samples.push_back((t, x));
        self.sum += x;
        while self
            .samples
            .front()
            .is_some_and(|(t0, _)| *t0 <= t - window)
        {
            let (_, old) = self.samples.pop_front().expect("front exists");
            self.sum -= old;
        }
        self.sum / self.samples.len() as f64
    }
}

/// Zone output: 0 inside ±l₁, ±v₁ between l₁ and l₂, ±v₂ beyond.
pub fn zone(x: f64, limits: [f64; 2], levels: [f64; 2]) -> f64 {
    let a = x.abs();
    let v = if a < limits[0] {
        0.0
    } else if a < limits[1] {
        levels[0]
    } else {
        levels[1]
    };
    v * x.signum()
}

/// Critically damped second-order low-pass filter, x'' = ω²(u − x) − 2ω x'.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct LowPass2 {
    x: f64,
    v: f64,
}

impl LowPass2 {
    /// Advances by `dt` towards `u` with natural frequency `omega` (rad/s); returns the output.
    pub fn step(&mut self, u: f64, omega: f64, dt: f64) -> f64 {
        // Semi-implicit Euler: stable for ω·dt < 2.
        let a = omega * omega * (u - self.x) - 2.0 * omega * self.v;
        self.v += dt * a;
        self.x += dt * self.v;
        self.x
    }

    /// The current output.
    pub fn value(&self) -> f64 {
        self.x
    }
}

/// The follower's guidance state.
#[derive(Debug, Clone)]
pub struct Guidance {
    spec: GuidanceSpec,
    theta_shift_rad: f64,
    vx: LowPass2,
    yaw_rate: LowPass2,
    last_t: Option<f64>,
    /// The means of θ over the last [`THETA_WINDOW_S`] and of ψ over the last [`PSI_WINDOW_S`].
    theta_mean: WindowMean,
    psi_mean: WindowMean,
}

impl Guidance {
    /// Guidance with the paper's zones; `rope` selects the 10° θ shift when the spec leaves it open.
    pub fn new(spec: GuidanceSpec, rope: bool) -> Self {
        let shift = spec
            .theta_shift_deg
            .unwrap_or(if rope { 10.0 } else { 0.0 });
        Self {
            spec,
            theta_shift_rad: shift.to_radians(),
            vx: LowPass2::default(),
            yaw_rate: LowPass2::default(),
            last_t: None,
            theta_mean: WindowMean::default(),
            psi_mean: WindowMean::default(),
        }
    }

    /// The velocity command (vx, 0, ψ̇) at time `t` from the arm angles θ and ψ (one call per
    /// control tick).
    pub fn command(&mut self, t: f64, theta: f64, psi: f64) -> [f64; 3] {
        let dt = self.last_t.map_or(0.0, |l| (t - l).max(0.0));
        self.last_t = Some(t);
        let theta_mean = self.theta_mean.push(t, theta, THETA_WINDOW_S);
        let psi_mean = self.psi_mean.push(t, psi, PSI_WINDOW_S);
        let s = &self.spec;
        let th = [s.theta_deg[0].to_radians(), s.theta_deg[1].to_radians()];
        let ps = [s.psi_deg[0].to_radians(), s.psi_deg[1].to_radians()];
        let shift = self.theta_shift_rad;
        // Each zone as the paper's, on the raw angle, unless the angle's mean is neutral.
        let neutral = |mean: f64, limits: [f64; 2]| mean.abs() < limits[0];
        let v = if neutral(theta_mean - shift, th) {
            0.0
        } else {
            zone(theta - shift, th, s.velocity_m_s)
        };
        let w = if neutral(psi_mean, ps) {
            0.0
        } else {
            zone(psi, ps, s.yaw_rate_rad_s)
        };
        let omega = std::f64::consts::TAU * s.filter_hz;
        [
            self.vx.step(v, omega, dt),
            0.0,
            self.yaw_rate.step(w, omega, dt),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn zones_follow_fig_3() {
        let d = f64::to_radians;
        let (l, v) = ([d(10.0), d(25.0)], [0.1, 0.2]);
        assert_eq!(zone(d(5.0), l, v), 0.0);
        assert_eq!(zone(d(-9.9), l, v), 0.0);
        assert_eq!(zone(d(12.0), l, v), 0.1);
        assert_eq!(zone(d(-12.0), l, v), -0.1);
        assert_eq!(zone(d(30.0), l, v), 0.2);
    }

    #[test]
    fn a_payload_swinging_about_the_neutral_zone_asks_for_nothing() {
        // θ swinging ±0.4 rad at the pendulum's 0.8 s about 3°: past both edges of the ±10°
        // neutral zone in every swing, but centred in it.
        let mut g = Guidance::new(GuidanceSpec::default(), false);
        let mut max = 0.0f64;
        for k in 0..5000 {
            let t = k as f64 * 0.002;
            let theta = 3f64.to_radians() + 0.4 * (std::f64::consts::TAU * t / 0.8).sin();
            let out = g.command(t, theta, 0.0);
            if t > 5.0 {
                max = max.max(out[0].abs());
            }
        }
        // Only the filter's tail of the first second (the window not yet full) is left.
        assert!(max < 1e-3, "command {max}");
        // The same swing about 30° (the first level's far side): it walks.
        let mut g = Guidance::new(GuidanceSpec::default(), false);
        let mut out = [0.0; 3];
        for k in 0..5000 {
            let t = k as f64 * 0.002;
            let theta = 30f64.to_radians() + 0.4 * (std::f64::consts::TAU * t / 0.8).sin();
            out = g.command(t, theta, 0.0);
        }
        assert!(out[0] > 0.1, "{out:?}");
    }

    #[test]
    fn filter_settles_without_overshoot_and_rope_shifts_theta() {
        let mut g = Guidance::new(GuidanceSpec::default(), false);
        let mut max = 0.0f64;
        let mut out = [0.0; 3];
        for k in 0..5000 {
            out = g.command(k as f64 * 0.002, 30f64.to_radians(), 15f64.to_radians());
            max = max.max(out[0]);
        }
        assert!(
            (out[0] - 0.2).abs() < 1e-3 && (out[2] - 0.3).abs() < 1e-3,
            "{out:?}"
        );
        assert!(max <= 0.2 + 1e-9, "overshoot {max}");
        // Rope: θ = 15° is inside the shifted neutral zone (10°..20° → 0..10° after the shift).
        let mut r = Guidance::new(GuidanceSpec::default(), true);
        for k in 0..5000 {
            out = r.command(k as f64 * 0.002, 15f64.to_radians(), 0.0);
        }
        assert!(out[0].abs() < 1e-6, "{out:?}");
    }
}
