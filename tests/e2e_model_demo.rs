//! End-to-end on the model-driven demo (`gaitlab demo --generator model`): every stage runs,
//! `ik` fits the built-in model to the generated markers and `id` gives the pelvis residuals.
//!
//! Not asserted yet (see the issue note): IK joint angles against the generator's truth. The
//! generator currently drives the ankles past the model's range (44° dorsiflexion vs the 30°
//! bound), which IK rightly refuses, so the foot chain cannot match there.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

#[test]
fn model_driven_demo_runs_ik_and_id() {
    let dir = tempfile::tempdir().unwrap();
    run_ok(&[
        "demo",
        dir.path().to_str().unwrap(),
        "--seed",
        "5",
        "--generator",
        "model",
    ]);
    let s = dir.path().join("session.toml");
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let st = stdout(&run_ok(&["status", sp]));
    assert!(st.lines().all(|l| l.contains(" fresh")), "{st}");
    for trial in ["walk_pass", "walk_act60", "walk_normal"] {
        let ik = stdout(&run_ok(&["show", sp, &format!("ik/{trial}")]));
        let q = parquet_io::read(std::path::Path::new(
            ik.lines().find(|l| l.ends_with("q.parquet")).unwrap(),
        ))
        .unwrap();
        let truth = parquet_io::read(&dir.path().join(format!("truth/{trial}_q.parquet"))).unwrap();
        assert_eq!(q.n_rows(), truth.n_rows(), "one IK frame per generated frame");
        // the pelvis position is recovered to a few millimetres (lab z-up -> model y-up)
        for c in ["pelvis_tx", "pelvis_ty", "pelvis_tz"] {
            let (a, b) = (q.get(c).unwrap(), truth.get(c).unwrap());
            let rms = (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
            assert!(rms < 0.01, "{trial} {c}: {rms} m RMS from the truth");
        }
        let id = stdout(&run_ok(&["show", sp, &format!("id/{trial}")]));
        let tau = parquet_io::read(std::path::Path::new(
            id.lines().find(|l| l.ends_with("tau.parquet")).unwrap(),
        ))
        .unwrap();
        assert_eq!(
            &tau.names()[1..7],
            [
                "pelvis_tilt_moment",
                "pelvis_list_moment",
                "pelvis_rotation_moment",
                "pelvis_tx_force",
                "pelvis_ty_force",
                "pelvis_tz_force"
            ]
        );
    }
}

/// Crutch tip forces from the calibrated load cells (`crutch_calibration` on the demo's
/// calibration trial, `crutch_forces` on the PASS walk, whose crutch tips also land on the
/// plates) against the generator's true crutch loads, per crutch and axis: the 2 % of
/// the peak. Measured (seed 6): 0.1-0.13 % on fx/fy, 0.3-0.43 % on fz (the logger now samples
/// the truth by a cubic, not a linear interpolation, which had cost 2.7 % on fz).
#[test]
fn crutch_forces_match_the_generators_truth() {
    let dir = tempfile::tempdir().unwrap();
    run_ok(&[
        "demo",
        dir.path().to_str().unwrap(),
        "--seed",
        "6",
        "--generator",
        "model",
    ]);
    let s = dir.path().join("session.toml");
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let f = stdout(&run_ok(&["show", sp, "crutch_forces/walk_pass"]));
    let ours = parquet_io::read(std::path::Path::new(
        f.lines().find(|l| l.ends_with("crutch_forces.parquet")).unwrap(),
    ))
    .unwrap();
    let truth = parquet_io::read(&dir.path().join("truth/walk_pass_loads.parquet")).unwrap();
    assert_eq!(ours.n_rows(), truth.n_rows());
    for (mine, theirs) in [("r_crutch", "right_crutch"), ("l_crutch", "left_crutch")] {
        let peak = ["fx", "fy", "fz"]
            .iter()
            .flat_map(|a| truth.get(&format!("{theirs}.{a}")).unwrap().iter().map(|v| v.abs()))
            .fold(0.0f64, f64::max);
        for a in ["fx", "fy", "fz"] {
            let t = truth.get(&format!("{theirs}.{a}")).unwrap();
            let o = ours.get(&format!("{mine}.{a}")).unwrap();
            let (mut ss, mut n) = (0.0, 0.0);
            for (x, y) in t.iter().zip(o) {
                let x = if x.is_finite() { *x } else { 0.0 };
                if y.is_finite() {
                    ss += (x - y).powi(2);
                    n += 1.0;
                }
            }
            let rms = (ss / n).sqrt();
            eprintln!("{mine}.{a}: RMS {rms:.2} N of peak {peak:.0} N ({} samples)", n);
            assert!(n > 0.8 * t.len() as f64, "{mine}.{a}: too few finite samples");
            assert!(
                rms < 0.02 * peak,
                "{mine}.{a}: RMS {rms:.2} N is over 2 % of the peak {peak:.0} N"
            );
        }
    }
}

/// `[id] wrench_point = "hindfoot"` (METHODS §1.8) re-expresses each plate's foot wrench about
/// the foot body's origin: a different point and moment for the same wrench, so the joint
/// torques must equal those of the CoP application; and the applied moment about the
/// hindfoot must differ from the free moment (else nothing was moved).
#[test]
fn hindfoot_wrench_gives_the_same_torques() {
    let dir = tempfile::tempdir().unwrap();
    run_ok(&[
        "demo",
        dir.path().to_str().unwrap(),
        "--seed",
        "2",
        "--generator",
        "model",
    ]);
    let s = dir.path().join("session.toml");
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let read = |trial: &str, what: &str| {
        let id = stdout(&run_ok(&["show", sp, &format!("id/{trial}")]));
        parquet_io::read(std::path::Path::new(
            id.lines().find(|l| l.ends_with(&format!("{what}.parquet"))).unwrap(),
        ))
        .unwrap()
    };
    let (tau_cop, w_cop) = (read("walk_normal", "tau"), read("walk_normal", "foot_wrenches"));
    let text = std::fs::read_to_string(&s)
        .unwrap()
        .replace("[id]\n", "[id]\nwrench_point = \"hindfoot\"\n");
    std::fs::write(&s, text).unwrap();
    let o = run_ok(&["run", sp]);
    assert!(ran_nodes(&o).contains(&"id/walk_normal".to_string()));
    let (tau_h, w_h) = (read("walk_normal", "tau"), read("walk_normal", "foot_wrenches"));
    let mut moved = 0.0f64;
    for n in w_cop.names().iter().filter(|n| n.contains("torque_")) {
        let (a, b) = (w_cop.get(n).unwrap(), w_h.get(n).unwrap());
        moved = moved.max(a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max));
    }
    assert!(
        moved > 10.0,
        "hindfoot moments equal the free moments (max diff {moved} N m)"
    );
    let mut worst = (0.0f64, String::new());
    for n in &tau_cop.names()[1..] {
        let (a, b) = (tau_cop.get(n).unwrap(), tau_h.get(n).unwrap());
        let peak = a.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        let d = a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max) / peak;
        if d > worst.0 {
            worst = (d, n.clone());
        }
    }
    eprintln!(
        "hindfoot vs CoP application: worst torque difference {:.2e} of peak ({})",
        worst.0, worst.1
    );
    assert!(worst.0 < 1e-3, "{}: {:.2e} of peak", worst.1, worst.0);
}
