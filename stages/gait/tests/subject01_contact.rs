//! Contact calibration on real data (issue 15, acceptance line "Real data"): OpenSim's
//! subject01 walk1 (Gait2354 model and OpenSim's own IK, plate wrenches via ExternalLoads),
//! the `foot16_6groups` layout on its calcn / toes bodies.
//!
//! What makes it solvable (RESULTS.md, "Contact calibration on real data"):
//! * subject01 walks on a treadmill: the stance feet move at about −1.13 m/s in x, so the
//!   ground of the contact model moves with the belt ([`stance_ground_velocity`]);
//! * the layout's sole (y = −0.02 of calcn / toes, designed for the built-in model) sits
//!   16–48 mm above the floor in the Gait2354 IK poses: the resting length y0 is free per
//!   group, started at the one value that matches the measured loads
//!   ([`resting_length_for_load`]);
//! * a soft start (K = 1e4 N/m), a consistency band widened to ε + 36 N where a foot carries
//!   less than 5 % of body weight, moments tracked from K+c on, smoother friction (latching
//!   0.2 m/s) and force onset (5e-4 m), 20 intervals.
use gaitlab_contact::layout::ParamRange;
use gaitlab_gait::calibrate::*;
use gaitlab_gait::*;
use std::path::PathBuf;

fn data() -> Option<PathBuf> {
    let d = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data");
    let ok = d
        .join("opensim-reference/gait2354_subject01/subject01_simbody.osim")
        .exists()
        && d.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_grf.xml")
            .exists();
    if ok {
        return Some(d);
    }
    if std::env::var("CI").is_ok() {
        panic!("shared data not found at {} (required when CI is set)", d.display());
    }
    eprintln!("notice: shared data not found at {}; skipping", d.display());
    None
}

/// Right heel strike to the end of OpenSim's IK record (both feet load in this window).
const T0: f64 = 0.6183;
const T1: f64 = 1.6;
const INTERVALS: usize = 20;
/// 5 % of subject01's body weight (72.6 kg).
const CONSISTENCY_LOAD_N: f64 = 36.0;
const START_STIFFNESS_N_PER_M: f64 = 1e4;
const Y0_RANGE_M: (f64, f64) = (-0.08, 0.03);
/// Smoother than the defaults (0.05 m/s, 1e-5 m): with those the K+c step does not converge.
const LATCHING_VELOCITY_M_PER_S: f64 = 0.2;
const ONSET_WIDTH_M: f64 = 5e-4;
/// Re-solves of the last step (force tolerance, N; moments scaled alike, N m).
const RETIGHTEN_N: [f64; 3] = [20.0, 10.0, 5.0];

/// The calibration problem: model, reference, contact setup (belt, y0 bounds and start) and
/// the first `steps` steps of the thesis' schedule at 30 N / 30 N m re-solved at
/// [`RETIGHTEN_N`] (y0 free in every step).
fn problem(d: &PathBuf, steps: usize) -> (gaitlab_body::Model, TrackingReference, ContactSetup, CalibrationConfig) {
    let (model, _) = gaitlab_opensim::load_model(
        &d.join("opensim-reference/gait2354_subject01/subject01_simbody.osim")
            .display()
            .to_string(),
    )
    .unwrap();
    let r = load_opensim_reference(
        &model,
        &d.join("opensim-reference/gait2354_subject01/subject01_walk1_ik.mot"),
        Some(&d.join("opensim-models/Pipelines/Gait2354_Simbody/subject01_walk1_grf.xml")),
        None,
        T0,
        T1,
        &LoadOptions::default(),
    )
    .unwrap();
    let mut setup = ContactSetup::builtin("foot16_6groups").unwrap();
    setup.foot_model.friction.latching_velocity_m_per_s = LATCHING_VELOCITY_M_PER_S;
    setup.foot_model.smoothing.onset_width_m = ONSET_WIDTH_M;
    for g in &mut setup.layout.groups {
        g.stiffness_n_per_m.initial = START_STIFFNESS_N_PER_M;
    }
    setup.foot_model.ground_velocity_m_per_s = stance_ground_velocity(&model, &r, &setup, 200.0).unwrap();
    let y0 = resting_length_for_load(&model, &r, &setup, &setup.initial_group_params(), 200.0, Y0_RANGE_M).unwrap();
    for g in &mut setup.layout.groups {
        g.resting_length_m = ParamRange {
            initial: y0,
            lower: Y0_RANGE_M.0,
            upper: Y0_RANGE_M.1,
        };
    }
    let mut schedule = thesis_schedule(30.0, Some(30.0), &RETIGHTEN_N);
    schedule.truncate(steps);
    for (i, s) in schedule.iter_mut().enumerate() {
        s.free.push(ParamKind::RestingLength);
        // moments tracked from step 2 on (forces only: the GRF controls' moments follow the
        // contact model and end 12 N m RMS off the plates)
        if i > 0 {
            s.tracked = GrfTracked::All;
        }
    }
    let cfg = CalibrationConfig {
        track: TrackConfig {
            intervals: INTERVALS,
            reduction: Reduction::Fraction(1.0),
            max_iter: 500,
            ..TrackConfig::default()
        },
        steps: schedule,
        start: None,
        consistency_load_n: CONSISTENCY_LOAD_N,
    };
    (model, r, setup, cfg)
}

