//! Marker registration on OpenSim's subject01 (Gait2354_Simbody pipeline) with the built-in
//! model: only the landmarks are corresponded by hand; every other TRC marker is registered
//! (body and offset), then IK of the walk on the registered model is compared with IK on the
//! same model carrying OpenSim's marker set mapped by hand.
mod common;
use common::*;
use gaitlab_body::{builtin, MarkerDef, Model, ModelDef};
use gaitlab_fit::ik::{inverse_kinematics, CoordinateTarget, CoordinateTask, IkOptions, MarkerFrames, MarkerTask};
use gaitlab_fit::register::{register, with_model_names, Landmark, RegisterOptions, Registration};
use gaitlab_fit::scale::{compute_scale_factors, place_markers, scale_model_def, PlacementSettings};
use gaitlab_opensim::setup::{Measurement, ScaleSettings, ScalingStep};
use nalgebra::Vector3;
use std::path::Path;

/// Static window of OpenSim's scale setup, IK window of its IK setup, subject mass.
const STATIC_S: [f64; 2] = [1.0, 2.0];
const WALK_S: [f64; 2] = [0.4, 1.6];
const MASS_KG: f64 = 72.6;

/// Built-in model marker ↔ subject01 label, IK weight: OpenSim's subject01 IK setup (the
/// knee and ankle markers, absent from the walk, as the pelvis ones: their class in the scale
/// setup). The built-in model has no sacral marker: `SACR` is added at the midpoint of its
/// PSIS markers (the usual sacral-marker convention).
const LANDMARKS: [(&str, &str, f64); 14] = [
    ("RASI", "R.ASIS", 10.0),
    ("LASI", "L.ASIS", 10.0),
    ("SACR", "V.Sacral", 10.0),
    ("RKNE", "R.Knee.Lat", 10.0),
    ("LKNE", "L.Knee.Lat", 10.0),
    ("RANK", "R.Ankle.Lat", 10.0),
    ("LANK", "L.Ankle.Lat", 10.0),
    ("RHEE", "R.Heel", 10.0),
    ("LHEE", "L.Heel", 10.0),
    ("RTOE", "R.Toe.Tip", 10.0),
    ("LTOE", "L.Toe.Tip", 10.0),
    ("STRN", "Sternum", 1.0),
    ("RSHO", "R.Acromium", 0.5),
    ("LSHO", "L.Acromium", 0.5),
];

fn landmarks() -> Vec<Landmark> {
    LANDMARKS
        .iter()
        .map(|(m, l, w)| Landmark::new(m, l).with_weight(*w))
        .collect()
}

/// The built-in model with `SACR`.
fn builtin_with_sacrum() -> ModelDef {
    let mut d = builtin::fullbody_def();
    let off = |n: &str| d.markers.iter().find(|m| m.name == n).unwrap().offset;
    let sacr = 0.5 * (off("RPSI") + off("LPSI"));
    d.markers.push(MarkerDef {
        name: "SACR".into(),
        body: "pelvis".into(),
        offset: sacr,
        fixed: false,
    });
    d
}

