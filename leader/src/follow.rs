//! Closed-loop waypoint following for a robot leader: the operator's loop of the paper's
//! experiments (Sec. IV, the operator steers the leader robot along the circuit), written as a
//! pure steering law on the leader robot's own reported pose.
//!
//! The path is the polyline start → waypoint 1 → … → waypoint n. On each leg the robot steers
//! to a carrot `lookahead` ahead of its projection on the leg (pure pursuit), which keeps it on
//! the lane instead of drifting with the gait's speed error. A heading error above
//! [`TURN_ENTER_RAD`] turns it in place until the error is below [`TURN_EXIT_RAD`]
//! (hysteresis), as the paper's operator turns the pair round at the end of the stairs. A
//! waypoint counts as reached within `tolerance` or once the robot has passed it along its
//! leg; after the last one the command is zero.

use pacc_protocol::scenario::{LeaderSpec, Pose2};

/// Heading error above which the robot stops and turns in place.
pub const TURN_ENTER_RAD: f64 = 0.5;
/// Heading error below which a turn in place ends.
pub const TURN_EXIT_RAD: f64 = 0.12;
/// Heading-rate gain (1/s) on the heading error to the carrot.
pub const YAW_GAIN: f64 = 0.5;

/// The steering law and its state (current leg, turning or walking).
#[derive(Debug, Clone, PartialEq)]
pub struct WaypointFollower {
    /// Polyline vertices: the start, then the waypoints.
    points: Vec<[f64; 2]>,
    /// Index of the waypoint being walked to (`points[leg]`); `points.len()` when done.
    leg: usize,
    turning: bool,
    speed: f64,
    yaw_rate: f64,
    tolerance: f64,
    lookahead: f64,
}

impl WaypointFollower {
    /// The follower of `spec`'s waypoints for a robot starting at `start`.
    pub fn new(spec: &LeaderSpec, start: Pose2) -> Self {
        let mut points = vec![[start.x_m, start.y_m]];
        points.extend(spec.waypoints.iter().map(|w| [w.x_m, w.y_m]));
        Self {
            points,
            leg: 1,
            turning: false,
            speed: spec.waypoint_speed_m_s,
            yaw_rate: spec.waypoint_yaw_rate_rad_s,
            tolerance: spec.waypoint_tolerance_m,
            lookahead: spec.waypoint_lookahead_m,
        }
    }

    /// Whether the last waypoint has been reached.
    pub fn done(&self) -> bool {
        self.leg >= self.points.len()
    }

    /// Index (0-based, into the scenario's waypoints) of the waypoint being walked to.
    pub fn target(&self) -> Option<usize> {
        (!self.done()).then(|| self.leg - 1)
    }

    /// The velocity command `[vx, vy, yaw rate]` (horizontal frame) for a robot at `pose`.
    pub fn command(&mut self, pose: Pose2) -> [f64; 3] {
        let p = [pose.x_m, pose.y_m];
        while !self.done() && self.reached(p) {
            self.leg += 1;
        }
        if self.done() {
            return [0.0; 3];
        }
        let carrot = self.carrot(p);
        let heading = (carrot[1] - p[1]).atan2(carrot[0] - p[0]);
        let err = wrap(heading - pose.yaw_rad);
        if err.abs() > TURN_ENTER_RAD {
            self.turning = true;
        } else if err.abs() < TURN_EXIT_RAD {
            self.turning = false;
        }
        let wz = (YAW_GAIN * err).clamp(-self.yaw_rate, self.yaw_rate);
        if self.turning {
            [0.0, 0.0, wz]
        } else {
            [self.speed * err.cos(), 0.0, wz]
        }
    }

