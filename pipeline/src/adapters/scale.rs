//! `scale`: scale the session's generic model from the static trial (OpenSim Scale Tool
//! semantics, `gaitlab-fit`), then place its markers on the static pose. Outputs the scaled
//! model (`model.osim`, read back by `ik` and `id`; `model.json`, its internal description),
//! the scale set (`scale_set.xml`, OpenSim format), the static pose, the marker errors of the
//! static pose and a summary.

use gaitlab_body as body;
use gaitlab_fit as fit;
use gaitlab_mocap::MarkerData;
use gaitlab_opensim as opensim;
use gaitlab_table::Table;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

use super::spec::ModelSpec;
use super::{node, section};
use crate::engine::{Inputs, NodePlan, Outputs, StageDef, StageError};
use crate::session::{Axis, Session};

pub struct Scale;

/// What `scale` reads: the `[scale]` settings, the generic model, the subject's mass, the lab's
/// vertical axis and the static trial.
#[derive(Serialize, Deserialize)]
struct Config {
    scale: ScaleConfig,
    model: String,
    mass_kg: f64,
    vertical_axis: Axis,
    static_trial: String,
    static_file: PathBuf,
    /// The effective measurement set (listed so that status can say what changed).
    measurements: serde_json::Value,
}

pub const UNIT: &str = "session";

/// Name of the scaled model artifact.
pub const MODEL_FILE: &str = "model.osim";

fn input(e: impl std::fmt::Display) -> StageError {
    StageError::input(e)
}

/// Files the stage reads besides its upstream artifacts: the generic model, the setup and
/// the files the setup names with `file="..."` (task and measurement sets).
fn files(s: &Session) -> Vec<PathBuf> {
    let mut v = ModelSpec::of(s, None).files(s);
    if let Some(p) = &s.file.scale.setup {
        let p = s.resolve(p);
        if let Ok(txt) = std::fs::read_to_string(&p) {
            let dir = p.parent().map(|d| d.to_path_buf()).unwrap_or_default();
            for part in txt.split("file=\"").skip(1) {
                if let Some(end) = part.find('"') {
                    let f = dir.join(&part[..end]);
                    if f.is_file() {
                        v.push(f);
                    }
                }
            }
            if let Some(ms) = between(&txt, "<marker_set_file>", "</marker_set_file>") {
                let f = dir.join(ms.trim());
                if f.is_file() {
                    v.push(f);
                }
            }
        }
        v.push(p);
    }
    v
}

fn between<'a>(s: &'a str, a: &str, b: &str) -> Option<&'a str> {
    let i = s.find(a)? + a.len();
    let j = s[i..].find(b)? + i;
    Some(&s[i..j])
}

/// Measurements of the `[scale]` table (or the built-in model's default set).
fn inline_measurements(c: &ScaleConfig, model_source: &str) -> Vec<opensim::setup::Measurement> {
    if c.measurement.is_empty() && model_source == "builtin:fullbody" {
        return body::builtin::measurement_set()
            .into_iter()
            .map(|m| opensim::setup::Measurement {
                name: m.name,
                apply: true,
                marker_pairs: m.pairs,
                bodies: m.bodies.into_iter().map(|b| (b, vec![0, 1, 2])).collect(),
            })
            .collect();
    }
    c.measurement
        .iter()
        .map(|m| opensim::setup::Measurement {
            name: m.name.clone(),
            apply: true,
            marker_pairs: m.pairs.iter().map(|[a, b]| (a.clone(), b.clone())).collect(),
            bodies: m
                .bodies
                .iter()
                .map(|b| {
                    let axes = m.axes.chars().map(|c| (c as u8 - b'x') as usize).collect();
                    (b.clone(), axes)
                })
                .collect(),
        })
        .collect()
}

