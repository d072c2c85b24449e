//! Hand-computed values of the foot spring-damper unit (Eqs. 3.1, 3.3–3.5) and the documented
//! smoothing bounds: onset error, swing residual, no pulling.

use gaitlab_contact::friction::FrictionParams;
use gaitlab_contact::spring_damper::{
    foot_loads, normal_force, unit_force, unit_moment, Application, FootModel, Segment, UnitKinematics, UnitParams,
    UnitSmoothing,
};
use nalgebra::Vector3;

fn params(k: f64, c: f64, mu: f64, y0: f64) -> UnitParams<f64> {
    UnitParams {
        stiffness_n_per_m: k,
        damping_s_per_m: c,
        friction_coefficient: mu,
        resting_length_m: y0,
    }
}

#[test]
fn foot_static_unit_1mm_deep_with_k_1e5_gives_100_n() {
    let s = UnitSmoothing::default();
    let n = normal_force(0.001, 0.0, &params(1e5, 1.0, 0.8, 0.0), &s);
    assert!((n - 100.0).abs() < 1e-9, "N = {n}");
    // with a resting length of 0.5 mm the same depth compresses by 0.5 mm only
    let n = normal_force(0.001, 0.0, &params(1e5, 1.0, 0.8, 0.0005), &s);
    assert!((n - 50.0).abs() < 1e-9, "N = {n}");
    // nonlinear damping: compressing at 0.5 m/s with c = 2 s/m doubles it (1 + 2·0.5)
    let n = normal_force(0.001, 0.5, &params(1e5, 2.0, 0.8, 0.0), &s);
    assert!((n - 200.0).abs() < 1e-9, "N = {n}");
}

#[test]
fn foot_onset_error_is_within_k_b_ln2() {
    let s = UnitSmoothing::default();
    for k in [1e4, 1e5, 1e6] {
        let bound = s.max_onset_error_n(k);
        let p = params(k, 1.0, 0.8, 0.0);
        // at δ = y0 the error is the whole bound
        let at_onset = normal_force(0.0, 0.0, &p, &s);
        assert!(
            (at_onset - bound).abs() < 1e-12 * k,
            "K {k}: N(0) = {at_onset}, bound {bound}"
        );
        // everywhere in ±1 mm the error is at most the bound
        for i in -1000..=1000 {
            let d = i as f64 * 1e-6;
            let err = normal_force(d, 0.0, &p, &s) - k * d.max(0.0);
            assert!(
                err >= 0.0 && err <= bound * (1.0 + 1e-12),
                "K {k}, δ {d}: error {err} > {bound}"
            );
        }
    }
    assert!((s.max_onset_error_n(1e6) - 6.931).abs() < 1e-3);
}

#[test]
fn foot_swing_force_is_below_1e_minus_6_n() {
    let s = UnitSmoothing::default();
    let fr = FrictionParams::default();
    let p = params(1e6, 1.0, 1.0, 0.0);
    // 5 cm above the ground, moving fast: exactly no force
    let f = unit_force(
        &Vector3::new(0.1, 0.05, 0.0),
        &Vector3::new(2.0, -1.0, 0.5),
        &p,
        &s,
        &fr,
    );
    assert_eq!(f, Vector3::zeros());
    // 0.2 mm above, approaching at 9 m/s (damping factor 10): documented bound 1e-6 N
    let n = normal_force(-0.0002, 9.0, &p, &s);
    assert!(n > 0.0 && n < 1e-6, "N = {n}");
}

#[test]
fn foot_damping_cannot_pull() {
    let s = UnitSmoothing::default();
    let p = params(1e5, 1.0, 0.8, 0.0);
    // 5 mm deep, lifting at 10 m/s: 1 + c δ̇ = −9, the exact clamped force is 0
    let n = normal_force(0.005, -10.0, &p, &s);
    assert!((0.0..1e-300).contains(&n), "N = {n}");
    // where the factor crosses 0 the error is at most b_f ln 2 of the elastic force (500 N)
    let n = normal_force(0.005, -1.0, &p, &s);
    let bound = 500.0 * s.clamp_width * std::f64::consts::LN_2;
    assert!(n > 0.0 && n <= bound * (1.0 + 1e-12), "N = {n}, bound {bound}");
}

#[test]
fn foot_unit_friction_at_high_speed_is_mu_n_against_sliding() {
    let s = UnitSmoothing::default();
    let fr = FrictionParams::default();
    // 2 mm deep, K = 5e4: N = 100 N; sliding at (1.0, −0.5) m/s ≫ v_l
    let f = unit_force(
        &Vector3::new(0.1, -0.002, 0.02),
        &Vector3::new(1.0, 0.0, -0.5),
        &params(5e4, 1.0, 0.8, 0.0),
        &s,
        &fr,
    );
    let speed = 1.25f64.sqrt();
    assert!((f.y - 100.0).abs() < 1e-9);
    assert!((f.x - (-80.0 * 1.0 / speed)).abs() < 1e-6, "T_x = {}", f.x);
    assert!((f.z - (80.0 * 0.5 / speed)).abs() < 1e-6, "T_z = {}", f.z);
}

