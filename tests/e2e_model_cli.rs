//! End-to-end: `gaitlab model info` and `gaitlab model markers` against OpenSim 4.6's own
//! results on subject01 (`../shared/data/opensim-reference/gait2354_subject01/`).

mod common;
use common::*;

#[test]
fn model_info_reports_dof_and_mass() {
    let out = run_ok(&["model", "info", "builtin:fullbody", "--json"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    assert_eq!(v["dof"], 37);
    assert!((v["total_mass"].as_f64().unwrap() - 75.0).abs() < 1e-9);
    let hat = run_ok(&["model", "info", "builtin:fullbody", "--variant", "hat", "--json"]);
    let h: serde_json::Value = serde_json::from_str(&stdout(&hat)).unwrap();
    // arms removed (shoulder, elbow, pro-sup, 2 wrist DOF per side), mass kept in the torso
    assert_eq!(h["dof"], 37 - 14);
    assert!((h["total_mass"].as_f64().unwrap() - 75.0).abs() < 1e-9);
    let e = gaitlab().args(["model", "info", "nope.osim"]).output().unwrap();
    assert!(!e.status.success());
    assert!(stderr(&e).contains("nope.osim: model file not found"), "{}", stderr(&e));
}

/// OpenSim's IK on the shipped scaled model (`OutputReference/subject01_simbody.osim`, whose
/// run also wrote `subject01_ik_marker_errors.sto`) wrote, per frame, the RMS of the model-minus-experimental marker distances over
/// the IK task markers. Our model markers for OpenSim's IK coordinates, compared with the same
/// TRC, must give the same RMS: an independent check of kinematics, `.mot` reading (degrees)
/// and `.osim` import on a scaled subject model.
#[test]
fn model_markers_reproduce_opensims_ik_marker_errors() {
    let Some(data) = shared_data() else { return };
    let refd = data.join("opensim-reference/gait2354_subject01");
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let out = tempfile::tempdir().unwrap();
    let trc_out = out.path().join("model_markers.trc");
    run_ok(&[
        "model",
        "markers",
        pipe.join("OutputReference/subject01_simbody.osim").to_str().unwrap(),
        "--motion",
        refd.join("subject01_walk1_ik_refmodel.mot").to_str().unwrap(),
        "--out",
        trc_out.to_str().unwrap(),
    ]);
    let model = gaitlab_opensim::trc::read_trc(&trc_out).unwrap();
    let model_t = gaitlab_opensim::trc::read_trc_table(&trc_out).unwrap();
    let exp = gaitlab_opensim::trc::read_trc(pipe.join("subject01_walk1.trc")).unwrap();
    // markers with <apply>true</apply> in the IK task set
    let setup = std::fs::read_to_string(pipe.join("subject01_Setup_IK.xml")).unwrap();
    let mut tasks = Vec::new();
    for block in setup.split("<IKMarkerTask").skip(1) {
        let name = block.split('"').nth(1).unwrap().to_string();
        let apply = block
            .split("<apply>")
            .nth(1)
            .map(|s| s.trim_start().starts_with("true"))
            .unwrap_or(true);
        if apply {
            tasks.push(name);
        }
    }
    assert!(tasks.len() > 20, "{tasks:?}");
    let errs = gaitlab_opensim::storage::read_storage(refd.join("subject01_ik_marker_errors.sto")).unwrap();
    let t_err = errs.table.get("time_s").unwrap();
    let rms_ref = errs.table.get("marker_error_RMS").unwrap();
    let times = model_t.get("time_s").unwrap();
    let exp_times = gaitlab_opensim::trc::read_trc_table(pipe.join("subject01_walk1.trc")).unwrap();
    let exp_t = exp_times.get("time_s").unwrap();
    let mut worst: f64 = 0.0;
    for (k, &te) in t_err.iter().enumerate() {
        let f = times
            .iter()
            .position(|t| (t - te).abs() < 1e-6)
            .unwrap_or_else(|| panic!("no model row at {te}"));
        let fe = exp_t.iter().position(|t| (t - te).abs() < 1e-6).unwrap();
        let (mut ss, mut n) = (0.0, 0.0);
        for name in &tasks {
            let (Some(i), Some(j)) = (model.index_of(name), exp.index_of(name)) else {
                continue;
            };
            let (a, b) = (model.get(f, i), exp.get(fe, j));
            if b.iter().any(|v| v.is_nan()) {
                continue;
            }
            ss += (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f64>();
            n += 1.0;
        }
        let rms = (ss / n).sqrt();
        worst = worst.max((rms - rms_ref[k]).abs());
    }
    assert!(
        worst < 1e-6,
        "per-frame marker RMS differs from OpenSim's by up to {worst} m"
    );
}
