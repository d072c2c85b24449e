//! `ik`: inverse kinematics per trial on the session's model (weighted least squares on the
//! synchronised markers; `gaitlab-fit`). Lab axes: when `[events] vertical_axis = "z"` the
//! markers are rotated into the model's y-up frame, (x, y, z)_lab -> (x, z, -y)_model.

use gaitlab_body as body;
use gaitlab_fit as fit;
use gaitlab_mocap::MarkerData;
use gaitlab_table::Table;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::spec::{lab_to_model, ModelSpec};
use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Axis, Session};

pub struct Ik;

/// What an IK node reads: the `[ik]` settings, its model and its marker file's name (for
/// messages).
#[derive(Serialize, Deserialize)]
struct Config {
    ik: IkConfig,
    model: ModelSpec,
    marker_file: PathBuf,
}

/// The settings of one IK fit on a given model (`ik` and `ik_crutch`).
pub struct Fit<'a> {
    pub ik: &'a IkConfig,
    pub vertical_axis: Axis,
    pub marker_file: &'a Path,
    /// Capture label -> model marker of the generic model (a registered model's markers carry
    /// the capture's labels; `[ik] weights` and `exclude` may name either).
    pub aliases: std::collections::BTreeMap<String, String>,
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
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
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
            .map(|t| {
                let model = ModelSpec::of(s, Some(t));
                NodePlan {
                    unit: t.name.clone(),
                    files: model.files(s),
                    deps: [vec![node("sync", &t.name)], model.deps()].concat(),
                    config: section(&Config {
                        ik: s.file.ik.clone(),
                        model,
                        marker_file: t.files[0].clone(),
                    }),
                }
            })
            .collect())
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let c: Config = inp.config_as()?;
        let model = c.model.load(inp)?;
        let aliases = if c.model.registered {
            serde_json::from_value(inp.json(&node("register", super::register::UNIT), "aliases")?)
                .map_err(|e| StageError::Internal(format!("aliases.json: {e}")))?
        } else {
            Default::default()
        };
        let fit = Fit {
            ik: &c.ik,
            vertical_axis: c.model.vertical_axis,
            marker_file: &c.marker_file,
            aliases,
        };
        fit_trial(&fit, inp, &model)
    }
}

/// Synchronised markers (lab frame) as `fit`'s frames in the model axes.
pub fn marker_frames(vertical: Axis, md: &MarkerData, source: &Path) -> fit::MarkerFrames {
    let nm = md.labels.len();
    fit::MarkerFrames {
        times: md.times_s(),
        names: md.labels.clone(),
        xyz: (0..md.n_frames)
            .map(|f| (0..nm).map(|k| lab_to_model(vertical, md.get(f, k))).collect())
            .collect(),
        source: source.to_path_buf(),
    }
}

/// Coordinate tasks holding each named coordinate at its model default, at its weight (as
/// OpenSim's `IKCoordinateTask` with `default_value`): `[ik]`/`[scale] coordinate_weights`.
pub fn default_value_tasks(weights: &std::collections::BTreeMap<String, f64>) -> Vec<fit::CoordinateTask> {
    weights
        .iter()
        .map(|(n, w)| fit::CoordinateTask {
            name: n.clone(),
            weight: *w,
            target: fit::CoordinateTarget::Default,
        })
        .collect()
}

/// The `[ik]` weight of marker `name` (`None` when excluded), as the IK task set uses it.
pub fn marker_weight(cfg: &IkConfig, name: &str) -> Option<f64> {
    (!cfg.exclude.iter().any(|e| e == name)).then(|| cfg.weights.get(name).copied().unwrap_or(cfg.default_weight))
}

/// IK of the trial `inp.unit()` on `model` (its synchronised markers that the model has):
/// coordinates, marker errors, an OpenSim `.mot` and a summary.
pub fn fit_trial(fit: &Fit, inp: &Inputs, model: &body::Model) -> Result<Outputs, StageError> {
    let trial = inp.unit();
    let md = MarkerData::from_table(&inp.table(&node("sync", inp.unit()), "markers")?)
        .map_err(|e| StageError::Internal(e.to_string()))?;
    let frames = marker_frames(fit.vertical_axis, &md, fit.marker_file);
    let cfg = fit.ik;
    let tasks: Vec<fit::MarkerTask> = model
        .marker_names()
        .iter()
        .filter(|n| md.index_of(n).is_some())
        .filter_map(|n| {
            // by the marker's name, else by the generic model's name of it
            let alias = fit.aliases.get(*n).map(|a| a.as_str());
            let excluded = [Some(*n), alias]
                .into_iter()
                .flatten()
                .any(|k| marker_weight(cfg, k).is_none());
            let weight = cfg.weights.get(*n).or_else(|| alias.and_then(|a| cfg.weights.get(a)));
            (!excluded).then(|| fit::MarkerTask {
                name: n.to_string(),
                weight: weight.copied().unwrap_or(cfg.default_weight),
            })
        })
        .collect();
    if tasks.len() < 4 {
        return Err(StageError::input(format!(
            "trial {}: only {} of the model's markers are in the capture (need at least 4); model markers: {}",
            trial,
            tasks.len(),
            model.marker_names().join(", ")
        )));
    }
    if md.n_frames == 0 {
        return Err(StageError::input(format!("trial {trial}: no marker frames")));
    }
    let coord_tasks = default_value_tasks(&cfg.coordinate_weights);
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
    let st = gaitlab_opensim::storage::Storage::new("ik", Some(true), mot);
    let tmp = std::env::temp_dir().join(format!("gaitlab-ik-{}-{}.mot", std::process::id(), inp.unit()));
    gaitlab_opensim::storage::write_storage(&tmp, &st).map_err(|e| StageError::Internal(e.to_string()))?;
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
        out.note(format!("trial {}: largest marker error {:.1} mm", trial, mx * 1000.0));
    }
    Ok(out)
}

// ---- the stage's settings (`[ik]` of the session) ----

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IkConfig {
    /// Run inverse kinematics on the session model (needs the model's markers in the captures).
    #[serde(default)]
    pub enabled: bool,
    /// Weight of every model marker present in the capture, unless listed in `weights`.
    #[serde(default = "crate::session::one")]
    pub default_weight: f64,
    #[serde(default)]
    pub weights: std::collections::BTreeMap<String, f64>,
    /// Model markers left out of the fit.
    #[serde(default)]
    pub exclude: Vec<String>,
    /// Coordinate tasks: weight of keeping a coordinate at its model default value (as
    /// OpenSim's `IKCoordinateTask` with `default_value`), e.g. `subtalar_angle_r = 1000`.
    #[serde(default)]
    pub coordinate_weights: std::collections::BTreeMap<String, f64>,
}

impl Default for IkConfig {
    fn default() -> Self {
        toml::from_str("").expect("defaults")
    }
}
