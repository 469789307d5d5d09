//! Base position and velocity from the IMU and leg kinematics: the linear Kalman filter of MIT
//! Cheetah 3 (Bledt et al., "MIT Cheetah 3: Design and Control of a Robust, Dynamic Quadruped
//! Robot", IROS 2018), with the stance feet as measurements.
//!
//! State (world frame): the base position p, its velocity v and the four foot positions p_i.
//! - Prediction over dt with the IMU's acceleration a = R f + g (f the accelerometer's specific
//!   force in the trunk frame): p += dt v + ½dt² a, v += dt a; the feet stay where they are.
//! - Per leg, two measurements from the encoders and the IMU's attitude and rate:
//!   p_i − p = R fk_i(q) (the foot relative to the base), and the foot's velocity
//!   v + R(ω × fk_i + J_i q̇) = u_i for a foot on the ground, where u_i is the velocity of the
//!   foot sphere's centre rolling without slipping (its calf's rate in the world × r ẑ; zero
//!   for a point foot). Stance feet are predicted to move at u_i.
//! - Contact confidence (trust ∈ [0, 1], from the gait phase and the foot force sensor, chosen by
//!   the caller): a foot with trust 0 may move freely (large process noise) and its velocity
//!   measurement is ignored; in between, the noises are scaled.
//! - A slipping foot: a velocity measurement whose normalized innovation is too large for its
//!   covariance is rejected (χ² test, 3 degrees of freedom), so one foot sliding on the ground
//!   does not drag the estimate with it.
//!
//! Orientation and angular velocity are the IMU's own (its filter), as on the robot.

use nalgebra::{Cholesky, Matrix3, SMatrix, SVector, Vector3};

/// State size: p, v, and four feet.
const N: usize = 18;
type Mn = SMatrix<f64, N, N>;
type Vn = SVector<f64, N>;

/// Noise levels of the filter (standard deviations).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryNoise {
    /// Accelerometer noise as an acceleration, m/s².
    pub accel_m_s2: f64,
    /// Drift of a foot on the ground, m/√s.
    pub foot_stance_m: f64,
    /// Drift of a foot in the air, m/√s (it may go anywhere).
    pub foot_swing_m: f64,
    /// Foot position from the encoders (kinematics), m.
    pub kinematics_m: f64,
    /// Foot velocity from the encoders and gyro, m/s.
    pub foot_velocity_m_s: f64,
    /// χ² gate of a foot velocity innovation (3 degrees of freedom; 16.3 is the 99.9 % point).
    pub velocity_gate: f64,
}

impl Default for OdometryNoise {
    fn default() -> Self {
        Self {
            accel_m_s2: 0.5,
            foot_stance_m: 0.002,
            foot_swing_m: 1.0,
            kinematics_m: 0.005,
            foot_velocity_m_s: 0.05,
            velocity_gate: 16.3,
        }
    }
}

/// What the filter reads at one tick, beyond dt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryInput {
    /// Trunk → world rotation (the IMU's attitude).
    pub rot: Matrix3<f64>,
    /// Angular velocity in the trunk frame (gyro).
    pub omega_b: Vector3<f64>,
    /// Accelerometer: specific force in the trunk frame (at rest: +g up).
    pub accel_b: Vector3<f64>,
    /// Foot positions relative to the trunk, trunk frame (forward kinematics).
    pub feet_b: [Vector3<f64>; 4],
    /// Foot velocities relative to the trunk, trunk frame (J q̇).
    pub feet_vel_b: [Vector3<f64>; 4],
    /// Velocity of each foot's centre in the world if it rolls on the ground without slipping.
    pub feet_roll_w: [Vector3<f64>; 4],
    /// Contact confidence per leg, 0..=1.
    pub trust: [f64; 4],
}

/// The filter.
#[derive(Debug, Clone)]
pub struct LegOdometry {
    x: Vn,
    p: Mn,
    noise: OdometryNoise,
    /// Foot velocity measurements rejected by the gate, per leg.
    pub rejected: [u64; 4],
}

const GRAVITY: Vector3<f64> = Vector3::new(0.0, 0.0, -crate::geometry::GRAVITY_M_S2);

impl LegOdometry {
    /// A filter started at base position `p0` at rest, the feet where `input` puts them.
    pub fn new(p0: Vector3<f64>, input: &OdometryInput, noise: OdometryNoise) -> Self {
        let mut x = Vn::zeros();
        x.fixed_rows_mut::<3>(0).copy_from(&p0);
        for leg in 0..4 {
            let foot = p0 + input.rot * input.feet_b[leg];
            x.fixed_rows_mut::<3>(6 + 3 * leg).copy_from(&foot);
        }
        let mut p = Mn::identity() * 1e-4;
        for i in 3..6 {
            p[(i, i)] = 1e-2;
        }
        Self {
            x,
            p,
            noise,
            rejected: [0; 4],
        }
    }

