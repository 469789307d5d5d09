//! Rotations and frames shared by every module of the agent (one copy).

use nalgebra::{Matrix3, Quaternion, UnitQuaternion, Vector3};

/// Standard gravity.
pub const GRAVITY_M_S2: f64 = 9.81;

/// Rotation trunk → world from a (w, x, y, z) quaternion (normalized here).
pub fn rotation_from_wxyz(q: [f64; 4]) -> Matrix3<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3]))
        .to_rotation_matrix()
        .into_inner()
}

/// Roll, pitch, yaw (ZYX) of a (w, x, y, z) quaternion.
pub fn rpy_from_wxyz(q: [f64; 4]) -> Vector3<f64> {
    let (r, p, y) =
        UnitQuaternion::from_quaternion(Quaternion::new(q[0], q[1], q[2], q[3])).euler_angles();
    Vector3::new(r, p, y)
}

/// Rotation about x.
pub fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

/// Rotation about y.
pub fn rot_y(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, 0.0, s, 0.0, 1.0, 0.0, -s, 0.0, c)
}

/// Rotation about z.
pub fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quaternion_and_euler_agree() {
        let (r, p, y) = (0.1, -0.2, 2.5);
        let m = rot_z(y) * rot_y(p) * rot_x(r);
        let q =
            UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(m));
        let wxyz = [q.w, q.i, q.j, q.k];
        assert!((rotation_from_wxyz(wxyz) - m).norm() < 1e-12);
        assert!((rpy_from_wxyz(wxyz) - Vector3::new(r, p, y)).norm() < 1e-12);
    }
}
