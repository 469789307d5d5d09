//! The leader's scripted plan: piecewise-constant velocity over control ticks.
//!
//! Segments play in order from `start_delay_s`; waypoints become, open loop, a turn in place
//! towards each point followed by a straight walk to it (used for the simulated human, whose
//! motion is exact; a robot leader follows waypoints closed loop, [`crate::feedback`]). After the
//! plan ends the command is zero.

use pacc_protocol::messages::leader::VelocityWindow;
use pacc_protocol::scenario::{LeaderSpec, Pose2, VelocitySegment};

/// A plan: `(first tick, velocity)` pieces in increasing tick order, zero after `end_tick`.
#[derive(Debug, Clone, PartialEq)]
pub struct Script {
    pieces: Vec<(u64, [f64; 3])>,
    end_tick: u64,
}

impl Script {
    /// The plan of `spec`, for a leader starting at `start`, with control period `dt`.
    pub fn new(spec: &LeaderSpec, start: Pose2, dt: f64) -> Self {
        let segments = if spec.waypoints.is_empty() {
            spec.segments.clone()
        } else {
            waypoint_segments(spec, start)
        };
        let mut t = spec.start_delay_s;
        let mut pieces = Vec::new();
        if t > 0.0 {
            pieces.push((0, [0.0; 3]));
        }
        for s in &segments {
            pieces.push((
                (t / dt).round() as u64,
                [s.vx_m_s, s.vy_m_s, s.yaw_rate_rad_s],
            ));
            t += s.duration_s;
        }
        Self {
            pieces,
            end_tick: (t / dt).round() as u64,
        }
    }

    /// The command at `tick`.
    pub fn at(&self, tick: u64) -> [f64; 3] {
        if tick >= self.end_tick {
            return [0.0; 3];
        }
        self.pieces
            .iter()
            .rev()
            .find(|(from, _)| *from <= tick)
            .map(|(_, v)| *v)
            .unwrap_or([0.0; 3])
    }

    /// The next tick after `tick` at which the command changes (`u64::MAX` if never).
    pub fn next_change(&self, tick: u64) -> u64 {
        self.pieces
            .iter()
            .map(|(from, _)| *from)
            .chain(std::iter::once(self.end_tick))
            .filter(|t| *t > tick)
            .min()
            .unwrap_or(u64::MAX)
    }

    /// Windows covering `[tick, tick + lookahead)`, split where the command changes.
    pub fn windows(&self, tick: u64, lookahead: u64) -> Vec<VelocityWindow> {
        let end = tick.saturating_add(lookahead);
        let mut out = Vec::new();
        let mut from = tick;
        while from < end {
            let until = self.next_change(from).min(end);
            let [vx, vy, wz] = self.at(from);
            out.push(VelocityWindow {
                from_tick: from,
                until_tick: until,
                vx_m_s: vx,
                vy_m_s: vy,
                yaw_rate_rad_s: wz,
            });
            from = until;
        }
        out
    }
}

fn waypoint_segments(spec: &LeaderSpec, start: Pose2) -> Vec<VelocitySegment> {
    let (mut x, mut y, mut yaw) = (start.x_m, start.y_m, start.yaw_rad);
    let mut out = Vec::new();
    for w in &spec.waypoints {
        let (dx, dy) = (w.x_m - x, w.y_m - y);
        let dist = dx.hypot(dy);
        if dist < 1e-6 {
            continue;
        }
        let heading = dy.atan2(dx);
        let turn = crate::follow::wrap(heading - yaw);
        if turn.abs() > 1e-6 {
            out.push(VelocitySegment {
                duration_s: turn.abs() / spec.waypoint_yaw_rate_rad_s,
                vx_m_s: 0.0,
                vy_m_s: 0.0,
                yaw_rate_rad_s: spec.waypoint_yaw_rate_rad_s * turn.signum(),
            });
        }
        out.push(VelocitySegment {
            duration_s: dist / spec.waypoint_speed_m_s,
            vx_m_s: spec.waypoint_speed_m_s,
            vy_m_s: 0.0,
            yaw_rate_rad_s: 0.0,
        });
        (x, y, yaw) = (w.x_m, w.y_m, heading);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::scenario::Waypoint;

    fn seg(d: f64, vx: f64, wz: f64) -> VelocitySegment {
        VelocitySegment {
            duration_s: d,
            vx_m_s: vx,
            vy_m_s: 0.0,
            yaw_rate_rad_s: wz,
        }
    }

    #[test]
    fn segments_play_in_order_after_the_delay() {
        let spec = LeaderSpec {
            segments: vec![seg(1.0, 0.2, 0.0), seg(0.5, 0.0, 0.3)],
            start_delay_s: 0.5,
            ..Default::default()
        };
        let s = Script::new(&spec, Pose2::default(), 0.002);
        assert_eq!(s.at(0), [0.0; 3]);
        assert_eq!(s.at(250), [0.2, 0.0, 0.0]);
        assert_eq!(s.at(749), [0.2, 0.0, 0.0]);
        assert_eq!(s.at(750), [0.0, 0.0, 0.3]);
        assert_eq!(s.at(1000), [0.0; 3]);
        let w = s.windows(700, 100);
        assert_eq!(w.len(), 2);
        assert_eq!(
            (w[0].from_tick, w[0].until_tick, w[0].vx_m_s),
            (700, 750, 0.2)
        );
        assert_eq!(
            (w[1].from_tick, w[1].until_tick, w[1].yaw_rate_rad_s),
            (750, 800, 0.3)
        );
    }

    #[test]
    fn waypoints_turn_then_walk() {
        let spec = LeaderSpec {
            waypoints: vec![Waypoint { x_m: 0.0, y_m: 2.0 }],
            waypoint_speed_m_s: 0.2,
            waypoint_yaw_rate_rad_s: 0.5,
            ..Default::default()
        };
        let s = Script::new(&spec, Pose2::default(), 0.01);
        // Turn π/2 at 0.5 rad/s (≈ 3.14 s), then 2 m at 0.2 m/s (10 s).
        assert_eq!(s.at(100), [0.0, 0.0, 0.5]);
        assert_eq!(s.at(500), [0.2, 0.0, 0.0]);
        assert_eq!(s.at(1400), [0.0; 3]);
    }
}
