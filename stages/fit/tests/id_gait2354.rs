mod common;
use common::*;
use gaitlab_fit::io::read_series;

fn run_case(ik: &str, reference: &str, tol: f64) {
    let (Some(pipe), Some(refd)) = (
        shared("opensim-models/Pipelines/Gait2354_Simbody"),
        shared("opensim-reference/gait2354_subject01"),
    ) else {
        return;
    };
    let dir = copy_dir(&pipe, &tmpdir("id2354"));
    std::fs::copy(
        pipe.join("OutputReference/subject01_simbody.osim"),
        dir.join("subject01_simbody.osim"),
    )
    .unwrap();
    std::fs::copy(pipe.join(ik), dir.join("subject01_walk1_ik.mot")).unwrap();
    let sum = gaitlab_fit::run_id_setup(&dir.join("subject01_Setup_InverseDynamics.xml")).unwrap();
    let (ours, _) = read_series(&sum.output_file).unwrap();
    let (theirs, _) = read_series(&refd.join(reference)).unwrap();
    eprintln!(
        "rows ours {} theirs {}; first t {} vs {}; last {} vs {}",
        ours.len(),
        theirs.len(),
        ours.time[0],
        theirs.time[0],
        ours.time.last().unwrap(),
        theirs.time.last().unwrap()
    );
    assert_eq!(ours.len(), theirs.len());
    assert_eq!(ours.names, theirs.names, "column order");
    let mut worst = 0.0f64;
    for (name, rms, mx) in compare_columns(&ours, &theirs) {
        eprintln!("{name:28} rms {rms:.2e} max {mx:.2e}");
        worst = worst.max(rms);
    }
    for (l, r) in &sum.residual_rms {
        eprintln!("residual {l}: rms {r:.3}");
    }
    eprintln!(
        "ID: {} frames in {:.4} s; worst column RMS {worst:.6}",
        ours.len(),
        sum.wall_s
    );
    assert!(worst < tol, "worst column RMS {worst} >= {tol}");
}

/// ID with the inputs OpenSim's reference run used (shipped scaled model and shipped IK
/// motion `OutputReference/subject01_walk1_ik.mot`, the setup's 6 Hz low-pass).
#[test]
fn id_matches_opensim_with_reference_inputs() {
    run_case("OutputReference/subject01_walk1_ik.mot", "id_ref_inputs.sto", 1.0);
}
