//! Exact derivatives (FDual) of the foot unit force equal central finite differences, with
//! respect to position, velocity and all four parameters, at a generic state, at exactly zero
//! penetration (δ = y0), at zero sliding speed and in swing; all finite.

use gaitlab_contact::friction::FrictionParams;
use gaitlab_contact::spring_damper::{unit_force, UnitParams, UnitSmoothing};
use gaitlab_dual::{FDual, Scalar};
use nalgebra::Vector3;

/// Inputs: position (3, m), velocity (3, m/s), K, c, µ, y0.
const N_IN: usize = 10;
/// Central-difference steps per input (position-like inputs well below the 1e-5 m onset width,
/// velocities well below the 1e-4 m/s friction regularisation).
const STEP: [f64; N_IN] = [1e-8, 1e-8, 1e-8, 1e-8, 1e-8, 1e-8, 1e-2, 1e-6, 1e-6, 1e-8];

fn force<T: Scalar>(x: &[T]) -> Vector3<T> {
    let p = UnitParams {
        stiffness_n_per_m: x[6],
        damping_s_per_m: x[7],
        friction_coefficient: x[8],
        resting_length_m: x[9],
    };
    let pos = Vector3::new(x[0], x[1], x[2]);
    let vel = Vector3::new(x[3], x[4], x[5]);
    unit_force(&pos, &vel, &p, &UnitSmoothing::default(), &FrictionParams::default())
}

/// Compare the dual Jacobian with central differences at `x0`; returns the largest |dF| seen.
fn check(x0: [f64; N_IN], label: &str) -> f64 {
    let xd: Vec<FDual<N_IN>> = (0..N_IN).map(|k| FDual::variable(x0[k], k)).collect();
    let fd = force(&xd);
    let f0 = force(&x0);
    let mut largest = 0.0f64;
    for k in 0..N_IN {
        let (mut xp, mut xm) = (x0, x0);
        xp[k] += STEP[k];
        xm[k] -= STEP[k];
        let num = (force(&xp) - force(&xm)) / (2.0 * STEP[k]);
        for r in 0..3 {
            let ad = fd[r].eps[k];
            assert!(
                ad.is_finite() && fd[r].re.is_finite(),
                "{label}: non-finite d F{r}/dx{k}"
            );
            assert_eq!(fd[r].re, f0[r], "{label}: dual value differs from f64");
            let tol = 1e-5 * ad.abs() + 1e3 * f64::EPSILON * f0.norm().max(1.0) / STEP[k];
            assert!(
                (ad - num[r]).abs() <= tol,
                "{label}: dF{r}/dx{k} dual {ad} vs central difference {} (tol {tol})",
                num[r]
            );
            largest = largest.max(ad.abs());
        }
    }
    largest
}

#[test]
fn foot_unit_derivatives_match_central_differences_generic_state() {
    // 3 mm deep, compressing at 0.2 m/s, sliding at (0.03, -0.02) m/s
    let x0 = [0.12, -0.003, 0.04, 0.03, -0.2, -0.02, 5e4, 1.5, 0.8, 0.0005];
    let largest = check(x0, "generic");
    // dN/dδ ≈ K (1 + c δ̇) = 5e4 · 1.3: the check is not vacuous
    assert!(largest > 6e4, "largest derivative {largest}");
}

#[test]
fn foot_unit_derivatives_match_at_exactly_zero_penetration() {
    // δ = −p_y = 0.0005 = y0 exactly
    let x0 = [0.0, -0.0005, 0.0, 0.1, -0.3, 0.05, 1e5, 1.0, 0.9, 0.0005];
    let largest = check(x0, "zero penetration");
    // logistic slope 1/2 at the onset: dN/dδ = K/2 · (1 + c δ̇)
    assert!(largest > 0.5 * 1e5, "largest derivative {largest}");
}

#[test]
fn foot_unit_derivatives_match_at_zero_sliding_speed() {
    let x0 = [0.05, -0.002, -0.01, 0.0, 0.0, 0.0, 1e5, 1.0, 0.8, 0.0];
    check(x0, "zero sliding");
    // at rest the friction slope is −µ N / v_l (N = 200 N): d T_x / d v_x = −0.8 · 200 / 0.05
    let xd: Vec<FDual<N_IN>> = (0..N_IN).map(|k| FDual::variable(x0[k], k)).collect();
    let f = force(&xd);
    assert!((f[0].eps[3] + 0.8 * 200.0 / 0.05).abs() < 1e-2, "{}", f[0].eps[3]);
    assert_eq!(f[0].re, 0.0);
    assert_eq!(f[2].re, 0.0);
}

#[test]
fn foot_unit_derivatives_are_zero_and_finite_in_swing() {
    let x0 = [0.05, 0.05, -0.01, 1.2, 0.5, 0.3, 1e6, 1.0, 0.8, 0.0];
    let xd: Vec<FDual<N_IN>> = (0..N_IN).map(|k| FDual::variable(x0[k], k)).collect();
    let f = force(&xd);
    for r in 0..3 {
        assert_eq!(f[r].re, 0.0);
        assert!(f[r].eps.iter().all(|d| *d == 0.0), "{:?}", f[r].eps);
    }
}
