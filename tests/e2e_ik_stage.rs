//! End-to-end: the `ik` stage on OpenSim's subject01 walk (TRC, y up) with OpenSim's shipped
//! scaled model and the IK task weights of `subject01_Setup_IK.xml` agrees with OpenSim 4.6's
//! IK of the same model (`subject01_walk1_ik_refmodel.mot`) to 0.2° / 0.2 mm RMS per coordinate.

mod common;
use common::*;

use gaitlab_pipeline::engine::parquet_io;

fn subject01_session(data: &std::path::Path) -> (tempfile::TempDir, std::path::PathBuf) {
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    subject01_session_with(data, &pipe.join("subject01_walk1_grf.xml"))
}

/// The subject01 session with `loads` as the walk's ExternalLoads XML.
fn subject01_session_with(data: &std::path::Path, loads: &std::path::Path) -> (tempfile::TempDir, std::path::PathBuf) {
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let setup = std::fs::read_to_string(pipe.join("subject01_Setup_IK.xml")).unwrap();
    let mut weights = String::new();
    let mut exclude = Vec::new();
    for (name, apply, w) in opensim_ik_marker_tasks(&setup) {
        if apply {
            weights.push_str(&format!("\"{name}\" = {w}\n"));
        } else {
            exclude.push(format!("\"{name}\""));
        }
    }
    let mut coords = String::new();
    for block in setup.split("<IKCoordinateTask").skip(1) {
        let name = block.split('"').nth(1).unwrap();
        let w: f64 = block
            .split("<weight>")
            .nth(1)
            .and_then(|s| s.split('<').next())
            .and_then(|s| s.trim().parse().ok())
            .unwrap();
        assert!(
            block.contains("default_value"),
            "{name}: only default-value coordinate tasks are used here"
        );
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
external_loads = "{}"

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

[id]
enabled = true
lowpass_hz = 6.0

[ik.weights]
{weights}
[ik.coordinate_weights]
{coords}"#,
            pipe.join("OutputReference/subject01_simbody.osim").display(),
            pipe.join("subject01_walk1.trc").display(),
            loads.display(),
            exclude.join(", ")
        ),
    )
    .unwrap();
    // only the stages these checks need (the gait parameters would want this lab's marker names)
    run_ok(&[
        "run",
        s.to_str().unwrap(),
        "--only",
        "ingest",
        "--only",
        "sync",
        "--only",
        "ik",
        "--only",
        "markers",
        "--only",
        "events",
        "--only",
        "id",
    ]);
    (dir, s)
}