/// Measurement-based scaling with the landmarks only (OpenSim's subject01 measurements where
/// the built-in model has the markers: ASIS–ASIS, ASIS–knee, knee–ankle, heel–toe; the torso
/// and arms by sacrum–acromion), on the static trial renamed to model names.
fn scale_to_subject(def: &ModelDef, stat: &MarkerFrames) -> ModelDef {
    let model = Model::new(def.clone()).unwrap();
    let meas = |name: &str, pairs: &[(&str, &str)], bodies: &[&str]| Measurement {
        name: name.into(),
        apply: true,
        marker_pairs: pairs.iter().map(|(a, b)| (a.to_string(), b.to_string())).collect(),
        bodies: bodies.iter().map(|b| (b.to_string(), vec![0, 1, 2])).collect(),
    };
    let mut measurements = vec![
        meas("pelvis", &[("RASI", "LASI")], &["pelvis"]),
        meas(
            "torso",
            &[("SACR", "RSHO"), ("SACR", "LSHO")],
            &[
                "torso",
                "humerus_r",
                "ulna_r",
                "radius_r",
                "hand_r",
                "humerus_l",
                "ulna_l",
                "radius_l",
                "hand_l",
            ],
        ),
    ];
    for (s, u) in [("r", "R"), ("l", "L")] {
        let p = |a: &str, b: &str| (format!("{u}{a}"), format!("{u}{b}"));
        let pair = |a, b| {
            let (x, y) = p(a, b);
            vec![(x, y)]
        };
        let body = |b: &str| (format!("{b}_{s}"), vec![0, 1, 2]);
        let m = |name: &str, pairs: Vec<(String, String)>, bodies: Vec<(String, Vec<usize>)>| Measurement {
            name: format!("{name}_{s}"),
            apply: true,
            marker_pairs: pairs,
            bodies,
        };
        measurements.push(m("thigh", pair("ASI", "KNE"), vec![body("femur")]));
        measurements.push(m("shank", pair("KNE", "ANK"), vec![body("tibia")]));
        measurements.push(m(
            "foot",
            pair("HEE", "TOE"),
            vec![body("talus"), body("calcn"), body("toes")],
        ));
    }
    let settings = ScaleSettings {
        order: vec![ScalingStep::Measurements],
        measurements,
        manual: vec![],
        time_range: STATIC_S,
        preserve_mass_distribution: false,
        subject_mass: MASS_KG,
        symmetric: false,
    };
    let (sf, reports) = compute_scale_factors(&model, Some(stat), &settings).unwrap();
    for r in &reports {
        eprintln!("scale {:10} {:.4}", r.name, r.factor);
        assert!(
            r.factor.is_finite() && (0.7..1.4).contains(&r.factor),
            "{}: {}",
            r.name,
            r.factor
        );
    }
    scale_model_def(def, &sf, false, MASS_KG)
}

/// Marker placement on the static window (Levenberg–Marquardt IK of the averaged pose), with
/// the coordinate tasks of OpenSim's subject01 scale setup (subtalar, MTP and lumbar
/// extension at 0, weight 1000).
fn place(def: &ModelDef, stat: &MarkerFrames, tasks: Vec<MarkerTask>) -> ModelDef {
    let mut coordinates = coordinate_tasks();
    coordinates.push(CoordinateTask {
        name: "lumbar_extension".into(),
        weight: 1000.0,
        target: CoordinateTarget::Value(0.0),
    });
    let settings = PlacementSettings {
        time_range: STATIC_S,
        markers: tasks,
        coordinates,
        move_markers: true,
        method: gaitlab_fit::IkMethod::LevenbergMarquardt,
    };
    let p = place_markers(def, stat, &settings).unwrap();
    eprintln!(
        "placement: static-pose marker RMS {:.1} mm, max {:.1} mm",
        1e3 * p.rms,
        1e3 * p.max
    );
    p.def
}

/// `(name, weight)` of the applied `IKMarkerTask`s of an OpenSim setup file.
fn ik_weights(setup: &Path) -> Vec<(String, f64)> {
    let txt = std::fs::read_to_string(setup).unwrap();
    let doc = roxmltree::Document::parse(&txt).unwrap();
    let child = |n: roxmltree::Node, tag: &str| {
        n.children()
            .find(|c| c.has_tag_name(tag))
            .and_then(|c| c.text())
            .unwrap_or("")
            .trim()
            .to_string()
    };
    doc.descendants()
        .filter(|n| n.has_tag_name("IKMarkerTask"))
        .filter(|n| child(*n, "apply") == "true")
        .map(|n| {
            (
                n.attribute("name").unwrap().to_string(),
                child(n, "weight").parse().unwrap(),
            )
        })
        .collect()
}

