//! Swing-foot trajectories: cubic splines between lift-off and touch-down (paper Sec. III-B).
//!
//! Horizontal: one cubic with zero velocity at both ends. Vertical: two cubics, up to the apex
//! `height` above the higher of the two ends at mid-swing (zero vertical velocity there) and down.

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
    progress: f64,
    duration_s: f64,
) -> (Vector3<f64>, Vector3<f64>) {
    let s = progress.clamp(0.0, 1.0);
    let (x, dx) = cubic(lift_off.x, touch_down.x, s);
    let (y, dy) = cubic(lift_off.y, touch_down.y, s);
    let apex = lift_off.z.max(touch_down.z) + height_m;
    let (z, dz) = if s < 0.5 {
        let (z, dz) = cubic(lift_off.z, apex, 2.0 * s);
        (z, 2.0 * dz)
    } else {
        let (z, dz) = cubic(apex, touch_down.z, 2.0 * s - 1.0);
        (z, 2.0 * dz)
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
        let (p0, v0) = swing_point(a, b, 0.07, 0.0, 0.4);
        let (p1, v1) = swing_point(a, b, 1.0, 1.0, 0.4);
        assert!((p0 - a).norm() < 1e-12 && v0.norm() < 1e-12);
        assert!((p1 - b).norm() < 1e-12 && v1.norm() < 1e-12);
        let (pm, vm) = swing_point(a, b, 0.07, 0.5, 0.4);
        assert!((pm.z - 0.12).abs() < 1e-12 && vm.z.abs() < 1e-12);
        // Finite differences of position match the velocity (in m/s).
        for k in 1..20 {
            let s = k as f64 / 20.0;
            let h = 1e-6;
            let (pp, _) = swing_point(a, b, 0.07, s + h, 0.4);
            let (pm, _) = swing_point(a, b, 0.07, s - h, 0.4);
            let (_, v) = swing_point(a, b, 0.07, s, 0.4);
            assert!(((pp - pm) / (2.0 * h * 0.4) - v).norm() < 1e-5, "at {s}");
        }
    }
}
