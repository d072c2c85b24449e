mod common;
use common::*;
use gaitlab_fit::io::read_series;

/// IK on OpenSim 4.6's scaled subject01 model with the shipped IK setup: per-coordinate RMS
/// against OpenSim's IK of the same model within 0.2 deg (0.2 mm for translations).
fn run_case(model: &str, reference: &str) {
    let (Some(pipe), Some(refd)) = (
        shared("opensim-models/Pipelines/Gait2354_Simbody"),
        shared("opensim-reference/gait2354_subject01"),
    ) else {
        return;
    };
    let dir = copy_dir(&pipe, &tmpdir("ik2354"));
    std::fs::copy(
        pipe.join(model)
            .exists()
            .then(|| pipe.join(model))
            .unwrap_or(refd.join(model)),
        dir.join("subject01_simbody.osim"),
    )
    .unwrap();
    let sum = gaitlab_fit::run_ik_setup(&dir.join("subject01_Setup_IK.xml")).unwrap();
    let (ours, _) = read_series(&sum.motion_file).unwrap();
    let (theirs, _) = read_series(&refd.join(reference)).unwrap();
    assert_eq!(ours.len(), theirs.len());
    let cmp = compare_columns(&ours, &theirs);
    let mut worst = 0.0f64;
    for (name, rms, mx) in &cmp {
        let tol = if name.ends_with("_tx") || name.ends_with("_ty") || name.ends_with("_tz") {
            0.0002
        } else {
            0.2
        };
        eprintln!("{name:20} rms {rms:.6} max {mx:.6} (tol {tol})");
        worst = worst.max(rms / tol);
        assert!(*rms < tol, "{name}: rms {rms} >= {tol}");
    }
    eprintln!(
        "IK: {} frames in {:.3} s ({:.3} ms/frame); marker RMS {:.4} m, max {:.4} m; worst rms/tol {worst:.3}",
        ours.len(),
        sum.wall_s,
        1e3 * sum.wall_s / ours.len() as f64,
        sum.marker_rms,
        sum.marker_max
    );
}

/// The shipped (OutputReference) scaled model vs OpenSim 4.6's IK on it.
#[test]
fn ik_matches_opensim_on_shipped_model() {
    run_case(
        "OutputReference/subject01_simbody.osim",
        "subject01_walk1_ik_refmodel.mot",
    );
}

/// OpenSim 4.6's own scaled model vs OpenSim 4.6's IK on it.
#[test]
fn ik_matches_opensim_on_opensim46_model() {
    run_case("subject01_simbody.osim", "subject01_walk1_ik.mot");
}
