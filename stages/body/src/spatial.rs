//! Small 3-D helpers generic over the scalar type.

use crate::scalar::Scalar;
use nalgebra::{Matrix3, Vector3};

/// Rotation matrix of angle `a` about unit axis `u` (Rodrigues; same as `SimTK::Rotation(a, u)`).
#[inline]
pub fn axis_angle<T: Scalar>(u: &Vector3<f64>, a: T) -> Matrix3<T> {
    let (s, c) = (a.sin(), a.cos());
    let t = T::one() - c;
    let (x, y, z) = (u.x, u.y, u.z);
    // products with the constant axis components are scalings, not full products
    let (txy, txz, tyz) = (
        t.mul_cst(x).mul_cst(y),
        t.mul_cst(x).mul_cst(z),
        t.mul_cst(y).mul_cst(z),
    );
    let (sx, sy, sz) = (s.mul_cst(x), s.mul_cst(y), s.mul_cst(z));
    Matrix3::new(
        t.mul_cst(x).mul_cst(x) + c,
        txy - sz,
        txz + sy,
        txy + sz,
        t.mul_cst(y).mul_cst(y) + c,
        tyz - sx,
        txz - sy,
        tyz + sx,
        t.mul_cst(z).mul_cst(z) + c,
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

// ---------------------------------------------------------------------------------------------
// Explicit 3-D products for the hot paths.
//
// nalgebra's generic products go through gemv-style kernels (`alpha·a·x + beta·y` with
// `alpha = beta = 1`), i.e. three scalar multiplications per term for a dual scalar where one
// is needed. These spell the products out component-wise, in the same summation order as
// nalgebra (`m[r,0] x + m[r,1] y + m[r,2] z`). Products with `f64` model constants use
// [`Scalar::mul_cst`] (a scaling, not a dual product) and skip identity / zero constants.
// ---------------------------------------------------------------------------------------------

/// `a × b`.
#[inline(always)]
pub fn cross<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> Vector3<T> {
    Vector3::new(a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x)
}

/// `a · b`.
#[inline(always)]
pub fn dot<T: Scalar>(a: &Vector3<T>, b: &Vector3<T>) -> T {
    a.x * b.x + a.y * b.y + a.z * b.z
}

/// `v s`.
#[inline(always)]
pub fn scale<T: Scalar>(v: &Vector3<T>, s: T) -> Vector3<T> {
    Vector3::new(v.x * s, v.y * s, v.z * s)
}

/// `v c` for an `f64` constant `c`.
#[inline(always)]
pub fn scale_cst<T: Scalar>(v: &Vector3<T>, c: f64) -> Vector3<T> {
    Vector3::new(v.x.mul_cst(c), v.y.mul_cst(c), v.z.mul_cst(c))
}

/// `m v`.
#[inline(always)]
pub fn mat_vec<T: Scalar>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        m.m11 * v.x + m.m12 * v.y + m.m13 * v.z,
        m.m21 * v.x + m.m22 * v.y + m.m23 * v.z,
        m.m31 * v.x + m.m32 * v.y + m.m33 * v.z,
    )
}

/// `mᵀ v`.
#[inline(always)]
pub fn mat_tr_vec<T: Scalar>(m: &Matrix3<T>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        m.m11 * v.x + m.m21 * v.y + m.m31 * v.z,
        m.m12 * v.x + m.m22 * v.y + m.m32 * v.z,
        m.m13 * v.x + m.m23 * v.y + m.m33 * v.z,
    )
}

/// `Some((k, ±1))` when `u = ±e_k` exactly (a coordinate axis, as most joint axes are).
#[inline(always)]
fn coordinate_axis(u: &Vector3<f64>) -> Option<(usize, f64)> {
    match (u.x, u.y, u.z) {
        (x, 0.0, 0.0) if x.abs() == 1.0 => Some((0, x)),
        (0.0, y, 0.0) if y.abs() == 1.0 => Some((1, y)),
        (0.0, 0.0, z) if z.abs() == 1.0 => Some((2, z)),
        _ => None,
    }
}

/// `m c` for a constant vector `c` (zeros when `c = 0`, a column of `m` when `c = ±e_k`).
#[inline(always)]
pub fn mat_cvec<T: Scalar>(m: &Matrix3<T>, c: &Vector3<f64>) -> Vector3<T> {
    if *c == Vector3::zeros() {
        return Vector3::zeros();
    }
    if let Some((k, sign)) = coordinate_axis(c) {
        let col = Vector3::new(m[(0, k)], m[(1, k)], m[(2, k)]);
        return if sign > 0.0 { col } else { -col };
    }
    Vector3::new(
        m.m11.mul_cst(c.x) + m.m12.mul_cst(c.y) + m.m13.mul_cst(c.z),
        m.m21.mul_cst(c.x) + m.m22.mul_cst(c.y) + m.m23.mul_cst(c.z),
        m.m31.mul_cst(c.x) + m.m32.mul_cst(c.y) + m.m33.mul_cst(c.z),
    )
}