/// OpenSim's marker set: (name, body, location).
fn opensim_marker_set(path: &Path) -> Vec<(String, String, Vector3<f64>)> {
    let txt = std::fs::read_to_string(path).unwrap();
    let doc = roxmltree::Document::parse(&txt).unwrap();
    let text = |n: roxmltree::Node, tag: &str| {
        n.children()
            .find(|c| c.has_tag_name(tag))
            .and_then(|c| c.text())
            .unwrap()
            .trim()
            .to_string()
    };
    doc.descendants()
        .filter(|n| n.has_tag_name("Marker"))
        .map(|n| {
            let v: Vec<f64> = text(n, "location")
                .split_whitespace()
                .map(|x| x.parse().unwrap())
                .collect();
            (
                n.attribute("name").unwrap().to_string(),
                text(n, "body"),
                Vector3::new(v[0], v[1], v[2]),
            )
        })
        .collect()
}

/// OpenSim's IK setup holds subtalar and MTP at their defaults (weight 1000).
fn coordinate_tasks() -> Vec<CoordinateTask> {
    ["subtalar_angle_r", "mtp_angle_r", "subtalar_angle_l", "mtp_angle_l"]
        .iter()
        .map(|n| CoordinateTask {
            name: n.to_string(),
            weight: 1000.0,
            target: CoordinateTarget::Default,
        })
        .collect()
}

/// IK of the walk window on `def` with the walk's markers that the model has (weights of
/// OpenSim's IK setup, 1 for markers it lacks; `skip` left out).
fn walk_ik(def: &ModelDef, walk: &MarkerFrames, weights: &[(String, f64)], skip: &[String]) -> gaitlab_fit::IkResult {
    let model = Model::new(def.clone()).unwrap();
    let tasks: Vec<MarkerTask> = walk
        .names
        .iter()
        .filter(|n| model.marker_index(n).is_some() && !skip.contains(n))
        .map(|n| MarkerTask {
            name: n.clone(),
            weight: weights.iter().find(|(w, _)| w == n).map_or(1.0, |w| w.1),
        })
        .collect();
    let frames = walk.frame_range(WALK_S).unwrap();
    inverse_kinematics(
        &model,
        walk,
        &tasks,
        &coordinate_tasks(),
        frames,
        IkOptions::default(),
        None,
    )
    .unwrap()
}

/// RMS difference (deg) of a coordinate between two IK results.
fn rms_deg(a: &gaitlab_fit::IkResult, b: &gaitlab_fit::IkResult, coord: &str) -> f64 {
    let ia = a.coordinate_names.iter().position(|n| n == coord).unwrap();
    let ib = b.coordinate_names.iter().position(|n| n == coord).unwrap();
    let n = a.coordinates.len();
    let ss: f64 = (0..n)
        .map(|f| (a.coordinates[f][ia] - b.coordinates[f][ib]).powi(2))
        .sum();
    (ss / n as f64).sqrt().to_degrees()
}

fn print_table(rep: &Registration, opensim: &[(String, String, Vector3<f64>)]) {
    eprintln!(
        "{:14} {:10} {:10} {:>7} {:>8} {:>8} {:>7} {:>10} {:>7}  flags",
        "label", "body", "OpenSim", "spread", "resid", "walkres", "shift", "runner-up", "spread"
    );
    for m in &rep.markers {
        let os = opensim.iter().find(|o| o.0 == m.label).map_or("-", |o| o.1.as_str());
        eprintln!(
            "{:14} {:10} {:10} {:7.1} {:8.1} {:8.1} {:7.1} {:>10} {:7.1}  {}{}",
            m.label,
            m.body,
            os,
            1e3 * m.spread_m,
            1e3 * m.residual_m,
            1e3 * m.walking_residual_m,
            1e3 * m.static_walking_shift_m,
            m.runner_up.as_deref().unwrap_or("-"),
            1e3 * m.runner_up_spread_m.unwrap_or(f64::NAN),
            m.why.join("; "),
            m.ambiguity
                .as_ref()
                .map_or(String::new(), |a| format!(" [ambiguous: {a}]"))
        );
    }
    for u in &rep.unregistered {
        eprintln!("{:14} unregistered: {}", u.label, u.why);
    }
    for l in &rep.landmarks {
        eprintln!(
            "landmark {:12} ({:4} on {:8}) IK rms static {:5.1} mm walking {:5.1} mm, max {:5.1} mm",
            l.label,
            l.model_marker,
            l.body,
            1e3 * l.static_rms_m.unwrap_or(f64::NAN),
            1e3 * l.walking_rms_m.unwrap_or(f64::NAN),
            1e3 * l.max_m,
        );
    }
    eprintln!(
        "registration: {} registered, {} unregistered, {} static + {} walking frames, {:.3} s; untracked bodies {:?}; left out of the second pass {:?}",
        rep.markers.len(),
        rep.unregistered.len(),
        rep.frames_static,
        rep.frames_walking,
        rep.wall_s,
        rep.untracked_bodies,
        rep.left_out_of_second_pass
    );
}

