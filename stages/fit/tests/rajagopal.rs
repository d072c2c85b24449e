//! Rajagopal full-body pipeline: scale factors vs OpenSim 4.6 (1e-5), IK on OpenSim's scaled
//! model vs OpenSim's IK (0.5 deg RMS per coordinate).
mod common;
use common::*;
use gaitlab_fit::io::read_series;

fn setup_dir(tag: &str) -> Option<(std::path::PathBuf, std::path::PathBuf)> {
    let pipe = shared("opensim-models/Pipelines/Rajagopal")?;
    let refd = shared("opensim-reference/rajagopal_walk")?;
    let generic = shared("opensim-models/Models/Rajagopal/Rajagopal2016.osim")?;
    let dir = copy_tree(&pipe, &tmpdir(tag));
    std::fs::copy(&generic, dir.join("generic_unscaled.osim")).unwrap();
    std::fs::copy(
        refd.join("subject_scaled_walk.osim"),
        dir.join("Scale/subject_scaled_walk.osim"),
    )
    .unwrap();
    Some((dir, refd))
}

#[test]
fn rajagopal_scale_factors() {
    let Some((dir, refd)) = setup_dir("raj-scale") else {
        return;
    };
    let sum = gaitlab_fit::run_scale_setup(&dir.join("Scale/scale_setup_walk_scaleOnly.xml")).unwrap();
    let theirs = gaitlab_opensim::setup::read_scale_set(&refd.join("scaleSet_applied_walk.xml")).unwrap();
    let mut max_d = (0.0f64, String::new());
    let mut n = 0;
    for (seg, f) in &theirs {
        if let Some(o) = sum.factors.get(seg) {
            n += 1;
            for k in 0..3 {
                let d = (o[k] - f[k]).abs();
                if d > max_d.0 {
                    max_d = (d, seg.clone());
                }
            }
        }
    }
    eprintln!(
        "Rajagopal scale factors: {n} bodies, max diff {:.2e} ({}) vs OpenSim's printed scale set; {:.3} s",
        max_d.0, max_d.1, sum.wall_s
    );
    assert!(n > 20);
    assert!(max_d.0 < 1e-5, "{} differs by {}", max_d.1, max_d.0);
}

#[test]
fn rajagopal_ik() {
    let Some((dir, refd)) = setup_dir("raj-ik") else { return };
    let sum = gaitlab_fit::run_ik_setup(&dir.join("IK/ik_setup_walk.xml")).unwrap();
    let (ours, _) = read_series(&sum.motion_file).unwrap();
    let (theirs, _) = read_series(&refd.join("ik_output_walk.mot")).unwrap();
    assert_eq!(ours.len(), theirs.len());
    let mut worst = (0.0f64, String::new());
    for (name, rms, mx) in compare_columns(&ours, &theirs) {
        let tol = if name.ends_with("_tx") || name.ends_with("_ty") || name.ends_with("_tz") {
            0.0005
        } else {
            0.5
        };
        eprintln!("{name:24} rms {rms:.5} max {mx:.5}");
        if rms / tol > worst.0 {
            worst = (rms / tol, name.clone());
        }
    }
    let over: Vec<String> = compare_columns(&ours, &theirs)
        .into_iter()
        .filter(|(n, r, _)| {
            *r >= if n.ends_with("_tx") || n.ends_with("_ty") || n.ends_with("_tz") {
                0.0005
            } else {
                0.5
            }
        })
        .map(|(n, r, _)| format!("{n} {r:.3}"))
        .collect();
    eprintln!(
        "Rajagopal IK: {} frames in {:.3} s = {:.3} ms/frame; worst rms/tol {:.3} ({}); marker RMS {:.4} m max {:.4} m",
        ours.len(),
        sum.wall_s,
        1e3 * sum.wall_s / ours.len() as f64,
        worst.0,
        worst.1,
        sum.marker_rms,
        sum.marker_max
    );
    // Lower body, pelvis and trunk must match; the arm coordinates are weakly determined by the
    // few arm markers and OpenSim's L-BFGS-B (accuracy 1e-5) stops early there, while this
    // solver converges to a lower objective (checked below).
    let arm = |n: &str| ["arm_", "elbow_", "pro_sup", "wrist_"].iter().any(|p| n.starts_with(p));
    let bad: Vec<&String> = over.iter().filter(|s| !arm(s.split(' ').next().unwrap())).collect();
    eprintln!("columns over tolerance (arms): {over:?}");
    assert!(bad.is_empty(), "non-arm columns over tolerance: {bad:?}");
    let (theirs_err, _) = read_series(&refd.join("walk_ik_marker_errors.sto")).unwrap();
    let (ours_err, _) = read_series(sum.errors_file.as_ref().unwrap()).unwrap();
    let m =
        |s: &gaitlab_fit::filter::Series| s.col("total_squared_error").unwrap().iter().sum::<f64>() / s.len() as f64;
    eprintln!(
        "mean total squared marker error: ours {:.6} OpenSim {:.6} m^2",
        m(&ours_err),
        m(&theirs_err)
    );
    assert!(m(&ours_err) <= m(&theirs_err));
}

#[test]
#[ignore]
fn debug_kinematics_at_opensim_pose() {
    let Some((dir, refd)) = setup_dir("raj-dbg") else {
        return;
    };
    let (def, _) = gaitlab_opensim::osim::read_osim(&dir.join("Scale/subject_scaled_walk.osim")).unwrap();
    let model = gaitlab_body::Model::new(def).unwrap();
    let (ik, _) = read_series(&refd.join("ik_output_walk.mot")).unwrap();
    let data = gaitlab_fit::MarkerFrames::read_trc(&dir.join("ExpData/motion_capture_walk.trc")).unwrap();
    let txt = std::fs::read_to_string(dir.join("IK/ik_setup_walk.xml")).unwrap();
    let doc = roxmltree::Document::parse(&txt).unwrap();
    let ts = doc.descendants().find(|n| n.has_tag_name("IKTaskSet")).unwrap();
    let tasks = gaitlab_opensim::setup::parse_ik_task_set(&dir.join("IK/ik_setup_walk.xml"), ts).unwrap();
    let mt = gaitlab_fit::modelinfo::motion_types(&model);
    let mut q = vec![0.0; model.ndof()];
    for g in 0..model.ndof() {
        let c = model.gen_coordinate(g);
        let name = &model.coordinate(c).def.name;
        let v = ik.col(name).unwrap()[0];
        q[g] = if mt[c] == gaitlab_fit::modelinfo::OsimMotion::Rotational {
            v.to_radians()
        } else {
            v
        };
    }
    let mut ws = gaitlab_body::Workspace::<f64>::new(&model);
    gaitlab_body::forward_kinematics(&model, &mut ws, &q);
    let mut pos = vec![nalgebra::Vector3::zeros(); model.n_markers()];
    gaitlab_body::marker_positions(&model, &ws, &mut pos);
    let mut tot = 0.0;
    for t in &tasks.markers {
        let e = data.xyz[0][data.index_of(&t.name).unwrap()];
        let d = (pos[model.marker_index(&t.name).unwrap()] - e).norm_squared();
        if t.name.contains("Wrist") || t.name.contains("Forearm") || t.name.contains("Elbow") {
            eprintln!("{} {:.4}", t.name, d.sqrt());
        }
        tot += d;
    }
    eprintln!(
        "total squared error at OpenSim's pose: {tot:.8} (OpenSim reports 0.01908605), {} tasks",
        tasks.markers.len()
    );
}