    /// Base position.
    pub fn position(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(0).into()
    }

    /// Base velocity.
    pub fn velocity(&self) -> Vector3<f64> {
        self.x.fixed_rows::<3>(3).into()
    }

    /// Estimated position of foot `leg`.
    pub fn foot(&self, leg: usize) -> Vector3<f64> {
        self.x.fixed_rows::<3>(6 + 3 * leg).into()
    }

    /// Standard deviation of the position estimate along each axis.
    pub fn position_sigma(&self) -> Vector3<f64> {
        Vector3::new(self.p[(0, 0)], self.p[(1, 1)], self.p[(2, 2)]).map(f64::sqrt)
    }

    /// One tick: predict over `dt` with the accelerometer, then correct with each leg.
    pub fn step(&mut self, dt: f64, input: &OdometryInput) {
        self.predict(dt, input);
        for leg in 0..4 {
            self.correct_position(leg, input);
            self.correct_velocity(leg, input);
        }
    }

    fn predict(&mut self, dt: f64, input: &OdometryInput) {
        let a = input.rot * input.accel_b + GRAVITY;
        let v = self.velocity();
        let mut f = Mn::identity();
        for i in 0..3 {
            f[(i, 3 + i)] = dt;
            self.x[i] += dt * v[i] + 0.5 * dt * dt * a[i];
            self.x[3 + i] += dt * a[i];
        }
        for leg in 0..4 {
            let t = input.trust[leg].clamp(0.0, 1.0);
            for i in 0..3 {
                self.x[6 + 3 * leg + i] += dt * t * input.feet_roll_w[leg][i];
            }
        }
        let mut q = Mn::zeros();
        let n = &self.noise;
        let s2 = n.accel_m_s2 * n.accel_m_s2;
        for i in 0..3 {
            // White acceleration noise over dt.
            q[(i, i)] = s2 * dt.powi(3) / 3.0;
            q[(i, 3 + i)] = s2 * dt * dt / 2.0;
            q[(3 + i, i)] = q[(i, 3 + i)];
            q[(3 + i, 3 + i)] = s2 * dt;
        }
        for (leg, &trust) in input.trust.iter().enumerate() {
            let t = trust.clamp(0.0, 1.0);
            let sigma = t * n.foot_stance_m + (1.0 - t) * n.foot_swing_m;
            for i in 0..3 {
                let k = 6 + 3 * leg + i;
                q[(k, k)] = sigma * sigma * dt;
            }
        }
        self.p = f * self.p * f.transpose() + q;
    }

    /// p_i − p = R fk_i: always applied (a swinging foot's state just follows it).
    fn correct_position(&mut self, leg: usize, input: &OdometryInput) {
        let z = input.rot * input.feet_b[leg];
        let h = |x: &Vn| x.fixed_rows::<3>(6 + 3 * leg) - x.fixed_rows::<3>(0);
        let mut hm = SMatrix::<f64, 3, N>::zeros();
        for i in 0..3 {
            hm[(i, i)] = -1.0;
            hm[(i, 6 + 3 * leg + i)] = 1.0;
        }
        let r = Matrix3::identity() * self.noise.kinematics_m.powi(2);
        let y = z - h(&self.x);
        self.update(&hm, y, r);
    }

    /// v + R(ω × fk_i + J q̇) = u_i for a foot on the ground, gated against slips.
    fn correct_velocity(&mut self, leg: usize, input: &OdometryInput) {
        let t = input.trust[leg].clamp(0.0, 1.0);
        if t < 1e-3 {
            return;
        }
        let z = input.feet_roll_w[leg]
            - input.rot * (input.omega_b.cross(&input.feet_b[leg]) + input.feet_vel_b[leg]);
        let mut hm = SMatrix::<f64, 3, N>::zeros();
        for i in 0..3 {
            hm[(i, 3 + i)] = 1.0;
        }
        let r = Matrix3::identity() * (self.noise.foot_velocity_m_s.powi(2) / t);
        let y = z - self.velocity();
        let Some(c) = self.innovation_factor(&hm, r) else {
            return;
        };
        if y.dot(&c.solve(&y)) > self.noise.velocity_gate {
            self.rejected[leg] += 1;
            return;
        }
        self.apply(&hm, y, r, &c);
    }

    /// The Cholesky factor of the innovation covariance H P Hᵀ + R.
    fn innovation_factor(
        &self,
        hm: &SMatrix<f64, 3, N>,
        r: Matrix3<f64>,
    ) -> Option<Cholesky<f64, nalgebra::Const<3>>> {
        Cholesky::new(hm * self.p * hm.transpose() + r)
    }

    /// The Kalman update with innovation `y` of measurement matrix `hm` and noise `r`.
    fn update(&mut self, hm: &SMatrix<f64, 3, N>, y: Vector3<f64>, r: Matrix3<f64>) {
        if let Some(c) = self.innovation_factor(hm, r) {
            self.apply(hm, y, r, &c);
        }
    }