/// `c v` for a constant matrix `c`.
#[inline(always)]
pub fn cmat_vec<T: Scalar>(c: &Matrix3<f64>, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(
        v.x.mul_cst(c.m11) + v.y.mul_cst(c.m12) + v.z.mul_cst(c.m13),
        v.x.mul_cst(c.m21) + v.y.mul_cst(c.m22) + v.z.mul_cst(c.m23),
        v.x.mul_cst(c.m31) + v.y.mul_cst(c.m32) + v.z.mul_cst(c.m33),
    )
}

/// `a b`.
#[inline(always)]
pub fn mat_mat<T: Scalar>(a: &Matrix3<T>, b: &Matrix3<T>) -> Matrix3<T> {
    let e = |r: usize, c: usize| a[(r, 0)] * b[(0, c)] + a[(r, 1)] * b[(1, c)] + a[(r, 2)] * b[(2, c)];
    Matrix3::from_fn(e)
}

/// `m ← m R(u, a)` with `R(u, a)` = [`axis_angle`]`(u, a)`. For a coordinate axis `u = ±e_k`
/// only the two columns of `m` perpendicular to `e_k` are mixed (12 products instead of 27).
#[inline(always)]
pub fn mul_axis_angle<T: Scalar>(m: &mut Matrix3<T>, u: &Vector3<f64>, a: T) {
    let Some((k, sign)) = coordinate_axis(u) else {
        *m = mat_mat(m, &axis_angle(u, a));
        return;
    };
    // R(e_k, a) e_i = c e_i + s e_j, R(e_k, a) e_j = c e_j - s e_i, (i, j, k) cyclic;
    // R(-e_k, a) = R(e_k, -a).
    let (s, c) = (a.sin().mul_cst(sign), a.cos());
    let (i, j) = ((k + 1) % 3, (k + 2) % 3);
    for row in 0..3 {
        let (mi, mj) = (m[(row, i)], m[(row, j)]);
        m[(row, i)] = mi * c + mj * s;
        m[(row, j)] = mj * c - mi * s;
    }
}

/// `a c` for a constant matrix `c` (`a` itself when `c` is the identity).
#[inline(always)]
pub fn mat_cmat<T: Scalar>(a: &Matrix3<T>, c: &Matrix3<f64>) -> Matrix3<T> {
    if *c == Matrix3::identity() {
        return *a;
    }
    let e =
        |r: usize, k: usize| a[(r, 0)].mul_cst(c[(0, k)]) + a[(r, 1)].mul_cst(c[(1, k)]) + a[(r, 2)].mul_cst(c[(2, k)]);
    Matrix3::from_fn(e)
}

/// `a cᵀ` for a constant matrix `c` (`a` itself when `c` is the identity).
#[inline(always)]
pub fn mat_cmat_tr<T: Scalar>(a: &Matrix3<T>, c: &Matrix3<f64>) -> Matrix3<T> {
    if *c == Matrix3::identity() {
        return *a;
    }
    let e =
        |r: usize, k: usize| a[(r, 0)].mul_cst(c[(k, 0)]) + a[(r, 1)].mul_cst(c[(k, 1)]) + a[(r, 2)].mul_cst(c[(k, 2)]);
    Matrix3::from_fn(e)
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

    /// The explicit products agree with nalgebra's.
    #[test]
    fn explicit_products() {
        let a = Matrix3::from_fn(|r, c| ((r * 3 + c) as f64 * 0.37).sin());
        let b = Matrix3::from_fn(|r, c| ((r * 5 + c) as f64 * 0.91 + 0.2).cos());
        let (u, v) = (Vector3::new(0.3, -1.2, 0.7), Vector3::new(-0.5, 0.4, 2.0));
        let close = |x: &Matrix3<f64>, y: &Matrix3<f64>| assert!((x - y).norm() < 1e-14, "{x} vs {y}");
        assert!((cross(&u, &v) - u.cross(&v)).norm() < 1e-15);
        assert!((dot(&u, &v) - u.dot(&v)).abs() < 1e-15);
        assert!((mat_vec(&a, &u) - a * u).norm() < 1e-15);
        assert!((mat_tr_vec(&a, &u) - a.transpose() * u).norm() < 1e-15);
        assert!((mat_cvec(&a, &u) - a * u).norm() < 1e-15);
        assert!((cmat_vec(&b, &u) - b * u).norm() < 1e-15);
        close(&mat_mat(&a, &b), &(a * b));
        close(&mat_cmat(&a, &b), &(a * b));
        close(&mat_cmat_tr(&a, &b), &(a * b.transpose()));
        for axis in [
            Vector3::x(),
            -Vector3::y(),
            Vector3::z(),
            -Vector3::x(),
            Vector3::new(0.6, 0.0, 0.8),
        ] {
            assert_eq!(mat_cvec(&a, &axis), a * axis);
            let mut m = a;
            mul_axis_angle(&mut m, &axis, 0.83);
            close(&m, &(a * axis_angle(&axis, 0.83)));
        }
    }
}
