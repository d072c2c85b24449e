//! Ground truth for the contact calibration (METHODS P4.2, issue 15): a reference whose plate
//! data come from the contact model itself with KNOWN parameters; the calibration, started
//! from parameters ×2 / ×0.5 away, must recover them.
//!
//! How the reference is made (all deterministic):
//! * motion: `gaitlab_synth::motion::solve_motion` (the synthetic normal walk of the built-in
//!   37-DOF model, stance feet pinned to the floor), right single support t = 0.15–0.45 s
//!   (left foot in swing; right heel off at 0.30 s), solved on the HAT variant
//!   (`builtin:fullbody?variant=hat`, 23 DOF) with 24 mesh intervals;
//! * adjusted so that the right foot penetrates, rocks and slides: pelvis_ty lowered so that
//!   the lowest unit is 3 mm deep on average with a ±2 mm, 5 Hz bob (penetration rates up to
//!   6 cm/s, so the damping acts); the ankle (±0.015 rad, 3.7 Hz) and subtalar (±0.03 rad,
//!   4.3 Hz) rock, so the six groups load unevenly over time; the whole body slides at 5 cm/s
//!   forward and 3 cm/s sideways (|v| / v_l ≈ 1.2: friction mostly developed);
//! * node-level reference exactly consistent with the trapezoidal chain: q̇ at the mesh nodes
//!   from the motion's spline, q integrated from it with the trapezoidal rule, and the
//!   "measured" GRF of the right foot = the `foot16_6groups` model with the true parameters at
//!   those q, q̇ (applied at the calcaneus origin). The left foot has no load and no stance.
//!   So the truth (q, q̇, GRF_u = measured, s = truth) satisfies the problem's dynamics and
//!   consistency exactly, with zero tracking error.
//!
//! Identifiability (why the test is set up as it is; the figures in brackets were measured on
//! earlier variants of this test, each lacking the measure described):
//! * parameters enter only through the consistency constraint `|GRF_u − GRF_CM(q, q̇, s)| ≤ ε`,
//!   so they are pinned only as far as ε and the data allow [ε = 0.5 N, no rocking, forces
//!   tracked: K of groups 1–3 off by 11–50 %, c by up to 52 %]. The schedule here
//!   re-solves the last step at 1 → 0.1 → 0.01 N (moments a tenth, N m);
//! * a group that never loads keeps its start value and could not be asserted (here every
//!   group loads: the heel groups in the first half, groups 4–6 throughout);
//! * c needs penetration rates (the bob) and µ needs sliding (without it `tanh(v/v_l) ≈ 0`);
//! * with a flat foot and a pure bob the five heel groups see the same penetration, and only
//!   three combinations of their K are observable (F_y, M_x, M_z): hence the rocking. The
//!   weakest direction left is c of groups 2 vs 3 (the two 2-unit groups, 4.5 cm apart; the
//!   smallest singular value of the relative sensitivity is ~1 N, `diagnose_identifiability`);
//! * the moments must be tracked (from step 2): with forces only, the GRF_u moments follow
//!   the contact model freely and carry no information on the split over the groups [K of
//!   group 2 came out 21 % off, c of group 2 +115 %];
//! * the cost must not pull q off the truth: the jerk regularisation [1000 rad/s³ default:
//!   moved the foot by ~0.005° and K of group 2 by 7 %]; here σ_jerk = 1e4, σ_q = 0.02° / 0.2 mm;
//! * the truth must be feasible: the reference's pelvis residuals (these loads are not the
//!   motion's dynamics) peak at up to 2.3 × their RMS, so the residual tolerance is 1.2 × the
//!   largest peak/RMS ratio (2.73 × RMS) instead of P4.2's ±100 %.

use gaitlab_body::{forward_kinematics, forward_kinematics_vel, inverse_dynamics, ExternalLoad, Model, Workspace};
use gaitlab_contact::layout::kinematics::{evaluate_foot, lift_points, unit_kinematics, FootBodies};
use gaitlab_contact::layout::{FootScales, Side};
use gaitlab_contact::spring_damper::{FootModel, UnitParams};
use gaitlab_gait::calibrate::{calibrate, thesis_schedule, CalibrationConfig, ContactSetup, GrfTracked, ParamKind};
use gaitlab_gait::{
    dc_cycle, DcCycleConfig, DcTracked, FootGrf, GaitError, Reduction, Spline, TrackConfig, TrackingReference,
};

