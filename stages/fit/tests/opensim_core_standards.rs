//! opensim-core's own regression standards (Applications/{IK,ID,Scale}/tests), with the
//! tolerances their C++ tests use.
mod common;
use common::*;
use gaitlab_fit::filter::Series;
use gaitlab_fit::io::read_series;

/// `CHECK_STORAGE_AGAINST_STANDARD`-like: per standard column, RMS of (ours interpolated
/// linearly at the standard's times − standard) over the common time span.
fn rms_vs_standard(ours: &Series, std: &Series) -> Vec<(String, f64)> {
    let (t0, t1) = (ours.time[0], *ours.time.last().unwrap());
    let mut out = vec![];
    for (k, name) in std.names.iter().enumerate() {
        let Some(c) = ours.col(name) else {
            out.push((name.clone(), f64::INFINITY));
            continue;
        };
        let (mut ss, mut n) = (0.0, 0);
        for (i, &t) in std.time.iter().enumerate() {
            if t < t0 - 1e-9 || t > t1 + 1e-9 {
                continue;
            }
            let j = ours.time.partition_point(|&x| x < t).min(ours.time.len() - 1);
            let v = if j == 0 || (ours.time[j] - t).abs() < 1e-12 {
                c[j]
            } else {
                let (ta, tb) = (ours.time[j - 1], ours.time[j]);
                c[j - 1] + (c[j] - c[j - 1]) * (t - ta) / (tb - ta)
            };
            let d = v - std.cols[k][i];
            ss += d * d;
            n += 1;
        }
        out.push((name.clone(), (ss / n.max(1) as f64).sqrt()));
    }
    out
}

#[test]
fn ik_standard() {
    let Some(res) = shared("opensim-core/Applications/IK/tests/resources") else {
        return;
    };
    let dir = copy_dir(&res, &tmpdir("std-ik"));
    let sum = gaitlab_fit::run_ik_setup(&dir.join("subject01_Setup_InverseKinematics.xml")).unwrap();
    let (ours, _) = read_series(&sum.motion_file).unwrap();
    let (std, _) = read_series(&dir.join("std_subject01_walk1_ik.mot")).unwrap();
    let mut worst = 0.0f64;
    for (n, r) in rms_vs_standard(&ours, &std) {
        worst = worst.max(r);
        assert!(r < 0.2, "{n}: rms {r} >= 0.2");
    }
    eprintln!(
        "IK standard: worst column RMS {worst:.4} (tol 0.2); {} frames",
        ours.len()
    );
}

#[test]
fn id_standard() {
    let Some(res) = shared("opensim-core/Applications/ID/tests/resources") else {
        return;
    };
    let dir = copy_dir(&res, &tmpdir("std-id"));
    let sum = gaitlab_fit::run_id_setup(&dir.join("subject01_Setup_InverseDynamics.xml")).unwrap();
    assert!(
        sum.output_file.ends_with("Results/subject01_InverseDynamics.sto"),
        "{}",
        sum.output_file.display()
    );
    let (ours, _) = read_series(&sum.output_file).unwrap();
    let (std, _) = read_series(&dir.join("std_subject01_InverseDynamics.sto")).unwrap();
    let mut worst = (0.0f64, String::new());
    for (n, r) in rms_vs_standard(&ours, &std) {
        if r > worst.0 {
            worst = (r, n.clone());
        }
        assert!(r < 2.0, "{n}: rms {r} >= 2.0");
    }
    eprintln!("ID standard: worst column RMS {:.4} ({}) (tol 2.0)", worst.0, worst.1);
}

#[test]
fn scale_standard() {
    let Some(res) = shared("opensim-core/Applications/Scale/tests/resources") else {
        return;
    };
    let dir = copy_dir(&res, &tmpdir("std-scale"));
    let sum = gaitlab_fit::run_scale_setup(&dir.join("subject01_Setup_Scale.xml")).unwrap();
    let theirs = gaitlab_opensim::setup::read_scale_set(&dir.join("std_subject01_scaleSet_applied.xml")).unwrap();
    let mut max_d = 0.0f64;
    for (seg, f) in &theirs {
        if let Some(o) = sum.factors.get(seg) {
            for k in 0..3 {
                max_d = max_d.max((o[k] - f[k]).abs());
            }
        }
    }
    eprintln!("Scale standard: max scale-factor diff {max_d:.2e} (std printed to 6 digits)");
    assert!(max_d < 5e-6);
    let (std, _) = gaitlab_opensim::osim::read_osim(&dir.join("std_subject01_simbody.osim")).unwrap();
    let mut worst = (0.0f64, String::new());
    let mut over = vec![];
    for m in &std.markers {
        let o = sum.model.markers.iter().find(|x| x.name == m.name).expect("marker");
        let d = (o.offset - m.offset).abs().max();
        if d > 1e-6 {
            over.push(format!("{} {:.2} mm", m.name, 1e3 * d));
        }
        if d > worst.0 {
            worst = (d, m.name.clone());
        }
    }
    eprintln!(
        "Scale standard: markers max |d| {:.3} mm ({}); over 1e-6: {}/{} {:?}",
        1e3 * worst.0,
        worst.1,
        over.len(),
        std.markers.len(),
        over
    );
    assert_eq!(std.markers.len(), sum.model.markers.len());
    // testScale.cpp: compareModelToStandard(..., 1.0e-6) on every marker location
    assert!(over.is_empty(), "markers over the C++ test's 1e-6 m: {over:?}");
}
