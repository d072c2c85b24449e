//! End-to-end: the `ik` stage on OpenSim's subject01 walk (TRC, y up) with OpenSim's shipped
//! scaled model and the IK task weights of `subject01_Setup_IK.xml` agrees with OpenSim 4.6's
//! IK of the same model (`subject01_walk1_ik_refmodel.mot`) to 0.2° / 0.2 mm RMS per coordinate.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

#[test]
fn ik_stage_matches_opensim_on_subject01() {
    let Some(data) = shared_data() else { return };
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let setup = std::fs::read_to_string(pipe.join("subject01_Setup_IK.xml")).unwrap();
    let mut weights = String::new();
    let mut exclude = Vec::new();
    for block in setup.split("<IKMarkerTask").skip(1) {
        let name = block.split('"').nth(1).unwrap();
        let apply = block.split("<apply>").nth(1).is_none_or(|s| s.trim_start().starts_with("true"));
        let w: f64 = block.split("<weight>").nth(1).and_then(|s| s.split('<').next()).and_then(|s| s.trim().parse().ok()).unwrap_or(1.0);
        if apply {
            weights.push_str(&format!("\"{name}\" = {w}\n"));
        } else {
            exclude.push(format!("\"{name}\""));
        }
    }
    let mut coords = String::new();
    for block in setup.split("<IKCoordinateTask").skip(1) {
        let name = block.split('"').nth(1).unwrap();
        let w: f64 = block.split("<weight>").nth(1).and_then(|s| s.split('<').next()).and_then(|s| s.trim().parse().ok()).unwrap();
        assert!(block.contains("default_value"), "{name}: only default-value coordinate tasks are used here");
        coords.push_str(&format!("\"{name}\" = {w}\n"));
    }
    let dir = tempfile::tempdir().unwrap();
    let s = dir.path().join("session.toml");
    std::fs::write(
        &s,
        format!(
            r#"[subject]
id = "subject01"
mass_kg = 72.6
height_m = 1.8

[model]
source = "{}"
variant = "none"

[[trial]]
name = "walk1"
kind = "walk"
files = ["{}"]

[events]
vertical_axis = "y"
left_heel = "L.Heel"
right_heel = "R.Heel"
left_toe = "L.Toe.Tip"
right_toe = "R.Toe.Tip"

[ik]
enabled = true
default_weight = 0.0
exclude = [{}]

[ik.weights]
{weights}
[ik.coordinate_weights]
{coords}"#,
            pipe.join("OutputReference/subject01_simbody.osim").display(),
            pipe.join("subject01_walk1.trc").display(),
            exclude.join(", ")
        ),
    )
    .unwrap();
    // only the stages this check needs (the gait parameters would want this lab's marker names)
    run_ok(&["run", s.to_str().unwrap(), "--only", "ingest", "--only", "sync", "--only", "ik"]);
    let q = stdout(&run_ok(&["show", s.to_str().unwrap(), "ik/walk1"]));
    let qpath = q.lines().find(|l| l.ends_with("q.parquet")).unwrap();
    let ours = parquet_io::read(std::path::Path::new(qpath)).unwrap();
    let theirs = gaitlab_mocap::opensim_io::read_storage(data.join("opensim-reference/gait2354_subject01/subject01_walk1_ik_refmodel.mot")).unwrap();
    let t_ours = ours.get("time_s").unwrap();
    let t_ref = theirs.table.get("time_s").unwrap();
    let rows: Vec<usize> = t_ref
        .iter()
        .map(|t| (0..t_ours.len()).min_by(|&a, &b| (t_ours[a] - t).abs().partial_cmp(&(t_ours[b] - t).abs()).unwrap()).unwrap())
        .collect();
    let mut worst = (String::new(), 0.0f64);
    for (name, col) in theirs.table.columns() {
        if name == "time_s" {
            continue;
        }
        let Some(mine) = ours.get(name) else { panic!("ik lacks {name}") };
        let translational = name.ends_with("_tx") || name.ends_with("_ty") || name.ends_with("_tz");
        let rms = (col
            .iter()
            .zip(&rows)
            .map(|(r, &i)| {
                let v = if translational { mine[i] } else { mine[i].to_degrees() };
                (v - r).powi(2)
            })
            .sum::<f64>()
            / col.len() as f64)
            .sqrt();
        let rms = if translational { rms * 1000.0 } else { rms };
        if rms > worst.1 {
            worst = (name.to_string(), rms);
        }
    }
    assert!(worst.1 < 0.2, "worst coordinate {}: {:.4} (deg or mm) RMS", worst.0, worst.1);
}