/// The built-in model's default measurements on a static trial that lacks some of their
/// markers (another lab's marker set, under the model's names after the landmark mapping):
/// a measurement that lacks any of its pairs takes its landmark pair (ASIS–ASIS for the pelvis, ASIS–shoulder for the torso, ASIS–knee for the thigh,
/// knee–ankle for the shank, heel–toe for the foot: OpenSim's subject01 measurements), else
/// keeps the pairs it has; an arm segment with none scales with the torso; anything else left
/// without a pair is dropped (its bodies unscaled). Returns what changed, for the stage's note.
fn adapt_builtin_measurements(ms: &mut Vec<opensim::setup::Measurement>, has: impl Fn(&str) -> bool) -> Vec<String> {
    let fallback = |name: &str| -> Vec<(String, String)> {
        let (seg, side) = name.rsplit_once('_').map_or((name, ""), |(a, b)| (a, b));
        let u = side.to_uppercase();
        let pair = |a: &str, b: &str| vec![(format!("{u}{a}"), format!("{u}{b}"))];
        match (seg, side) {
            ("pelvis", _) => vec![("RASI".into(), "LASI".into())],
            ("torso", _) => vec![("RASI".into(), "RSHO".into()), ("LASI".into(), "LSHO".into())],
            ("thigh", "r" | "l") => pair("ASI", "KNE"),
            ("shank", "r" | "l") => pair("KNE", "ANK"),
            ("foot", "r" | "l") => pair("HEE", "TOE"),
            _ => vec![],
        }
    };
    let mut notes = vec![];
    let mut to_torso = vec![];
    for m in ms.iter_mut() {
        let before = m.marker_pairs.len();
        m.marker_pairs.retain(|(a, b)| has(a) && has(b));
        let fb: Vec<(String, String)> = fallback(&m.name)
            .into_iter()
            .filter(|(a, b)| has(a) && has(b))
            .collect();
        // a partial set keeps widths (knee, ankle) but loses the length: the landmark pair wins
        if m.marker_pairs.len() < before && !fb.is_empty() {
            m.marker_pairs.clear();
        }
        if m.marker_pairs.is_empty() {
            m.marker_pairs = fb;
            if m.marker_pairs.is_empty() {
                let arm = ["upper_arm", "forearm", "hand"].iter().any(|a| m.name.starts_with(a));
                if arm {
                    to_torso.extend(m.bodies.drain(..));
                }
                notes.push(format!(
                    "measurement {} has none of its markers: {}",
                    m.name,
                    if arm {
                        "its bodies scale with the torso"
                    } else {
                        "its bodies are not scaled"
                    }
                ));
            } else {
                let p: Vec<String> = m.marker_pairs.iter().map(|(a, b)| format!("{a}-{b}")).collect();
                notes.push(format!("measurement {} by {}", m.name, p.join(", ")));
            }
        } else if m.marker_pairs.len() < before {
            notes.push(format!(
                "measurement {}: {} of {} pairs",
                m.name,
                m.marker_pairs.len(),
                before
            ));
        }
    }
    ms.retain(|m| !m.marker_pairs.is_empty());
    if let Some(t) = ms.iter_mut().find(|m| m.name == "torso") {
        t.bodies.extend(to_torso);
    }
    notes
}

/// The marker placement's tasks and method: the setup's placer (its task set and coordinate
/// tasks) or the `[scale]` weights, on the scaled model `smodel`.
fn placement_settings(
    c: &ScaleConfig,
    placer: Option<&(opensim::setup::PlacerParts, PathBuf)>,
    smodel: &body::Model,
    data: &fit::MarkerFrames,
    range: [f64; 2],
    st_name: &str,
) -> Result<fit::scale::PlacementSettings, StageError> {
    let (markers, coordinates, move_markers) = match placer {
        Some((pl, setup)) => {
            let t0 = range[0].max(data.times[0]);
            let coords = fit::setup::coordinate_tasks(
                smodel,
                &pl.tasks.coordinates,
                pl.coordinate_file.as_deref(),
                &[t0],
                setup,
            )
            .map_err(input)?;
            (fit::setup::marker_tasks(&pl.tasks.markers), coords, pl.move_markers)
        }
        None => (
            smodel
                .marker_names()
                .iter()
                .filter(|n| data.index_of(n).is_some())
                .map(|n| fit::MarkerTask {
                    name: n.to_string(),
                    weight: c.weights.get(*n).copied().unwrap_or(c.default_weight),
                })
                .collect(),
            super::ik::default_value_tasks(&c.coordinate_weights),
            true,
        ),
    };
    for m in &markers {
        if data.index_of(&m.name).is_none() {
            return Err(input(format!(
                "static trial {}: marker '{}' of the placement task set is not in the capture",
                st_name, m.name
            )));
        }
    }
    if markers.len() < 4 {
        return Err(input(format!(
            "static trial {}: only {} model markers to place the model with (need at least 4)",
            st_name,
            markers.len()
        )));
    }
    Ok(fit::scale::PlacementSettings {
        time_range: range,
        markers,
        coordinates,
        move_markers,
        method: if c.opensim_compatible {
            fit::IkMethod::OpensimAssembler { accuracy: 1e-4 }
        } else {
            fit::IkMethod::LevenbergMarquardt
        },
    })
}

