//! End-to-end: `gaitlab track` on OpenSim's subject01 (Gait2354, OpenSim 4.6's IK on its own
//! scaled model) writes the solution and a summary with the documented keys, and reports a
//! converged, dynamically consistent result; and the Rajagopal walk through gaitlab's own
//! scale, IK and tracking.

mod common;
use common::*;

#[test]
fn track_command_writes_solution_and_summary() {
    let Some(data) = shared_data() else { return };
    let r = data.join("opensim-reference/gait2354_subject01");
    let p = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let out = tempfile::tempdir().unwrap();
    let o = gaitlab()
        .args([
            "track",
            "--model",
            r.join("subject01_simbody.osim").to_str().unwrap(),
            "--coordinates",
            r.join("subject01_walk1_ik.mot").to_str().unwrap(),
            "--loads",
            p.join("subject01_walk1_grf.xml").to_str().unwrap(),
            "--start",
            "0.6183",
            "--end",
            "1.6",
            "--formulation",
            "D2",
            "--nodes",
            "20",
            "--out",
            out.path().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.path().join("summary.json")).unwrap()).unwrap();
    for k in [
        "status",
        "iterations",
        "solve_s",
        "residual_rms_before",
        "residual_rms_after",
        "rmse_deg_mean",
        "rmse_cm_mean",
        "rmse_grf_n_mean",
        "rmse_grm_nm_mean",
    ] {
        assert!(!s[k].is_null(), "summary.json lacks {k}");
    }
    assert_eq!(s["status"], "converged");
    let before: Vec<f64> = s["residual_rms_before"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    let after: Vec<f64> = s["residual_rms_after"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    assert_eq!(before.len(), 6);
    for (b, a) in before.iter().zip(&after) {
        // full reduction: within 5 % of the experimental residual RMS (a little slack for the
        // node-wise bound vs the RMS over nodes)
        assert!(*a <= 0.06 * b, "residual {a} not reduced from {b}");
    }
    assert!(s["rmse_deg_mean"].as_f64().unwrap() < 2.0);
    assert!(s["rmse_cm_mean"].as_f64().unwrap() < 1.0);
    let sol = gaitlab_opensim::storage::read_storage(out.path().join("solution.sto")).unwrap();
    assert_eq!(sol.table.n_rows(), 21);
}

/// Rajagopal walk (`opensim-models/Pipelines/Rajagopal`), every step with gaitlab's own tools
/// on the shipped setup files: `scale` (scale-only setup on the generic Rajagopal2016 model,
/// then the marker-placement setup), `ik`, and `study` (all eight formulations A1–D2) over one
/// whole right stride, heel strike to heel strike, read here from the GRF file (right vertical
/// force > 20 N). The bounds: every formulation converges at full residual reduction
/// (mean residual RMS reduced ≥ 95 %); D2's mean angular RMSE ≤ 2°, linear ≤ 1 cm. (From
/// OpenSim files, A/C track the model's markers at the IK coordinates.)
#[test]
fn study_command_on_a_whole_rajagopal_stride() {
    let Some(data) = shared_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    copy_dir(&data.join("opensim-models/Pipelines/Rajagopal"), d);
    std::fs::copy(
        data.join("opensim-models/Models/Rajagopal/Rajagopal2016.osim"),
        d.join("generic_unscaled.osim"),
    )
    .unwrap();
    for setup in [
        ["scale", "Scale/scale_setup_walk_scaleOnly.xml"],
        ["scale", "Scale/scale_setup_walk.xml"],
        ["ik", "IK/ik_setup_walk.xml"],
    ] {
        let o = gaitlab()
            .current_dir(d)
            .args([setup[0], "--setup", setup[1]])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "gaitlab {} --setup {}: {}",
            setup[0],
            setup[1],
            stderr(&o)
        );
    }
    let grf = gaitlab_opensim::storage::read_storage(d.join("ExpData/grf_walk.mot")).unwrap();
    let t = grf.table.get("time_s").unwrap();
    let fy = grf.table.get("ground_force_r_vy").unwrap();
    let strikes: Vec<f64> = (1..t.len())
        .filter(|&k| fy[k] > 20.0 && fy[k - 1] <= 20.0)
        .map(|k| t[k])
        .collect();
    assert!(strikes.len() >= 2, "right strikes {strikes:?}");
    let (t0, t1) = (strikes[0], strikes[1]);
    let out = d.join("study");
    let o = gaitlab()
        .current_dir(d)
        .args([
            "study",
            "--model",
            "Scale/subject_scaled_walk.osim",
            "--coordinates",
            "IK/results_walk/ik_output_walk.mot",
            "--loads",
            "ID/grf_walk.xml",
            "--start",
            &t0.to_string(),
            "--end",
            &t1.to_string(),
            "--formulations",
            "all",
            "--max-wall-s",
            "600",
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));
    eprintln!("{}", std::fs::read_to_string(out.join("formulation_study.md")).unwrap());
    assert!(t1 - t0 > 1.0, "a whole stride: {t0}-{t1}");
    let study = read_json(&out.join("formulation_study.json"));
    let rows = study["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 8);
    // measured (cycle 0.268-1.412 s): all converge in 16-27 iterations, 95.00-95.07 %;
    // D2 23 iterations, 0.25 deg, 0.61 cm
    for r in rows {
        assert_eq!(r["status"], "converged", "{}: {}", r["formulation"], r["status"]);
        assert!(
            r["residual_reduction_percent_mean"].as_f64().unwrap() >= 95.0,
            "{}",
            r["formulation"]
        );
    }
    let d2 = rows.iter().find(|r| r["formulation"] == "D2").unwrap();
    assert!(d2["rmse_deg_mean"].as_f64().unwrap() <= 2.0);
    assert!(d2["rmse_cm_mean"].as_f64().unwrap() <= 1.0);
    assert!(out.join("D2/solution.sto").is_file());
}
