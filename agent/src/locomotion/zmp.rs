//! The ZMP of eq. (15) from the applied forces, and its margin inside the support polygon.

use crate::arm::ArmWrench;
use crate::estimator::Estimate;
use crate::geometry::GRAVITY_M_S2;
use nalgebra::{Vector2, Vector3};

/// Eq. (15) with the arm terms, for a body of mass `m` whose stance feet push with `f_sum`,
/// over the ground at height `ground`: the true disturbance acts whether or not the MPC models
/// it.
pub(super) fn zmp(
    est: &Estimate,
    arm: Option<&ArmWrench>,
    f_sum: &Vector3<f64>,
    ground: f64,
    m: f64,
) -> Vector2<f64> {
    let h = (est.com.z - ground).max(0.1);
    match arm {
        Some(w) => {
            let (d, pz) = (w.f_world, w.tip_world.z - ground);
            let den = m * GRAVITY_M_S2 - d.z;
            Vector2::new(
                (m * GRAVITY_M_S2 * est.com.x - h * f_sum.x + (pz - h) * d.x - w.tip_world.x * d.z)
                    / den,
                (m * GRAVITY_M_S2 * est.com.y - h * f_sum.y + (pz - h) * d.y - w.tip_world.y * d.z)
                    / den,
            )
        }
        None => est.com.xy() - h / (m * GRAVITY_M_S2) * f_sum.xy(),
    }
}

/// Signed distance of `p` inside the convex polygon of the stance feet (positive inside);
/// None with fewer than three stance feet.
pub fn polygon_margin(
    p: &Vector2<f64>,
    feet: &[Vector3<f64>; 4],
    stance: &[bool; 4],
) -> Option<f64> {
    let legs: Vec<usize> = crate::mpc::problem::CCW_LEGS
        .iter()
        .copied()
        .filter(|l| stance[*l])
        .collect();
    if legs.len() < 3 {
        return None;
    }
    let mut margin = f64::INFINITY;
    for e in 0..legs.len() {
        let a = feet[legs[e]].xy();
        let b = feet[legs[(e + 1) % legs.len()]].xy();
        let d = b - a;
        let n = Vector2::new(d.y, -d.x) / d.norm().max(1e-9);
        margin = margin.min(-n.dot(&(p - a)));
    }
    Some(margin)
}