#[test]
fn ik_stage_matches_opensim_on_subject01() {
    let Some(data) = shared_data() else { return };
    let (_dir, s) = subject01_session(&data);
    let q = stdout(&run_ok(&["show", s.to_str().unwrap(), "ik/walk1"]));
    let qpath = q.lines().find(|l| l.ends_with("q.parquet")).unwrap();
    let ours = parquet_io::read(std::path::Path::new(qpath)).unwrap();
    let theirs = gaitlab_opensim::storage::read_storage(
        data.join("opensim-reference/gait2354_subject01/subject01_walk1_ik_refmodel.mot"),
    )
    .unwrap();
    let t_ours = ours.get("time_s").unwrap();
    let t_ref = theirs.table.get("time_s").unwrap();
    let rows: Vec<usize> = t_ref
        .iter()
        .map(|t| {
            (0..t_ours.len())
                .min_by(|&a, &b| (t_ours[a] - t).abs().partial_cmp(&(t_ours[b] - t).abs()).unwrap())
                .unwrap()
        })
        .collect();
    let mut worst = (String::new(), 0.0f64);
    for (name, col) in theirs.table.columns() {
        if name == "time_s" {
            continue;
        }
        let Some(mine) = ours.get(name) else {
            panic!("ik lacks {name}")
        };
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
    assert!(
        worst.1 < 0.2,
        "worst coordinate {}: {:.4} (deg or mm) RMS",
        worst.0,
        worst.1
    );
}

/// The `id` stage on the same trial, with the trial's OpenSim ExternalLoads file, agrees with
/// OpenSim 4.6's ID tool run on OpenSim's IK of the same model (`id_ref_inputs.sto`), away from
/// the filter's edges (our IK spans the whole capture, OpenSim's 0.4-1.6 s).
/// Issue 19's defect: `id` keyed on the ExternalLoads XML but not on the GRF `.mot` it names,
/// so editing the `.mot` did not rerun `id`.
#[test]
fn id_reruns_when_the_grf_file_its_external_loads_names_changes() {
    let Some(data) = shared_data() else { return };
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let grf = tempfile::tempdir().unwrap();
    for f in ["subject01_walk1_grf.xml", "subject01_walk1_grf.mot"] {
        std::fs::copy(pipe.join(f), grf.path().join(f)).unwrap();
    }
    let (_dir, s) = subject01_session_with(&data, &grf.path().join("subject01_walk1_grf.xml"));
    let sp = s.to_str().unwrap();
    let only = [
        "--only", "ingest", "--only", "sync", "--only", "markers", "--only", "events", "--only", "ik", "--only", "id",
    ];
    let again = run_ok(&[&["run", sp][..], &only[..]].concat());
    assert!(
        !ran_nodes(&again).contains(&"id/walk1".to_string()),
        "{}",
        stderr(&again)
    );
    // scale every force of the GRF file by 2 (a recalibrated plate): the torques change
    let mot = grf.path().join("subject01_walk1_grf.mot");
    let text = std::fs::read_to_string(&mot).unwrap();
    let (head, body) = text.split_once("endheader").unwrap();
    let body: Vec<String> = body
        .lines()
        .map(|l| {
            let v: Vec<String> = l
                .split_whitespace()
                .enumerate()
                .map(|(k, x)| match x.parse::<f64>() {
                    Ok(f) if k > 0 => format!("{}", 2.0 * f),
                    _ => x.to_string(),
                })
                .collect();
            v.join("\t")
        })
        .collect();
    std::fs::write(&mot, format!("{head}endheader{}\n", body.join("\n"))).unwrap();
    let st = stdout(&run_ok(&["status", sp]));
    assert!(
        st.lines().any(|l| l.starts_with("id/walk1") && l.contains("stale")),
        "{st}"
    );
    let after = run_ok(&[&["run", sp][..], &only[..]].concat());
    assert!(
        ran_nodes(&after).contains(&"id/walk1".to_string()),
        "{}",
        stderr(&after)
    );
    assert!(
        !ran_nodes(&after).contains(&"ik/walk1".to_string()),
        "{}",
        stderr(&after)
    );
}

#[test]
fn id_stage_matches_opensim_on_subject01() {
    let Some(data) = shared_data() else { return };
    let (_dir, s) = subject01_session(&data);
    let tau = stdout(&run_ok(&["show", s.to_str().unwrap(), "id/walk1"]));
    let tpath = tau.lines().find(|l| l.ends_with("tau.parquet")).unwrap();
    let ours = parquet_io::read(std::path::Path::new(tpath)).unwrap();
    let theirs =
        gaitlab_opensim::storage::read_storage(data.join("opensim-reference/gait2354_subject01/id_ref_inputs.sto"))
            .unwrap();
    let t_ours = ours.get("time_s").unwrap();
    let t_ref = theirs.table.get("time_s").unwrap();
    let mut worst = (String::new(), 0.0f64);
    for (name, col) in theirs.table.columns() {
        if name == "time_s" {
            continue;
        }
        let mine = ours.get(name).unwrap_or_else(|| panic!("id lacks {name}"));
        let (mut ss, mut n) = (0.0, 0.0);
        for (k, &t) in t_ref.iter().enumerate() {
            if !(0.6..=1.4).contains(&t) {
                continue;
            }
            let i = (0..t_ours.len())
                .min_by(|&a, &b| (t_ours[a] - t).abs().partial_cmp(&(t_ours[b] - t).abs()).unwrap())
                .unwrap();
            if (t_ours[i] - t).abs() > 0.006 {
                continue;
            }
            ss += (mine[i] - col[k]).powi(2);
            n += 1.0;
        }
        let rms = (ss / n).sqrt();
        if rms > worst.1 {
            worst = (name.to_string(), rms);
        }
    }
    eprintln!("worst ID column {}: {:.3} RMS", worst.0, worst.1);
    assert!(
        worst.1 < 1.0,
        "worst ID column {}: {:.3} N·m (or N) RMS",
        worst.0,
        worst.1
    );
}

/// `track` on subject01 through the pipeline, every step gaitlab's own: the generic gait2354
/// model scaled by the `scale` stage with the lab's `subject01_Setup_Scale.xml`, IK of the whole
/// walk, and OpenSim's ExternalLoads; the cycle is heel strike to heel strike of one foot from
/// the GRF file. D2 converges at full residual reduction within the issue's RMSE bounds (≤ 2°,
/// ≤ 1 cm mean), and the formulation study (`[track] study = "all"`) converges in all eight
/// formulations A1–D2 at full reduction (residual RMS reduced ≥ 95 % on average).
#[test]
fn track_stage_on_a_whole_subject01_cycle() {
    let Some(data) = shared_data() else { return };
    let (_dir, s) = subject01_session(&data);
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let text = std::fs::read_to_string(&s).unwrap().replace(
        &pipe
            .join("OutputReference/subject01_simbody.osim")
            .display()
            .to_string(),
        &data
            .join("opensim-models/Models/Gait2354_Simbody/gait2354_simbody.osim")
            .display()
            .to_string(),
    );
    std::fs::write(
        &s,
        format!(
            "{text}\n[[trial]]\nname = \"static\"\nkind = \"static\"\nfiles = [\"{}\"]\n\n[scale]\nenabled = true\nsetup = \"{}\"\nopensim_compatible = true\n\n[track]\nenabled = true\nstudy = \"all\"\n",
            pipe.join("subject01_static.trc").display(),
            pipe.join("subject01_Setup_Scale.xml").display()
        ),
    )
    .unwrap();
    let sp = s.to_str().unwrap();
    let mut args = vec!["run", sp];
    for st in ["ingest", "sync", "markers", "events", "scale", "ik", "id", "track"] {
        args.extend(["--only", st]);
    }
    let o = run_ok(&args);
    assert!(ran_nodes(&o).contains(&"scale/session".to_string()), "{}", stderr(&o));
    assert!(ran_nodes(&o).contains(&"track/walk1".to_string()), "{}", stderr(&o));
    let sum = read_json(&show(&s, "track/walk1", "summary.json"));
    eprintln!("{sum}");
    // measured: 20 iterations, 4.8 s, 95.03 %, 0.30 deg, 0.12 cm (gaitlab-scaled model)
    assert_eq!(sum["status"], "converged");
    // right heel strike 0.6183 s -> 1.8533 s in subject01_walk1_grf.mot (> 20 N)
    let (t0, t1) = (sum["t0"].as_f64().unwrap(), sum["tf"].as_f64().unwrap());
    assert!(
        (t0 - 0.6183).abs() < 1e-3 && (t1 - 1.8533).abs() < 1e-3,
        "cycle {t0}-{t1}"
    );
    assert_eq!(sum["cycle"]["side"], "calcn_r");
    assert!(sum["residual_reduction_percent_mean"].as_f64().unwrap() >= 95.0);
    assert!(sum["rmse_deg_mean"].as_f64().unwrap() <= 2.0);
    assert!(sum["rmse_cm_mean"].as_f64().unwrap() <= 1.0);
    let study = read_json(&show(&s, "track/walk1", "formulation_study.json"));
    let md = std::fs::read_to_string(show(&s, "track/walk1", "formulation_study.md")).unwrap();
    eprintln!("{md}");
    let rows = study["rows"].as_array().expect("study rows");
    let names: Vec<&str> = rows.iter().map(|r| r["formulation"].as_str().unwrap()).collect();
    assert_eq!(names, ["A1", "A2", "B1", "B2", "C1", "C2", "D1", "D2"]);
    for r in rows {
        assert_eq!(r["status"], "converged", "{}: {}", r["formulation"], r["status"]);
        assert!(
            r["residual_reduction_percent_mean"].as_f64().unwrap() >= 95.0,
            "{}: {}",
            r["formulation"],
            r["residual_reduction_percent_mean"]
        );
    }
}
