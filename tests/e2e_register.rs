//! Issue 21, automatic marker registration through the pipeline: OpenSim's subject01 static and
//! walk (TRC, OpenSim's gait2354 marker names), `gaitlab init` (which turns `scale`, `register`
//! and `ik` on), run as written, then with OpenSim's IK weights, on the built-in model with nothing but the TRC's own marker names (the `[markers]`
//! mapping pairs the landmarks with the model's; every other marker is registered). The walk's
//! hip, knee and ankle flexion must be within 3° RMS of the IK with OpenSim's marker set mapped
//! by hand onto the same scaled model (each OpenSim marker on the body OpenSim's set names, its
//! offset placed on the same static pose), computed here with the fit library.

mod common;
use common::*;

use gaitlab_body::{MarkerDef, Model};
use gaitlab_fit::ik::{inverse_kinematics, CoordinateTarget, CoordinateTask, IkOptions, MarkerFrames, MarkerTask};
use gaitlab_fit::scale::{place_markers, PlacementSettings};
use gaitlab_pipeline::engine::parquet_io;

/// The same landmarks by hand: built-in model marker ↔ TRC label.
const BY_HAND: &[(&str, &str)] = &[
    ("RASI", "R.ASIS"),
    ("LASI", "L.ASIS"),
    ("SACR", "V.Sacral"),
    ("RHEE", "R.Heel"),
    ("LHEE", "L.Heel"),
    ("RTOE", "R.Toe.Tip"),
    ("LTOE", "L.Toe.Tip"),
    ("RKNE", "R.Knee.Lat"),
    ("LKNE", "L.Knee.Lat"),
    ("RANK", "R.Ankle.Lat"),
    ("LANK", "L.Ankle.Lat"),
    ("STRN", "Sternum"),
    ("RSHO", "R.Acromium"),
    ("LSHO", "L.Acromium"),
];

const HELD: [&str; 4] = ["subtalar_angle_r", "mtp_angle_r", "subtalar_angle_l", "mtp_angle_l"];

fn held() -> Vec<CoordinateTask> {
    HELD.iter()
        .map(|n| CoordinateTask {
            name: n.to_string(),
            weight: 1000.0,
            target: CoordinateTarget::Default,
        })
        .collect()
}