/// The pre-solve figures the setup rests on, measured from the data alone (fast): the belt
/// moves at about −1.1 m/s (a treadmill walk, the feet move that fast in stance), and the
/// layout's sole is 1.5–5 cm above the floor in every stance sample (no unit below y = 0),
/// which a free y0 must absorb.
#[test]
fn subject01_treadmill_and_sole_offset() {
    let Some(d) = data() else { return };
    let (model, r, setup, _) = problem(&d, 1);
    let v = setup.foot_model.ground_velocity_m_per_s;
    assert!(v[0] < -1.0 && v[0] > -1.3 && v[2].abs() < 0.05, "belt {v:?}");
    let bare = ContactSetup::builtin("foot16_6groups").unwrap();
    for f in stance_diagnostics(&model, &r, &bare, &bare.initial_group_params()).unwrap() {
        assert_eq!(f.samples_without_contact, f.stance_samples, "{f:?}");
        assert!(f.lowest_unit_height_m[0] > 0.01, "{f:?}");
    }
    let y0 = setup.layout.groups[0].resting_length_m.initial;
    assert!(y0 < -0.015 && y0 > -0.05, "start y0 {y0}");
}

/// The whole schedule converges on real data, the consistency constraint holds at the
/// solution, and the contact model agrees with the plates within issue 15's goal (force RMSE
/// ≤ 10 N, moment RMSE ≤ 6 N m; the thesis reached 11.1–16.8 N and 6.6–9.9 N m on its
/// HAT/Full data). About 5 min on 2 shared cores:
/// `cargo test --release -p gaitlab-gait --test subject01_contact -- --ignored --nocapture`.
#[test]
#[ignore = "about 5 min; run with --ignored"]
fn subject01_contact_calibration_converges() {
    let Some(d) = data() else { return };
    let (model, r, setup, cfg) = problem(&d, usize::MAX);
    let res = calibrate(&model, &r, &setup, &cfg).unwrap_or_else(|e| panic!("{e}"));
    for s in &res.steps {
        eprintln!(
            "{}: {} it, {:.1} s, q RMSE {:.2} deg / {:.2} cm, GRF controls {:.1} N / {:.1} N m, contact model {:.1} N / {:.1} N m",
            s.name,
            s.iterations,
            s.total_s,
            s.rmse_deg_mean,
            s.rmse_cm_mean,
            s.rmse_grf_n_mean,
            s.rmse_grm_nm_mean,
            s.cm_rmse_grf_n_mean,
            s.cm_rmse_grm_nm_mean
        );
        assert!(s.converged, "{}: {}", s.name, s.status);
    }
    for p in &res.params {
        eprintln!(
            "{} = {:.4e}{}",
            p.name,
            p.value,
            if p.at_bound { " (at a bound)" } else { "" }
        );
        // within the bounds up to the solver's bound relaxation (c_g6 ended at −4.5e-8 of 0 … 10)
        let slack = 1e-6 * (p.upper - p.lower);
        assert!(p.lower - slack <= p.value && p.value <= p.upper + slack, "{p:?}");
    }
    assert_eq!(res.steps.len(), 6);
    let last = res.steps.last().unwrap();
    // the consistency constraint holds at the solution: the contact model re-evaluated at the
    // solution's q, q̇ and parameters vs the GRF controls, within ε where the foot carries
    // 36 N or more, within ε + 36 N (N m) at the lighter stance nodes (both zero in swing)
    let tol = RETIGHTEN_N[RETIGHTEN_N.len() - 1];
    let mut constrained = 0;
    for (f, series) in last.cm_grf.iter().enumerate() {
        for (n, cm) in series.iter().enumerate() {
            let band = if res.solution.grf_exp[f][n][1] < CONSISTENCY_LOAD_N {
                tol + CONSISTENCY_LOAD_N
            } else {
                constrained += 1;
                tol
            };
            for c in 0..6 {
                let e = (cm[c] - res.solution.grf[f][n][c]).abs();
                assert!(
                    e <= band * (1.0 + 1e-4),
                    "foot {f} node {n} component {c}: {e} > {band}"
                );
            }
        }
    }
    assert!(constrained >= 20, "{constrained} constrained nodes");
    // issue 15's goal (the thesis: 11.1–16.8 N, 6.6–9.9 N m)
    assert!(
        last.cm_rmse_grf_n_mean <= 10.0 && last.cm_rmse_grm_nm_mean <= 6.0,
        "contact model vs plates {:.2} N, {:.2} N m",
        last.cm_rmse_grf_n_mean,
        last.cm_rmse_grm_nm_mean
    );
    // the coordinates stay near OpenSim's IK
    assert!(last.rmse_deg_mean < 1.0 && last.rmse_cm_mean < 1.0, "{last:?}");
}
