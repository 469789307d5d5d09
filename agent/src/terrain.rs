//! Blind terrain estimate from the feet (paper Sec. III-B, the "locally estimated terrain
//! inclination" of eq. (3)).
//!
//! The agents have no terrain map. Each foot's last ground contact (where it stands, or where it
//! lifted off) is a sample of the ground; a least-squares plane z = h₀ + g·(x − x̄) through the
//! four samples gives the local height and inclination. The gradient is low-pass filtered so that
//! one foot landing on a step tilts the estimate gradually rather than at once.

use nalgebra::{Matrix2, Vector2, Vector3};

/// The local ground plane under a robot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GroundPlane {
    /// Centroid of the contact samples (x, y) and the plane's height there.
    pub centre: Vector3<f64>,
    /// Gradient (∂z/∂x, ∂z/∂y) in the world frame.
    pub gradient: Vector2<f64>,
}

impl GroundPlane {
    /// Flat ground at height `z`.
    pub fn flat(z: f64) -> Self {
        Self {
            centre: Vector3::new(0.0, 0.0, z),
            gradient: Vector2::zeros(),
        }
    }

    /// Height of the plane at `xy`.
    pub fn height_at(&self, xy: Vector2<f64>) -> f64 {
        self.centre.z + self.gradient.dot(&(xy - self.centre.xy()))
    }

    /// Slope along the unit direction of heading `yaw` (positive uphill).
    pub fn slope_along(&self, yaw: f64) -> f64 {
        let (s, c) = yaw.sin_cos();
        self.gradient.dot(&Vector2::new(c, s))
    }

    /// Slope across, towards the robot's left (positive when the left side is higher).
    pub fn slope_across(&self, yaw: f64) -> f64 {
        let (s, c) = yaw.sin_cos();
        self.gradient.dot(&Vector2::new(-s, c))
    }

    /// The trunk (roll, pitch) that keeps it parallel to the plane at heading `yaw`
    /// (ZYX Euler angles: a positive pitch lowers the nose, so uphill gives a negative pitch).
    pub fn trunk_roll_pitch(&self, yaw: f64) -> (f64, f64) {
        (self.slope_across(yaw).atan(), -self.slope_along(yaw).atan())
    }

    /// Eq. (3)'s V_z: the desired horizontal velocity `v_world` projected along the terrain
    /// inclination, with the paper's sign (p_z = p_lo,z − D_f/f_step · V_z, so V_z > 0 downhill).
    pub fn vertical_velocity(&self, v_world: Vector2<f64>) -> f64 {
        -self.gradient.dot(&v_world)
    }
}

/// Least-squares plane through contact samples; `None` when they are fewer than three or (nearly)
/// collinear.
pub fn fit_plane(points: &[Vector3<f64>]) -> Option<GroundPlane> {
    if points.len() < 3 {
        return None;
    }
    let n = points.len() as f64;
    let mean = points.iter().fold(Vector3::zeros(), |a, p| a + p) / n;
    let mut a = Matrix2::zeros();
    let mut b = Vector2::zeros();
    for p in points {
        let d = p - mean;
        let u = d.xy();
        a += u * u.transpose();
        b += u * d.z;
    }
    // Reject degenerate layouts: the smaller spread must be a few centimetres.
    if a.symmetric_eigenvalues().min() / n < 0.02 * 0.02 {
        return None;
    }
    let gradient = a.lu().solve(&b)?;
    Some(GroundPlane {
        centre: mean,
        gradient,
    })
}

/// The filtered plane of one robot.
#[derive(Debug, Clone)]
pub struct TerrainEstimate {
    plane: Option<GroundPlane>,
    last_t: Option<f64>,
    /// Time constant of the gradient filter.
    pub time_constant_s: f64,
    /// Largest slope accepted (steeper fits are clipped): 0.6 ≈ 31°.
    pub max_slope: f64,
}

impl Default for TerrainEstimate {
    fn default() -> Self {
        Self {
            plane: None,
            last_t: None,
            time_constant_s: 0.3,
            max_slope: 0.6,
        }
    }
}