impl StageDef<Session> for Scale {
    fn name(&self) -> &'static str {
        "scale"
    }
    fn version(&self) -> u32 {
        1
    }
    fn about(&self) -> &'static str {
        "scale the model from the static trial (measurement sets, mass) and place its markers"
    }
    fn code(&self) -> std::collections::BTreeMap<String, String> {
        super::code!()
    }
    fn plan(&self, s: &Session) -> Result<Vec<NodePlan>, String> {
        if !s.file.scale.enabled {
            return Ok(vec![]);
        }
        let st = s.static_trial()?;
        Ok(vec![NodePlan {
            unit: UNIT.into(),
            files: files(s),
            deps: vec![node("sync", &st.name), node("markers", &st.name)],
            config: section(&Config {
                scale: s.file.scale.clone(),
                model: s.file.model.source.clone(),
                mass_kg: s.file.subject.mass_kg,
                vertical_axis: s.file.events.vertical_axis,
                static_trial: st.name.clone(),
                static_file: st.files[0].clone(),
                measurements: inline_measurements(&s.file.scale, &s.file.model.source)
                    .iter()
                    .map(|m| {
                        serde_json::json!({
                            "name": m.name, "pairs": m.marker_pairs, "bodies": m.bodies,
                        })
                    })
                    .collect(),
            }),
        }])
    }

    fn run(&self, inp: &Inputs) -> Result<Outputs, StageError> {
        let cfg: Config = inp.config_as()?;
        let c = &cfg.scale;
        let st_name = &cfg.static_trial;
        let source = ModelSpec {
            source: cfg.model.clone(),
            variant: String::new(),
            scaled: false,
            registered: false,
            vertical_axis: cfg.vertical_axis,
        };
        let model_src = PathBuf::from(source.source_spec(inp)?);
        let generic = source.load(inp)?;
        let mut def = generic.def().clone();
        // name the source as the session does, not by its absolute path (the artifact must not
        // depend on where the session folder is)
        for n in def.notes.iter_mut().filter(|n| n.starts_with("source: ")) {
            *n = format!("source: {}", cfg.model);
        }
        let md = MarkerData::from_table(&inp.table(&node("sync", st_name), "markers")?)
            .map_err(|e| StageError::Internal(e.to_string()))?;
        if md.n_frames == 0 {
            return Err(input(format!("static trial {st_name}: no marker frames")));
        }
        let data = super::ik::marker_frames(cfg.vertical_axis, &md, &cfg.static_file);
        // the capture's landmark labels under the model's marker names (a lab's own names)
        let trial_lm = super::markers::landmarks(inp, st_name)?;
        super::register::with_sacrum(&mut def, &cfg.model, &trial_lm);
        let names: Vec<String> = def.markers.iter().map(|m| m.name.clone()).collect();
        let pairs = super::register::correspondence(
            &super::register::model_landmarks(&cfg.model, &names),
            &names,
            &trial_lm,
            &data.names,
        );
        let data = super::register::with_model_names(data, &pairs);
        let whole = [data.times[0], *data.times.last().unwrap()];
        // what to do: from the OpenSim setup, or from the [scale] table
        let (mut settings, placer) = match &c.setup {
            Some(p) => {
                let p = inp.file(p)?;
                let parts = opensim::setup::read_scale_setup_parts(&p).map_err(input)?;
                if let Some(ms) = &parts.marker_set_file {
                    let markers = opensim::setup::read_marker_set(ms).map_err(input)?;
                    fit::setup::update_marker_set(&mut def, &markers);
                }
                let settings = parts.scaler.unwrap_or(opensim::setup::ScaleSettings {
                    order: vec![],
                    measurements: vec![],
                    manual: vec![],
                    time_range: whole,
                    preserve_mass_distribution: false,
                    subject_mass: -1.0,
                    symmetric: false,
                });
                (settings, parts.placer.map(|pl| (pl, p.clone())))
            }
            None => (
                opensim::setup::ScaleSettings {
                    order: vec![
                        opensim::setup::ScalingStep::Measurements,
                        opensim::setup::ScalingStep::ManualScale,
                    ],
                    measurements: inline_measurements(c, &cfg.model),
                    manual: c
                        .manual
                        .iter()
                        .map(|m| opensim::setup::ManualScale {
                            segment: m.body.clone(),
                            factors: m.factors,
                            apply: true,
                        })
                        .collect(),
                    time_range: whole,
                    preserve_mass_distribution: c.preserve_mass_distribution,
                    subject_mass: -1.0,
                    symmetric: false,
                },
                None,
            ),
        };
        if let Some(r) = c.time_range_s {
            settings.time_range = r;
        }
        settings.subject_mass = cfg.mass_kg;
        settings.symmetric = c.symmetric;
        let adapted = if c.setup.is_none() && c.measurement.is_empty() && cfg.model == "builtin:fullbody" {
            adapt_builtin_measurements(&mut settings.measurements, |n| data.index_of(n).is_some())
        } else {
            vec![]
        };
        data.frame_range(settings.time_range).map_err(input)?;
        let generic =
            body::Model::new(def.clone()).map_err(|e| input(format!("model {}: {e}", model_src.display())))?;
        // OpenSim skips bodies a measurement names but the model lacks (gait2354's setup names
        // patellae): so do we, and say so
        let mut skipped = vec![];
        for m in settings.measurements.iter().filter(|m| m.apply) {
            for (b, _) in &m.bodies {
                if generic.body_index(b).is_none() {
                    skipped.push(format!("{} ({b})", m.name));
                }
            }
        }
        let uses_meas = settings.order.contains(&opensim::setup::ScalingStep::Measurements);
        if uses_meas {
            fit::scale::check_measurement_markers(&generic, &model_src, &data, &settings.measurements)
                .map_err(input)?;
        }
        let (factors, reports) = fit::scale::compute_scale_factors(&generic, Some(&data), &settings).map_err(input)?;
        if let Some(r) = reports.iter().find(|r| !r.factor.is_finite()) {
            return Err(input(format!(
                "static trial {}: measurement '{}' has no valid marker distance (a marker is missing in every frame of the window)",
                st_name, r.name
            )));
        }
        let scaled = fit::scale::scale_model_def(
            &def,
            &factors,
            settings.preserve_mass_distribution,
            settings.subject_mass,
        );
        let smodel = body::Model::new(scaled.clone()).map_err(|e| StageError::Internal(e.to_string()))?;
        // marker placement
        let placement = if c.place_markers {
            let range = c.time_range_s.unwrap_or(match &placer {
                Some((pl, _)) => pl.time_range,
                None => settings.time_range,
            });
            let ps = placement_settings(c, placer.as_ref(), &smodel, &data, range, st_name)?;
            Some(fit::scale::place_markers(&scaled, &data, &ps).map_err(input)?)
        } else {
            None
        };
        let final_def = placement.as_ref().map_or(scaled.clone(), |p| p.def.clone());
        let final_model = body::Model::new(final_def).map_err(|e| StageError::Internal(e.to_string()))?;
        let mut out = Outputs::new();
        if !adapted.is_empty() {
            out.note(format!("static trial {st_name}: {}", adapted.join("; ")));
        }
        if !skipped.is_empty() {
            out.note(format!(
                "measurements name bodies the model lacks (not scaled): {}",
                skipped.join(", ")
            ));
        }
        out.file(MODEL_FILE, opensim::osim::to_osim_string(&final_model).into_bytes());
        // the internal form (bodies, joints, coordinates, markers; `gaitlab model info --json`)
        out.json("model", final_model.info_json());
        let segs: Vec<String> = def.bodies.iter().map(|b| b.name.clone()).collect();
        out.file(
            "scale_set.xml",
            opensim::setup::scale_set_xml(&segs, &factors).into_bytes(),
        );
        let mut js = serde_json::json!({
            "static_trial": st_name,
            "time_range_s": settings.time_range,
            "symmetric": settings.symmetric,
            "factors": factors,
            "measurements": reports.iter().map(|r| serde_json::json!({
                "name": r.name,
                "factor": r.factor,
                "pairs": r.pairs.iter().map(|(a, b, md, ed)| serde_json::json!({
                    "markers": [a, b], "model_m": md, "experiment_m": ed,
                })).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "mass_kg": final_model.total_mass(),
        });
        if let Some(p) = &placement {
            let mut pose = Table::new();
            pose.push("time_s", vec![p.time]).expect("fresh");
            for k in 0..smodel.n_coordinates() {
                pose.push(smodel.coordinate(k).def.name.clone(), vec![p.coordinates[k]])
                    .expect("one row");
            }
            out.table("static_pose", pose);
            let mut err = Table::new();
            for (n, e) in p.marker_names.iter().zip(&p.marker_errors) {
                err.push(format!("{n}_m"), vec![*e]).expect("one row");
            }
            out.table("marker_errors", err);
            let mut worst: Vec<(&String, f64)> = p
                .marker_names
                .iter()
                .zip(p.marker_errors.iter().copied())
                .filter(|(_, e)| e.is_finite())
                .collect();
            worst.sort_by(|a, b| b.1.total_cmp(&a.1));
            js["placement"] = serde_json::json!({
                "marker_rms_m": p.rms,
                "marker_max_m": p.max,
                "worst_markers": worst.iter().take(5).map(|(n, e)| serde_json::json!({"marker": n, "error_m": e})).collect::<Vec<_>>(),
                "moved": p.moved,
            });
            if p.max > 0.03 {
                out.note(format!(
                    "static trial {}: largest marker error of the static pose {:.1} mm ({})",
                    st_name,
                    p.max * 1000.0,
                    worst[0].0
                ));
            }
        }
        out.json("summary", js);
        Ok(out)
    }
}

// ---- the stage's settings (`[scale]` of the session) ----

/// Model scaling from the static trial (OpenSim Scale Tool semantics) and marker placement.
/// When enabled, `ik` and `id` use the scaled model (the `[model]` variant is applied on top).
#[derive(Clone, Debug, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleConfig {
    #[serde(default)]
    pub enabled: bool,
    /// Static trial (default: the session's only `kind = "static"` trial).
    pub static_trial: Option<String>,
    /// OpenSim `Setup_Scale.xml` (relative to the session file): its measurement set, manual
    /// scales, scaling order, time ranges, `preserve_mass_distribution` and marker-placer task
    /// set are used; its model and marker files are not (the session's `[model]` and static
    /// trial are), and the subject mass is `[subject] mass_kg`. Without a setup, the
    /// measurements below are used (none given + `builtin:fullbody`: its default set).
    pub setup: Option<PathBuf>,
    /// Window of the static trial (s) for the measurements and the placement (default: all).
    pub time_range_s: Option<[f64; 2]>,
    /// Average `_r`/`_l` factors (thesis §2.4); OpenSim does not (default false).
    #[serde(default)]
    pub symmetric: bool,
    /// Keep the generic model's mass distribution (default true; ignored with a setup,
    /// which says it itself).
    #[serde(default = "crate::session::yes")]
    pub preserve_mass_distribution: bool,
    /// Move the non-fixed model markers onto the static pose (default true).
    #[serde(default = "crate::session::yes")]
    pub place_markers: bool,
    /// Solve the static pose as OpenSim's MarkerPlacer does (Simbody's L-BFGS(-B) and its
    /// early stop, accuracy 1e-4) to reproduce OpenSim's placed markers; false (default):
    /// to the optimum (a lower marker error).
    #[serde(default)]
    pub opensim_compatible: bool,
    #[serde(default)]
    pub measurement: Vec<MeasurementConfig>,
    /// Manual scale factors per body, applied after the measurements.
    #[serde(default)]
    pub manual: Vec<ManualScaleConfig>,
    /// Marker-placement weights (as `[ik]`).
    #[serde(default = "crate::session::one")]
    pub default_weight: f64,
    #[serde(default)]
    pub weights: std::collections::BTreeMap<String, f64>,
    /// Coordinate tasks of the placement: weight of keeping a coordinate at its default.
    #[serde(default)]
    pub coordinate_weights: std::collections::BTreeMap<String, f64>,
}

/// One measurement: the mean of experimental / model distance over the marker pairs scales
/// `axes` of `bodies`.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MeasurementConfig {
    pub name: String,
    pub pairs: Vec<[String; 2]>,
    pub bodies: Vec<String>,
    /// Any of `x`, `y`, `z` (default `xyz`).
    #[serde(default = "xyz")]
    pub axes: String,
}

fn xyz() -> String {
    "xyz".into()
}

#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ManualScaleConfig {
    pub body: String,
    pub factors: [f64; 3],
}