    /// The update with the innovation covariance's factor `c` (Joseph form, so that P stays
    /// symmetric and positive).
    fn apply(
        &mut self,
        hm: &SMatrix<f64, 3, N>,
        y: Vector3<f64>,
        r: Matrix3<f64>,
        c: &Cholesky<f64, nalgebra::Const<3>>,
    ) {
        let pht = self.p * hm.transpose();
        let k: SMatrix<f64, N, 3> = c.solve(&pht.transpose()).transpose();
        self.x += k * y;
        let ikh = Mn::identity() - k * hm;
        self.p = ikh * self.p * ikh.transpose() + k * r * k.transpose();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A reproducible normal sample stream (xorshift + Box–Muller).
    struct Noise(u64);

    impl Noise {
        fn uniform(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }

        fn normal(&mut self) -> f64 {
            let (u, v) = (self.uniform().max(1e-300), self.uniform());
            (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
        }

        fn vec(&mut self, sigma: f64) -> Vector3<f64> {
            Vector3::new(self.normal(), self.normal(), self.normal()) * sigma
        }
    }

    /// A trunk moving at constant velocity `v` from (0, 0, 0.33) m, level, its four feet fixed on
    /// the ground at the corners of a 0.48 × 0.26 m stance, sensed with noise (σ: accelerometer
    /// 0.1 m/s², kinematics 3 mm, foot velocity 0.02 m/s) every 2 ms for `seconds`. The feet in
    /// `slipping` slide at 0.3 m/s along +x while their contact still reads as firm. Returns the
    /// filter and the true final position.
    fn run(v: Vector3<f64>, seconds: f64, slipping: &[usize]) -> (LegOdometry, Vector3<f64>) {
        let dt = 0.002;
        let p0 = Vector3::new(0.0, 0.0, 0.33);
        let mut feet = [
            Vector3::new(0.24, 0.13, 0.0),
            Vector3::new(0.24, -0.13, 0.0),
            Vector3::new(-0.24, 0.13, 0.0),
            Vector3::new(-0.24, -0.13, 0.0),
        ];
        let mut noise = Noise(0x9e37_79b9_7f4a_7c15);
        let sense = |p: Vector3<f64>, feet: &[Vector3<f64>; 4], noise: &mut Noise| {
            let feet_vel = |leg: usize| {
                let slip = if slipping.contains(&leg) {
                    Vector3::new(0.3, 0.0, 0.0)
                } else {
                    Vector3::zeros()
                };
                slip - v
            };
            OdometryInput {
                rot: Matrix3::identity(),
                omega_b: Vector3::zeros(),
                accel_b: Vector3::new(0.0, 0.0, 9.81) + noise.vec(0.1),
                feet_b: std::array::from_fn(|l| feet[l] - p + noise.vec(0.003)),
                feet_vel_b: std::array::from_fn(|l| feet_vel(l) + noise.vec(0.02)),
                feet_roll_w: [Vector3::zeros(); 4],
                trust: [1.0; 4],
            }
        };
        let mut kf = LegOdometry::new(p0, &sense(p0, &feet, &mut noise), OdometryNoise::default());
        let steps = (seconds / dt).round() as usize;
        let mut p = p0;
        for _ in 0..steps {
            p += dt * v;
            for &leg in slipping {
                feet[leg].x += dt * 0.3;
            }
            kf.step(dt, &sense(p, &feet, &mut noise));
        }
        (kf, p)
    }

    #[test]
    fn standing_still_the_estimate_stays_put() {
        let (kf, p) = run(Vector3::zeros(), 5.0, &[]);
        assert!((kf.position() - p).norm() < 0.005, "{:?}", kf.position());
        assert!(kf.velocity().norm() < 0.01, "{:?}", kf.velocity());
        assert_eq!(kf.rejected, [0; 4]);
    }

    #[test]
    fn at_constant_velocity_the_velocity_and_the_distance_are_tracked() {
        let v = Vector3::new(0.3, -0.1, 0.0);
        let (kf, p) = run(v, 5.0, &[]);
        assert!((kf.velocity() - v).norm() < 0.01, "{:?}", kf.velocity());
        // Walked 1.58 m: under 1 % drift.
        assert!(
            (kf.position() - p).norm() < 0.016,
            "{:?} vs {p:?}",
            kf.position()
        );
    }

    #[test]
    fn one_slipping_foot_does_not_drag_the_estimate() {
        let v = Vector3::new(0.2, 0.0, 0.0);
        let (kf, _) = run(v, 3.0, &[1]);
        assert!((kf.velocity() - v).norm() < 0.03, "{:?}", kf.velocity());
        assert!(kf.rejected[1] > 1000, "{:?}", kf.rejected);
        assert!(
            kf.rejected[0] + kf.rejected[2] + kf.rejected[3] < 30,
            "{:?}",
            kf.rejected
        );
    }
}