/// Force tolerances (N) of the re-solves of the last step (moments: a tenth, in N m).
const RETIGHTEN_N: [f64; 3] = [1.0, 0.1, 0.01];
/// Tracking and regularisation scales of the test (see the module doc).
const SIGMA_ANGLE_DEG: f64 = 0.02;
const SIGMA_LENGTH_M: f64 = 2e-4;
const SIGMA_JERK: f64 = 1e4;
const T0: f64 = 0.15;
const TF: f64 = 0.45;
const INTERVALS: usize = 24;
/// Amplitudes of the ankle (pitch) and subtalar (roll) rocking added to the stance foot.
const ROCK_PITCH_RAD: f64 = 0.015;
const ROCK_ROLL_RAD: f64 = 0.03;
/// Frequencies of the vertical bob (±2 mm), the pitch and the roll (Hz).
const BOB_HZ: f64 = 5.0;
const PITCH_HZ: f64 = 3.7;
const ROLL_HZ: f64 = 4.3;

/// The known (generating) parameters per group of `foot16_6groups`.
fn truth() -> Vec<UnitParams<f64>> {
    let k = [3.0e4, 2.0e4, 1.0e4, 1.5e4, 2.5e4, 2.0e4];
    let c = [4.0, 3.0, 5.0, 3.5, 4.5, 3.0];
    let mu = [0.6, 0.7, 0.8, 0.9, 0.5, 0.75];
    (0..6)
        .map(|g| UnitParams {
            stiffness_n_per_m: k[g],
            damping_s_per_m: c[g],
            friction_coefficient: mu[g],
            resting_length_m: 0.0,
        })
        .collect()
}

/// Start: ×2 / ×0.5 alternating by group (×0.5 / ×2 for c and µ).
fn perturbed() -> Vec<UnitParams<f64>> {
    truth()
        .iter()
        .enumerate()
        .map(|(g, p)| {
            let (a, b) = if g % 2 == 0 { (2.0, 0.5) } else { (0.5, 2.0) };
            UnitParams {
                stiffness_n_per_m: p.stiffness_n_per_m * a,
                damping_s_per_m: p.damping_s_per_m * b,
                friction_coefficient: p.friction_coefficient * b,
                resting_length_m: 0.0,
            }
        })
        .collect()
}

/// HAT model, reference and the residual fraction that keeps the truth feasible.
fn make_reference(setup: &ContactSetup) -> (Model, TrackingReference, f64) {
    make_reference_with(setup, 0.0)
}

