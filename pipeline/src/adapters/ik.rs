//! `ik`: inverse kinematics per trial on the session's model (weighted least squares on the
//! synchronised markers; `gaitlab-fit`). Lab axes: when `[events] vertical_axis = "z"` the
//! markers are rotated into the model's y-up frame, (x, y, z)_lab -> (x, z, -y)_model.

use gaitlab_body as body;
use gaitlab_fit as fit;
use gaitlab_mocap::MarkerData;
use gaitlab_table::Table;
use nalgebra::Vector3;

use super::{node, section, trial_of};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::Session;

pub struct Ik;

/// Lab to model axes for the session's vertical axis.
pub fn lab_to_model(s: &Session, p: [f64; 3]) -> Vector3<f64> {
    match s.file.events.vertical_axis.as_str() {
        "z" => Vector3::new(p[0], p[2], -p[1]),
        "x" => Vector3::new(p[1], p[0], -p[2]),
        _ => Vector3::new(p[0], p[1], p[2]),
    }
}

/// The model variant of a trial: the `[model]` variant, plus `orthoses` (the KAFO segments'
/// mass, ankle/subtalar/MTP locked) when the trial's `device` lists orthoses and the variant
/// does not have them already. `None` (session-level stages): the `[model]` variant.
pub fn model_variant(s: &Session, trial: Option<&crate::session::Trial>) -> String {
    let v = &s.file.model.variant;
    let base = if v.is_empty() || v == "none" {
        String::new()
    } else {
        v.clone()
    };
    let orth = trial.is_some_and(|t| t.devices().contains(&crate::session::Device::Orthoses));
    if orth && !base.split('+').any(|p| p == "orthoses") {
        if base.is_empty() {
            "full+orthoses".into()
        } else {
            format!("{base}+orthoses")
        }
    } else {
        base
    }
}

/// The model of node `inp.unit()`: the `scale` stage's scaled model when `[scale]` is
/// enabled, else the `[model]` source; the trial's [`model_variant`] applied on top (the
/// `[model]` variant for session-level units).
pub fn load_model(s: &Session, inp: &Inputs) -> Result<body::Model, StageError> {
    load_model_for(s, inp, s.trial(inp.unit()))
}

/// [`load_model`] for a given trial (or none: the session model).
pub fn load_model_for(
    s: &Session,
    inp: &Inputs,
    trial: Option<&crate::session::Trial>,
) -> Result<body::Model, StageError> {
    let m = &s.file.model;
    let base = if s.file.scale.enabled {
        inp.path(&node("scale", super::scale::UNIT), super::scale::MODEL_FILE)?
            .display()
            .to_string()
    } else {
        source_spec(s)
    };
    let variant = model_variant(s, trial);
    let spec = if variant.is_empty() {
        base
    } else {
        format!("{base}?variant={variant}")
    };
    body::load_model(&spec)
        .map(|(m, _)| m)
        .map_err(|e| StageError::input(format!("model {}: {e}", m.source)))
}

/// The `[model]` source as a `body::load_model` spec (no variant): `builtin:...` as given, a
/// file resolved against the session folder.
pub fn source_spec(s: &Session) -> String {
    let src = &s.file.model.source;
    if src.starts_with("builtin:") {
        src.clone()
    } else {
        s.resolve(std::path::Path::new(src)).display().to_string()
    }
}

/// Upstream nodes every model-using stage needs: the scaled model when scaling is on.
pub fn model_deps(s: &Session) -> Vec<crate::engine::NodeId> {
    if s.file.scale.enabled {
        vec![node("scale", super::scale::UNIT)]
    } else {
        vec![]
    }
}

pub fn model_files(s: &Session) -> Vec<std::path::PathBuf> {
    if s.file.model.source.starts_with("builtin:") {
        vec![]
    } else {
        vec![s.resolve(std::path::Path::new(&s.file.model.source))]
    }
}

/// `time_s` + one column per model coordinate (rad / m).
pub fn coordinates_table(times: &[f64], names: &[String], rows: &[Vec<f64>]) -> Table {
    let mut t = Table::new();
    t.push("time_s", times.to_vec()).expect("fresh");
    for (k, n) in names.iter().enumerate() {
        t.push(n.clone(), rows.iter().map(|r| r[k]).collect())
            .expect("same length");
    }
    t
}

impl StageDef<Session> for Ik {
    fn name(&self) -> &'static str {
        "ik"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "inverse kinematics on the session model (weighted marker least squares, bounded)"
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !s.file.ik.enabled {
            return Ok(vec![]);
        }
        Ok(s.file
            .trials
            .iter()
            // a crutch calibration capture has crutch markers only
            .filter(|t| t.kind != crate::session::TrialKind::CrutchCalibration)
            .map(|t| NodePlan {
                unit: t.name.clone(),
                files: model_files(s),
                deps: [vec![node("sync", &t.name)], model_deps(s)].concat(),
                config: serde_json::json!({
                    "ik": section(&s.file.ik),
                    "model": section(&s.file.model),
                    "model_variant": model_variant(s, Some(t)),
                    "vertical_axis": s.file.events.vertical_axis,
                }),
            })
            .collect())
    }

    fn run(&self, s: &Session, inp: &Inputs) -> Result<Outputs, StageError> {
        let model = load_model(s, inp)?;
        fit_trial(s, inp, &model)
    }
}

