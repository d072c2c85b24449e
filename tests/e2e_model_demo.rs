//! End-to-end on the model-driven demo (`gaitlab demo`, the default generator): every stage
//! runs, `ik` fits the built-in model to the generated markers and `id` gives the pelvis
//! residuals; crutch calibration, crutch forces, foot wrenches and the crutch weld against the
//! generator's truth.
//!
//! IK against the truth: every rotational coordinate within 1° RMS on every walk (normal
//! walking included), on the body alone (`ik`) and on the crutch-welded model (`ik_crutch`).

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

#[test]
fn model_driven_demo_runs_ik_and_id() {
    // two seeds (not tuned): the IK bounds are about the marker noise, not one draw of it
    for seed in [5, 11] {
        demo_runs_ik_and_id(seed);
    }
}

fn demo_runs_ik_and_id(seed: u64) {
    let (dir, s) = model_demo(seed);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let st = stdout(&run_ok(&["status", sp]));
    assert!(st.lines().all(|l| l.contains(" fresh")), "{st}");
    for trial in ["walk_pass", "walk_act40", "walk_act60", "walk_normal"] {
        let q = parquet_io::read(&show(&s, &format!("ik/{trial}"), "q.parquet")).unwrap();
        let truth = parquet_io::read(&dir.path().join(format!("truth/{trial}_q.parquet"))).unwrap();
        assert_eq!(q.n_rows(), truth.n_rows(), "one IK frame per generated frame");
        // the pelvis position is recovered to a few millimetres (lab z-up -> model y-up)
        for c in ["pelvis_tx", "pelvis_ty", "pelvis_tz"] {
            let (a, b) = (q.get(c).unwrap(), truth.get(c).unwrap());
            let rms = (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
            assert!(rms < 0.01, "{trial} {c}: {rms} m RMS from the truth");
        }
        // every rotational coordinate within 1° RMS of the truth with the generator's 0.5 mm
        // marker noise, on the body alone (`ik`) and with the crutches welded on (`ik_crutch`)
        // (seed 5, `ik`: mtp 0.79-0.82°, pro_sup 0.64-0.72°, the rest ≤ 0.72°)
        let crutches = trial != "walk_normal";
        let qc = crutches.then(|| parquet_io::read(&show(&s, &format!("ik_crutch/{trial}"), "q.parquet")).unwrap());
        for c in truth
            .names()
            .iter()
            .filter(|c| **c != "time_s" && !c.starts_with("pelvis_t"))
        {
            let rms_of = |q: &gaitlab_table::Table| {
                let (a, b) = (q.get(c).unwrap(), truth.get(c).unwrap());
                (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64)
                    .sqrt()
                    .to_degrees()
            };
            if q.get(c).is_none() {
                continue;
            }
            let body_only = rms_of(&q);
            eprintln!("seed {seed} {trial} {c}: ik {body_only:.3} deg RMS");
            assert!(
                body_only < 1.0,
                "seed {seed} {trial} {c}: ik {body_only:.2} deg RMS from the truth"
            );
            if let Some(qc) = &qc {
                let welded = rms_of(qc);
                assert!(
                    welded < 1.0,
                    "seed {seed} {trial} {c}: ik_crutch {welded:.2} deg RMS from the truth"
                );
            }
        }
        let tau = parquet_io::read(&show(&s, &format!("id/{trial}"), "tau.parquet")).unwrap();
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

/// The demo session's low-pass of plates and load cells (6 Hz, 3rd order, zero phase, as in
/// the thesis) applied to a truth column at the marker rate: what the stages' outputs are to
/// be compared with.
fn lowpass_as_the_session(x: &[f64]) -> Vec<f64> {
    let bw = gaitlab_mocap::signal::Butterworth::lowpass(3, 6.0, 100.0).unwrap();
    gaitlab_mocap::signal::filtfilt(x, &bw)
}

/// Crutch tip forces from the calibrated load cells (`crutch_calibration` on the demo's
/// calibration trial, `crutch_forces` on the PASS walk, whose crutch tips also land on the
/// plates) against the generator's true crutch loads through the session's filter, per crutch
/// and axis: the 2 % of the peak; measured (seed 6) 0.1 % on fx/fy, 0.03 % on fz.
/// (Before the stage took sync's filtered load cells,
/// raw-channel forces against the unfiltered truth measured 0.1-0.43 %, once the generator's
/// logger sampled the truth by a cubic instead of linearly, which had cost 2.7 % on fz.)
#[test]
fn crutch_forces_match_the_generators_truth() {
    let (dir, s) = model_demo(6);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let ours = parquet_io::read(&show(&s, "crutch_forces/walk_pass", "crutch_forces.parquet")).unwrap();
    let truth = parquet_io::read(&dir.path().join("truth/walk_pass_loads.parquet")).unwrap();
    assert_eq!(ours.n_rows(), truth.n_rows());
    for (mine, theirs) in [("r_crutch", "right_crutch"), ("l_crutch", "left_crutch")] {
        let peak = ["fx", "fy", "fz"]
            .iter()
            .flat_map(|a| truth.get(&format!("{theirs}.{a}")).unwrap().iter().map(|v| v.abs()))
            .fold(0.0f64, f64::max);
        for a in ["fx", "fy", "fz"] {
            let t: Vec<f64> = truth
                .get(&format!("{theirs}.{a}"))
                .unwrap()
                .iter()
                .map(|x| if x.is_finite() { *x } else { 0.0 })
                .collect();
            let t = &lowpass_as_the_session(&t);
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
    let (_dir, s) = model_demo(2);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let read = |trial: &str, what: &str| {
        parquet_io::read(&show(&s, &format!("id/{trial}"), &format!("{what}.parquet"))).unwrap()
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

/// `crutch_calibration` on the generated calibration trial (the session states no clock
/// offset for it, so the stage estimates it): per crutch, the fitted raw → tip-force matrix M
/// within 1 % (relative Frobenius) of the inverse of the generator's raw = A·F + b, the
/// offset within 1 N of −A⁻¹b, and the logger clock offset within one marker sample, on
/// several seeds (not tuned).
#[test]
fn crutch_calibration_recovers_the_generators_transforms_and_clock() {
    use nalgebra::{Matrix3, Vector3};
    for seed in [3u64, 9] {
        let (dir, s) = model_demo(seed);
        let sp = s.to_str().unwrap();
        let toml = std::fs::read_to_string(&s).unwrap();
        assert!(
            toml.contains("loadcell = { file = \"crutch_cal_crutches.csv\" }"),
            "{toml}"
        );
        run_ok(&["run", sp]);
        let cal = read_json(&show(&s, "crutch_calibration/session", ".json"));
        let truth = read_json(&dir.path().join("truth/crutch_cal.json"));
        let m3 = |v: &serde_json::Value| Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap());
        let v3 = |v: &serde_json::Value| Vector3::from_fn(|i, _| v[i].as_f64().unwrap());
        let true_offset = truth["loadcell_clock_offset_s"].as_f64().unwrap();
        let cells = truth["crutch_cells"].as_array().unwrap();
        assert_eq!(cells.len(), 2);
        for c in cal["crutches"].as_array().unwrap() {
            let name = c["crutch"]["name"].as_str().unwrap();
            // the session's crutch names vs the generator's contact elements
            let element = if name == "r_crutch" {
                "right_crutch"
            } else {
                "left_crutch"
            };
            let cell = cells.iter().find(|x| x["crutch"].as_str() == Some(element)).unwrap();
            // the stage's crutch frame is built from the markers (its template); the generator's
            // A acts in the crutch body frame: rotate by the Kabsch fit of the template onto the
            // body-frame marker positions (F_stage = R F_body)
            let markers: Vec<&str> = c["crutch"]["markers"]
                .as_array()
                .unwrap()
                .iter()
                .map(|m| m.as_str().unwrap())
                .collect();
            let body: Vec<Vector3<f64>> = markers.iter().map(|m| v3(&cell["frame_markers_m"][m])).collect();
            let tmpl: Vec<Vector3<f64>> = c["template_m"].as_array().unwrap().iter().map(v3).collect();
            let r = kabsch_rt(&body, &tmpl).0;
            let a_inv = r * m3(&cell["matrix"]).try_inverse().unwrap();
            let m = m3(&c["matrix"]);
            let err = (m - a_inv).norm() / a_inv.norm();
            let off_err = (v3(&c["offset"]) + a_inv * v3(&cell["offset"])).norm();
            let fit_err = body
                .iter()
                .zip(&tmpl)
                .map(|(b, t)| (r * (b - body[0]) - (t - tmpl[0])).norm())
                .fold(0.0, f64::max);
            assert!(fit_err < 1e-3, "{name}: template vs body markers {fit_err} m");
            let dt = (c["clock_offset_s"].as_f64().unwrap() - true_offset).abs();
            eprintln!(
                "seed {seed} {name}: |M - A^-1|/|A^-1| = {:.3} %, offset error {off_err:.3} N, clock error {:.3} ms, fit RMS {:.2} N, cond {:.2}",
                100.0 * err,
                1e3 * dt,
                c["fit_rms_n"].as_f64().unwrap(),
                c["condition_number"].as_f64().unwrap()
            );
            assert!(
                err < 0.01,
                "seed {seed} {name}: matrix {:.3} % from the truth",
                100.0 * err
            );
            assert!(off_err < 1.0, "seed {seed} {name}: offset {off_err} N from the truth");
            assert!(dt < 0.01, "seed {seed} {name}: clock offset {dt} s from the truth");
        }
    }
}

/// Rigid fit `b ≈ R a + t` (Kabsch).
fn kabsch_rt(
    a: &[nalgebra::Vector3<f64>],
    b: &[nalgebra::Vector3<f64>],
) -> (nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>) {
    let n = a.len() as f64;
    let (ma, mb) = (
        a.iter().sum::<nalgebra::Vector3<f64>>() / n,
        b.iter().sum::<nalgebra::Vector3<f64>>() / n,
    );
    let h: nalgebra::Matrix3<f64> = a.iter().zip(b).map(|(x, y)| (x - ma) * (y - mb).transpose()).sum();
    let svd = h.svd(true, true);
    let (u, vt) = (svd.u.unwrap(), svd.v_t.unwrap());
    let d = (vt.transpose() * u.transpose()).determinant().signum();
    let r = vt.transpose() * nalgebra::Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, d)) * u.transpose();
    (r, mb - r * ma)
}

/// `crutch_weld` over the orthosis walks (IK of the body, crutch poses from the crutch
/// markers) against the generator's weld of each crutch in its hand: position within 2 mm and
/// orientation within 1° (the numbers), per crutch. The stage's crutch frame is the
/// calibration's marker template; the truth is the crutch body's frame, related through the
/// rigid fit of the template onto the body-frame marker positions. The welded model it writes
/// reproduces the captured crutch markers from the body IK.
#[test]
fn crutch_weld_recovers_the_generators_weld() {
    use nalgebra::{Matrix3, Vector3};
    let (dir, s) = model_demo(7);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    let weld = read_json(&show(&s, "crutch_weld/session", ".json"));
    let cal = read_json(&show(&s, "crutch_calibration/session", ".json"));
    let truth = read_json(&dir.path().join("truth/walk_pass.json"));
    let m3 = |v: &serde_json::Value| Matrix3::from_fn(|i, j| v[i][j].as_f64().unwrap());
    let v3 = |v: &serde_json::Value| Vector3::from_fn(|i, _| v[i].as_f64().unwrap());
    let trials: Vec<&str> = weld["trials"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_str().unwrap())
        .collect();
    assert_eq!(trials, ["walk_pass", "walk_act40", "walk_act60"]);
    for c in weld["crutches"].as_array().unwrap() {
        let name = c["crutch"].as_str().unwrap();
        let element = if name == "r_crutch" {
            "right_crutch"
        } else {
            "left_crutch"
        };
        let tw = truth["crutch_welds"]
            .as_array()
            .unwrap()
            .iter()
            .find(|w| w["crutch"] == element)
            .unwrap();
        assert_eq!(c["parent_body"], tw["parent_body"]);
        let cc = cal["crutches"]
            .as_array()
            .unwrap()
            .iter()
            .find(|x| x["crutch"]["name"] == name)
            .unwrap();
        let markers: Vec<&str> = cc["crutch"]["markers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| m.as_str().unwrap())
            .collect();
        let body: Vec<Vector3<f64>> = markers.iter().map(|m| v3(&tw["frame_markers_m"][m])).collect();
        let tmpl: Vec<Vector3<f64>> = cc["template_m"].as_array().unwrap().iter().map(v3).collect();
        // template frame C in the body frame B: x_B = R_BC x_C + t_BC
        let (r_bc, t_bc) = kabsch_rt(&tmpl, &body);
        let (r_hb, t_hb) = (m3(&tw["rotation"]), v3(&tw["translation_m"]));
        let (r_true, t_true) = (r_hb * r_bc, r_hb * t_bc + t_hb);
        let (r, t) = (m3(&c["rotation"]), v3(&c["translation_m"]));
        let dp = (t - t_true).norm();
        let da = nalgebra::Rotation3::from_matrix(&(r.transpose() * r_true))
            .angle()
            .to_degrees();
        eprintln!(
            "{name}: weld position {:.2} mm, orientation {da:.3} deg from the truth ({} frames; per-frame spread {:.1} mm, {:.2} deg)",
            1e3 * dp,
            c["n_frames"],
            1e3 * c["translation_rms_m"].as_f64().unwrap(),
            c["rotation_rms_deg"].as_f64().unwrap()
        );
        assert!(dp < 0.002, "{name}: weld position {dp} m from the truth");
        assert!(da < 1.0, "{name}: weld orientation {da} deg from the truth");
    }
    // the welded model puts the crutch markers where the capture has them: forward kinematics
    // at PASS's IK coordinates against the synchronised crutch markers (lab z-up -> model y-up)
    let osim = show(&s, "crutch_weld/session", "model_with_crutches.osim");
    let (model, _) = gaitlab_opensim::load_model(osim.to_str().unwrap()).unwrap();
    let q = parquet_io::read(&show(&s, "ik/walk_pass", "q.parquet")).unwrap();
    let mk = parquet_io::read(&show(&s, "sync/walk_pass", "markers.parquet")).unwrap();
    let mut ws = gaitlab_body::Workspace::<f64>::new(&model);
    let mut pos = vec![Vector3::zeros(); model.n_markers()];
    for m in [
        "RCR1",
        "RCR2",
        "RCR3",
        "RCRUTCH_TIP",
        "LCR1",
        "LCR2",
        "LCR3",
        "LCRUTCH_TIP",
    ] {
        let k = model
            .marker_index(m)
            .unwrap_or_else(|| panic!("welded model lacks marker {m}"));
        let (mut ss, mut n) = (0.0, 0.0);
        for fr in (0..q.n_rows()).step_by(5) {
            let qv: Vec<f64> = model.dof_names().iter().map(|d| q.get(d).unwrap()[fr]).collect();
            gaitlab_body::forward_kinematics(&model, &mut ws, &qv);
            gaitlab_body::marker_positions(&model, &ws, &mut pos);
            let lab = [
                mk.get(&format!("{m}.x")).unwrap()[fr],
                mk.get(&format!("{m}.y")).unwrap()[fr],
                mk.get(&format!("{m}.z")).unwrap()[fr],
            ];
            if lab.iter().all(|v| v.is_finite()) {
                let meas = Vector3::new(lab[0], lab[2], -lab[1]);
                ss += (pos[k] - meas).norm_squared();
                n += 1.0;
            }
        }
        let rms = (ss / n).sqrt();
        eprintln!("welded model: {m} {:.1} mm RMS from the capture", 1e3 * rms);
        // the body IK's hand orientation scatters by ~1.4° (the weld's per-frame spread), which
        // the 0.94 m to the tip turns into up to ~2 cm; a wrong weld convention would be
        // decimetres off
        let limit = if m.contains("TIP") { 0.025 } else { 0.01 };
        assert!(rms < limit, "welded model: {m} {rms} m RMS from the capture");
    }
}

/// The feet's wrenches after `crutch_forces` removed the crutch loads from the plates the tips
/// stood on (the orthosis walks: tips land on the plates), against the generator's true foot
/// loads per plate (filtered as the session filters the plates): force components within 2 %
/// of the peak (RMS), and the frames flagged as inseparable reported; the plate gait events
/// (which use these plates) within 30 ms of the truth. Both plates, PASS and ACT40.
#[test]
fn foot_wrenches_after_crutch_subtraction_match_the_truth() {
    let (dir, s) = model_demo(4);
    let sp = s.to_str().unwrap();
    run_ok(&["run", sp]);
    for trial in ["walk_pass", "walk_act40"] {
        let feet = parquet_io::read(&show(&s, &format!("crutch_forces/{trial}"), "foot_plates.parquet")).unwrap();
        let truth = parquet_io::read(&dir.path().join(format!("truth/{trial}_loads.parquet"))).unwrap();
        assert_eq!(feet.n_rows(), truth.n_rows());
        let n = truth.n_rows();
        let mut crutch_frames = 0;
        for plate in 1..=3 {
            // true foot force on this plate (feet standing on it), and whether a tip is on it too
            let mut tf = vec![[0.0f64; 3]; n];
            for fr in 0..n {
                for e in ["left_foot", "right_foot"] {
                    if truth.get(&format!("{e}.plate")).unwrap()[fr] == plate as f64 {
                        for (k, a) in ["fx", "fy", "fz"].iter().enumerate() {
                            tf[fr][k] += truth.get(&format!("{e}.{a}")).unwrap()[fr];
                        }
                    }
                }
                if ["left_crutch", "right_crutch"]
                    .iter()
                    .any(|c| truth.get(&format!("{c}.plate")).unwrap()[fr] == plate as f64)
                {
                    crutch_frames += 1;
                }
            }
            // the session low-passes plates and load cells (6 Hz, 3rd order, zero phase, as in
            // the thesis), so the reference is the truth through the same filter; unfiltered
            // (cutoff 300/45 Hz) the same comparison measured 1.1-1.7 N RMS on fz, and 6-10 N
            // while the crutch loads were subtracted unfiltered
            for k in 0..3 {
                let col: Vec<f64> = tf.iter().map(|v| v[k]).collect();
                for (fr, v) in lowpass_as_the_session(&col).into_iter().enumerate() {
                    tf[fr][k] = v;
                }
            }
            let peak = tf.iter().flat_map(|v| v.iter().map(|x| x.abs())).fold(0.0f64, f64::max);
            assert!(peak > 300.0, "{trial} plate {plate}: no foot on it ({peak} N)");
            for (k, a) in ["fx", "fy", "fz"].iter().enumerate() {
                let o = feet.get(&format!("fp{plate}.{a}")).unwrap();
                let (mut ss, mut m) = (0.0, 0.0);
                for fr in 0..n {
                    if o[fr].is_finite() {
                        ss += (o[fr] - tf[fr][k]).powi(2);
                        m += 1.0;
                    }
                }
                let rms = (ss / m).sqrt();
                eprintln!("{trial} plate {plate} foot {a}: RMS {rms:.2} N of peak {peak:.0} N");
                assert!(m > 0.9 * n as f64, "{trial} plate {plate}: too few samples");
                assert!(
                    rms < 0.02 * peak,
                    "{trial} plate {plate} {a}: RMS {rms:.2} N over 2 % of {peak:.0} N"
                );
            }
        }
        assert!(
            crutch_frames > 40,
            "{trial}: the crutch tips never shared a plate ({crutch_frames} frames)"
        );
        // id loads the feet with these plates (crutch loads removed), not with the raw plates:
        // its applied vertical force (model y = lab z) is the feet's plate fz wherever applied
        let fw = parquet_io::read(&show(&s, &format!("id/{trial}"), "foot_wrenches.parquet")).unwrap();
        assert_eq!(fw.n_rows(), n);
        let mut applied = 0;
        for plate in 1..=3 {
            let (a, b) = (
                fw.get(&format!("fp{plate}_force_vy")).unwrap(),
                feet.get(&format!("fp{plate}.fz")).unwrap(),
            );
            for fr in 0..n {
                if a[fr] != 0.0 {
                    applied += 1;
                    assert!(
                        (a[fr] - b[fr]).abs() < 1e-9 * b[fr].abs().max(1.0),
                        "{trial} plate {plate} frame {fr}: id applies {} N, the feet's plate has {} N",
                        a[fr],
                        b[fr]
                    );
                }
            }
        }
        assert!(applied > n / 2, "{trial}: id applied foot loads in {applied} samples");
        // gait events from these plates (the feet's share where a tip stood on them): each
        // within 30 ms of the generator's event of the same kind and side
        let ev = read_json(&show(&s, &format!("events/{trial}"), ".json"));
        let tev = read_json(&dir.path().join(format!("truth/{trial}.json")));
        let plate_ev = plate_events_vs_truth(&ev, &tev);
        let n_plate = plate_ev.len();
        for (e, d) in plate_ev {
            let t = e["time_s"].as_f64().unwrap();
            eprintln!(
                "{trial}: {} {} {t:.3} s from {}: {:.1} ms from the truth",
                e["context"],
                e["label"],
                e["source"],
                1e3 * d
            );
            assert!(
                d < 0.03,
                "{trial}: {} {} at {t:.3} s is {d:.3} s from the truth",
                e["context"],
                e["label"]
            );
        }
        assert!(n_plate >= 4, "{trial}: only {n_plate} plate events");
        let flags = read_json(&show(&s, &format!("crutch_forces/{trial}"), "flags.json"));
        eprintln!(
            "{trial}: {} flagged frames, {crutch_frames} plate-frames with a tip",
            flags.as_array().unwrap().len()
        );
    }
}

/// A crutch session without a crutch-calibration trial plans: the crutch stages that need the
/// calibration (`crutch_forces`, `crutch_weld`, `ik_crutch`) are left out, not an error.
#[test]
fn crutch_session_without_calibration_trial_plans_without_crutch_stages() {
    let (_dir, s) = model_demo(8);
    let text = std::fs::read_to_string(&s).unwrap();
    let i = text.find("[[trial]]\nname = \"crutch_cal\"").unwrap();
    let j = i + 5 + text[i + 5..].find("[[trial]]").unwrap();
    std::fs::write(&s, format!("{}{}", &text[..i], &text[j..])).unwrap();
    let st = stdout(&run_ok(&["status", s.to_str().unwrap()]));
    assert!(st.contains("ik/walk_pass"), "{st}");
    for stage in ["crutch_calibration/", "crutch_forces/", "crutch_weld/", "ik_crutch/"] {
        assert!(
            !st.contains(stage),
            "{stage} planned without a calibration trial:\n{st}"
        );
    }
}