/// [`make_reference`] with the left knee flexed by `left_knee_lift_rad` more and the hip by half
/// that (the swing foot
/// of the synthetic walk passes up to 3 cm below the lowered floor; a contact model on it
/// would load it).
fn make_reference_with(setup: &ContactSetup, left_knee_lift_rad: f64) -> (Model, TrackingReference, f64) {
    let full = gaitlab_body::builtin::fullbody();
    let (hat, _) = gaitlab_opensim::load_model("builtin:fullbody?variant=hat").unwrap();
    // the problem runs on the C³-smoothed splines (TrackConfig::smooth_splines): same here
    let (hat_raw, hat) = (hat.clone(), hat.with_smooth_splines().unwrap());
    let ng = 4 * INTERVALS + 1;
    let time: Vec<f64> = (0..ng).map(|k| T0 + (TF - T0) * k as f64 / (ng - 1) as f64).collect();
    let walk = gaitlab_synth::motion::MotionParams::normal();
    let frames = gaitlab_synth::motion::solve_motion(&full, &walk, &time).unwrap();
    let names: Vec<String> = full.dof_names().iter().map(|s| s.to_string()).collect();
    let mut q: Vec<Vec<f64>> = (0..names.len())
        .map(|i| frames.q.iter().map(|f| f[i]).collect())
        .collect();
    let idx = |n: &str| names.iter().position(|x| x == n).unwrap();
    // lowest right-foot unit height per sample
    let bodies = FootBodies::find(&full, Side::Right).unwrap();
    let pts = lift_points(&setup.layout.unit_positions_m(Side::Right, &FootScales::default()));
    let mut ws = Workspace::<f64>::new(&full);
    let lowest: Vec<f64> = (0..ng)
        .map(|k| {
            let qk: Vec<f64> = q.iter().map(|c| c[k]).collect();
            forward_kinematics_vel(&full, &mut ws, &qk, &vec![0.0; qk.len()]);
            unit_kinematics(&ws, &bodies, &setup.layout, &pts)
                .iter()
                .map(|u| u.pos_m.y)
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let h0 = lowest.iter().sum::<f64>() / ng as f64;
    for k in 0..ng {
        let s = time[k] - T0;
        q[idx("pelvis_ty")][k] -= h0 + 0.003 + 0.002 * (2.0 * std::f64::consts::PI * BOB_HZ * s).sin();
        q[idx("pelvis_tx")][k] += 0.05 * s;
        q[idx("pelvis_tz")][k] += 0.03 * s;
        // rock the foot in pitch and roll (distinct frequencies), so the groups load unevenly
        q[idx("ankle_angle_r")][k] += ROCK_PITCH_RAD * (2.0 * std::f64::consts::PI * PITCH_HZ * s).sin();
        q[idx("subtalar_angle_r")][k] += ROCK_ROLL_RAD * (2.0 * std::f64::consts::PI * ROLL_HZ * s + 0.5).sin();
        q[idx("knee_angle_l")][k] += left_knee_lift_rad;
        q[idx("hip_flexion_l")][k] += 0.5 * left_knee_lift_rad;
    }
    // Node-level reference, exactly consistent with the trapezoidal chain: q̇ at the mesh nodes
    // from the spline of the motion, q integrated from it by the trapezoidal rule (so the
    // truth's q, q̇ satisfy the problem's dynamics exactly; it differs from the spline's q by
    // O(h²) microns).
    let splines: Vec<Spline> = q.iter().map(|c| Spline::new(&time, c)).collect();
    let tn: Vec<f64> = (0..=INTERVALS).map(|k| time[4 * k]).collect();
    let h = tn[1] - tn[0];
    let qd_n: Vec<Vec<f64>> = splines
        .iter()
        .map(|sp| tn.iter().map(|&t| sp.eval(t)[1]).collect())
        .collect();
    let qdd_n: Vec<Vec<f64>> = splines
        .iter()
        .map(|sp| tn.iter().map(|&t| sp.eval(t)[2]).collect())
        .collect();
    let q_n: Vec<Vec<f64>> = (0..names.len())
        .map(|i| {
            let mut v = vec![splines[i].eval(tn[0])[0]];
            for k in 1..tn.len() {
                v.push(v[k - 1] + 0.5 * h * (qd_n[i][k - 1] + qd_n[i][k]));
            }
            v
        })
        .collect();
    // "measured" loads: the contact model with the true parameters at the node q, q̇
    let hat_names = hat.dof_names();
    let col = |src: &Vec<Vec<f64>>, k: usize| -> Vec<f64> { hat_names.iter().map(|n| src[idx(n)][k]).collect() };
    let hb = FootBodies::find(&hat, Side::Right).unwrap();
    let unit_params = setup.layout.unit_params(&truth());
    let fm = FootModel::default();
    let mut wsh = Workspace::<f64>::new(&hat);
    let nn = tn.len();
    let mut right = FootGrf {
        body: "calcn_r".into(),
        time: tn.clone(),
        force: vec![],
        point: vec![],
        torque: vec![],
        stance: vec![true; nn],
    };
    let mut res: Vec<Vec<f64>> = vec![vec![]; 6];
    for k in 0..nn {
        let (qk, qdk, qddk) = (col(&q_n, k), col(&qd_n, k), col(&qdd_n, k));
        forward_kinematics_vel(&hat, &mut wsh, &qk, &qdk);
        let w = evaluate_foot(&wsh, &hb, &setup.layout, &pts, &unit_params, &fm).total_about_hindfoot();
        right.force.push([w.force_n.x, w.force_n.y, w.force_n.z]);
        right.point.push([w.point_m.x, w.point_m.y, w.point_m.z]);
        right.torque.push([w.moment_nm.x, w.moment_nm.y, w.moment_nm.z]);
        forward_kinematics(&hat, &mut wsh, &qk);
        let load = ExternalLoad {
            body: hb.hindfoot,
            force: w.force_n,
            point: wsh.body_position(hb.hindfoot),
            torque: w.moment_nm,
        };
        let mut tau = vec![0.0; hat.ndof()];
        inverse_dynamics(&hat, &mut wsh, &qk, &qdk, &qddk, &[load], &mut tau);
        for j in 0..6 {
            res[j].push(tau[j]);
        }
    }
    let ratio = res
        .iter()
        .map(|r| {
            let rms = (r.iter().map(|v| v * v).sum::<f64>() / r.len() as f64).sqrt();
            r.iter().fold(0.0f64, |a, v| a.max(v.abs())) / rms
        })
        .fold(0.0f64, f64::max);
    let left = FootGrf {
        body: "calcn_l".into(),
        time: tn.clone(),
        force: vec![[0.0; 3]; nn],
        point: vec![[0.0; 3]; nn],
        torque: vec![[0.0; 3]; nn],
        stance: vec![false; nn],
    };
    let reference = TrackingReference {
        time: tn,
        dof_names: names,
        q: q_n,
        markers: None,
        grf: vec![right, left],
    };
    (hat_raw, reference, 1.2 * ratio)
}

fn config(residual_fraction: f64) -> CalibrationConfig {
    let mut steps = thesis_schedule(30.0, Some(3.0), &RETIGHTEN_N);
    // Moments tracked from step 2 on: without them the GRF_u moments follow the contact model
    // freely and carry no information on how the load splits over the groups.
    for s in steps.iter_mut().skip(1) {
        s.tracked = GrfTracked::All;
    }
    CalibrationConfig {
        track: TrackConfig {
            reduction: Reduction::Fraction(residual_fraction),
            intervals: INTERVALS,
            sigma_angle_rad: SIGMA_ANGLE_DEG.to_radians(),
            sigma_length_m: SIGMA_LENGTH_M,
            sigma_jerk: SIGMA_JERK,
            threads: 2,
            ..TrackConfig::default()
        },
        steps,
        start: Some(perturbed()),
        consistency_load_n: 0.0,
    }
}

/// Calibration from ×2 / ×0.5 recovers every group's K, c and µ within 5 % and the contact
/// model's GRF within 2 % of the peak (RMS over stance).
///
/// Measured (release, 2 shared cores, 2 threads; whole test 6.7 s):
///
/// | step | iterations | solve (s) | CM GRF RMSE (N) | CM GRM RMSE (N m) |
/// |---|---|---|---|---|
/// | K (30 N, normal force tracked) | 30 | 1.1 | 61.0 | 10.5 |
/// | K+c (30 N, all tracked) | 35 | 1.6 | 19.0 | 2.30 |
/// | K+c+µ (30 N) | 16 | 0.9 | 0.652 | 0.063 |
/// | K+c+µ @ 1 N | 16 | 0.9 | 0.047 | 0.006 |
/// | K+c+µ @ 0.1 N | 17 | 1.0 | 0.015 | 0.001 |
/// | K+c+µ @ 0.01 N | 16 | 0.9 | 0.002 | 0.000 |
///
/// Recovered vs true (start ×2 / ×0.5): K within 0.13 % (group 2: 20 026 vs 20 000 N/m),
/// c within 1.2 % (group 2: 2.964 vs 3.0 s/m; group 3: 5.028 vs 5.0), µ within 0.18 %
/// (group 3: 0.8015 vs 0.8). GRF RMS error 0.001 / 0.003 / 0.002 N (x, y, z) at a peak of
/// 998 N; q RMSE 0.0001°, < 0.0001 cm.
#[test]
fn calibration_recovers_known_contact_parameters() {
    let setup = ContactSetup::builtin("foot16_6groups").unwrap();
    let (model, reference, frac) = make_reference(&setup);
    let cfg = config(frac);
    let r = calibrate(&model, &reference, &setup, &cfg).unwrap();
    println!("residual fraction {frac:.2}");
    for s in &r.steps {
        println!(
            "step {:>14}: {} it, {:.1} s, residual RMS {:.1?}, q {:.4} deg {:.4} cm, GRF_u {:.2} N {:.2} N m, CM {:.3} N {:.3} N m",
            s.name,
            s.iterations,
            s.solve_s,
            s.residual_rms,
            s.rmse_deg_mean,
            s.rmse_cm_mean,
            s.rmse_grf_n_mean,
            s.rmse_grm_nm_mean,
            s.cm_rmse_grf_n_mean,
            s.cm_rmse_grm_nm_mean
        );
    }
    let t = truth();
    let mut worst: f64 = 0.0;
    for p in &r.params {
        let g = setup.layout.groups.iter().position(|g| g.id == p.group).unwrap();
        let v = p.kind.get(&t[g]);
        let e = (p.value - v) / v;
        println!(
            "{:>6}: true {:>10.4} start {:>10.4} recovered {:>10.4} ({:+.2} %){}",
            p.name,
            v,
            p.kind.get(&perturbed()[g]),
            p.value,
            100.0 * e,
            if p.at_bound { " at bound" } else { "" }
        );
        worst = worst.max(e.abs());
    }
    // GRF: contact model at the solution vs measured, right foot, RMS per component / peak |Fy|
    let right = &r.steps.last().unwrap().cm_grf[0];
    let meas = &r.solution.grf_exp[0];
    let peak = meas.iter().fold(0.0f64, |a, w| a.max(w[1].abs()));
    for c in 0..3 {
        let rms = (right.iter().zip(meas).map(|(a, b)| (a[c] - b[c]).powi(2)).sum::<f64>() / right.len() as f64).sqrt();
        println!("GRF component {c}: RMS error {rms:.3} N, peak {peak:.1} N");
        assert!(rms < 0.02 * peak, "GRF component {c}: RMS {rms} N vs peak {peak} N");
    }
    for p in &r.params {
        let g = setup.layout.groups.iter().position(|g| g.id == p.group).unwrap();
        let v = p.kind.get(&t[g]);
        assert!(
            ((p.value - v) / v).abs() < 0.05,
            "{} recovered {} vs true {v}",
            p.name,
            p.value
        );
    }
    assert!(r.steps.iter().all(|s| s.converged));
    assert!(worst < 0.05);
}

/// P4.3 on the same truth: the DC cycle with the TRUE parameters fixed, the contact model at
/// every node of both feet and the GRF controls free everywhere (no stance mask). Tracking
/// only q (every load predicted, no plate data used) and tracking q + GRF: the contact
/// model's wrench at the solution and the controls equal the generating loads within 2 % of
/// the peak (RMS), and the swing foot (left, lifted clear of the floor) carries nothing
/// although its controls were free. The residual tolerance is the truth's own (as in the
/// calibration test: these loads are not the motion's dynamics).
///
/// Measured (release, 2 shared cores, 2 threads): q only 19 iterations, 2.2 s, contact model
/// vs generating loads 0.12 / 0.05 / 0.46 N RMS (x, y, z) at a 998 N peak; q + GRF 16
/// iterations, 2.0 s, 0.05 / 0.03 / 0.06 N. With the synthetic swing foot as generated
/// (passing up to 3 cm below the lowered floor, so the contact model loads it where the
/// reference has no load) the q-only solve ended 145 N RMS off: the check below guards that.
#[test]
fn dc_cycle_with_the_true_parameters_predicts_the_generating_loads() {
    let setup = ContactSetup::builtin("foot16_6groups").unwrap();
    // the left foot lifted clear of the floor (its lowest unit ≥ 5 cm up, checked below)
    let (model, reference, frac) = make_reference_with(&setup, 0.8);
    for tracked in [DcTracked::Coordinates, DcTracked::CoordinatesAndGrf] {
        dc_cycle_reproduces_the_truth(&setup, &model, &reference, frac, tracked);
    }
}

fn dc_cycle_reproduces_the_truth(
    setup: &ContactSetup,
    model: &Model,
    reference: &TrackingReference,
    frac: f64,
    tracked: DcTracked,
) {
    let cfg = DcCycleConfig {
        track: config(frac).track,
        reductions_percent: vec![100.0 * (1.0 - frac)],
        force_tol_n: 1.0,
        moment_tol_nm: 0.1,
        tracked,
    };
    let r = dc_cycle(model, reference, setup, &truth(), &cfg).unwrap();
    let s = &r.steps[0];
    println!(
        "dc cycle ({}): {} it, {:.1} s, residual RMS {:.1?}, q {:.4} deg {:.4} cm, GRF_u vs measured {:.3} N {:.3} N m, CM vs measured {:.3} N {:.3} N m",
        tracked.name(), s.iterations, s.solve_s, s.residual_rms, s.rmse_deg_mean, s.rmse_cm_mean, s.rmse_grf_n_mean,
        s.rmse_grm_nm_mean, s.cm_rmse_grf_n_mean, s.cm_rmse_grm_nm_mean
    );
    let meas = &r.solution.grf_exp[0];
    let peak = meas.iter().fold(0.0f64, |a, w| a.max(w[1].abs()));
    for (what, series) in [("contact model", &r.cm_grf[0]), ("GRF controls", &r.solution.grf[0])] {
        for c in 0..3 {
            let rms =
                (series.iter().zip(meas).map(|(a, b)| (a[c] - b[c]).powi(2)).sum::<f64>() / meas.len() as f64).sqrt();
            println!(
                "{}: {what} component {c}: RMS error {rms:.3} N, peak {peak:.1} N",
                tracked.name()
            );
            assert!(
                rms < 0.02 * peak,
                "{}: {what} component {c}: RMS {rms} N vs peak {peak} N",
                tracked.name()
            );
        }
    }
    {
        let m = model.with_smooth_splines().unwrap();
        let lb = FootBodies::find(&m, Side::Left).unwrap();
        let pts = lift_points(&setup.layout.unit_positions_m(Side::Left, &FootScales::default()));
        let mut ws = Workspace::<f64>::new(&m);
        let idx = |n: &str| reference.dof_names.iter().position(|x| x == n).unwrap();
        let low = (0..reference.time.len())
            .map(|k| {
                let q: Vec<f64> = m.dof_names().iter().map(|n| reference.q[idx(n)][k]).collect();
                forward_kinematics_vel(&m, &mut ws, &q, &vec![0.0; q.len()]);
                unit_kinematics(&ws, &lb, &setup.layout, &pts)
                    .iter()
                    .map(|u| u.pos_m.y)
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        println!("left foot: lowest unit {:.1} mm above the floor", 1e3 * low);
        assert!(low > 0.05, "left foot not clear of the floor: {low} m");
    }
    let swing = r.cm_grf[1]
        .iter()
        .chain(&r.solution.grf[1])
        .fold(0.0f64, |a, w| a.max(w[1].abs()));
    assert!(swing < 1.5, "swing foot loaded: {swing} N");
    // the controls were free everywhere (no stance mask) and still agree with the model
    assert!(r.solution.grf[0].iter().any(|w| w[1].abs() > 100.0));
    assert!(
        s.rmse_deg_mean < 0.05 && s.rmse_cm_mean < 0.05,
        "{} deg {} cm",
        s.rmse_deg_mean,
        s.rmse_cm_mean
    );
}

/// Inverted bounds and a unit outside its foot: one-line errors naming the item.
#[test]
fn bad_contact_inputs_give_one_line_errors() {
    let mut setup = ContactSetup::builtin("foot16_6groups").unwrap();
    setup.layout.groups[2].stiffness_n_per_m.lower = 1e6;
    setup.layout.groups[2].stiffness_n_per_m.upper = 1e1;
    let (model, _) = gaitlab_opensim::load_model("builtin:fullbody?variant=hat").unwrap();
    let reference = TrackingReference {
        time: vec![0.0, 0.1, 0.2, 0.3],
        dof_names: model.dof_names().iter().map(|s| s.to_string()).collect(),
        q: vec![vec![0.0; 4]; model.ndof()],
        markers: None,
        grf: vec![],
    };
    let e = calibrate(&model, &reference, &setup, &CalibrationConfig::default()).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, GaitError::Input(_)));
    assert!(!msg.contains('\n'), "{msg}");
    assert!(
        msg.contains("group 3 stiffness_n_per_m") && msg.contains("lower bound 1000000 > upper bound 10"),
        "{msg}"
    );
    // a unit 10 cm below the calcaneus
    let text = include_str!("../../../data/contact/foot16_6groups.toml").replacen(
        "position_m = [0.000, -0.02, -0.018]",
        "position_m = [0.000, -0.12, -0.018]",
        1,
    );
    let e = ContactSetup::from_toml_str(&text, "bad_foot.toml").unwrap_err();
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "{msg}");
    assert!(msg.contains("bad_foot.toml") && msg.contains("unit 1"), "{msg}");
}

/// Diagnostic (not a check): per-group normal force over the window and the singular values of
/// the relative sensitivity of the measured wrench to the 18 parameters.
#[test]
#[ignore]
fn diagnose_identifiability() {
    let setup = ContactSetup::builtin("foot16_6groups").unwrap();
    let (model, reference, _) = make_reference(&setup);
    let model = model.with_smooth_splines().unwrap();
    let names = model.dof_names();
    let idx = |n: &str| reference.dof_names.iter().position(|x| x == n).unwrap();
    let splines: Vec<Spline> = reference.q.iter().map(|c| Spline::new(&reference.time, c)).collect();
    let hb = FootBodies::find(&model, Side::Right).unwrap();
    let pts = lift_points(&setup.layout.unit_positions_m(Side::Right, &FootScales::default()));
    let fm = FootModel::default();
    let mut ws = Workspace::<f64>::new(&model);
    let wrench_all = |gp: &[UnitParams<f64>], ws: &mut Workspace<f64>| -> Vec<f64> {
        let up = setup.layout.unit_params(gp);
        let mut out = vec![];
        for k in (0..reference.time.len()).step_by(1) {
            let t = reference.time[k];
            let q: Vec<f64> = names.iter().map(|n| splines[idx(n)].eval(t)[0]).collect();
            let qd: Vec<f64> = names.iter().map(|n| splines[idx(n)].eval(t)[1]).collect();
            forward_kinematics_vel(&model, ws, &q, &qd);
            let w = evaluate_foot(ws, &hb, &setup.layout, &pts, &up, &fm).total_about_hindfoot();
            out.extend([
                w.force_n.x,
                w.force_n.y,
                w.force_n.z,
                w.moment_nm.x,
                w.moment_nm.y,
                w.moment_nm.z,
            ]);
        }
        out
    };
    // per-group normal force
    for k in (0..reference.time.len()).step_by(2) {
        let t = reference.time[k];
        let q: Vec<f64> = names.iter().map(|n| splines[idx(n)].eval(t)[0]).collect();
        let qd: Vec<f64> = names.iter().map(|n| splines[idx(n)].eval(t)[1]).collect();
        forward_kinematics_vel(&model, &mut ws, &q, &qd);
        let units = unit_kinematics(&ws, &hb, &setup.layout, &pts);
        let mut per = [0.0; 6];
        let mut depth = [0.0f64; 6];
        for (i, u) in units.iter().enumerate() {
            let g = setup.layout.units[i].group;
            per[g] += truth()[g].stiffness_n_per_m * (-u.pos_m.y).max(0.0);
            depth[g] = depth[g].max(-u.pos_m.y * 1000.0);
        }
        println!(
            "t {t:.3}: N per group {per:.0?} N, max depth {depth:.2?} mm, v {:.3?}",
            units[0].vel_m_per_s
        );
    }
    let base = wrench_all(&truth(), &mut ws);
    let mut cols = vec![];
    for g in 0..6 {
        for k in ParamKind::ALL {
            let mut p = truth();
            let v = k.get(&p[g]);
            k.set(&mut p[g], v * 1.01);
            let w = wrench_all(&p, &mut ws);
            cols.push(w.iter().zip(&base).map(|(a, b)| (a - b) / 0.01).collect::<Vec<f64>>());
        }
    }
    let m = nalgebra::DMatrix::from_fn(base.len(), 18, |r, c| cols[c][r]);
    let svd = m.clone().svd(false, true);
    println!(
        "singular values (N per relative change): {:.3?}",
        svd.singular_values.as_slice()
    );
    let vt = svd.v_t.unwrap();
    let last = vt.nrows() - 1;
    println!("weakest direction: {:.2?}", vt.row(last).iter().collect::<Vec<_>>());
}

/// A step that does not converge (here: 3 iterations allowed) makes `calibrate` fail, naming
/// the step, instead of returning parameters a pipeline could cache.
#[test]
fn unconverged_step_is_an_error() {
    let setup = ContactSetup::builtin("foot16_6groups").unwrap();
    let (model, reference, frac) = make_reference(&setup);
    let mut cfg = config(frac);
    cfg.track.max_iter = 3;
    let e = calibrate(&model, &reference, &setup, &cfg).unwrap_err();
    let msg = e.to_string();
    assert!(matches!(e, GaitError::NotConverged(_)), "{msg}");
    assert!(
        msg.contains("calibration step 'K'") && msg.contains("MaxIterations"),
        "{msg}"
    );
}
