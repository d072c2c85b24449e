//! Small 3-D helpers generic over the scalar type.

use crate::scalar::Scalar;
use nalgebra::{Matrix3, Vector3};

/// Rotation matrix of angle `a` about unit axis `u` (Rodrigues; same as `SimTK::Rotation(a, u)`).
#[inline]
pub fn axis_angle<T: Scalar>(u: &Vector3<f64>, a: T) -> Matrix3<T> {
    let (s, c) = (a.sin(), a.cos());
    let t = T::one() - c;
    let (x, y, z) = (T::cst(u.x), T::cst(u.y), T::cst(u.z));
    Matrix3::new(
        t * x * x + c,
        t * x * y - s * z,
        t * x * z + s * y,
        t * x * y + s * z,
        t * y * y + c,
        t * y * z - s * x,
        t * x * z - s * y,
        t * y * z + s * x,
        t * z * z + c,
    )
}

/// Body-fixed X-Y-Z Euler rotation `Rx(a) Ry(b) Rz(c)` (OpenSim frame `orientation`).
pub fn euler_xyz(e: &Vector3<f64>) -> Matrix3<f64> {
    axis_angle(&Vector3::x(), e.x) * axis_angle(&Vector3::y(), e.y) * axis_angle(&Vector3::z(), e.z)
}

/// Inverse of [`euler_xyz`]: angles (a, b, c) with `R = Rx(a) Ry(b) Rz(c)`.
pub fn euler_xyz_from_matrix(r: &Matrix3<f64>) -> Vector3<f64> {
    // R = Rx Ry Rz: r02 = sin b, r12 = -sin a cos b, r22 = cos a cos b,
    // r01 = -cos b sin c, r00 = cos b cos c.
    let b = r[(0, 2)].clamp(-1.0, 1.0).asin();
    if b.cos().abs() > 1e-12 {
        let a = (-r[(1, 2)]).atan2(r[(2, 2)]);
        let c = (-r[(0, 1)]).atan2(r[(0, 0)]);
        Vector3::new(a, b, c)
    } else {
        // gimbal lock: put everything in a
        let a = r[(2, 1)].atan2(r[(1, 1)]);
        Vector3::new(a, b, 0.0)
    }
}

/// Lift an f64 matrix.
#[inline]
pub fn lift_m<T: Scalar>(m: &Matrix3<f64>) -> Matrix3<T> {
    m.map(T::cst)
}

/// Lift an f64 vector.
#[inline]
pub fn lift_v<T: Scalar>(v: &Vector3<f64>) -> Vector3<T> {
    v.map(T::cst)
}

/// Inertia tensor from OpenSim's six numbers (Ixx Iyy Izz Ixy Ixz Iyz).
pub fn inertia_from6(i: &[f64; 6]) -> Matrix3<f64> {
    Matrix3::new(i[0], i[3], i[4], i[3], i[1], i[5], i[4], i[5], i[2])
}

/// OpenSim's six numbers (Ixx Iyy Izz Ixy Ixz Iyz) from a tensor.
pub fn inertia_to6(m: &Matrix3<f64>) -> [f64; 6] {
    [m[(0, 0)], m[(1, 1)], m[(2, 2)], m[(0, 1)], m[(0, 2)], m[(1, 2)]]
}

/// Parallel-axis shift of a COM inertia by offset `d` (mass `m`): `I + m (|d|^2 1 - d d^T)`.
pub fn parallel_axis(i_com: &Matrix3<f64>, m: f64, d: &Vector3<f64>) -> Matrix3<f64> {
    i_com + (Matrix3::identity() * d.norm_squared() - d * d.transpose()) * m
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn euler_round_trip() {
        let e = Vector3::new(0.3, -0.7, 1.1);
        let r = euler_xyz(&e);
        let e2 = euler_xyz_from_matrix(&r);
        assert!((e - e2).norm() < 1e-12);
        assert!((r.transpose() * r - Matrix3::identity()).norm() < 1e-14);
    }
}