    /// Whether `p` has reached the current waypoint: within the tolerance, or beyond the line
    /// through it perpendicular to its leg.
    fn reached(&self, p: [f64; 2]) -> bool {
        let (a, b) = (self.points[self.leg - 1], self.points[self.leg]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let to_b = [b[0] - p[0], b[1] - p[1]];
        to_b[0].hypot(to_b[1]) < self.tolerance || d[0] * to_b[0] + d[1] * to_b[1] < 0.0
    }

    /// The point `lookahead` ahead of `p`'s projection on the current leg, capped at its end.
    fn carrot(&self, p: [f64; 2]) -> [f64; 2] {
        let (a, b) = (self.points[self.leg - 1], self.points[self.leg]);
        let d = [b[0] - a[0], b[1] - a[1]];
        let len = d[0].hypot(d[1]);
        if len < 1e-9 {
            return b;
        }
        let u = [d[0] / len, d[1] / len];
        let s = (p[0] - a[0]) * u[0] + (p[1] - a[1]) * u[1];
        let s = (s + self.lookahead).clamp(0.0, len);
        [a[0] + s * u[0], a[1] + s * u[1]]
    }
}

/// `a` wrapped to (−π, π].
pub(crate) fn wrap(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w <= -PI {
        w + TAU
    } else {
        w
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use pacc_protocol::scenario::Waypoint;

    fn spec(points: &[(f64, f64)]) -> LeaderSpec {
        LeaderSpec {
            waypoints: points
                .iter()
                .map(|&(x_m, y_m)| Waypoint { x_m, y_m })
                .collect(),
            waypoint_speed_m_s: 0.1,
            waypoint_yaw_rate_rad_s: 0.2,
            ..Default::default()
        }
    }

    fn pose(x: f64, y: f64, yaw: f64) -> Pose2 {
        Pose2 {
            x_m: x,
            y_m: y,
            yaw_rad: yaw,
        }
    }

    /// Unicycle that walks `gain` times faster than commanded (the crawl's speed error), with a
    /// constant heading-rate bias: the follower still brings it along the polyline.
    fn drive(f: &mut WaypointFollower, mut p: Pose2, gain: f64, steps: usize) -> Vec<Pose2> {
        let dt = 0.1;
        let mut out = Vec::new();
        for _ in 0..steps {
            let [vx, _, wz] = f.command(p);
            p.x_m += gain * vx * p.yaw_rad.cos() * dt;
            p.y_m += gain * vx * p.yaw_rad.sin() * dt;
            p.yaw_rad += (wz + 0.01) * dt;
            out.push(p);
        }
        out
    }

    #[test]
    fn walks_straight_at_the_speed_when_on_the_leg() {
        let mut f = WaypointFollower::new(&spec(&[(3.0, 0.0)]), Pose2::default());
        assert_eq!(f.command(pose(0.0, 0.0, 0.0)), [0.1, 0.0, 0.0]);
        // Off the lane to the left: steer right while walking.
        let [vx, _, wz] = f.command(pose(1.0, 0.3, 0.0));
        assert!(vx > 0.09 && wz < -0.1, "{vx} {wz}");
    }

    #[test]
    fn turns_in_place_with_hysteresis() {
        let mut f = WaypointFollower::new(&spec(&[(0.0, 2.0)]), Pose2::default());
        // Facing +x, the leg goes +y: turn left in place at the yaw-rate limit.
        assert_eq!(f.command(pose(0.0, 0.0, 0.0)), [0.0, 0.0, 0.2]);
        // Below the entry threshold but above the exit one: still turning.
        let [vx, _, wz] = f.command(pose(0.0, 0.0, 1.2));
        assert_eq!(vx, 0.0);
        assert!(wz > 0.0);
        // Aligned: walks.
        assert!(f.command(pose(0.0, 0.0, 1.52))[0] > 0.09);
    }

    #[test]
    fn follows_the_circuit_polyline_despite_a_speed_error_and_stops_at_the_end() {
        let pts = [(4.6, 0.0), (5.4, -1.0), (4.6, -2.0), (-0.3, -2.0)];
        let mut f = WaypointFollower::new(&spec(&pts), Pose2::default());
        let path = drive(&mut f, Pose2::default(), 1.2, 3000);
        assert!(f.done());
        let last = path.last().unwrap();
        assert!(
            (last.x_m + 0.3).abs() < 0.25 && (last.y_m + 2.0).abs() < 0.25,
            "{last:?}"
        );
        // On the return lane (x between 3.5 and 0.5) it stays within 10 cm of y = −2.
        let worst = path
            .iter()
            .skip_while(|p| p.y_m > -1.5)
            .filter(|p| (0.5..3.5).contains(&p.x_m))
            .map(|p| (p.y_m + 2.0).abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.1, "lane error {worst}");
        // And on the stairs lane within 5 cm of y = 0.
        let worst = path
            .iter()
            .take_while(|p| p.x_m < 4.0)
            .map(|p| p.y_m.abs())
            .fold(0.0, f64::max);
        assert!(worst < 0.05, "stairs lane error {worst}");
        assert_eq!(f.command(*last), [0.0; 3]);
    }

    #[test]
    fn a_passed_waypoint_counts_as_reached() {
        let mut f = WaypointFollower::new(&spec(&[(1.0, 0.0), (2.0, 0.0)]), Pose2::default());
        f.command(pose(1.3, 0.5, 0.0));
        assert_eq!(f.target(), Some(1));
    }

    #[test]
    fn wrap_is_in_range() {
        for a in [-7.0, -3.2, 0.0, 3.2, 7.0, std::f64::consts::PI] {
            let w = wrap(a);
            assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
            assert!(((a - w) / std::f64::consts::TAU).fract().abs() < 1e-9);
        }
    }
}