/// Synchronised markers (lab frame) as `fit`'s frames in the model axes.
pub fn marker_frames(s: &Session, md: &MarkerData, source: &std::path::Path) -> fit::MarkerFrames {
    let nm = md.labels.len();
    fit::MarkerFrames {
        times: md.times_s(),
        names: md.labels.clone(),
        xyz: (0..md.n_frames)
            .map(|f| (0..nm).map(|k| lab_to_model(s, md.get(f, k))).collect())
            .collect(),
        source: source.to_path_buf(),
    }
}

/// The `[ik]` weight of marker `name` (`None` when excluded), as the IK task set uses it.
pub fn marker_weight(s: &Session, name: &str) -> Option<f64> {
    let cfg = &s.file.ik;
    (!cfg.exclude.iter().any(|e| e == name)).then(|| cfg.weights.get(name).copied().unwrap_or(cfg.default_weight))
}

/// IK of the trial `inp.unit()` on `model` (its synchronised markers that the model has):
/// coordinates, marker errors, an OpenSim `.mot` and a summary.
pub fn fit_trial(s: &Session, inp: &Inputs, model: &body::Model) -> Result<Outputs, StageError> {
    let trial = trial_of(s, inp.unit())?;
    let md = MarkerData::from_table(&inp.table(&node("sync", inp.unit()), "markers")?)
        .map_err(|e| StageError::Internal(e.to_string()))?;
    let frames = marker_frames(s, &md, &trial.files[0]);
    let cfg = &s.file.ik;
    let tasks: Vec<fit::MarkerTask> = model
        .marker_names()
        .iter()
        .filter(|n| md.index_of(n).is_some())
        .filter_map(|n| {
            marker_weight(s, n).map(|weight| fit::MarkerTask {
                name: n.to_string(),
                weight,
            })
        })
        .collect();
    if tasks.len() < 4 {
        return Err(StageError::input(format!(
            "trial {}: only {} of the model's markers are in the capture (need at least 4); model markers: {}",
            trial.name,
            tasks.len(),
            model.marker_names().join(", ")
        )));
    }
    if md.n_frames == 0 {
        return Err(StageError::input(format!("trial {}: no marker frames", trial.name)));
    }
    let coord_tasks: Vec<fit::CoordinateTask> = cfg
        .coordinate_weights
        .iter()
        .map(|(n, w)| fit::CoordinateTask {
            name: n.clone(),
            weight: *w,
            target: fit::CoordinateTarget::Default,
        })
        .collect();
    let r = fit::inverse_kinematics(
        model,
        &frames,
        &tasks,
        &coord_tasks,
        (0, md.n_frames - 1),
        fit::IkOptions::default(),
        None,
    )
    .map_err(|e| StageError::input(e.to_string()))?;
    let mut out = Outputs::new();
    out.table("q", coordinates_table(&r.times, &r.coordinate_names, &r.coordinates));
    let mut err = Table::new();
    err.push("time_s", r.times.clone()).expect("fresh");
    err.push("rms_m", r.frames.iter().map(|f| f.rms).collect())
        .expect("len");
    err.push("max_m", r.frames.iter().map(|f| f.max).collect())
        .expect("len");
    for (k, n) in r.marker_names.iter().enumerate() {
        err.push(format!("{n}_m"), r.frames.iter().map(|f| f.marker_error[k]).collect())
            .expect("len");
    }
    out.table("marker_errors", err);
    // OpenSim motion file (degrees for rotations), as OpenSim's IK writes it
    let mut mot = Table::new();
    mot.push("time_s", r.times.clone()).expect("fresh");
    for (k, n) in r.coordinate_names.iter().enumerate() {
        let c = model.coordinate(k);
        let deg = c.def.motion != body::MotionType::Translational;
        mot.push(
            n.clone(),
            r.coordinates
                .iter()
                .map(|row| if deg { row[k].to_degrees() } else { row[k] })
                .collect(),
        )
        .expect("len");
    }
    let st = gaitlab_mocap::opensim_io::Storage::new("ik", Some(true), mot);
    let tmp = std::env::temp_dir().join(format!("gaitlab-ik-{}-{}.mot", std::process::id(), inp.unit()));
    gaitlab_mocap::opensim_io::write_storage(&tmp, &st).map_err(|e| StageError::Internal(e.to_string()))?;
    let bytes = std::fs::read(&tmp).map_err(|e| StageError::Internal(e.to_string()))?;
    let _ = std::fs::remove_file(&tmp);
    out.file("ik.mot", bytes);
    let (rms, mx) = r.summary();
    let worst: Vec<serde_json::Value> = r
        .worst_markers()
        .into_iter()
        .take(5)
        .map(|(n, mean, max)| serde_json::json!({"marker": n, "mean_m": mean, "max_m": max}))
        .collect();
    out.json(
        "summary",
        serde_json::json!({ "marker_rms_m": rms, "marker_max_m": mx, "worst_markers": worst, "tasks": tasks.len() }),
    );
    if mx > 0.05 {
        out.note(format!(
            "trial {}: largest marker error {:.1} mm",
            trial.name,
            mx * 1000.0
        ));
    }
    Ok(out)
}
