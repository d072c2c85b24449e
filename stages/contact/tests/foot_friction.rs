//! Smooth Coulomb friction (Eq. 3.2): high-speed value, rest, and the documented bound of the
//! error of the regularised norm against the exact law.

use gaitlab_contact::friction::{friction_force, FrictionParams};
use gaitlab_dual::FDual;

#[test]
fn foot_friction_at_high_speed_is_mu_n_opposite_to_motion() {
    let p = FrictionParams::default();
    let [tx, tz] = friction_force(0.9, 400.0, -0.6, 0.8, &p);
    // |v| = 1 m/s = 20 v_l: tanh(20) = 1 − 8e-18; the regularised norm errs by ε²/2 = 5e-9
    // relative, within the documented bound
    let tol = p.max_relative_error() * 0.9 * 400.0;
    assert!((tx - 0.9 * 400.0 * 0.6).abs() < tol, "T_x = {tx}");
    assert!((tz + 0.9 * 400.0 * 0.8).abs() < tol, "T_z = {tz}");
    // at v = v_l along x: µ N tanh(1)
    let [tx, tz] = friction_force(0.5, 100.0, 0.05, 0.0, &p);
    assert!(
        (tx + 50.0 * 1f64.tanh()).abs() < p.max_relative_error() * 50.0,
        "T_x = {tx}"
    );
    assert_eq!(tz, 0.0);
}

#[test]
fn foot_friction_is_zero_with_finite_slope_at_rest() {
    let p = FrictionParams::default();
    let vx = FDual::<2>::variable(0.0, 0);
    let vz = FDual::<2>::variable(0.0, 1);
    let [tx, tz] = friction_force(FDual::from_re(0.8), FDual::from_re(200.0), vx, vz, &p);
    assert_eq!((tx.re, tz.re), (0.0, 0.0));
    let slope = -0.8 * 200.0 / 0.05;
    assert!((tx.eps[0] - slope).abs() < 1e-4 * slope.abs(), "{:?}", tx.eps);
    assert!((tz.eps[1] - slope).abs() < 1e-4 * slope.abs(), "{:?}", tz.eps);
    assert_eq!((tx.eps[1], tz.eps[0]), (0.0, 0.0));
}

#[test]
fn foot_friction_regularisation_error_is_within_documented_bound() {
    let p = FrictionParams::default();
    let (mu, n) = (1.0, 1.0);
    let bound = p.max_relative_error();
    assert!(bound < 1e-6, "bound {bound}");
    let mut worst = 0.0f64;
    for i in 0..=4000 {
        let v = 10f64.powf(-8.0 + 9.0 * i as f64 / 4000.0); // 1e-8 … 10 m/s
        let [tx, _] = friction_force(mu, n, v, 0.0, &p);
        let exact = -mu * n * (v / p.latching_velocity_m_per_s).tanh();
        worst = worst.max((tx - exact).abs());
    }
    assert!(worst <= bound, "worst {worst} > bound {bound}");
    // the bound is tight (not vacuous): the worst case is more than half of it
    assert!(worst > 0.5 * bound, "worst {worst}, bound {bound}");
}
