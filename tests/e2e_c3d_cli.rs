//! End-to-end: `gaitlab c3d info` and `gaitlab c3d export` on real files, checked against
//! ezc3d 1.7.2's reading of the same files (`../shared/data/c3d/_ezc3d_reference/`) and by
//! reading the exported OpenSim files back.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

fn reference(data: &std::path::Path, name: &str) -> serde_json::Value {
    let p = data.join("c3d/_ezc3d_reference").join(format!("{name}.json"));
    serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
}

#[test]
fn info_json_matches_ezc3d_header() {
    let Some(data) = shared_data() else { return };
    let file = data.join("c3d/opensim-core/walking2.c3d");
    let out = run_ok(&["c3d", "info", file.to_str().unwrap(), "--json"]);
    let info: serde_json::Value = serde_json::from_str(&stdout(&out)).unwrap();
    let r = reference(&data, "walking2.c3d");
    assert_eq!(
        info["points"]["rate_hz"].as_f64().unwrap(),
        r["header"]["points"]["frame_rate"].as_f64().unwrap()
    );
    assert_eq!(
        info["analogs"]["rate_hz"].as_f64().unwrap(),
        r["header"]["analogs"]["frame_rate"].as_f64().unwrap()
    );
    let labels: Vec<&str> = info["points"]["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    let rl: Vec<&str> = r["points"]["labels"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap())
        .collect();
    assert_eq!(labels, rl);
    let plates = info["force_platforms"].as_array().unwrap();
    assert_eq!(plates.len(), 2);
    assert!(plates.iter().all(|p| p["type"] == 2));
}

#[test]
fn export_writes_opensim_files_and_tables_that_match_ezc3d() {
    let Some(data) = shared_data() else { return };
    let file = data.join("c3d/opensim-core/walking2.c3d");
    let out = tempfile::tempdir().unwrap();
    run_ok(&[
        "c3d",
        "export",
        file.to_str().unwrap(),
        "--out",
        out.path().to_str().unwrap(),
    ]);
    for f in [
        "markers.trc",
        "grf.mot",
        "markers.parquet",
        "analog.parquet",
        "forceplates.parquet",
        "events.json",
    ] {
        assert!(out.path().join(f).is_file(), "{f} missing");
    }
    let r = reference(&data, "walking2.c3d");
    let fp = parquet_io::read(&out.path().join("forceplates.parquet")).unwrap();
    assert_eq!(
        fp.n_rows() as u64,
        r["force_platforms"][0]["n_samples"].as_u64().unwrap()
    );
    for (pi, plate) in r["force_platforms"].as_array().unwrap().iter().enumerate() {
        for (sample, at) in plate["at"].as_object().unwrap() {
            let k: usize = sample.parse().unwrap();
            let f: Vec<f64> = at["force"]
                .as_array()
                .unwrap()
                .iter()
                .map(|v| v.as_f64().unwrap())
                .collect();
            for (c, axis) in ["fx", "fy", "fz"].iter().enumerate() {
                let got = fp.get(&format!("fp{}.{axis}", pi + 1)).unwrap()[k];
                assert!(
                    (got - f[c]).abs() <= 1e-4 * f[c].abs().max(1.0),
                    "plate {} sample {k} {axis}: {got} vs {}",
                    pi + 1,
                    f[c]
                );
            }
            let fz = fp.get(&format!("fp{}.fz", pi + 1)).unwrap()[k];
            if fz.abs() > 50.0 {
                let cop: Vec<f64> = at["cop"]
                    .as_array()
                    .unwrap()
                    .iter()
                    .map(|v| v.as_f64().unwrap() / 1000.0)
                    .collect();
                for (c, axis) in ["copx", "copy", "copz"].iter().enumerate() {
                    let got = fp.get(&format!("fp{}.{axis}", pi + 1)).unwrap()[k];
                    assert!(
                        (got - cop[c]).abs() < 1e-6,
                        "plate {} sample {k} {axis}: {got} vs {}",
                        pi + 1,
                        cop[c]
                    );
                }
            }
        }
    }
    // the TRC reads back with the same labels and values (mm in the file, m in the table)
    let trc = gaitlab_opensim::trc::read_trc(out.path().join("markers.trc")).unwrap();
    let m = parquet_io::read(&out.path().join("markers.parquet")).unwrap();
    assert_eq!(trc.n_frames, m.n_rows());
    let label = &trc.labels[5];
    let col = m.get(&format!("{label}.x")).unwrap();
    for f in [0, trc.n_frames / 2, trc.n_frames - 1] {
        let a = trc.get(f, 5)[0];
        assert!(
            (a.is_nan() && col[f].is_nan()) || (a - col[f]).abs() < 1e-6,
            "{label} frame {f}: {a} vs {}",
            col[f]
        );
    }
    let grf = gaitlab_opensim::storage::read_storage(out.path().join("grf.mot")).unwrap();
    assert!(grf.table.get("ground_force_1_vy").is_some());
    assert_eq!(grf.table.n_rows(), fp.n_rows());
}