/// OpenSim's marker set mapped by hand onto `scaled`: the markers the built-in model has are
/// its landmarks (renamed to their labels, its generic offsets); every other one goes on the
/// body OpenSim's set names, at OpenSim's location as the first guess.
fn opensim_set_on(scaled: &ModelDef, lm: &[Landmark], opensim: &[(String, String, Vector3<f64>)]) -> ModelDef {
    let mut d = scaled.clone();
    d.markers.retain(|m| lm.iter().any(|l| l.model_marker == m.name));
    for m in d.markers.iter_mut() {
        m.name = lm.iter().find(|l| l.model_marker == m.name).unwrap().label.clone();
    }
    for (n, b, o) in opensim {
        if !lm.iter().any(|l| &l.label == n) {
            d.markers.push(MarkerDef {
                name: n.clone(),
                body: b.clone(),
                offset: *o,
                fixed: false,
            });
        }
    }
    d
}

/// Per-coordinate RMS differences (deg) of the flexion angles; prints them, returns the worst.
fn compare_flexion(ours: &gaitlab_fit::IkResult, theirs: &gaitlab_fit::IkResult, tag: &str) -> f64 {
    let mut worst = 0.0f64;
    for c in [
        "hip_flexion_r",
        "hip_flexion_l",
        "knee_angle_r",
        "knee_angle_l",
        "ankle_angle_r",
        "ankle_angle_l",
    ] {
        let r = rms_deg(ours, theirs, c);
        eprintln!("{tag}: {c:16} RMS difference {r:.2} deg");
        worst = worst.max(r);
    }
    for c in [
        "hip_adduction_r",
        "hip_adduction_l",
        "hip_rotation_r",
        "hip_rotation_l",
        "pelvis_tilt",
        "pelvis_list",
    ] {
        eprintln!(
            "{tag}: {c:16} RMS difference {:.2} deg (not asserted)",
            rms_deg(ours, theirs, c)
        );
    }
    worst
}

