//! Swing-foot trajectories: cubic splines between lift-off and touch-down (paper Sec. III-B).
//!
//! Horizontal: one cubic with zero velocity at both ends. Vertical: two cubics, up to the apex
//! `height` above the higher of the two ends at mid-swing (zero vertical velocity there) and down.
//! With an `xy_delay` d > 0 the horizontal cubic runs over progress [d, 1 − d] only, so the foot
//! rises before it moves forward and lands nearly vertically (for steps the robot cannot see):
//! the foot then rises over [0, ½ − d], stays at the apex, and descends over [½ + d, 1].

use nalgebra::Vector3;

/// Cubic with zero end velocities from a to b: value and derivative w.r.t. s ∈ [0, 1].
fn cubic(a: f64, b: f64, s: f64) -> (f64, f64) {
    let s = s.clamp(0.0, 1.0);
    let h = 3.0 * s * s - 2.0 * s * s * s;
    let dh = 6.0 * s - 6.0 * s * s;
    (a + (b - a) * h, (b - a) * dh)
}

/// Position and velocity of the swing foot at `progress` ∈ [0, 1] of a swing of `duration_s`.
pub fn swing_point(
    lift_off: Vector3<f64>,
    touch_down: Vector3<f64>,
    height_m: f64,
    xy_delay: f64,
    progress: f64,
    duration_s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let s = progress.clamp(0.0, 1.0);
    let d = xy_delay.clamp(0.0, 0.45);
    let (sxy, dsxy) = if s < d || s > 1.0 - d {
        (if s < d { 0.0 } else { 1.0 }, 0.0)
    } else {
        ((s - d) / (1.0 - 2.0 * d), 1.0 / (1.0 - 2.0 * d))
    };
    let (x, dx) = cubic(lift_off.x, touch_down.x, sxy);
    let (y, dy) = cubic(lift_off.y, touch_down.y, sxy);
    let (dx, dy) = (dx * dsxy, dy * dsxy);
    let apex = lift_off.z.max(touch_down.z) + height_m;
    // Up over [0, ½ − d], at the apex until ½ + d, down over [½ + d, 1].
    let rise = 0.5 - d;
    let (z, dz) = if s < rise {
        let (z, dz) = cubic(lift_off.z, apex, s / rise);
        (z, dz / rise)
    } else if s <= 1.0 - rise {
        (apex, 0.0)
    } else {
        let (z, dz) = cubic(apex, touch_down.z, (s - 1.0 + rise) / rise);
        (z, dz / rise)
    };
    (Vector3::new(x, y, z), Vector3::new(dx, dy, dz) / duration_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn spline_hits_ends_apex_and_has_consistent_velocity() {
        let a = Vector3::new(0.0, 0.1, 0.0);
        let b = Vector3::new(0.3, 0.1, 0.05);
        let (p0, v0) = swing_point(a, b, 0.07, 0.0, 0.0, 0.4);
        let (p1, v1) = swing_point(a, b, 1.0, 0.0, 1.0, 0.4);
        assert!((p0 - a).norm() < 1e-12 && v0.norm() < 1e-12);
        assert!((p1 - b).norm() < 1e-12 && v1.norm() < 1e-12);
        let (pm, vm) = swing_point(a, b, 0.07, 0.0, 0.5, 0.4);
        assert!((pm.z - 0.12).abs() < 1e-12 && vm.z.abs() < 1e-12);
        // Finite differences of position match the velocity (in m/s).
        for k in 1..20 {
            let s = k as f64 / 20.0;
            let h = 1e-6;
            let (pp, _) = swing_point(a, b, 0.07, 0.0, s + h, 0.4);
            let (pm, _) = swing_point(a, b, 0.07, 0.0, s - h, 0.4);
            let (_, v) = swing_point(a, b, 0.07, 0.0, s, 0.4);
            assert!(((pp - pm) / (2.0 * h * 0.4) - v).norm() < 1e-5, "at {s}");
        }
    }

    #[test]
    fn delayed_swing_rises_first_and_lands_vertically() {
        let a = Vector3::new(0.0, 0.0, 0.0);
        let b = Vector3::new(0.2, 0.0, 0.0);
        let (p, _) = swing_point(a, b, 0.2, 0.15, 0.15, 0.4);
        assert_eq!(p.x, 0.0);
        assert!(p.z > 0.07, "{p}");
        let (p, v) = swing_point(a, b, 0.2, 0.15, 0.9, 0.4);
        assert!((p.x - 0.2).abs() < 1e-12 && v.x == 0.0 && v.z < 0.0);
        for k in 1..40 {
            let s = k as f64 / 40.0;
            let h = 1e-6;
            let (pp, _) = swing_point(a, b, 0.2, 0.15, s + h, 0.4);
            let (pm, _) = swing_point(a, b, 0.2, 0.15, s - h, 0.4);
            let (_, v) = swing_point(a, b, 0.2, 0.15, s, 0.4);
            assert!(((pp - pm) / (2.0 * h * 0.4) - v).norm() < 1e-4, "at {s}");
        }
    }
}