impl TerrainEstimate {
    /// Updates the estimate at time `t` with the feet's last contact points and returns it.
    /// The height follows the samples at once; the gradient with the filter's time constant.
    pub fn update(&mut self, t: f64, contacts: &[Vector3<f64>; 4]) -> GroundPlane {
        let dt = self.last_t.map_or(0.0, |l| (t - l).max(0.0));
        self.last_t = Some(t);
        let fit = fit_plane(contacts).map(|mut p| {
            let g = p.gradient.norm();
            if g > self.max_slope {
                p.gradient *= self.max_slope / g;
            }
            p
        });
        let centre = contacts.iter().fold(Vector3::zeros(), |a, p| a + p) / 4.0;
        let gradient = match (self.plane, fit) {
            (None, fit) => fit.map_or(Vector2::zeros(), |f| f.gradient),
            (Some(old), fit) => {
                let alpha = if self.time_constant_s > 0.0 {
                    1.0 - (-dt / self.time_constant_s).exp()
                } else {
                    1.0
                };
                let target = fit.map_or(old.gradient, |f| f.gradient);
                old.gradient + alpha * (target - old.gradient)
            }
        };
        let plane = GroundPlane { centre, gradient };
        self.plane = Some(plane);
        plane
    }

    /// The current estimate, if any.
    pub fn plane(&self) -> Option<GroundPlane> {
        self.plane
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feet(z: [f64; 4]) -> [Vector3<f64>; 4] {
        [
            Vector3::new(0.24, 0.13, z[0]),
            Vector3::new(0.24, -0.13, z[1]),
            Vector3::new(-0.24, 0.13, z[2]),
            Vector3::new(-0.24, -0.13, z[3]),
        ]
    }

    #[test]
    fn plane_through_a_slope_is_recovered() {
        // z = 0.1 + 0.3 x − 0.1 y.
        let pts = feet([0.0; 4]).map(|p| Vector3::new(p.x, p.y, 0.1 + 0.3 * p.x - 0.1 * p.y));
        let plane = fit_plane(&pts).unwrap();
        assert!((plane.gradient - Vector2::new(0.3, -0.1)).norm() < 1e-12);
        assert!((plane.height_at(Vector2::new(1.0, 0.0)) - 0.4).abs() < 1e-12);
        let (roll, pitch) = plane.trunk_roll_pitch(0.0);
        assert!((pitch + 0.3f64.atan()).abs() < 1e-12 && (roll + 0.1f64.atan()).abs() < 1e-12);
        // Walking +x at 0.1 m/s uphill: V_z = −0.03 m/s, so eq. (3) raises the foothold.
        assert!((plane.vertical_velocity(Vector2::new(0.1, 0.0)) + 0.03).abs() < 1e-12);
    }

    #[test]
    fn front_feet_on_a_step_tilt_the_estimate_gradually() {
        let mut est = TerrainEstimate::default();
        let flat = est.update(0.0, &feet([0.0; 4]));
        assert_eq!(flat.gradient, Vector2::zeros());
        let step = feet([0.16, 0.16, 0.0, 0.0]);
        let early = est.update(0.1, &step);
        let mut late = early;
        for k in 2..40 {
            late = est.update(0.1 * k as f64, &step);
        }
        let full = 0.16 / 0.48;
        assert!(
            early.gradient.x > 0.0 && early.gradient.x < 0.5 * full,
            "{early:?}"
        );
        assert!((late.gradient.x - full).abs() < 1e-3, "{late:?}");
        assert!((late.height_at(Vector2::zeros()) - 0.08).abs() < 1e-9);
    }

    #[test]
    fn collinear_feet_give_no_plane_and_steep_fits_are_clipped() {
        let line = [
            Vector3::new(0.0, 0.0, 0.0),
            Vector3::new(0.1, 0.0, 0.1),
            Vector3::new(0.2, 0.0, 0.2),
        ];
        assert!(fit_plane(&line).is_none());
        let mut est = TerrainEstimate {
            time_constant_s: 0.0,
            ..Default::default()
        };
        let wall = est.update(0.0, &feet([0.5, 0.5, 0.0, 0.0]));
        assert!((wall.gradient.norm() - 0.6).abs() < 1e-12);
    }
}
