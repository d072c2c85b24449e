mod common;
use common::*;
use gaitlab_opensim::setup::{format_g6, read_scale_set};

/// Shipped setup with the generic model beside it: scale factors equal OpenSim 4.6's scale
/// set (as printed, 6 significant digits) and placed markers within 2 mm of OpenSim 4.6's
/// scaled model.
#[test]
fn scale_matches_opensim() {
    let (Some(pipe), Some(refd), Some(generic)) = (
        shared("opensim-models/Pipelines/Gait2354_Simbody"),
        shared("opensim-reference/gait2354_subject01"),
        shared("opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim"),
    ) else {
        return;
    };
    let dir = copy_dir(&pipe, &tmpdir("scale2354"));
    std::fs::copy(&generic, dir.join("gait2354_simbody.osim")).unwrap();
    let sum = gaitlab_fit::run_scale_setup(&dir.join("subject01_Setup_Scale.xml")).unwrap();
    for m in &sum.measurements {
        eprintln!("measurement {:8} factor {:.9}", m.name, m.factor);
    }
    // factors vs OpenSim's printed scale set
    let theirs = read_scale_set(&refd.join("subject01_scaleSet_applied.xml")).unwrap();
    let ours = read_scale_set(&dir.join("subject01_scaleSet_applied.xml")).unwrap();
    assert_eq!(ours.len(), theirs.len(), "same segments");
    let mut max_raw = 0.0f64;
    for ((sa, fa), (sb, fb)) in ours.iter().zip(&theirs) {
        assert_eq!(sa, sb);
        for k in 0..3 {
            assert!((fa[k] - fb[k]).abs() <= 1e-6, "{sa}: {} vs {}", fa[k], fb[k]);
        }
        if let Some(f) = sum.factors.get(sa) {
            for k in 0..3 {
                assert_eq!(format_g6(f[k]), format_g6(fb[k]), "{sa} printed factor");
                max_raw = max_raw.max((f[k] - fb[k]).abs());
            }
        }
    }
    eprintln!("scale factors: printed values identical; full-precision vs printed max diff {max_raw:.2e}");
    // total mass
    let total: f64 = sum.model.bodies.iter().map(|b| b.mass).sum();
    assert!((total - 72.6).abs() < 1e-9, "mass {total}");
    // placed markers vs OpenSim 4.6's scaled + placed model
    let (rdef, _) = gaitlab_opensim::osim::read_osim(&refd.join("subject01_simbody.osim")).unwrap();
    let mut worst = (0.0f64, String::new());
    let mut sum_d = 0.0;
    for m in &rdef.markers {
        let ours = sum
            .model
            .markers
            .iter()
            .find(|x| x.name == m.name)
            .unwrap_or_else(|| panic!("marker {} missing", m.name));
        assert_eq!(ours.body, m.body);
        let d = (ours.offset - m.offset).norm();
        sum_d += d;
        if d > 0.002 {
            eprintln!("  marker {:16} on {:8} differs by {:.2} mm", m.name, m.body, 1e3 * d);
        }
        if d > worst.0 {
            worst = (d, m.name.clone());
        }
    }
    assert_eq!(rdef.markers.len(), sum.model.markers.len(), "marker count");
    eprintln!(
        "placed markers: max {:.3} mm ({}), mean (all) {:.3} mm over {}",
        1e3 * worst.0,
        worst.1,
        1e3 * sum_d / rdef.markers.len() as f64,
        rdef.markers.len()
    );
    assert!(worst.0 < 0.002, "marker {} off by {} m", worst.1, worst.0);
    // bodies: mass, com and inertia vs OpenSim's scaled model
    let mut dm = 0.0f64;
    let mut di = 0.0f64;
    let mut dc = 0.0f64;
    for b in &rdef.bodies {
        let o = sum.model.bodies.iter().find(|x| x.name == b.name).unwrap();
        dm = dm.max((o.mass - b.mass).abs());
        dc = dc.max((o.com - b.com).norm());
        di = di.max((o.inertia - b.inertia).abs().max());
    }
    eprintln!("bodies vs OpenSim: max |dmass| {dm:.2e} kg, |dcom| {dc:.2e} m, |dI| {di:.2e} kg m2");
    assert!(dm < 1e-9 && dc < 1e-9 && di < 1e-9);
    // joint frames vs OpenSim's scaled model
    let mut dj = 0.0f64;
    for j in &rdef.joints {
        let o = sum.model.joints.iter().find(|x| x.name == j.name).unwrap();
        dj = dj.max((o.parent_frame.translation - j.parent_frame.translation).norm());
        dj = dj.max((o.child_frame.translation - j.child_frame.translation).norm());
    }
    eprintln!("joint frames: max diff {dj:.2e} m");
    assert!(dj < 1e-9);
    // the written model reads back with the same markers
    let (wdef, _) = gaitlab_opensim::osim::read_osim(&dir.join("subject01_simbody.osim")).unwrap();
    for m in &wdef.markers {
        let o = sum.model.markers.iter().find(|x| x.name == m.name).unwrap();
        assert!((o.offset - m.offset).norm() < 1e-12);
    }
    for (a, b) in wdef.bodies.iter().zip(&sum.model.bodies) {
        assert!(
            (a.mass - b.mass).abs() < 1e-12 && (a.com - b.com).norm() < 1e-12,
            "written body {}",
            a.name
        );
    }
    let st = sum.static_pose.as_ref().unwrap();
    eprintln!(
        "static pose: marker RMS {:.4} m, max {:.4} m; {} markers moved; {:.3} s",
        st.rms,
        st.max,
        st.moved.len(),
        sum.wall_s
    );
}

#[test]
#[ignore]
fn debug_static_pose() {
    let (Some(pipe), Some(refd), Some(generic)) = (
        shared("opensim-models/Pipelines/Gait2354_Simbody"),
        shared("opensim-reference/gait2354_subject01"),
        shared("opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim"),
    ) else {
        return;
    };
    let dir = copy_dir(&pipe, &tmpdir("scale2354dbg"));
    std::fs::copy(&generic, dir.join("gait2354_simbody.osim")).unwrap();
    let sum = gaitlab_fit::run_scale_setup(&dir.join("subject01_Setup_Scale.xml")).unwrap();
    let (theirs, _) = gaitlab_fit::io::read_series(&refd.join("subject01_static_output.mot")).unwrap();
    let (ours, _) = gaitlab_fit::io::read_series(&dir.join("subject01_static_output.mot")).unwrap();
    for (k, n) in ours.names.iter().enumerate() {
        if n.ends_with("/value") {
            let t = theirs.col(n).map(|c| c[0]).unwrap_or(f64::NAN);
            eprintln!(
                "{n:50} ours {:10.6} theirs {:10.6} diff {:10.6}",
                ours.cols[k][0],
                t,
                ours.cols[k][0] - t
            );
        }
    }
    let st = sum.static_pose.unwrap();
    for (n, e) in st.marker_names.iter().zip(&st.marker_errors) {
        eprintln!("{n:20} {e:.5}");
    }
}
