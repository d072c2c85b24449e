//! End-to-end: `gaitlab track` on OpenSim's subject01 (Gait2354, OpenSim 4.6's IK on its own
//! scaled model) writes the solution and a summary with the documented keys, and reports a
//! converged, dynamically consistent result.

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
    let sol = gaitlab_mocap::opensim_io::read_storage(out.path().join("solution.sto")).unwrap();
    assert_eq!(sol.table.n_rows(), 21);
}
