//! Bad input gives clear errors naming the file and the item.
mod common;
use common::*;

fn pipeline(tag: &str) -> Option<std::path::PathBuf> {
    let pipe = shared("opensim-models/Pipelines/Gait2354_Simbody")?;
    let dir = copy_dir(&pipe, &tmpdir(tag));
    std::fs::copy(
        pipe.join("OutputReference/subject01_simbody.osim"),
        dir.join("subject01_simbody.osim"),
    )
    .unwrap();
    Some(dir)
}

fn edit(path: &std::path::Path, from: &str, to: &str) {
    let s = std::fs::read_to_string(path).unwrap();
    assert!(s.contains(from), "{from} not in {}", path.display());
    std::fs::write(path, s.replacen(from, to, 1)).unwrap();
}

#[test]
fn marker_task_missing_from_trc() {
    let Some(dir) = pipeline("bad-marker") else { return };
    edit(&dir.join("subject01_walk1.trc"), "R.Heel", "R.HeelRenamed");
    let e = gaitlab_fit::run_ik_setup(&dir.join("subject01_Setup_IK.xml"))
        .unwrap_err()
        .to_string();
    eprintln!("{e}");
    assert!(
        e.contains("subject01_walk1.trc") && e.contains("'R.Heel'") && e.contains("not in the marker file"),
        "{e}"
    );
}

#[test]
fn setup_points_to_missing_model() {
    let Some(dir) = pipeline("bad-model") else { return };
    for (setup, run) in [
        ("subject01_Setup_IK.xml", 0),
        ("subject01_Setup_InverseDynamics.xml", 1),
        ("subject01_Setup_Scale.xml", 2),
    ] {
        let p = dir.join(setup);
        let s = std::fs::read_to_string(&p).unwrap();
        let s = s
            .replace("subject01_simbody.osim", "no_such_model.osim")
            .replace("gait2354_simbody.osim", "no_such_model.osim");
        std::fs::write(&p, s).unwrap();
        let e = match run {
            0 => gaitlab_fit::run_ik_setup(&p).unwrap_err(),
            1 => gaitlab_fit::run_id_setup(&p).unwrap_err(),
            _ => gaitlab_fit::run_scale_setup(&p).unwrap_err(),
        }
        .to_string();
        eprintln!("{e}");
        assert!(
            e.contains(setup)
                && e.contains("model_file")
                && e.contains("no_such_model.osim")
                && e.contains("does not exist"),
            "{e}"
        );
    }
}

#[test]
fn time_range_outside_data() {
    let Some(dir) = pipeline("bad-time") else { return };
    let p = dir.join("subject01_Setup_IK.xml");
    edit(
        &p,
        "<time_range> 0.4 1.6</time_range>",
        "<time_range> 10 11</time_range>",
    );
    let e = gaitlab_fit::run_ik_setup(&p).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(
        e.contains("subject01_walk1.trc") && e.contains("time range [10, 11]") && e.contains("outside the data"),
        "{e}"
    );
    let p = dir.join("subject01_Setup_InverseDynamics.xml");
    let s = std::fs::read_to_string(&p).unwrap();
    let s = s.replace("0.40000000       1.60000000", "20 30");
    std::fs::write(&p, s).unwrap();
    let e = gaitlab_fit::run_id_setup(&p).unwrap_err().to_string();
    eprintln!("{e}");
    assert!(
        e.contains("subject01_walk1_ik.mot") && e.contains("time range [20, 30]"),
        "{e}"
    );
}
