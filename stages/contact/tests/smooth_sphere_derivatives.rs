//! Exact derivatives of `smooth_sphere_half_space` with `gaitlab_dual::FDual` against central
//! finite differences, on states of the OpenSim reference and at zero indentation and zero
//! slip (where `constant_contact_force` keeps everything finite and smooth).

use gaitlab_contact::smooth_sphere::*;
use gaitlab_dual::{FDual, Scalar};
use nalgebra::{Matrix3, Vector3};

/// Inputs: sphere-body origin (3), rotation angle about ground z applied on top of `R0` (1),
/// angular velocity (3), origin velocity (3).
const N: usize = 10;

fn params() -> SmoothSphereParams {
    // 2D_gait.osim's values.
    SmoothSphereParams {
        stiffness_n_per_m2: 3_067_776.0,
        dissipation_s_per_m: 2.0,
        static_friction: 0.8,
        dynamic_friction: 0.8,
        viscous_friction_s_per_m: 0.5,
        transition_velocity_mps: 0.2,
        ..Default::default()
    }
}

fn geometry() -> SmoothSphereGeometry {
    SmoothSphereGeometry {
        sphere_radius_m: 0.035,
        sphere_location_in_body_m: Vector3::new(0.0313, 0.0104, 0.002),
        half_space_rotation_in_body: rotation_from_orientation_rad(&Vector3::new(
            0.0,
            0.0,
            -std::f64::consts::FRAC_PI_2,
        )),
        half_space_location_in_body_m: Vector3::zeros(),
    }
}

/// The 12 outputs (sphere force, torque, half-space force, torque) at inputs `x`.
fn eval<T: Scalar>(x: &[T; N], r0: &Matrix3<f64>) -> [T; 12] {
    let (s, c) = (x[3].sin(), x[3].cos());
    let rz = Matrix3::new(c, -s, T::zero(), s, c, T::zero(), T::zero(), T::zero(), T::one());
    let body = BodyMotion {
        rotation: rz * r0.map(T::cst),
        origin_m: Vector3::new(x[0], x[1], x[2]),
        angular_velocity_rad_per_s: Vector3::new(x[4], x[5], x[6]),
        origin_velocity_mps: Vector3::new(x[7], x[8], x[9]),
    };
    let out = smooth_sphere_half_space(&params(), &geometry(), &body, &BodyMotion::ground());
    let mut y = [T::zero(); 12];
    for (k, v) in [
        out.sphere.force_n,
        out.sphere.torque_nm,
        out.half_space.force_n,
        out.half_space.torque_nm,
    ]
    .iter()
    .enumerate()
    {
        for i in 0..3 {
            y[3 * k + i] = v[i];
        }
    }
    y
}

fn dual_jacobian(x: &[f64; N], r0: &Matrix3<f64>) -> ([f64; 12], [[f64; N]; 12]) {
    let xd: [FDual<N>; N] = std::array::from_fn(|k| FDual::variable(x[k], k));
    let y = eval(&xd, r0);
    (y.map(|v| v.re), y.map(|v| v.eps))
}

fn fd_jacobian(x: &[f64; N], r0: &Matrix3<f64>, h: f64) -> [[f64; N]; 12] {
    let mut j = [[0.0; N]; 12];
    for k in 0..N {
        let (mut xp, mut xm) = (*x, *x);
        xp[k] += h;
        xm[k] -= h;
        let (yp, ym) = (eval(&xp, r0), eval(&xm, r0));
        for i in 0..12 {
            j[i][k] = (yp[i] - ym[i]) / (2.0 * h);
        }
    }
    j
}

