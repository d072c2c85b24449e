//! Correctness checks on OpenSim's subject01 (Gait2354) data.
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

fn setup(d: &PathBuf, t0: f64, t1: f64) -> (gaitlab_body::Model, TrackingReference) {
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
        t0,
        t1,
        &LoadOptions::default(),
    )
    .unwrap();
    (model, r)
}

/// Small problem: D2 on 0.38 s with 10 intervals. (a) With the residual bound inactive the
/// optimum is the (experimental) guess; (b) at full reduction every node's residual satisfies
/// the bound when recomputed by independent ID, with small coordinate changes.
#[test]
fn small_d2_is_consistent() {
    let Some(d) = data() else { return };
    let (model, r) = setup(&d, 0.6183, 1.0);
    let loose = TrackConfig {
        intervals: 10,
        reduction: Reduction::Fraction(100.0),
        ..Default::default()
    };
    let res = track(&model, &r, &loose).unwrap();
    assert!(res.converged, "{}", res.status);
    // Only the jerk regularisation moves the optimum off the reference.
    assert!(
        res.rmse_deg_mean < 0.5 && res.rmse_cm_mean < 0.1,
        "loose: {} deg {} cm",
        res.rmse_deg_mean,
        res.rmse_cm_mean
    );

    let cfg = TrackConfig {
        intervals: 10,
        ..Default::default()
    };
    let res = track(&model, &r, &cfg).unwrap();
    assert!(res.converged, "{}", res.status);
    for j in 0..6 {
        let tol = 0.05 * res.residual_rms_before[j] * (1.0 + 1e-4) + 1e-6;
        for (k, v) in res.tau[j].iter().enumerate() {
            assert!(v.abs() <= tol, "residual {j} at node {k}: {v} > {tol}");
        }
    }
    assert!(res.mean_reduction_percent() >= 94.99);
    assert!(res.rmse_deg_mean < 2.0 && res.rmse_cm_mean < 1.0);
    // q̇ is the derivative of q (trapezoidal consistency), spot check.
    let h = res.time[1] - res.time[0];
    for i in 0..res.q.len() {
        for k in 0..res.time.len() - 1 {
            let lhs = res.q[i][k + 1] - res.q[i][k];
            let rhs = 0.5 * h * (res.qd[i][k] + res.qd[i][k + 1]);
            assert!((lhs - rhs).abs() < 1e-6, "defect dof {i} node {k}");
        }
    }
}

/// subject01 D2 at 50 intervals over 0.6183–1.6 s (right heel strike to the end of the IK
/// record): acceptance targets.
#[test]
fn subject01_d2_full_reduction() {
    let Some(d) = data() else { return };
    let (model, r) = setup(&d, 0.6183, 1.6);
    let res = track(&model, &r, &TrackConfig::default()).unwrap();
    eprintln!(
        "D2: {} it, {:.2} s, {:.3} deg, {:.3} cm, GRF {:.3} N, GRM {:.3} N m, reduction {:.2} %",
        res.iterations,
        res.solve_s,
        res.rmse_deg_mean,
        res.rmse_cm_mean,
        res.rmse_grf_n_mean,
        res.rmse_grm_nm_mean,
        res.mean_reduction_percent()
    );
    assert!(res.converged, "{}", res.status);
    assert!(res.rmse_deg_mean <= 2.0 && res.rmse_cm_mean <= 1.0);
    assert!(res.mean_reduction_percent() >= 94.99);
}

/// `formulation_study` on a short window (B1, D2; 10 intervals): one row per formulation in
/// every table, and a warm start from the D2 solution re-converges quickly to the same optimum.
#[test]
fn small_formulation_study_and_warm_start() {
    let Some(d) = data() else { return };
    let (model, r) = setup(&d, 0.6183, 1.0);
    let base = TrackConfig {
        intervals: 10,
        ..Default::default()
    };
    let forms = [Formulation::parse("B1").unwrap(), Formulation::D2];
    let mut seen = vec![];
    let study = formulation_study(&model, &r, &base, &forms, "subject01 0.6183-1.0 s", |res| {
        seen.push(res.formulation.clone())
    })
    .unwrap();
    assert_eq!(seen, vec!["B1".to_string(), "D2".to_string()]);
    for res in &study.results {
        assert!(res.converged, "{}: {}", res.formulation, res.status);
        assert!(res.mean_reduction_percent() >= 94.99);
    }
    let md = study.markdown();
    assert_eq!(md.matches("| B1 |").count(), 4, "{md}");
    assert_eq!(md.matches("| D2 |").count(), 4, "{md}");
    assert_eq!(study.json()["rows"].as_array().unwrap().len(), 2);
    let d2 = &study.results[1];
    let warm = TrackConfig {
        warm_start: Some(std::sync::Arc::new(d2.clone())),
        ..base.clone()
    };
    let again = track(&model, &r, &warm).unwrap();
    assert!(again.converged, "{}", again.status);
    assert!(
        again.iterations <= d2.iterations,
        "warm {} vs cold {}",
        again.iterations,
        d2.iterations
    );
    assert!(
        (again.rmse_deg_mean - d2.rmse_deg_mean).abs() < 0.02,
        "{} vs {}",
        again.rmse_deg_mean,
        d2.rmse_deg_mean
    );
}
