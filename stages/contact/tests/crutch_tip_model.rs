//! Crutch-tip Hunt–Crossley sphere (Eq. 3.6): hand-computed values, smoothing bounds, and
//! exact derivatives (FDual) against central finite differences with respect to the centre's
//! position and velocity and the four parameters, including δ ≤ 0 (no NaN from δ^{3/2}).

use gaitlab_contact::friction::FrictionParams;
use gaitlab_contact::hunt_crossley::{crutch_tip_force, normal_force, CrutchTipParams, TipSmoothing};
use gaitlab_dual::{FDual, Scalar};
use nalgebra::Vector3;

/// Inputs: centre (3, m), velocity (3, m/s), R_s, K_n, χ, µ.
const N_IN: usize = 10;
const STEP: [f64; N_IN] = [1e-8, 1e-8, 1e-8, 1e-8, 1e-8, 1e-8, 1e-8, 10.0, 5.0, 1e-6];

fn force<T: Scalar>(x: &[T]) -> Vector3<T> {
    let p = CrutchTipParams {
        radius_m: x[6],
        stiffness_n_per_m1p5: x[7],
        damping_n_s_per_m2p5: x[8],
        friction_coefficient: x[9],
    };
    let c = Vector3::new(x[0], x[1], x[2]);
    let v = Vector3::new(x[3], x[4], x[5]);
    crutch_tip_force(&c, &v, &p, &TipSmoothing::default(), &FrictionParams::default())
}

fn tip(k: f64, chi: f64) -> CrutchTipParams<f64> {
    CrutchTipParams {
        radius_m: 0.02,
        stiffness_n_per_m1p5: k,
        damping_n_s_per_m2p5: chi,
        friction_coefficient: 0.7,
    }
}

/// Dual Jacobian against central differences at `x0`; returns the largest |dF| seen.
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
fn crutch_tip_hunt_crossley_hand_computed() {
    let s = TipSmoothing::default();
    // δ = 1 mm: δ^{3/2} = 3.16228e-5; K_n δ^{3/2} = 316.228 N
    let n = normal_force(0.001, 0.0, &tip(1e7, 5e6), &s);
    assert!((n - 316.227766).abs() < 1e-5, "N = {n}");
    // compressing at 0.2 m/s: + χ δ^{3/2} δ̇ = 31.6228 N
    let n = normal_force(0.001, 0.2, &tip(1e7, 5e6), &s);
    assert!((n - 347.850543).abs() < 1e-5, "N = {n}");
    // full force: centre 19 mm above ground (R_s = 20 mm), sliding at 2 m/s in +z
    let f = crutch_tip_force(
        &Vector3::new(0.3, 0.019, 0.1),
        &Vector3::new(0.0, 0.0, 2.0),
        &tip(1e7, 5e6),
        &s,
        &FrictionParams::default(),
    );
    assert!((f.y - 316.227766).abs() < 1e-5);
    assert!((f.z + 0.7 * 316.227766).abs() < 1e-4, "T_z = {}", f.z);
    assert_eq!(f.x, 0.0);
}

#[test]
fn crutch_tip_onset_error_and_swing_residual_are_bounded() {
    let s = TipSmoothing::default();
    for k in [1e6, 1e7, 1e8] {
        let bound = s.max_onset_error_n(k);
        // at δ = 0: K_n (b ln 2)^{3/2}
        let at_onset = normal_force(0.0, 0.0, &tip(k, 0.3 * k), &s);
        let expected = k * (s.onset_width_m * std::f64::consts::LN_2).powf(1.5);
        assert!(
            (at_onset - expected).abs() < 1e-9 * expected,
            "K_n {k}: N(0) = {at_onset}"
        );
        let mut worst = 0.0f64;
        for i in -5000..=5000 {
            let d = i as f64 * 1e-8;
            let err = normal_force(d, 0.0, &tip(k, 0.3 * k), &s) - k * d.max(0.0).powf(1.5);
            assert!(err >= 0.0 && err <= bound * (1.0 + 1e-9), "K_n {k}, δ {d}: error {err}");
            worst = worst.max(err);
        }
        // the bound is reached (to the grid's resolution), near δ = 0.27 b
        assert!(worst > 0.999 * bound, "K_n {k}: worst {worst}, bound {bound}");
    }
    assert!((s.max_onset_error_n(1e7) - 0.1979).abs() < 1e-3);
    // 0.15 mm above ground, K_n = 1e8, damping factor 10: below 1e-6 N
    let n = normal_force(-0.00015, 9.0, &tip(1e8, 1e8), &s);
    assert!(n > 0.0 && n < 1e-6, "N = {n}");
    // 5 cm above: exactly 0
    assert_eq!(normal_force(-0.05, 1.0, &tip(1e8, 1e8), &s), 0.0);
    // lifting fast cannot pull
    let n = normal_force(0.002, -10.0, &tip(1e7, 5e6), &s);
    assert!((0.0..1e-300).contains(&n), "N = {n}");
}

#[test]
fn crutch_tip_derivatives_match_central_differences() {
    // 1.5 mm deep, compressing at 0.1 m/s, sliding at (0.04, 0.01) m/s
    let x0 = [0.3, 0.0185, 0.2, 0.04, -0.1, 0.01, 0.02, 1e7, 5e6, 0.7];
    let largest = check(x0, "generic");
    // dN/dδ = 1.5 K_n sqrt(δ) (1 + χ/K_n δ̇) ≈ 6.1e5 N/m
    assert!(largest > 5e5, "largest {largest}");
}

#[test]
fn crutch_tip_derivatives_finite_at_zero_and_negative_penetration() {
    // exactly touching: centre height = R_s
    let touching = [0.3, 0.02, 0.2, 0.1, -0.2, -0.05, 0.02, 1e7, 5e6, 0.7];
    check(touching, "zero penetration");
    // 0.1 mm above ground (q = b e^{-10}, tiny but positive)
    let above = [0.3, 0.0201, 0.2, 0.1, -0.2, -0.05, 0.02, 1e7, 5e6, 0.7];
    check(above, "just above");
    // zero sliding speed, 1 mm deep
    let resting = [0.3, 0.019, 0.2, 0.0, 0.0, 0.0, 0.02, 1e7, 5e6, 0.7];
    check(resting, "zero sliding");
    // far above (q underflows to 0): value and derivatives exactly 0, no NaN
    let x0 = [0.3, 0.2, 0.2, 0.5, 1.0, 0.0, 0.02, 1e7, 5e6, 0.7];
    let xd: Vec<FDual<N_IN>> = (0..N_IN).map(|k| FDual::variable(x0[k], k)).collect();
    let f = force(&xd);
    for r in 0..3 {
        assert_eq!(f[r].re, 0.0);
        assert!(f[r].eps.iter().all(|d| *d == 0.0), "{:?}", f[r].eps);
    }
}