/// (1) scale with the landmarks and place them; (2) register every other marker, IK of the
/// walk with the TRC's own names; (3) reference: OpenSim's marker set mapped by hand, placed
/// on the same static pose (the placement IK has the landmarks only, so both models share
/// the static pose and differ only in the non-landmark bodies and offsets); (4) flexion
/// angles within 3 deg RMS, every registered marker on OpenSim's body, no flagged thigh or
/// shank marker. A second reference, placed with the whole task set of OpenSim's scale
/// setup, is printed, not asserted: OpenSim's generic foot and thigh locations then pull the
/// static pose by a few degrees, a calibration difference rather than a registration one.
#[test]
fn subject01_registration_matches_opensim_marker_set() {
    let Some(dir) = shared("opensim-models/Pipelines/Gait2354_Simbody") else {
        return;
    };
    let stat = MarkerFrames::read_trc(&dir.join("subject01_static.trc")).unwrap();
    let walk = MarkerFrames::read_trc(&dir.join("subject01_walk1.trc")).unwrap();
    let lm = landmarks();
    // (1) scale with the landmarks, place them on the static pose (OpenSim's scale-setup
    // weights, by label)
    let renamed = with_model_names(&stat, &lm);
    let scaled = scale_to_subject(&builtin_with_sacrum(), &renamed);
    let scale_weights = ik_weights(&dir.join("subject01_Setup_Scale.xml"));
    let weight_of = |label: &str| scale_weights.iter().find(|w| w.0 == label).unwrap().1;
    // the landmarks as placement tasks, by model name or by label
    let lm_tasks = |by_label: bool| -> Vec<MarkerTask> {
        lm.iter()
            .map(|l| MarkerTask {
                name: if by_label { &l.label } else { &l.model_marker }.clone(),
                weight: weight_of(&l.label),
            })
            .collect()
    };
    let placed = place(&scaled, &renamed, lm_tasks(false));
    // (2) register (the walk IK's coordinate tasks, subtalar and MTP held, in its IK too)
    let opts = RegisterOptions {
        coordinate_tasks: coordinate_tasks(),
        ..RegisterOptions::default()
    };
    let opensim = opensim_marker_set(&dir.join("gait2354_Scale_MarkerSet.xml"));
    let one_pass = RegisterOptions {
        second_pass: false,
        ..opts.clone()
    };
    let (registered1, rep1) = register(&placed, &stat, std::slice::from_ref(&walk), &lm, &one_pass).unwrap();
    eprintln!("--- first pass only");
    print_table(&rep1, &opensim);
    eprintln!("--- with the second pass");
    let (registered, rep) = register(&placed, &stat, std::slice::from_ref(&walk), &lm, &opts).unwrap();
    print_table(&rep, &opensim);
    let weights = ik_weights(&dir.join("subject01_Setup_IK.xml"));
    let flagged = |r: &Registration| -> Vec<String> {
        r.markers
            .iter()
            .filter(|m| m.flagged)
            .map(|m| m.label.clone())
            .collect()
    };
    let ours = walk_ik(&registered, &walk, &weights, &flagged(&rep));
    let ours1 = walk_ik(&registered1, &walk, &weights, &flagged(&rep1));
    // (3) references
    let by_hand = opensim_set_on(&scaled, &lm, &opensim);
    let theirs = walk_ik(&place(&by_hand, &stat, lm_tasks(true)), &walk, &weights, &[]);
    let all_tasks = scale_weights
        .iter()
        .map(|(n, w)| MarkerTask {
            name: n.clone(),
            weight: *w,
        })
        .collect();
    let theirs_all = walk_ik(&place(&by_hand, &stat, all_tasks), &walk, &weights, &[]);
    for (r, tag) in [
        (&ours, "registered"),
        (&ours1, "registered, one pass"),
        (&theirs, "OpenSim set"),
    ] {
        eprintln!(
            "walk IK marker RMS {:.1} mm over {} markers ({tag})",
            1e3 * r.summary().0,
            r.marker_names.len()
        );
    }
    // (4) joint angles, bodies, flags
    let worst = compare_flexion(&ours, &theirs, "registered vs OpenSim set");
    compare_flexion(&ours1, &theirs, "registered (one pass) vs OpenSim set");
    compare_flexion(
        &ours,
        &theirs_all,
        "registered vs OpenSim set placed with all its tasks",
    );
    compare_flexion(&theirs, &theirs_all, "OpenSim set: landmark placement vs all tasks");
    assert!(worst < 3.0, "flexion angles differ by {worst:.2} deg RMS");
    for m in &rep.markers {
        if let Some(o) = opensim.iter().find(|o| o.0 == m.label) {
            assert_eq!(
                m.body, o.1,
                "{}: registered on {}, OpenSim's set has {}",
                m.label, m.body, o.1
            );
        }
        let cluster = m.label.contains("Thigh") || m.label.contains("Shank");
        assert!(!(cluster && m.flagged), "{}: flagged ({:?})", m.label, m.why);
    }
    // every marker of OpenSim's set that the walk has is registered
    for (n, _, _) in &opensim {
        if walk.index_of(n).is_some() && !lm.iter().any(|l| &l.label == n) {
            assert!(rep.marker(n).is_some(), "{n}: not registered");
        }
    }
    assert!(rep.wall_s < 10.0, "registration took {:.1} s", rep.wall_s);
}