#[test]
fn registration_lets_ik_run_on_the_trcs_own_names_within_3_deg_of_opensims_set() {
    let Some(data) = shared_data() else { return };
    let pipe = data.join("opensim-models/Pipelines/Gait2354_Simbody");
    let dir = tempfile::tempdir().unwrap();
    for f in ["subject01_static.trc", "subject01_walk1.trc"] {
        std::fs::copy(pipe.join(f), dir.path().join(f)).unwrap();
    }
    run_ok(&["init", dir.path().to_str().unwrap()]);
    let s = dir.path().join("session.toml");
    let text = std::fs::read_to_string(&s)
        .unwrap()
        .replace("mass_kg = 70.0", "mass_kg = 72.6");
    // OpenSim's IK task set, by the TRC's names: its weights, 0 for markers it does not use
    let setup = std::fs::read_to_string(pipe.join("subject01_Setup_IK.xml")).unwrap();
    let task_set: Vec<(String, f64)> = opensim_ik_marker_tasks(&setup)
        .into_iter()
        .filter(|t| t.1)
        .map(|(n, _, w)| (n, w))
        .collect();
    let weights: Vec<String> = task_set.iter().map(|(n, w)| format!("\"{n}\" = {w}")).collect();
    let coords: Vec<String> = HELD.iter().map(|n| format!("{n} = 1000.0")).collect();
    // init turned scale, register and ik on (a static trial, a walk, another marker set): the
    // session runs as written, the subject's mass the one edit
    assert!(text.contains("[register]\nenabled = true"), "{text}");
    std::fs::write(&s, &text).unwrap();
    run_ok(&["run", s.to_str().unwrap()]);
    let plain = read_json(&show(&s, "ik/subject01_walk1", "summary.json"));
    println!("walk IK as init wrote the session: {plain}");
    assert!(plain["tasks"].as_u64().unwrap() >= 25, "{plain}");
    // then OpenSim's setup: its static window, its IK weights and held joints
    let text = text
        .replace(
            "[scale]\nenabled = true\n",
            &format!(
                "[scale]\nenabled = true\ntime_range_s = [1.0, 2.0]\ncoordinate_weights = {{ {}, lumbar_extension = 1000.0 }}\n",
                coords.join(", ")
            ),
        )
        .lines()
        .map(|l| {
            if l.starts_with("weights = ") {
                format!(
                    "default_weight = 0.0\nweights = {{ {} }}\ncoordinate_weights = {{ {} }}",
                    weights.join(", "),
                    coords.join(", ")
                )
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::write(&s, text).unwrap();
    run_ok(&["run", s.to_str().unwrap()]);

    // the registration report: the thigh and shank clusters on OpenSim's bodies
    let rep = read_json(&show(&s, "register/session", "registration.json"));
    let osim_set = gaitlab_opensim::setup::read_marker_set(&pipe.join("gait2354_Scale_MarkerSet.xml")).unwrap();
    let mut on_opensims_body = 0;
    for m in rep["markers"].as_array().unwrap() {
        let label = m["label"].as_str().unwrap();
        // the head markers are in the TRC, not in OpenSim's scale marker set
        let Some(o) = osim_set.iter().find(|o| o.name == label) else {
            continue;
        };
        println!(
            "{label:14} on {:8} (OpenSim: {:8}) flagged {}",
            m["body"], o.body, m["flagged"]
        );
        if label.contains("Thigh") || label.contains("Shank") || label.contains("Midfoot") {
            assert_eq!(m["body"], o.body.as_str(), "{label}");
        }
        on_opensims_body += usize::from(m["body"] == o.body.as_str());
    }
    assert!(on_opensims_body >= 14, "{on_opensims_body} markers on OpenSim's body");

    // issue 19's defect: the parameters of this walk (walking in place, no plates) come out;
    // the right foot's cycle of the GRF file (heel strikes 0.6183 s and 1.8533 s at 20 N) is
    // 1.235 s: cadence 97.2 steps/min
    let p = read_json(&show(&s, "parameters/subject01_walk1", "parameters.json"));
    let cadence = p["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|x| x["key"] == "cadence")
        .unwrap();
    let right: Vec<f64> = cadence["right"]["per_cycle"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    println!("cadence right {right:?}");
    assert!(
        !right.is_empty() && right.iter().all(|c| (c - 97.2).abs() < 3.0),
        "{right:?}"
    );

    // the pipeline's IK of the walk, on the TRC's names
    let q = parquet_io::read(&show(&s, "ik/subject01_walk1", "q.parquet")).unwrap();
    let summary = read_json(&show(&s, "ik/subject01_walk1", "summary.json"));
    println!("pipeline walk IK: {summary}");
    assert!(summary["tasks"].as_u64().unwrap() >= 25, "{summary}");

    // reference: OpenSim's set by hand on the pipeline's scaled model, placed on the static pose
    let (scaled, _) = gaitlab_opensim::load_model(show(&s, "scale/session", "model.osim").to_str().unwrap()).unwrap();
    let mut d = scaled.def().clone();
    d.markers.retain(|m| BY_HAND.iter().any(|(mm, _)| *mm == m.name));
    for m in d.markers.iter_mut() {
        m.name = BY_HAND.iter().find(|(mm, _)| *mm == m.name).unwrap().1.to_string();
    }
    for o in &osim_set {
        if !BY_HAND.iter().any(|(_, l)| *l == o.name) {
            d.markers.push(MarkerDef {
                fixed: false,
                ..o.clone()
            });
        }
    }
    let stat = MarkerFrames::read_trc(&pipe.join("subject01_static.trc")).unwrap();
    let walk = MarkerFrames::read_trc(&pipe.join("subject01_walk1.trc")).unwrap();
    let mut coordinates = held();
    coordinates.push(CoordinateTask {
        name: "lumbar_extension".into(),
        weight: 1000.0,
        target: CoordinateTarget::Value(0.0),
    });
    let weight = |n: &str| task_set.iter().find(|w| w.0 == n).map_or(0.0, |w| w.1);
    let placed = place_markers(
        &d,
        &stat,
        &PlacementSettings {
            time_range: [1.0, 2.0],
            markers: BY_HAND
                .iter()
                // the weight the pipeline's placement gives them ([scale] default_weight)
                .map(|(_, l)| MarkerTask {
                    name: l.to_string(),
                    weight: 1.0,
                })
                .collect(),
            coordinates,
            move_markers: true,
            method: gaitlab_fit::IkMethod::LevenbergMarquardt,
        },
    )
    .unwrap();
    let model = Model::new(placed.def).unwrap();
    let tasks: Vec<MarkerTask> = walk
        .names
        .iter()
        .filter(|n| model.marker_index(n).is_some() && weight(n) > 0.0)
        .map(|n| MarkerTask {
            name: n.clone(),
            weight: weight(n),
        })
        .collect();
    let n = walk.times.len();
    let theirs = inverse_kinematics(&model, &walk, &tasks, &held(), (0, n - 1), IkOptions::default(), None).unwrap();
    assert_eq!(q.get("time_s").unwrap().len(), n, "the pipeline fits every walk frame");

    let mut worst = 0.0f64;
    for c in [
        "hip_flexion_r",
        "hip_flexion_l",
        "knee_angle_r",
        "knee_angle_l",
        "ankle_angle_r",
        "ankle_angle_l",
    ] {
        let ours = q.get(c).unwrap();
        let k = theirs.coordinate_names.iter().position(|x| x == c).unwrap();
        let ss: f64 = (0..n).map(|f| (ours[f] - theirs.coordinates[f][k]).powi(2)).sum();
        let rms = (ss / n as f64).sqrt().to_degrees();
        println!("{c:16} registered (pipeline) vs OpenSim's set by hand: {rms:.2} deg RMS");
        worst = worst.max(rms);
    }
    println!(
        "walk IK marker RMS: pipeline {:.1} mm over {} tasks, OpenSim's set {:.1} mm over {} markers",
        1e3 * summary["marker_rms_m"].as_f64().unwrap(),
        summary["tasks"],
        1e3 * theirs.summary().0,
        theirs.marker_names.len()
    );
    assert!(worst < 3.0, "flexion differs by {worst:.2} deg RMS");
    // the registered markers fit the walk as well as OpenSim's set does
    assert!(
        summary["marker_rms_m"].as_f64().unwrap() < theirs.summary().0 + 0.002,
        "{summary}"
    );
}
