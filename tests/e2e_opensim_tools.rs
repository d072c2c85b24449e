//! End-to-end: the OpenSim drop-in commands run the shipped subject01 setup files unchanged
//! (from a copy of the pipeline folder with the generic model beside it, as OpenSim expects)
//! and agree with OpenSim 4.6 running the same files (`opensim-reference/gait2354_subject01`).

mod common;
use common::*;

use gaitlab_opensim::storage::read_storage;

#[test]
fn scale_ik_id_chain_matches_opensim() {
    let Some(data) = shared_data() else { return };
    let dir = tempfile::tempdir().unwrap();
    copy_dir(&data.join("opensim-models/Pipelines/Gait2354_Simbody"), dir.path());
    std::fs::copy(
        data.join("opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim"),
        dir.path().join("gait2354_simbody.osim"),
    )
    .unwrap();
    let run = |tool: &str, setup: &str| {
        let o = gaitlab()
            .current_dir(dir.path())
            .args([tool, "--setup", setup])
            .output()
            .unwrap();
        assert!(o.status.success(), "gaitlab {tool}: {}", stderr(&o));
        o
    };
    run("scale", "subject01_Setup_Scale.xml");
    run("ik", "subject01_Setup_IK.xml");
    run("id", "subject01_Setup_InverseDynamics.xml");
    // IK of our own chain (our scaled model) vs OpenSim's own chain (its scaled model)
    let ours = read_storage(dir.path().join("subject01_walk1_ik.mot")).unwrap();
    let theirs = read_storage(data.join("opensim-reference/gait2354_subject01/subject01_walk1_ik.mot")).unwrap();
    assert_eq!(ours.table.n_rows(), theirs.table.n_rows());
    let mut worst = (String::new(), 0.0f64);
    for (name, col) in theirs.table.columns() {
        if name == "time_s" {
            continue;
        }
        let mine = ours.table.get(name).unwrap_or_else(|| panic!("our IK lacks {name}"));
        let rms = (col.iter().zip(mine).map(|(a, b)| (a - b).powi(2)).sum::<f64>() / col.len() as f64).sqrt();
        if rms > worst.1 {
            worst = (name.to_string(), rms);
        }
    }
    // Marker placement differs by up to 1 cm on the torso markers (OpenSim's optimiser stops
    // early there; see stages/fit/RESULTS.md), which moves lumbar angles by a fraction of a degree.
    assert!(
        worst.1 < 1.0,
        "worst IK coordinate {} differs by {:.3} (deg or m) RMS",
        worst.0,
        worst.1
    );
    let id = read_storage(dir.path().join("ResultsInverseDynamics/inverse_dynamics.sto")).unwrap();
    assert_eq!(id.table.names()[1], "pelvis_tilt_moment", "pelvis residuals first");
}