/// Dual derivatives are finite and equal central differences (h = 1e-7) to `rtol · max(max_ij |J_ij|, 1)`.
fn check(x: &[f64; N], r0: &Matrix3<f64>, rtol: f64) -> [f64; 12] {
    let (y, jd) = dual_jacobian(x, r0);
    let y64 = eval(x, r0);
    let jf = fd_jacobian(x, r0, 1e-7);
    let scale = jd.iter().flatten().fold(1.0f64, |m, v| m.max(v.abs()));
    let mut worst = 0.0f64;
    for i in 0..12 {
        assert!(
            y[i].is_finite() && y[i] == y64[i],
            "value {i}: {} vs f64 {}",
            y[i],
            y64[i]
        );
        for k in 0..N {
            assert!(jd[i][k].is_finite(), "d y{i} / d x{k} not finite");
            let e = (jd[i][k] - jf[i][k]).abs() / scale;
            worst = worst.max(e);
            assert!(
                e <= rtol,
                "d y{i}/d x{k}: dual {} vs fd {} (rel {e:e})",
                jd[i][k],
                jf[i][k]
            );
        }
    }
    eprintln!("worst dual-vs-fd error {worst:e} (scale {scale:e})");
    y
}

/// Sphere-body origin that puts the sphere centre at `centre_m` with rotation `r0`.
fn origin_for(centre_m: Vector3<f64>, r0: &Matrix3<f64>) -> Vector3<f64> {
    centre_m - r0 * geometry().sphere_location_in_body_m
}

fn inputs(origin: Vector3<f64>, w: [f64; 3], v: [f64; 3]) -> [f64; N] {
    [origin.x, origin.y, origin.z, 0.0, w[0], w[1], w[2], v[0], v[1], v[2]]
}

#[test]
fn dual_derivatives_equal_central_differences_in_contact() {
    let r0 = rotation_from_orientation_rad(&Vector3::new(0.1, -0.2, 0.3));
    let cases = [
        (0.005, [0.5, -1.0, 2.0], [0.3, -0.1, 0.2]),    // sliding faster than v_trans
        (0.012, [0.1, 0.2, -0.3], [0.02, 0.01, -0.03]), // slow slip (static regime)
        (0.002, [-2.0, 1.0, 0.5], [-0.1, -0.3, 0.05]),  // leaving, Hunt-Crossley smoothing active
        (-0.003, [0.0, 0.0, 1.0], [0.1, 0.0, 0.0]),     // just above the floor
    ];
    for (depth_m, w, v) in cases {
        let centre = Vector3::new(0.2, 0.035 - depth_m, -0.1);
        let x = inputs(origin_for(centre, &r0), w, v);
        let y = check(&x, &r0, 1e-7);
        if depth_m > 0.0 {
            assert!(-y[1] > 1.0 || y[1] > 1.0, "normal force is tiny: {}", y[1]);
        }
    }
}

#[test]
fn finite_with_finite_derivatives_at_zero_indentation_and_zero_slip() {
    let r0 = Matrix3::identity();
    // Sphere exactly touching the floor (y = 0), body at rest: δ = 0, v = 0.
    let centre = Vector3::new(0.3, 0.035, 0.0);
    let x = inputs(origin_for(centre, &r0), [0.0; 3], [0.0; 3]);
    let out = smooth_sphere_half_space(
        &params(),
        &geometry(),
        &BodyMotion {
            origin_m: Vector3::new(x[0], x[1], x[2]),
            ..BodyMotion::ground()
        },
        &BodyMotion::ground(),
    );
    assert!(out.indentation_m.abs() < 1e-15, "δ = {}", out.indentation_m);
    let y = check(&x, &r0, 1e-7);
    // At δ = 0 the Hertz force is (4/3) k √(r k) cf^(3/4) · ½ and it points up on the sphere.
    let k = 0.5 * 3_067_776.0f64.powf(2.0 / 3.0);
    let f0 = (4.0 / 3.0) * k * (0.035 * k).sqrt() * 1e-5f64.powf(0.75) * 0.5;
    let fhc = f0 * (0.5 + 0.5 * (50.0f64 * (2.0 / 6.0)).tanh());
    assert!(
        (y[1] - fhc).abs() <= 1e-12 * fhc,
        "sphere normal force {} vs {fhc}",
        y[1]
    );
    assert!(
        y[0].abs() < 1e-12 && y[2].abs() < 1e-12,
        "no friction without slip: {y:?}"
    );
}