#[test]
fn foot_unit_moment_is_d_cross_f_hand_computed() {
    let d = Vector3::new(0.1, -0.02, 0.03);
    let f = Vector3::new(-10.0, 100.0, 5.0);
    // (dy Fz − dz Fy, dz Fx − dx Fz, dx Fy − dy Fx)
    let expected = Vector3::new(
        -0.02 * 5.0 - 0.03 * 100.0,
        0.03 * -10.0 - 0.1 * 5.0,
        0.1 * 100.0 - 0.02 * 10.0,
    );
    assert_eq!(expected, Vector3::new(-3.1, -0.8, 9.8));
    assert!((unit_moment(&d, &f) - expected).norm() < 1e-12);
}

/// A static heel unit (100 N) and a static forefoot unit (50 N) in front of it.
fn two_units() -> (Vec<UnitKinematics<f64>>, Vec<UnitParams<f64>>) {
    let unit = |segment, x: f64, depth: f64| UnitKinematics {
        segment,
        pos_m: Vector3::new(x, -depth, 0.01),
        vel_m_per_s: Vector3::zeros(),
    };
    let units = vec![unit(Segment::Hindfoot, 0.0, 0.002), unit(Segment::Forefoot, 0.2, 0.001)];
    (units, vec![params(5e4, 1.0, 0.8, 0.0); 2])
}

#[test]
fn foot_wrench_sums_units_about_the_hindfoot_reference() {
    let (units, p) = two_units();
    let hind_ref = Vector3::new(0.05, 0.02, 0.0);
    let fore_ref = Vector3::new(0.2, 0.0, 0.0);
    let loads = foot_loads(&units, &p, &hind_ref, &fore_ref, &FootModel::default());
    assert!((loads.hindfoot.force_n - Vector3::new(0.0, 150.0, 0.0)).norm() < 1e-9);
    assert_eq!(loads.forefoot.force_n, Vector3::zeros());
    // d1 = (−0.05, −0.022, 0.01), F1 = (0, 100, 0); d2 = (0.15, −0.021, 0.01), F2 = (0, 50, 0)
    // M = Σ (−dz Fy, 0, dx Fy) = (−1 − 0.5, 0, −5 + 7.5)
    let m = loads.hindfoot.moment_nm;
    assert!((m - Vector3::new(-1.5, 0.0, 2.5)).norm() < 1e-9, "M = {m}");
}

#[test]
fn foot_wrench_per_body_puts_forefoot_units_on_the_toes() {
    let (units, p) = two_units();
    let hind_ref = Vector3::new(0.05, 0.02, 0.0);
    let fore_ref = Vector3::new(0.2, 0.0, 0.0);
    let model = FootModel {
        application: Application::PerBody,
        ..FootModel::default()
    };
    let loads = foot_loads(&units, &p, &hind_ref, &fore_ref, &model);
    assert!((loads.hindfoot.force_n.y - 100.0).abs() < 1e-9);
    assert!((loads.forefoot.force_n.y - 50.0).abs() < 1e-9);
    // forefoot unit straight below its reference, offset 1 cm in z: M = (−0.01·50, 0, 0)
    assert!((loads.forefoot.moment_nm - Vector3::new(-0.5, 0.0, 0.0)).norm() < 1e-9);
    // the resultant about the hindfoot equals the thesis' single wrench
    let thesis = foot_loads(&units, &p, &hind_ref, &fore_ref, &FootModel::default());
    let total = loads.total_about_hindfoot();
    assert!((total.force_n - thesis.hindfoot.force_n).norm() < 1e-9);
    assert!((total.moment_nm - thesis.hindfoot.moment_nm).norm() < 1e-9);
    let load = total.external_load(7);
    assert_eq!((load.body, load.point), (7, hind_ref));
}

/// A treadmill belt (`ground_velocity_m_per_s`): units carried by the belt make no friction;
/// units standing still on a belt moving at 1 m/s forward are dragged forward at the full
/// sliding friction µN (tanh(1 / 0.05) = 1 to 1e-17), and the belt's own velocity makes no
/// penetration rate.
#[test]
fn friction_acts_on_the_velocity_relative_to_a_moving_ground() {
    let (mut units, p) = two_units();
    let (hind_ref, fore_ref) = (Vector3::zeros(), Vector3::new(0.2, 0.0, 0.0));
    let belt = FootModel {
        ground_velocity_m_per_s: [1.0, 0.0, 0.0],
        ..FootModel::default()
    };
    let still = foot_loads(&units, &p, &hind_ref, &fore_ref, &belt);
    // 100 N + 50 N normal, µ = 0.8: 120 N forward, less the friction regularisation (<1e-5 rel.)
    assert!((still.hindfoot.force_n.y - 150.0).abs() < 1e-9);
    assert!(
        (still.hindfoot.force_n.x - 120.0).abs() < 120.0 * 1e-5,
        "{}",
        still.hindfoot.force_n
    );
    assert!(still.hindfoot.force_n.z.abs() < 1e-9);
    for u in &mut units {
        u.vel_m_per_s = Vector3::new(1.0, 0.0, 0.0);
    }
    let carried = foot_loads(&units, &p, &hind_ref, &fore_ref, &belt);
    let over_ground = foot_loads(&units, &p, &hind_ref, &fore_ref, &FootModel::default());
    assert_eq!(carried.hindfoot.force_n, Vector3::new(0.0, 150.0, 0.0));
    assert!((over_ground.hindfoot.force_n.x + 120.0).abs() < 120.0 * 1e-5);
}
